# Included by tests/CMakeLists.txt for safeteleop_report_tests (${exe}): the MCAP reader of the tests is node
# (@mcap/core from npm, installed by scripts/web-deps.sh into the build's web-deps/node_modules).
find_program(SAFETELEOP_NODE node)
set(SAFETELEOP_WEB_DEPS ${CMAKE_BINARY_DIR}/web-deps/node_modules
    CACHE PATH "node_modules with three and playwright-core (scripts/web-deps.sh installs them)")
target_compile_definitions(${exe} PRIVATE SAFETELEOP_NODE="${SAFETELEOP_NODE}"
                                          SAFETELEOP_NODE_MODULES="${SAFETELEOP_WEB_DEPS}")
