#!/usr/bin/env bash
# Opt-in: fe_solver's P2 tetrahedra against FEniCS (python3-dolfin) on the
# same mesh (scripts/studies/compare_fenics.py). Installs python3-dolfin when
# it is missing (root), builds (scripts/build.sh, into OBM_BUILD_DIR or
# build/), then compares; the options go to the comparison:
#   scripts/studies/compare_fenics.sh [--out DIR] [--size H]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
[[ ${1:-} == -h || ${1:-} == --help ]] && { study_help; exec $python "$studies/compare_fenics.py" --help; }
if ! $python -c "import dolfin" 2>/dev/null; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "compare_fenics: python3-dolfin is missing; install it (apt-get install python3-dolfin) or run as root" >&2
    exit 1
  fi
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends python3-dolfin
fi
"$root/scripts/build.sh"
exec $python "$studies/compare_fenics.py" "$@"
