#!/usr/bin/env bash
# Opt-in: fe_solver's P2 tetrahedra against FEniCS (python3-dolfin) on the
# same mesh (scripts/compare_fenics.py). Installs python3-dolfin when it is
# missing (root), builds, then compares; the options go to the comparison.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if ! /usr/bin/python3 -c "import dolfin" 2>/dev/null; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "compare_fenics: python3-dolfin is missing; install it (apt-get install python3-dolfin) or run as root" >&2
    exit 1
  fi
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends python3-dolfin
fi
"$root/scripts/build.sh"
exec /usr/bin/python3 "$root/scripts/compare_fenics.py" "$@"
