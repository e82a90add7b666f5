#!/usr/bin/env bash
# fe_parallel_case.sh FE_SOLVER COMPARE MPIRUN_PRIVATE SCENE SOLVER RANKS WORK
# The FE solution of SCENE by `mpirun -n RANKS fe_solver standalone` with
# [fe] solver = SOLVER against the serial CHOLMOD solution, to 1e-10 relative.
set -euo pipefail
fe_solver=$1 compare=$2 mpirun_private=$3 scene=$4 solver=$5 ranks=$6 work=$7
rm -rf "$work" && mkdir -p "$work"
"$fe_solver" standalone "$scene" --run-dir "$work/serial" --log-level warning
# The same scene with the solver chosen ([fe] may follow its subtables in TOML).
{ cat "$scene"; printf '\n[fe]\nsolver = "%s"\n' "$solver"; } >"$work/scene.toml"
"$mpirun_private" -n "$ranks" "$fe_solver" standalone "$work/scene.toml" --run-dir "$work/parallel"
"$compare" "$work/serial/fe_solution.h5" "$work/parallel/fe_solution.h5" 1e-10
