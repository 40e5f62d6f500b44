# The stages of the assistant's cycle (src/assist/*.hpp, internal to the module) are tested alone too.
target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/assist)
# malloc counting (tests/support/malloc_counter.hpp) for the sensor-obstacle cycle test
target_sources(${exe} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../support/malloc_counter.cpp)
# the simulated depth camera of the sensor-obstacle cycle test (sim/depth_sensor.hpp)
target_link_libraries(${exe} PRIVATE safeteleop::sim)
