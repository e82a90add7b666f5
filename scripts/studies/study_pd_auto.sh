#!/usr/bin/env bash
# study_pd_auto.sh: the scenes behind pd.solver = "auto" (docs/pd_benchmark.md,
# "solver = auto"), each with no solver key and with the explicit paths, one
# run after another, timed by /usr/bin/time -v (wall time, max RSS). Not a test.
#
#   scripts/studies/study_pd_auto.sh [--out DIR] [--scenes "SCENE ..."] [--repeats N]
#
# --out: default runs/pd_auto. pd_solver is the build's (OBM_BUILD_DIR, else
# build/). --scenes (default: all but the direct cube): cube30, cube30_direct, cube40,
# mesh, bar, bar3. Standalone scenes run `pd_solver standalone` (no bus);
# the coupled ones (bar, bar3) run through scripts/obm, which gives every
# process a private network namespace.
#   cube30  unit cube, h = 1/30 (27,000 points), δ = 3.015 h, E = 1, ν = 0.25,
#           u = (x, 0, 0) prescribed in the layer of width δ along every face
#   cube30_direct  the same with solver = "direct" only (≈ 14 GB, minutes)
#   cube40  the same at h = 1/40 (64,000 points)
#   mesh    the same cube as the centroids of a gmsh tetrahedral mesh (size 1/12), δ = 1.5 h
#           (the centroids lie ≈ 2x denser than a lattice of that h)
#   bar     configs/prenotched_bar.toml, coupled (PD 2560 points, δ = 2 h)
#   bar3    the same with pd.spacing = 1/3 (PD 8640 points, δ = 3 h) and a
#           60 s heartbeat (its coordinator steps on the 5184-point overlap
#           outlast the scene's 10 s)
# Each case runs --repeats times (default 3), one after another; the table
# gives the median wall time and every run's.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out="" scenes=() scene_list="" repeats=${REPEATS:-3} old=()
[[ -z ${REPEATS:-} ]] || study_deprecated "REPEATS; use --repeats $repeats"
remember_old_argument() { old+=("$1"); }
study_parse_options "out=out scenes=scene_list repeats=repeats" remember_old_argument "$@"
[[ -z $scene_list ]] || read -ra scenes <<<"$scene_list"
if (( ${#old[@]} )); then  # the old call: BUILD_DIR OUT_DIR [SCENE...]
  study_deprecated "positional arguments; use OBM_BUILD_DIR=${old[0]} $study --out DIR --scenes \"SCENE ...\""
  build=$(cd "${old[0]}" && pwd)
  [[ -z ${old[1]:-} ]] || out=${old[1]}
  (( ${#old[@]} <= 2 )) || scenes=("${old[@]:2}")
fi
out=${out:-$root/runs/pd_auto}
[[ ${#scenes[@]} -gt 0 ]] || scenes=(cube30 cube40 mesh bar bar3)
pd_solver=$(study_program pd_solver)
mkdir -p "$out"

cube_scene() {  # FILE SPACING HORIZON SOLVER POINTS
  {
    printf '[material]\nyoungs_modulus = 1.0\npoisson_ratio = 0.25\n'
    printf '[exact]\nu = ["x", "0", "0"]\nbody_force = ["0", "0", "0"]\n'
    printf '[pd]\nspacing = %s\nhorizon = %s\nmemory_limit_gib = 20\n' "$2" "$3"
    [[ $4 == auto ]] || printf 'solver = "%s"\n' "$4"
    printf '%s\n' "$5"
    printf '[[pd.regions]]\nkind = "dirichlet"\n'
    printf 'where = "x < delta || x > 1 - delta || y < delta || y > 1 - delta || z < delta || z > 1 - delta"\n'
  } > "$1"
}
lattice=$'[[pd.boxes]]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]'

wall_of() {  # TIMEFILE: seconds
  awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$1" |
    awk -F: '{ if (NF == 3) print $1 * 3600 + $2 * 60 + $3; else print $1 * 60 + $2 }'
}

# One row: scene, the path asked for, the path that ran (from the PD log),
# the median wall s and each run's, the largest max RSS (MB) of any process
# of the runs, and the error against u = (x, 0, 0) (standalone scenes).
row() {  # NAME ASKED PD_LOG TIMEFILE...
  local name=$1 asked=$2 log=$3 ran walls rss result
  shift 3
  ran=$(grep -o 'solver "[a-z_]*"' "$log" | head -1 | tr -d '"' | awk '{print $2}' || true)
  walls=$(for t in "$@"; do wall_of "$t"; done | sort -g | tr '\n' ' ')
  rss=$(cat "$@" | awk -F': ' '/Maximum resident/ {if ($2 > m) m = $2} END {printf "%.0f", m / 1024}')
  result=$(grep -o 'error_l2_relative = [0-9.e+-]*' "$log" | head -1 | awk '{print $3}' || true)
  printf '| %s | %s | %s | %s | %s | %s | %s |\n' "$name" "$asked" "${ran:--}" \
    "$(awk '{print $(int((NF + 1) / 2))}' <<<"$walls")" "${walls% }" "$rss" "${result:--}"
}

# REPEATS runs of one case; sets `log` (the last PD log) and `times` (every time file).
repeat() {  # NAME ASKED KIND SCENE_FILE
  local r dir
  times=()
  for ((r = 1; r <= repeats; ++r)); do
    dir=$out/run_$1_$2_$r
    rm -rf "$dir"
    times+=("$out/$1_$2_$r.time")
    log=$out/$1_$2_$r.log
    if [[ $3 == standalone ]]; then
      /usr/bin/time -v -o "${times[-1]}" "$pd_solver" standalone "$4" --run-dir "$dir" > "$log" 2>&1 || return 1
    else
      /usr/bin/time -v -o "${times[-1]}" "$obm" run "$4" --out "$dir" > "$log" 2>&1 || return 1
      log=$dir/nonlocal.log
    fi
  done
}

run_case() {  # NAME ASKED KIND SCENE_FILE
  if repeat "$@"; then
    row "$1" "$2" "$log" "${times[@]}"
  else
    echo "| $1 | $2 | failed: $(tail -1 "$log") |"
  fi
}

bar_scene() {  # FILE SOLVER SPACING
  local text
  text=$(cat "$root/configs/prenotched_bar.toml")
  if [[ $3 != 0.5 ]]; then
    text=${text/$'[pd]\nspacing = 0.5'/$'[pd]\nspacing = '$3}
    text=${text/heartbeat_timeout = 10.0/heartbeat_timeout = 60.0}
  fi
  [[ $2 == auto ]] || text=${text/$'[pd]\n'/$'[pd]\nsolver = "'$2$'"\n'}
  printf '%s\n' "$text" > "$1"
}

mesh_file=$out/cube_tets.msh
mesh() {
  [[ -f $mesh_file ]] && return
  printf 'SetFactory("OpenCASCADE");\nBox(1) = {0, 0, 0, 1, 1, 1};\nMesh.MeshSizeMax = 0.08333333333333333;\nMesh.MeshSizeMin = 0.08333333333333333;\n' \
    > "$out/cube_tets.geo"
  gmsh -3 "$out/cube_tets.geo" -o "$mesh_file" -format msh4 > /dev/null
}

echo "load: $(uptime)"
echo "| scene | asked | ran | wall s (median) | wall s (each run) | max RSS MB | error_l2_relative |"
echo "|---|---|---|---|---|---|---|"
for scene in "${scenes[@]}"; do
  case $scene in
    cube30 | cube30_direct | cube40)
      h=0.03333333333333333 delta=0.1005 paths=(auto lattice_fft matrix_free)
      [[ $scene == cube40 ]] && h=0.025 delta=0.075375
      [[ $scene == cube30_direct ]] && paths=(direct)
      for path in "${paths[@]}"; do
        cube_scene "$out/${scene}_$path.toml" $h $delta $path "$lattice"
        run_case "$scene" $path standalone "$out/${scene}_$path.toml"
      done ;;
    mesh)
      mesh
      for path in auto matrix_free direct; do
        cube_scene "$out/mesh_$path.toml" 0.08333333333333333 0.125 $path "mesh = \"$mesh_file\""
        run_case mesh $path standalone "$out/mesh_$path.toml"
      done ;;
    bar | bar3)
      spacing=0.5
      [[ $scene == bar3 ]] && spacing=0.3333333333333333
      for path in auto direct lattice_fft matrix_free; do
        bar_scene "$out/${scene}_$path.toml" $path $spacing
        run_case "$scene" $path coupled "$out/${scene}_$path.toml"
      done ;;
    *) echo "$study: unknown scene $scene" >&2; exit 2 ;;
  esac
done
