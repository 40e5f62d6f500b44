# safeteleop_dds_peer: the independent DDS peer of the bridge's DDS tests (issue 15). eProsima Fast DDS, types
# generated at build time by fastddsgen from idl/*.idl (written from the public ROS 2 and px4_msgs definitions).
# Nothing of safeteleop is linked into it or included by it (not even safeteleop_build_flags).
find_package(fastcdr QUIET)
find_package(fastrtps QUIET)
find_program(SAFETELEOP_FASTDDSGEN fastddsgen)
find_program(SAFETELEOP_JAVA java)
if(NOT fastcdr_FOUND OR NOT fastrtps_FOUND OR NOT SAFETELEOP_FASTDDSGEN OR NOT SAFETELEOP_JAVA)
  message(STATUS "safeteleop_dds_peer (the Fast DDS peer of the DDS tests) is NOT built: it needs Fast DDS "
                 "(fastrtps: ${fastrtps_FOUND}, fastcdr: ${fastcdr_FOUND}), fastddsgen (${SAFETELEOP_FASTDDSGEN}) "
                 "and java (${SAFETELEOP_JAVA}); Debian: libfastrtps-dev fastddsgen, which pulls in a JRE "
                 "(scripts/deps-extra.txt)")
  return()
endif()

set(dds_peer_idl_dir ${CMAKE_CURRENT_SOURCE_DIR}/idl)
set(dds_peer_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(dds_peer_idl_names builtin_interfaces std_msgs geometry_msgs nav_msgs sensor_msgs diagnostic_msgs px4_msgs
                       px4_msgs_v1_14)
set(dds_peer_idl_files)
set(dds_peer_gen_files)
foreach(name ${dds_peer_idl_names})
  list(APPEND dds_peer_idl_files ${dds_peer_idl_dir}/${name}.idl)
  list(APPEND dds_peer_gen_files ${dds_peer_gen_dir}/${name}.cxx ${dds_peer_gen_dir}/${name}PubSubTypes.cxx
       ${dds_peer_gen_dir}/${name}.h ${dds_peer_gen_dir}/${name}PubSubTypes.h)
endforeach()
# No -typeros2: the IDL already spells the ROS 2 wire names (pkg::msg::dds_::Name_), which fastddsgen then
# registers verbatim; -typeros2 would add a second dds_ module and a second underscore.
add_custom_command(
  OUTPUT ${dds_peer_gen_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${dds_peer_gen_dir}
  COMMAND ${SAFETELEOP_FASTDDSGEN} -replace -d ${dds_peer_gen_dir} -I ${dds_peer_idl_dir} ${dds_peer_idl_files}
  DEPENDS ${dds_peer_idl_files}
  COMMENT "fastddsgen: Fast DDS types of the DDS peer"
  VERBATIM)

add_executable(safeteleop_dds_peer dds_peer.cpp ${dds_peer_gen_files})
target_include_directories(safeteleop_dds_peer SYSTEM PRIVATE ${dds_peer_gen_dir})
target_link_libraries(safeteleop_dds_peer PRIVATE fastrtps fastcdr)
# Our warnings on our file; the generated code is eProsima's and compiled as it comes.
set_source_files_properties(dds_peer.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wall;-Wextra;-Wpedantic;$<$<BOOL:${SAFETELEOP_WERROR}>:-Werror>")
set_source_files_properties(${dds_peer_gen_files} PROPERTIES COMPILE_OPTIONS "-w")
