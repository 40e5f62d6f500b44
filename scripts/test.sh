#!/usr/bin/env bash
# Command 2 of the README: install what is missing, build and run every test.
#   1. formatting check (clang-format)
#   2. ONE build with AddressSanitizer + UndefinedBehaviorSanitizer and -Werror (-O1): the library, unit tests,
#      examples, CLI and benchmarks (with clang also the fuzz targets, and precompiled test headers)
#   3. every test under the sanitizers (one ctest run): unit tests, CLI tests, examples, the e2e browser test,
#      the bridge closed loop, the MCAP reader check, pytest of the Python package
#      and a smoke run of every benchmark (label bench)
#   4. a libFuzzer smoke run of the fuzz targets (scripts/fuzz.sh: its own clang build, or this one with clang)
#   5. install + a consumer project built against the installed package (find_package(safeteleop))
# The Release build of the main job is scripts/run.sh's.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/deps.sh"
jobs=${SAFETELEOP_JOBS:-$(nproc)}
build=${SAFETELEOP_TEST_BUILD:-$root/build/test}

echo "== format check"
"$root/scripts/format.sh" --check

# ONE clang build serves the tests and the fuzz targets (clang compiles our test files about 1.9x faster than
# g++, precompiled headers save another 28 %; docs/safety.md, "CI time"). SAFETELEOP_TEST_CXX=g++ builds the
# tests with g++ instead; the fuzz run then uses scripts/fuzz.sh's own clang build of the libraries.
cxx=${SAFETELEOP_TEST_CXX:-clang++}
echo "== sanitizer build ($cxx, ASan + UBSan, -Werror; with clang the libraries are instrumented for libFuzzer too)"
clang_build=OFF
[[ $("$cxx" --version) == *clang* ]] && clang_build=ON  # clang: fuzz targets here, precompiled test headers (-28 % per test
# file measured; none with g++, whose time is code generation: 13.2 s vs 13.7 s for tests/geometry/test_polytope)
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DSAFETELEOP_SANITIZE=ON -DSAFETELEOP_FUZZ=$clang_build \
  -DSAFETELEOP_FUZZ_LIBRARY_FLAGS="-fsanitize-coverage=inline-8bit-counters,pc-table" -DSAFETELEOP_PCH=$clang_build \
  -DSAFETELEOP_WERROR=ON -DCMAKE_EXE_LINKER_FLAGS="-fuse-ld=lld" -DCMAKE_INSTALL_PREFIX="$build/install"
"$root/scripts/web-deps.sh" "$build"  # npm: three + playwright-core for the page and its e2e test (docs/serve.md)
cmake --build "$build" -j "$jobs"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
echo "== tests (unit, cli, examples, e2e, benchmark smoke) under the sanitizers"
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900

# == libFuzzer (docs/safety.md): the fuzz targets of this build, both at once
if [[ $clang_build == ON ]]; then
  SAFETELEOP_FUZZ_BUILD="$build" "$root/scripts/fuzz.sh" "${SAFETELEOP_FUZZ_SECONDS:-30}"
else
  "$root/scripts/fuzz.sh" "${SAFETELEOP_FUZZ_SECONDS:-30}"
fi

echo "== install + consumer"
cmake --install "$build" >/dev/null
cmake -S "$root/consumer" -B "$build/consumer" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_PREFIX_PATH="$build/install" -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined"
cmake --build "$build/consumer"
"$build/consumer/consumer"
echo "== all tests passed"
