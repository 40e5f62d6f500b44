#!/usr/bin/env bash
# libFuzzer run of the fuzz/ targets (docs/safety.md): configures a separate clang++ build
# (-DSAFETELEOP_FUZZ=ON: every library instrumented, ASan + UBSan), builds the fuzzers and runs them
# (in parallel, one process each) for N seconds on a scratch copy of their committed seed corpus
# (fuzz/corpus/<target>/).
#   scripts/fuzz.sh [SECONDS]         default 30 s per target (SAFETELEOP_FUZZ_SECONDS)
# A build directory already configured with -DSAFETELEOP_FUZZ=ON (SAFETELEOP_FUZZ_BUILD=DIR; scripts/test.sh
# passes its own build, whose tests use the same objects) is used as it is, not reconfigured.
# A crash (or a violated property, see fuzz/fuzz_targets.hpp) fails the script; the input is left in
# build/fuzz/artifacts/<target>/ — copy it to fuzz/regressions/<target>/ and it becomes a test case of
# tests/io/test_campaign_fuzz.cpp. New interesting inputs stay in build/fuzz/corpus-work/ (merge them into
# the committed corpus with `fuzz_<target> -merge=1 fuzz/corpus/<target> build/fuzz/corpus-work/<target>`).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-${SAFETELEOP_FUZZ_SECONDS:-30}}
jobs=${SAFETELEOP_JOBS:-$(nproc)}
build=${SAFETELEOP_FUZZ_BUILD:-$root/build/fuzz}
cxx=${SAFETELEOP_FUZZ_CXX:-clang++}

if ! grep -qs '^SAFETELEOP_FUZZ:BOOL=ON$' "$build/CMakeCache.txt"; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DSAFETELEOP_FUZZ=ON -DSAFETELEOP_BUILD_TESTS=OFF \
    -DSAFETELEOP_BUILD_BENCHMARKS=OFF -DSAFETELEOP_BUILD_EXAMPLES=OFF -DSAFETELEOP_BUILD_APPS=OFF >/dev/null
fi
cmake --build "$build" -j "$jobs" --target fuzz_scenario_parser fuzz_assistant_step fuzz_mavlink_parser

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
targets=(scenario_parser assistant_step mavlink_parser)
fuzz_one() {
  local target=$1 work="$build/corpus-work/$1" artifacts="$build/artifacts/$1/" extra=()
  mkdir -p "$work" "$artifacts"
  [[ -f "$root/fuzz/$target.dict" ]] && extra+=(-dict="$root/fuzz/$target.dict")
  # -timeout: an input takes about a millisecond (assistant_step: assistants built once per process), so
  # 120 s per input only catches a real hang, never a slow or loaded machine
  "$build/fuzz/fuzz_$target" -max_total_time="$seconds" -max_len=4096 -timeout=120 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$artifacts" "${extra[@]}" "$work" "$root/fuzz/corpus/$target" \
    2>"$build/fuzz-$target.log"
}
pids=()
for target in "${targets[@]}"; do
  echo "== fuzz $target for ${seconds} s"
  fuzz_one "$target" &
  pids+=($!)
done
status=0
for i in "${!targets[@]}"; do
  target=${targets[$i]}
  if ! wait "${pids[$i]}"; then
    status=1
    tail -40 "$build/fuzz-$target.log"
    echo "fuzz $target: FAILED, input in $build/artifacts/$target/"
  fi
  echo "-- fuzz $target:"
  grep -E "^(Done|stat::number_of_executed_units|stat::peak_rss_mb|INFO: seed corpus)" "$build/fuzz-$target.log" || true
done
exit $status
