#!/usr/bin/env bash
# Work–precision study (docs/design.md §6): coupled vs pure PD vs pure FE,
# accuracy and wall time side by side, for
#   bar  — the prenotched bar (configs/prenotched_bar.toml), δ = 1 fixed,
#          h = 0.5 and 0.4 (δ/h = 2, 2.5; δ/h = 1 has no bonds), FE size = h; reference = a pure-PD run of the whole
#          bar at the same h with the notch (configs/pd_whole_bar.toml); the
#          coupled run gets it as [pd] reference, so its history records the
#          error after every evaluation; pure FE (configs/fe_whole_bar.toml, no
#          notch) is judged by its field at the PD points of the reference.
#          Coupled: 600 L-BFGS evaluations (the test-size budget, not converged:
#          docs/scenes.md), and coupled_lsq: the exact minimizer (method =
#          "least_squares").
#   quad — the quadratic convergence scene (configs/quadratic_convergence.toml),
#          δ = 0.1, h = 0.05 and 0.04 (FE size 2h; the whole-cube pure PD at
#          δ/3 would need ~27k points with the 2δ-coupled direct solve); reference = the exact
#          solution; pure PD = the whole cube [0,1]³ with the 2δ layer of data,
#          pure FE = the whole cube with u = g on its faces.
#   long bar — with --long-bar-h "H…" (opt-in: the finest level the issue of
#          coupling's cost asks for, h = 1/6 with 691,200 whole-bar PD points,
#          takes about half an hour): scripts/studies/study_long_bar.sh in DIR/long_bar
#          (configs/long_bar.toml against pure PD on lattice_fft and pure FE;
#          errors against the finest pure PD; DIR/long_bar/long_bar.md, .png).
# Wall time = the whole `obm run` (set-up, factorization, optimization, output).
#   scripts/studies/study_work_precision.sh [--out DIR] [--bar-h "0.5 0.4"] [--quad-h "0.05 0.04"]
#                                           [--long-bar-h "0.5 0.3333333333333333 0.25 0.16666666666666666"]
# --out: default runs/work-precision-DATE. Writes DIR/work_precision.csv,
# DIR/work_precision.md (table), DIR/work_precision.png and
# DIR/bar_error_vs_time.png (error against wall time of the finest coupled bar run).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out=""
bar_h="0.5 0.4" quad_h="0.05 0.04" long_bar_h=""
study_parse_options "out=out bar-h=bar_h quad-h=quad_h long-bar-h=long_bar_h" study_positional_out "$@"
out=${out:-$root/runs/work-precision-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out"
obm="$obm"
manifest="$out/manifest.csv"
echo "case,h,method,run,wall_s" >"$manifest"

timed_run() {  # case h method scene
  local c=$1 h=$2 m=$3 scene=$4 run="$out/$1-$2-$3"
  local t0 t1
  t0=$(date +%s.%N)
  "$obm" run "$scene" --out "$run" >"$run.console" 2>&1 || { echo "$c $m h=$h failed: $(tail -n 2 "$run.console")" >&2; exit 1; }
  t1=$(date +%s.%N)
  echo "$c,$h,$m,$run,$($python -c "print(f'{$t1 - $t0:.3f}')")" >>"$manifest"
  echo "$c h=$h $m: $(tail -n 1 "$run.console")"
}

for h in $bar_h; do
  pd="$out/bar-$h-pd.toml" fe="$out/bar-$h-fe.toml" cp="$out/bar-$h-coupled.toml"
  sed "s/^spacing = .*/spacing = $h/" "$root/configs/pd_whole_bar.toml" >"$pd"
  sed "s/^size = .*/size = $h/" "$root/configs/fe_whole_bar.toml" >"$fe"
  timed_run bar "$h" pure_pd "$pd"
  # The reference is the same lattice only if the PD box's half-width w
  # differs from the bar's 18 by whole spacings: w = 18 − h·floor(13/h) (5 at h = 0.5, 5.2 at 0.4).
  w=$($python -c "import math; print(round(18 - $h * math.floor(13 / $h + 1e-9), 9))")
  sed "s/^spacing = .*/spacing = $h/; s/^size = .*/size = $h/; s/^gradient_tolerance = .*/&\nmax_evaluations = 600/; s#^horizon = .*#&\nreference = \"$out/bar-$h-pure_pd/pd_solution.h5\"#; s/^min = \[-5.0, -4.0, -2.0\]/min = [-$w, -4.0, -2.0]/; s/^max = \[5.0, 4.0, 2.0\]/max = [$w, 4.0, 2.0]/" \
    "$root/configs/prenotched_bar.toml" >"$cp"
  grep -q "^max = \[$w, 4.0, 2.0\]" "$cp" || { echo "could not set the PD box of $cp" >&2; exit 1; }
  timed_run bar "$h" pure_fe "$fe"
  timed_run bar "$h" coupled "$cp"
  # The same coupling solved exactly (coordinator.method = "least_squares").
  sed 's/^\[coordinator\]$/&\nmethod = "least_squares"/' "$cp" >"$out/bar-$h-coupled_lsq.toml"
  timed_run bar "$h" coupled_lsq "$out/bar-$h-coupled_lsq.toml"
done

for h in $quad_h; do
  fe2=$($python -c "print(2*$h)")
  cp="$out/quad-$h-coupled.toml" pd="$out/quad-$h-pd.toml" fe="$out/quad-$h-fe.toml"
  sed "s/^spacing = .*/spacing = $h/; s/^size = .*/size = $fe2/" "$root/configs/quadratic_convergence.toml" >"$cp"
  # Pure PD: the whole cube, u = g in the layer of width 2δ along every face.
  $python - "$cp" "$pd" "$fe" <<'PY'
import re, sys
src, pd, fe = sys.argv[1:]
text = open(src).read()
head = text[:text.index("[coordinator]")].replace('mode = "coupled"', 'mode = "nonlocal"')
pd_part = text[text.index("[pd]"):text.index("[fe.mesh]")]
pd_part = pd_part.replace("max = [0.7, 1.0, 1.0]", "max = [1.0, 1.0, 1.0]")
pd_part = re.sub(r'\[\[pd.regions\]\]\nkind = "control"\n[^\n]*\n\n', "", pd_part)
pd_part = pd_part.replace("x < 0.7 - 2*delta", "x < 1 - 2*delta")
pd_part = re.sub(r'\[\[pd.overlap\]\]\n[^\n]*\n', "", pd_part)
open(pd, "w").write("# pure-PD whole cube (generated by study_work_precision.sh)\n" + head + pd_part)
fe_part = text[text.index("[fe.mesh]"):]
fe_part = fe_part.replace("min = [0.35, 0.0, 0.0]", "min = [0.0, 0.0, 0.0]")
fe_part = fe_part.replace('condition = "x > 0.999999', 'condition = "x < 1e-6 || x > 0.999999')
fe_part = re.sub(r'\[fe.control\]\n[^\n]*\n?', "", fe_part)
open(fe, "w").write("# pure-FE whole cube (generated by study_work_precision.sh)\n" +
                    head.replace('mode = "nonlocal"', 'mode = "local"') + fe_part)
PY
  timed_run quad "$h" pure_pd "$pd"
  timed_run quad "$h" pure_fe "$fe"
  timed_run quad "$h" coupled "$cp"
done

$python "$studies/plot_work_precision.py" --out "$out"
if [[ -n $long_bar_h ]]; then
  "$studies/study_long_bar.sh" --out "$out/long_bar" --h "$long_bar_h"
fi
