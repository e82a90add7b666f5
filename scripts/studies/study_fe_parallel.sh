#!/usr/bin/env bash
# scripts/studies/study_fe_parallel.sh [--out DIR] [--big-size H] [--scaling-size H]
#
# Opt-in study of the distributed FE solver (docs/parallel.md), not part
# of the suite: minutes and several GB.
#  1. Strong scaling 1 -> 2 ranks, CG + GAMG, on the bar of
#     configs/fe_standalone_bar.toml meshed with hexahedra of size
#     --scaling-size (default 0.2: about 0.47 M unknowns).
#  2. An elasticity problem of more than 1,000,000 unknowns by CG + GAMG on
#     1 and 2 ranks (hexahedra of --big-size, default 0.125 on the bar
#     [-12,12] x [-4,4] x [-2,2]: about 1.24 M unknowns).
# --out: default runs/study_fe_parallel. The scenes are
# configs/fe_standalone_bar.toml, edited. fe_solver is the build's
# (OBM_BUILD_DIR, else build/). Each run goes through scripts/mpirun-private; the table (time of assembly,
# preconditioner set-up and solve, CG iterations, peak RSS per rank and the
# `uptime` load at the start of each run) goes to DIR/table.md.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
big_size=0.125 scaling_size=0.2 out=""
while [[ $# -gt 0 ]]; do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --big-size) big_size=$2; shift 2 ;;
    --scaling-size) scaling_size=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) study_usage_error "unknown option $1" ;;
  esac
done
out=${out:-$root/runs/study_fe_parallel}
[[ -z ${FE_SOLVER:-} ]] || study_deprecated "FE_SOLVER is not read any more; fe_solver is the build's (OBM_BUILD_DIR)"
fe_solver=$(study_program fe_solver)
mkdir -p "$out"

# bar SCENE_FILE HALF_LENGTH SIZE: configs/fe_standalone_bar.toml (the
# standalone bar's boundary conditions) at half-length HALF_LENGTH, meshed
# with hexahedra of SIZE, solved by CG + GAMG.
bar() {
  local file=$1 half=$2 size=$3
  sed "s/18\.0/$half/g; s#x / 18\"#x / $half\"#; s/^size = .*/size = $size/; s/^\[fe.mesh\]\$/[fe]\nsolver = \"cg_amg\"\n\n&/" \
    "$root/configs/fe_standalone_bar.toml" >"$file"
  grep -q "^max = \[$half, 4.0, 2.0\]" "$file" && grep -q "^solver = \"cg_amg\"" "$file" \
    || { echo "$study: could not edit configs/fe_standalone_bar.toml into $file" >&2; exit 1; }
}

table=$out/table.md
{
  echo "| case | ranks | free dofs | assembly s | set-up s | solve s | CG its | peak RSS per rank before assembly MB | peak RSS per rank MB | wall s | load (1, 5, 15 min) |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|"
} >"$table"

run() {
  local name=$1 scene=$2 ranks=$3
  local dir=$out/${name}_${ranks}
  local load
  load=$(uptime | sed 's/.*load average: //')
  local start end
  start=$(date +%s.%N)
  "$mpirun_private" -n "$ranks" "$fe_solver" standalone "$scene" --run-dir "$dir" >"$dir.log" 2>&1
  end=$(date +%s.%N)
  local dofs assembly setup solve its before peak
  dofs=$(grep -o 'dofs: [0-9]* free' "$dir.log" | head -1 | grep -o '[0-9]*')
  assembly=$(grep -o 'entries) on .* in [0-9.e+-]* s' "$dir.log" | grep -o 'in [0-9.e+-]* s' | grep -o '[0-9.e+-]*' | head -1)
  setup=$(grep -o 'set up in [0-9.e+-]* s' "$dir.log" | grep -o '[0-9.e+-]*' | tail -1)
  solve=$(grep -o 'right-hand side(s) in [0-9.e+-]* s' "$dir.log" | grep -o 'in [0-9.e+-]*' | grep -o '[0-9.e+-]*' | tail -1)
  its=$(grep -o '[0-9]* CG iterations' "$dir.log" | grep -o '^[0-9]*' | tail -1)
  before=$(grep 'before assembly' "$dir.log" | tail -1 | sed 's/.*(MB)://')
  peak=$(grep 'distributed solve' "$dir.log" | tail -1 | sed 's/.*(MB)://')
  printf '| %s | %s | %s | %s | %s | %s | %s | %s | %s | %.1f | %s |\n' "$name" "$ranks" "$dofs" "$assembly" \
    "$setup" "$solve" "$its" "$before" "$peak" "$(echo "$end - $start" | bc)" "$load" >>"$table"
  tail -1 "$table"
}

bar "$out/scaling.toml" 18.0 "$scaling_size"
bar "$out/big.toml" 12.0 "$big_size"
for ranks in 1 2; do run "bar_h$scaling_size" "$out/scaling.toml" "$ranks"; done
for ranks in 1 2; do run "bar24_h$big_size" "$out/big.toml" "$ranks"; done
echo "machine: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GB" >>"$table"
echo "wrote $table"
