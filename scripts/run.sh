#!/usr/bin/env bash
# Command 1 of the README: install what is missing, build in Release, run the main job.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/deps.sh"
build="$root/build/release"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSAFETELEOP_BUILD_TESTS=OFF
cmake --build "$build"
# Main job: the numbered examples, in order (the scenario runner takes this over later).
for exe in $(ls "$build"/examples/example_[0-9][0-9]_* | sort); do
  echo "== $(basename "$exe")"
  "$exe"
done
