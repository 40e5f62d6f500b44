# safeteleop_add_module(<name> DEPS <targets...>)
#
# Creates library target `safeteleop_<name>` (alias `safeteleop::<name>`) from
# src/<name>/*.cpp and headers under include/safeteleop/<name>/. A module with no
# sources yet is an INTERFACE library, so dependents can link it before it exists.
set(SAFETELEOP_MODULES "" CACHE INTERNAL "")

function(safeteleop_add_module name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  set(target safeteleop_${name})
  file(GLOB sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(sources)
    add_library(${target} ${sources})
    target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE $<BUILD_INTERFACE:safeteleop_build_flags>)
    target_compile_features(${target} PUBLIC cxx_std_20)
    set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  endif()
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME safeteleop_${name})
  add_library(safeteleop::${name} ALIAS ${target})
  install(TARGETS ${target} EXPORT safeteleopTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(SAFETELEOP_MODULES ${SAFETELEOP_MODULES} ${target} CACHE INTERNAL "")
endfunction()
