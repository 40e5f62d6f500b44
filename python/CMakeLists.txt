# The `safeteleop` Python package (docs/python.md): the native module _safeteleop (pybind11) and the pure-Python
# package around it, assembled in ${CMAKE_BINARY_DIR}/python/safeteleop and installed under
# <prefix>/lib/python3/dist-packages (Debian's layout for /usr/bin/python3).
set(PYBIND11_FINDPYTHON ON)
if(NOT Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3)  # Debian's: its python3-numpy / python3-pytest load only there
endif()
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(_safeteleop NO_EXTRAS ${CMAKE_CURRENT_SOURCE_DIR}/bindings.cpp)  # NO_EXTRAS: no LTO pass
target_link_libraries(_safeteleop PRIVATE safeteleop::safeteleop safeteleop_build_flags)
set(package_dir ${CMAKE_BINARY_DIR}/python/safeteleop)
set_target_properties(_safeteleop PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${package_dir})
add_custom_command(TARGET _safeteleop POST_BUILD
                   COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/safeteleop/__init__.py
                           ${package_dir}/__init__.py VERBATIM)
install(TARGETS _safeteleop LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages/safeteleop)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/safeteleop/__init__.py
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages/safeteleop)

if(SAFETELEOP_BUILD_TESTS)
  # pytest (Debian's python3-pytest) on the package of this build. Under the sanitizers the interpreter is not
  # instrumented: the ASan runtime is preloaded and leak checks are off (Python's own allocations at exit).
  set(python_env PYTHONPATH=${CMAKE_BINARY_DIR}/python SAFETELEOP_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 SAFETELEOP_CLI=$<TARGET_FILE:safeteleop_cli>)
  if(SAFETELEOP_SANITIZE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libclang_rt.asan-x86_64.so
                    OUTPUT_VARIABLE asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime
                      OUTPUT_STRIP_TRAILING_WHITESPACE)
    endif()
    list(APPEND python_env LD_PRELOAD=${asan_runtime} ASAN_OPTIONS=detect_leaks=0:verify_asan_link_order=0)
  endif()
  add_test(NAME python.pytest COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                                      ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python.pytest PROPERTIES LABELS "python" ENVIRONMENT "${python_env}" TIMEOUT 600)
endif()
