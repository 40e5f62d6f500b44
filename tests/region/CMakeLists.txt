# malloc counting (tests/support/malloc_counter.hpp) for the allocation test of SensorObstacles
target_sources(${exe} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../support/malloc_counter.cpp)
# the simulated depth camera of the allocation test (sim/depth_sensor.hpp)
target_link_libraries(${exe} PRIVATE safeteleop::sim)
