#!/usr/bin/env bash
# Run a scene of the paper (docs/design.md §5) at the paper's size, then post-process:
#   scripts/studies/scene_paper.sh --scene linear_patch|quadratic_convergence|prenotched_bar|compact_tension|traction_conversion [--out DIR]
# The scene files in configs/ are at test size; this script makes a copy with
# the paper-size settings (smaller h, more evaluations), runs it with
# scripts/obm, and writes the PNGs (deformed shape magnified as in Figures 5
# and 7, errors/J against wall time, Figures 10-11 for the volume
# constraints) and the symmetry numbers into DIR (default runs/paper-SCENE-DATE).
# Opt-in: minutes to hours.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
name="" out=""
while (( $# )); do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --scene) name=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -*) study_usage_error "unknown option $1" ;;
    *) if [[ -z $name ]]; then study_deprecated "the positional scene name; use --scene $1"; name=$1
       elif [[ -z $out ]]; then study_deprecated "the positional OUT; use --out $1"; out=$1
       else study_usage_error "unexpected argument $1"; fi
       shift ;;
  esac
done
[[ -n $name ]] || study_usage_error "--scene NAME is required"
out=${out:-$root/runs/paper-$name-$(date +%Y%m%d-%H%M%S)}
post="$python $studies/plot_scene.py"
mkdir -p "$out"
scene="$out/$name.toml"
sed "s#file = \"\([^/\"][^\"]*\)\"#file = \"$root/configs/\1\"#" "$root/configs/$name.toml" >"$scene"
case $name in
  linear_patch|quadratic_convergence)
    sed -i 's/^spacing = .*/spacing = 0.0333333333333333/; s/^size = .*/size = 0.0666666666666667/' "$scene" ;;
  prenotched_bar)
    # The exact minimizer (about 7800 forward rounds and a QR of a dense
    # ~15600 x 9800 matrix, 1.1 GiB) instead of thousands of L-BFGS steps.
    sed -i 's/^spacing = .*/spacing = 0.3333333333333333/; s/^size = .*/size = 0.3333333333333333/; s/^\[coordinator\]$/&\nmethod = "least_squares"/' "$scene" ;;
  compact_tension)
    sed -i 's/^spacing = .*/spacing = 0.1/; s/^size = .*/size = 0.3/; s/^max_evaluations = .*/max_evaluations = 5000/' "$scene" ;;
  traction_conversion)
    sed -i 's/^spacing = .*/spacing = 0.3333333333333333/; s/^size = .*/size = 0.3333333333333333/; s/^max_evaluations = .*/max_evaluations = 5000/' "$scene" ;;
  *) echo "unknown scene $name"; exit 2 ;;
esac
"$obm" run "$scene" --out "$out/run"
$post summary "$out/run" | tee "$out/summary.txt"
$post history "$out/run" "$out/history.png"
case $name in
  prenotched_bar) $post deformed "$out/run" "$out/deformed.png" 15; $post symmetry "$out/run" x x | tee "$out/symmetry.txt" ;;
  compact_tension) $post deformed "$out/run" "$out/deformed.png" 100; $post symmetry "$out/run" y y | tee "$out/symmetry.txt" ;;
  traction_conversion)
    $post deformed "$out/run" "$out/deformed.png" 15
    $post constraints "$out/run" "$out/constraints_traction_end.png" "x < 0"     # Figure 11
    $post constraints "$out/run" "$out/constraints_dirichlet_end.png" "x > 0"   # Figure 10
    for m in displacement force; do
      sed "s/^spacing = .*/spacing = $(awk '/^spacing/ {print $3}' "$scene")/" \
        "$root/configs/traction_reload_$m.toml" >"$out/reload_$m.toml"
      "$obm" run "$out/reload_$m.toml" --out "$out/reload_$m" \
        --nonlocal-arg --constraints --nonlocal-arg "$out/run/pd_constraints.csv"
      $post compare "$out/reload_$m" "$out/run"
    done ;;
esac
