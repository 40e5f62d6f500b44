#!/usr/bin/env bash
# Command 2 of the README: install what is missing, build and run every test.
#   1. formatting check (clang-format)
#   2. ONE build with AddressSanitizer + UndefinedBehaviorSanitizer and -Werror (-O1): the library,
#      unit tests, examples, CLI and benchmarks
#   3. every test under the sanitizers: unit tests, CLI tests, examples, a smoke run of every benchmark
#   4. install + a consumer project built against the installed package (find_package(safeteleop))
# The Release build of the main job is scripts/run.sh's.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/deps.sh"
jobs=${SAFETELEOP_JOBS:-$(nproc)}
build=${SAFETELEOP_TEST_BUILD:-$root/build/test}

echo "== format check"
"$root/scripts/format.sh" --check

echo "== sanitizer build (ASan + UBSan, -Werror)"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DSAFETELEOP_SANITIZE=ON -DSAFETELEOP_WERROR=ON \
  -DCMAKE_INSTALL_PREFIX="$build/install"
"$root/scripts/web-deps.sh" "$build"  # npm: three + playwright-core for the page and its e2e test (docs/serve.md)
cmake --build "$build" -j "$jobs"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
echo "== tests (unit, cli, examples) under the sanitizers"
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900

echo "== benchmark smoke run (the harness works; timings are meaningless under ASan)"
for b in "$build"/bench/bench_*; do
  [[ -x "$b" ]] || continue
  "$b" --benchmark_min_time=0.001 --benchmark_repetitions=1 >/dev/null
done

"$root/scripts/fuzz.sh" "${SAFETELEOP_FUZZ_SECONDS:-30}"  # == libFuzzer, separate clang build (docs/safety.md)

echo "== install + consumer"
cmake --install "$build" >/dev/null
cmake -S "$root/consumer" -B "$build/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$build/install" \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined"
cmake --build "$build/consumer"
"$build/consumer/consumer"
echo "== all tests passed"
