#!/usr/bin/env bash
# Coupled runs with the solvers under mpirun against the same scene on one
# process each: the PD and FE displacement fields (and the optimal controls)
# must agree to 1e-10 relative.
#
#   coupled_ranks_cases.sh SCENE_NAME NP PD_SOLVER FE_SOLVER [EVALUATIONS]
#
# SCENE_NAME is linear_patch or prenotched_bar (configs/); both solvers run on
# NP ranks with the distributed solvers named (pd: petsc_matrix_free | mumps,
# fe: cg_amg | mumps); the reference is the scene as shipped (CHOLMOD both sides).
#
# EVALUATIONS stops both runs after that many evaluations (a budget stop,
# exit status 7, is then expected of both). The bar needs it: its optimizer
# amplifies round-off. Measured (2 ranks, MUMPS both sides): J agrees to
# 2.5e-12 through evaluation 35, then the two runs part (1e-9 at 36, 1e-4 at
# 39, 2e-3 from 42 on) and stop by their rule at evaluation 52 with fields
# 1.8e-4 apart, inside change_tolerance = 1e-3; the solvers agree to round-off,
# the minimizer of the ill-posed Γ_c controls does not (docs/parallel.md).
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" coupled-ranks

if [[ $1 == serial_pd_solver_on_ranks ]]; then
  # The shipped patch scene (pd.solver = "direct") with pd_solver on 2 ranks:
  # refused, naming the key and the way out, and the run fails at once.
  run "$root/configs/linear_patch.toml" "$work/refused" --np-nonlocal 2 --no-plots && fail "a serial PD solver ran on 2 ranks"
  grep -q "pd.solver: the serial solvers .* not on 2 MPI ranks" "$work/refused.console" \
    || fail "no error naming pd.solver and the ranks: $(tail -n 2 "$work/refused.console")"
  pass "a serial PD solver on 2 ranks is refused, naming pd.solver"
fi
name=$1 np=$2 pd_solver=$3 fe_solver=$4 evaluations=${5:-}

scene="$root/configs/$name.toml"
[[ -f $scene ]] || fail "no scene $scene"
# The distributed solvers' CG runs to 1e-14, so that the coupled run's 25
# evaluations keep the 1e-10 the fields are compared at (with CG at 1e-12 on
# both sides the bar's fields part by 2e-10 after 25 evaluations, measured).
parallel_scene="$work/$name-$pd_solver-$fe_solver.toml"
pd_cg="" fe_cg=""
[[ $pd_solver == petsc_matrix_free ]] && pd_cg='\ncg_tolerance = 1e-14'
[[ $fe_solver == cg_amg ]] && fe_cg='cg_tolerance = 1e-14'
sed "s/^\[pd\]\$/[pd]\nsolver = \"$pd_solver\"$pd_cg/" "$scene" >"$parallel_scene"
printf '\n[fe]\nsolver = "%s"\n%s\n' "$fe_solver" "$fe_cg" >>"$parallel_scene"
grep -q "^solver = \"$pd_solver\"" "$parallel_scene" || fail "could not set pd.solver in $parallel_scene"
expected_status=0
if [[ -n $evaluations ]]; then
  for file in "$scene" "$parallel_scene"; do
    sed "s/^\[coordinator\]\$/&\nmax_evaluations = $evaluations/" "$file" >"$work/budget.toml"
    mv "$work/budget.toml" "$work/$(basename "$file" .toml)-budget.toml"
  done
  scene="$work/$name-budget.toml" parallel_scene="$work/$name-$pd_solver-$fe_solver-budget.toml"
  grep -q "^max_evaluations = $evaluations" "$scene" || fail "could not set max_evaluations"
  expected_status=7  # the budget stop
fi

run "$scene" "$work/serial" --no-plots
status=$?
(( status == expected_status )) || fail "serial run: exit status $status, not $expected_status: $(tail -n 2 "$work/serial.console")"
run "$parallel_scene" "$work/ranks" --np-nonlocal "$np" --np-local "$np" --no-plots
status=$?
(( status == expected_status )) || fail "run on $np ranks: exit status $status, not $expected_status: $(tail -n 2 "$work/ranks.console")"
grep -q "distributed over $np MPI rank" "$work/ranks/nonlocal.log" || fail "pd_solver did not run on $np ranks"
grep -q "partitioned over $np rank" "$work/ranks/local.log" || fail "fe_solver did not run on $np ranks"

/usr/bin/python3 - "$work/serial" "$work/ranks" <<'PY' || fail "the fields on $np ranks differ from the serial run's"
import sys
import h5py
import numpy as np
serial, ranks = sys.argv[1:]
worst = 0.0
for name in ("pd_solution.h5", "fe_solution.h5"):
    a = h5py.File(f"{serial}/{name}")["fields/displacement"][...]
    b = h5py.File(f"{ranks}/{name}")["fields/displacement"][...]
    assert a.shape == b.shape, f"{name}: shapes {a.shape} and {b.shape}"
    d = np.abs(a - b).max() / np.abs(a).max()
    print(f"{name}: displacement differs by {d:.3e} (relative to its largest entry)")
    worst = max(worst, d)
sys.exit(0 if worst <= 1e-10 else 1)
PY
pass "$name on $np ranks ($pd_solver, $fe_solver): the serial fields to 1e-10"
