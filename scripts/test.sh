#!/usr/bin/env bash
# Command 2 of the README: install what is missing, build and run every test.
#   1. formatting check (clang-format)
#   2. Release build with -Werror: examples, benchmark smoke run, install + consumer project
#   3. ASan+UBSan build of the unit tests, all unit tests run under the sanitizers
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/deps.sh"
jobs=$(nproc)

echo "== format check"
"$root/scripts/format.sh" --check

echo "== release build"
rel="$root/build/ci-release"
cmake -S "$root" -B "$rel" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSAFETELEOP_WERROR=ON \
  -DSAFETELEOP_BUILD_TESTS=ON -DCMAKE_INSTALL_PREFIX="$rel/install"
cmake --build "$rel" -j "$jobs"
ctest --test-dir "$rel" -L example --output-on-failure -j "$jobs"

echo "== benchmark smoke run (correctness of the harness, not timing)"
for b in "$rel"/bench/bench_*; do
  [[ -x "$b" ]] || continue
  "$b" --benchmark_min_time=0.001 >/dev/null
done

echo "== install + consumer"
cmake --install "$rel" >/dev/null
cmake -S "$root/consumer" -B "$rel/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$rel/install"
cmake --build "$rel/consumer"
"$rel/consumer/consumer"

echo "== sanitizer build (ASan + UBSan) and unit tests"
san="$root/build/ci-asan"
cmake -S "$root" -B "$san" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSAFETELEOP_SANITIZE=ON \
  -DSAFETELEOP_WERROR=ON -DSAFETELEOP_BUILD_BENCHMARKS=OFF -DSAFETELEOP_BUILD_EXAMPLES=OFF
cmake --build "$san" -j "$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$san" -L unit --output-on-failure -j "$jobs"
echo "== all tests passed"
