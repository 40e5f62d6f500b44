# A downstream project built against the installed package: find_package(safeteleop).
cmake_minimum_required(VERSION 3.25)
project(safeteleop_consumer LANGUAGES CXX)
find_package(safeteleop 0.1 REQUIRED)
# Every module is an exported target (safeteleop::<module>), plus the umbrella safeteleop::safeteleop.
foreach(module core geometry reach region qp mpc assist sim operator io flight report campaign bridge safeteleop)
  if(NOT TARGET safeteleop::${module})
    message(FATAL_ERROR "the installed package lacks safeteleop::${module}")
  endif()
endforeach()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE safeteleop::assist safeteleop::io)
