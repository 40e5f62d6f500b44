# The stages of the assistant's cycle (src/assist/*.hpp, internal to the module) are tested alone too.
target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/assist)
# malloc counting (tests/support/malloc_counter.hpp) for the sensor-obstacle cycle test
target_sources(${exe} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../support/malloc_counter.cpp)
