#!/usr/bin/env bash
# Installs what is missing, then configures and builds everything (Release)
# into build/ (or $OBM_BUILD_DIR). The build log is build/build.log.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${OBM_BUILD_DIR:-$root/build}
"$root/scripts/install-deps.sh"
mkdir -p "$build"
if ! cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >"$build/configure.log" 2>&1; then
  cat "$build/configure.log"; exit 1
fi
echo "build: compiling into $build (log: $build/build.log)"
if ! cmake --build "$build" -j "$(nproc)" >"$build/build.log" 2>&1; then
  grep -E "error|Error" "$build/build.log" | head -40; echo "build: failed" >&2; exit 1
fi
