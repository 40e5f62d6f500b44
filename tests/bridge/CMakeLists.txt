# Included by tests/CMakeLists.txt for safeteleop_bridge_tests (${exe}): the independent protocol peers are node
# scripts (node-mavlink from npm, installed by scripts/web-deps.sh into the build's web-deps/node_modules).
find_program(SAFETELEOP_NODE node)
set(SAFETELEOP_WEB_DEPS ${CMAKE_BINARY_DIR}/web-deps/node_modules
    CACHE PATH "node_modules with three and playwright-core (scripts/web-deps.sh installs them)")
target_compile_definitions(${exe} PRIVATE SAFETELEOP_NODE="${SAFETELEOP_NODE}"
                                          SAFETELEOP_NODE_MODULES="${SAFETELEOP_WEB_DEPS}")
# The DDS tests use the bridge's private typed readers and writers (src/bridge/dds_entities.hpp) and the
# idlc-generated types, to write and read raw messages on our side.
target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/bridge ${SAFETELEOP_IDL_DIR})
# The independent DDS peer (eProsima Fast DDS, tests/bridge/dds_peer) of test_dds_interop.cpp and the DDS
# closed loops; tests/CMakeLists.txt builds it before this file is read.
if(NOT TARGET safeteleop_dds_peer)
  message(FATAL_ERROR "the bridge's DDS tests need safeteleop_dds_peer (Fast DDS, fastddsgen): "
                      "run scripts/deps.sh, or configure with -DSAFETELEOP_BUILD_TESTS=OFF")
endif()
target_compile_definitions(${exe} PRIVATE SAFETELEOP_DDS_PEER="$<TARGET_FILE:safeteleop_dds_peer>")
add_dependencies(${exe} safeteleop_dds_peer)
# malloc counting (tests/support/malloc_counter.hpp): the DDS links' reads allocate nothing, even in Cyclone.
target_sources(${exe} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../support/malloc_counter.cpp)
