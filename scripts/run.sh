#!/usr/bin/env bash
# Command 1 of the README: install what is missing, build in Release, run the main job.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/deps.sh"
build="$root/build/release"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSAFETELEOP_BUILD_TESTS=OFF
"$root/scripts/web-deps.sh" "$build"  # the page of `safeteleop serve` (three.js from npm)
cmake --build "$build"
# Main job: fly the default scenario in closed loop and write its report (log, summary, figures).
out="$root/runs/default"
"$build/apps/safeteleop" run "$root/scenarios/default.yaml" --out "$out"
echo "report written to $out (open $out/top_view.svg)"
echo "fly it yourself: $build/apps/safeteleop serve $root/scenarios/default.yaml, then open http://127.0.0.1:8080/"
