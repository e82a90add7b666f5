#!/usr/bin/env bash
# study_pd_parallel.sh: the distributed PD solver (pd.solver = "petsc_matrix_free")
# at 1 and 2 MPI ranks, and a large block over 2 ranks (docs/parallel_pd.md).
# Not part of the test suite (the large case takes minutes and GiBs).
#
#   scripts/study_pd_parallel.sh [BUILD_DIR] [OUT_DIR] [STRONG_N] [LARGE_N]
#
# The scene is pd_benchmark's block [0,N]³ (h = 1, δ = 3.015 h) clamped on
# x < 2δ and loaded by a uniform body force: STRONG_N (default 50, 132 651
# points) at 1 and 2 ranks with the serial matrix_free path beside them, then
# LARGE_N (default 99: 100³ = 1 000 000 points) on 2 ranks. Each run goes
# through scripts/mpirun-private; the table gives wall time, the phases from
# the log, CG iterations, the peak RSS of every rank and `uptime`'s load
# average at the start of the run (the machine is shared).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
out=${2:-$here/../runs/pd_parallel}
strong_n=${3:-50}
large_n=${4:-99}
solver_bin=$build/pd_solver/pd_solver
[[ -x $solver_bin ]] || { echo "study_pd_parallel: $solver_bin not built" >&2; exit 2; }
mkdir -p "$out"

scene() {  # N SOLVER FILE
  cat > "$3" <<EOF
[material]
bulk_modulus = 140.0
poisson_ratio = 0.3
[pd]
spacing = 1.0
horizon = 3.015
solver = "$2"
cg_tolerance = 1e-10
memory_limit_gib = 20
body_force = ["0", "0", "-1"]
[[pd.boxes]]
min = [0, 0, 0]
max = [$1, $1, $1]
[[pd.regions]]
kind = "dirichlet"
where = "x < 2*delta"
u = ["0", "0", "0"]
EOF
}

echo "| solver | points | ranks | wall s | families s | setup s | solve s | CG iterations | peak RSS per rank MiB | load (1 min) |"
echo "|---|---|---|---|---|---|---|---|---|---|"
run() {  # N SOLVER RANKS
  local n=$1 solver=$2 ranks=$3 name="n$1_$2_r$3"
  scene "$n" "$solver" "$out/$name.toml"
  local load
  load=$(uptime | sed 's/.*load average: \([0-9.]*\),.*/\1/')
  local start end
  start=$(date +%s.%N)
  if [[ $solver == matrix_free ]]; then
    "$solver_bin" standalone "$out/$name.toml" --run-dir "$out/$name" > "$out/$name.log" 2>&1
  else
    "$here/mpirun-private" -n "$ranks" "$solver_bin" standalone "$out/$name.toml" --run-dir "$out/$name" \
      > "$out/$name.log" 2>&1
  fi
  end=$(date +%s.%N)
  local points families setup solve iterations peaks
  points=$(sed -n 's/.*points \([0-9]*\) (free.*/\1/p' "$out/$name.log" | head -1)
  families=$(sed -n 's/.*directed bonds ([0-9.]* per point) in \([0-9.e+-]*\) s.*/\1/p' "$out/$name.log" | head -1)
  setup=$(sed -n 's/.*\(preconditioner set up in\|block-Jacobi preconditioner, peak\) \([0-9.e+-]*\).*/\2/p' "$out/$name.log" | head -1)
  solve=$(sed -n 's/.*solved in \([0-9.e+-]*\) s.*/\1/p' "$out/$name.log" | head -1)
  iterations=$(sed -n 's/.*forward CG: \([0-9]*\) iterations.*/\1/p' "$out/$name.log" | head -1)
  peaks=$(sed -n 's/.*peak memory per rank (MiB): \(.*\)/\1/p' "$out/$name.log" | head -1)
  [[ -n $peaks ]] || peaks=$(sed -n 's/.*max |u| = .*, peak memory \([0-9.]*\) MiB.*/\1/p' "$out/$name.log" | head -1)
  printf "| %s | %s | %s | %.1f | %s | %s | %s | %s | %s | %s |\n" "$solver" "$points" "$ranks" \
    "$(echo "$end - $start" | bc)" "$families" "${setup:--}" "${solve:--}" "$iterations" "$peaks" "$load"
}

run "$strong_n" matrix_free 1
run "$strong_n" petsc_matrix_free 1
run "$strong_n" petsc_matrix_free 2
run "$large_n" petsc_matrix_free 2
