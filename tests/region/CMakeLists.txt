# malloc counting (tests/support/malloc_counter.hpp) for the allocation test of SensorObstacles
target_sources(${exe} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../support/malloc_counter.cpp)
