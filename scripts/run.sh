#!/usr/bin/env bash
# The main job: installs, builds, and runs a scene (default: the prenotched
# bar, coupled) through the launcher on a private bus. Extra arguments go to
# scripts/obm run, e.g. scripts/run.sh configs/prenotched_bar.toml --record
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/build.sh"
scene=${1:-$root/configs/prenotched_bar.toml}
[[ $# -gt 0 ]] && shift
exec "$root/scripts/obm" run "$scene" "$@"
