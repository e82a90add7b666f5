#!/usr/bin/env bash
# The whole test suite: installs, builds, then runs every unit and
# integration test with CTest (integration tests launch the real programs on
# a private bus). Extra arguments go to ctest, e.g. scripts/test.sh -R framework.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${OBM_BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
cd "$build"
ctest --output-on-failure -j 2 --timeout 600 "$@"
