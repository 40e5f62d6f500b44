# A downstream project built against the installed package: find_package(safeteleop).
cmake_minimum_required(VERSION 3.25)
project(safeteleop_consumer LANGUAGES CXX)
find_package(safeteleop 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE safeteleop::safeteleop)
