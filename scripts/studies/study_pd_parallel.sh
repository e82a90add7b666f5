#!/usr/bin/env bash
# study_pd_parallel.sh: the distributed PD solver (pd.solver = "petsc_matrix_free")
# at 1 and 2 MPI ranks, and a large block over 2 ranks (docs/parallel.md).
# Not part of the test suite (the large case takes minutes and GiBs).
#
#   scripts/studies/study_pd_parallel.sh [--out DIR] [--strong-n N] [--large-n N] [--large-tolerance T]
#
# --out: default runs/pd_parallel. pd_solver is the build's (OBM_BUILD_DIR,
# else build/). The scene is pd_benchmark's block [0,N]³ (h = 1, δ = 3.015 h;
# N³ points at cell centres) clamped on x < 2δ and loaded by a uniform body
# force (scripts/studies/pd_parallel_block.toml, copied per run): --strong-n
# (default 50: 125 000 points) at 1 and 2 ranks with the serial matrix_free
# path beside them (0 skips them), then --large-n (default 100:
# 1 000 000 points) on 2 ranks, CG to
# --large-tolerance (default 1e-10, as the others; a loose one measures the
# set-up, the memory and the cost per iteration in less time). Each run goes
# through scripts/mpirun-private; the table gives wall time, the phases from
# the log, CG iterations, the peak RSS of every rank and `uptime`'s load
# average at the start of the run (the machine is shared).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out="" strong_n=50 large_n=100 large_tolerance=1e-10
old=()
while (( $# )); do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --out) out=$2; shift 2 ;;
    --strong-n) strong_n=$2; shift 2 ;;
    --large-n) large_n=$2; shift 2 ;;
    --large-tolerance) large_tolerance=$2; shift 2 ;;
    -*) study_usage_error "unknown option $1" ;;
    *) old+=("$1"); shift ;;
  esac
done
if (( ${#old[@]} )); then  # the old call: BUILD_DIR [OUT_DIR] [STRONG_N] [LARGE_N] [LARGE_TOLERANCE]
  (( ${#old[@]} <= 5 )) || study_usage_error "unexpected argument ${old[5]}"
  study_deprecated "positional arguments; use OBM_BUILD_DIR=${old[0]} $study --out DIR --strong-n N --large-n N --large-tolerance T"
  build=${old[0]}
  [[ -z ${old[1]:-} ]] || out=${old[1]}
  [[ -z ${old[2]:-} ]] || strong_n=${old[2]}
  [[ -z ${old[3]:-} ]] || large_n=${old[3]}
  [[ -z ${old[4]:-} ]] || large_tolerance=${old[4]}
fi
out=${out:-$root/runs/pd_parallel}
solver_bin=$(study_program pd_solver)
mkdir -p "$out"

scene() {  # N SOLVER FILE TOLERANCE
  sed "s/^solver = .*/solver = \"$2\"/; s/^cg_tolerance = .*/cg_tolerance = $4/; s/^max = \[50, 50, 50\]$/max = [$1, $1, $1]/" \
    "$studies/pd_parallel_block.toml" >"$3"
  grep -q "^max = \[$1, $1, $1\]$" "$3" || { echo "$study: could not set the block of $3" >&2; exit 1; }
}

echo "| solver | points | ranks | CG tolerance | wall s | families s | setup s | solve s | CG iterations | s per iteration | peak RSS per rank MiB | load (1 min) |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
run() {  # N SOLVER RANKS TOLERANCE
  local n=$1 solver=$2 ranks=$3 tolerance=$4 name="n$1_$2_r$3"
  scene "$n" "$solver" "$out/$name.toml" "$tolerance"
  local load
  load=$(uptime | sed 's/.*load average: \([0-9.]*\),.*/\1/')
  local start end
  start=$(date +%s.%N)
  if [[ $solver == matrix_free ]]; then
    "$solver_bin" standalone "$out/$name.toml" --run-dir "$out/$name" > "$out/$name.log" 2>&1
  else
    "$mpirun_private" -n "$ranks" "$solver_bin" standalone "$out/$name.toml" --run-dir "$out/$name" \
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
  local per_iteration
  per_iteration=$(echo "scale=3; $solve / $iterations" | bc)
  printf "| %s | %s | %s | %s | %.1f | %.2f | %s | %.1f | %s | %s | %s | %s |\n" "$solver" "$points" "$ranks" \
    "$tolerance" "$(echo "$end - $start" | bc)" "$families" "${setup:--}" "$solve" "$iterations" "$per_iteration" \
    "$peaks" "$load"
}

if (( strong_n > 0 )); then
  run "$strong_n" matrix_free 1 1e-10
  run "$strong_n" petsc_matrix_free 1 1e-10
  run "$strong_n" petsc_matrix_free 2 1e-10
fi
run "$large_n" petsc_matrix_free 2 "$large_tolerance"
