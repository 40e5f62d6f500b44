#!/usr/bin/env bash
# scripts/web-deps.sh BUILD_DIR: the npm packages of the page, its end-to-end test and the bridge tests (three,
# playwright-core, node-mavlink, @mcap/core and its decoders; versions pinned by web/package-lock.json) into BUILD_DIR/web-deps/node_modules,
# with `npm ci` (nothing is downloaded when the lock file and node_modules already agree).
# Node.js: a node >= 18 on PATH is used as it is (it may come from outside Debian, whose npm would
# conflict with it); otherwise Debian's nodejs and npm are installed. The browser is Debian's
# chromium (scripts/deps-extra.txt); `npx playwright install` is never run.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:?usage: web-deps.sh BUILD_DIR}
node_major() { node -e 'process.stdout.write(String(process.versions.node.split(".")[0]))' 2>/dev/null || echo 0; }
if ! command -v node >/dev/null || (($(node_major) < 18)) || ! command -v npm >/dev/null; then
  sudo=""
  [[ $(id -u) -ne 0 ]] && sudo=sudo
  echo "web-deps: installing Debian's nodejs and npm"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends nodejs npm
fi
deps="$build/web-deps"
mkdir -p "$deps"
if ! cmp -s "$root/web/package-lock.json" "$deps/package-lock.json" || [[ ! -d "$deps/node_modules/three" ]] ||
  [[ ! -d "$deps/node_modules/playwright-core" ]] || [[ ! -d "$deps/node_modules/node-mavlink" ]] || [[ ! -d "$deps/node_modules/@mcap/core" ]] || [[ ! -d "$deps/node_modules/@foxglove/ws-protocol" ]]; then
  cp "$root/web/package.json" "$root/web/package-lock.json" "$deps/"
  (cd "$deps" && npm ci --no-audit --no-fund --loglevel=error)
fi
echo "web-deps: $(cd "$deps" && node -e 'const fs = require("fs"); for (const p of ["three", "playwright-core", "node-mavlink", "@mcap/core", "@foxglove/ws-protocol"]) process.stdout.write(p + "@" + JSON.parse(fs.readFileSync("node_modules/" + p + "/package.json")).version + " ")')in $deps/node_modules"
