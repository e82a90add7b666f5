#!/usr/bin/env bash
# Stability study: the coupled prenotched bar (h = 0.5 mm,
# tests/robustness/bar_mm.toml) under stiff and extreme parameters, one run
# per row through scripts/obm (private bus), then a markdown table
# (scripts/studies/stability_table.py) for docs/stability.md. Opt-in, not in the suite:
# about 20 runs of ~10–60 s each on 2 cores.
#
#   scripts/studies/study_stability.sh [--out DIR] [--rows ROW,ROW,...] [--method M]
#                                      [--max-evaluations N] [--regularization W]
# --out: default runs/stability.
#
# Rows: nu0 nu0.2 nu0.25 base(nu 0.3) nu0.45 nu0.49 nu0.499, tet0.3 tet0.49 (P1
# tetrahedra), m1.5 m3.015 m4.015 m6.015 (delta/h; base is 2.015), K1 K1e6 K1e12
# (bulk modulus in MPa; base 140e3), load1e-9 load1e3 (x the bar's 0.05 mm),
# thin (overlap one lattice layer of free points, |x| = 2.25), thin_ctrl (one
# layer inside the control region, |x| = 4.75), wide (overlap 4.5 horizons).
# Every row is solved by --method (default least_squares: the exact
# minimizer, so a row shows the physics and not how far L-BFGS got; lbfgs
# runs --max-evaluations evaluations, default 300; subspace, the default
# method, as many forward solves at most). --regularization sets
# coordinator.regularization (the Tikhonov weight, default 0) in every row.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
rows="base nu0 nu0.2 nu0.25 nu0.45 nu0.49 nu0.499 tet0.3 tet0.49 m1.5 m3.015 m4.015 m6.015 K1 K1e6 K1e12 load1e-9 load1e3 thin thin_ctrl wide"
out=""
budget=${STABILITY_MAX_EVALUATIONS:-300}
method=${STABILITY_METHOD:-least_squares}
regularization=${STABILITY_REGULARIZATION:-0}
[[ -z ${STABILITY_MAX_EVALUATIONS:-} ]] || study_deprecated "STABILITY_MAX_EVALUATIONS; use --max-evaluations $budget"
[[ -z ${STABILITY_METHOD:-} ]] || study_deprecated "STABILITY_METHOD; use --method $method"
[[ -z ${STABILITY_REGULARIZATION:-} ]] || study_deprecated "STABILITY_REGULARIZATION; use --regularization $regularization"
while (( $# > 0 )); do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --out) out=$2; shift 2 ;;
    --rows) rows=${2//,/ }; shift 2 ;;
    --method) method=$2; shift 2 ;;
    --max-evaluations) budget=$2; shift 2 ;;
    --regularization) regularization=$2; shift 2 ;;
    -*) study_usage_error "unknown option $1" ;;
    *) [[ -z $out ]] || study_usage_error "unexpected argument $1"
       study_deprecated "the positional OUTDIR; use --out $1"; out=$1; shift ;;
  esac
done
out=${out:-$root/runs/stability}
mkdir -p "$out/scenes"
# Reference for the rows with the base's physics and lattice (base, K*, thin*,
# wide): a pure-PD run of the whole notched bar (configs/pd_whole_bar.toml)
# at the base's delta; pd_solver then reports error_reference_* per evaluation.
reference="$out/reference/pd_solution.h5"
if [[ ! -f $reference ]]; then
  sed 's/^horizon = 1.0$/horizon = 1.0075/' "$root/configs/pd_whole_bar.toml" >"$out/scenes/reference.toml"
  rm -rf "$out/reference"
  "$obm" run "$out/scenes/reference.toml" --out "$out/reference" >"$out/reference.console" 2>&1 \
    || { echo "reference run failed: $(tail -n 1 "$out/reference.console")"; exit 1; }
fi
for row in $rows; do
  scene="$out/scenes/$row.toml"
  $python - "$root/tests/robustness/bar_mm.toml" "$scene" "$row" "$budget" "$reference" "$method" "$regularization" <<'PY' || { echo "cannot make row $row"; exit 2; }
import re, sys
src, dst, row, budget, reference, method, regularization = sys.argv[1:]
s = open(src).read()
def rep(old, new):
    global s
    assert old in s, (row, old)
    s = s.replace(old, new)
rep("objective_tolerance = 0.03  # reached near evaluation 20, before L-BFGS amplifies round-off (see unit_invariance.sh)",
    "objective_tolerance = 1e-20")
rep("max_evaluations = 200", f"max_evaluations = {budget}")
rep("[coordinator]\n", f'[coordinator]\nmethod = "{method}"\nregularization = {regularization}\n')
rep('name = "bar_mm"', f'name = "stability_{row.replace(".", "_").replace("-", "m")}"')
# κ(K_FF) of both solvers for the table (the power-iteration estimate is on request).
rep("[pd]\n", "[pd]\ncondition_estimate = true\n")
rep("[fe.mesh]\n", "[fe]\ncondition_estimate = true\n\n[fe.mesh]\n")
if row.startswith("nu"):
    rep("poisson_ratio = 0.3", f"poisson_ratio = {row[2:]}")
elif row.startswith("tet"):
    rep("poisson_ratio = 0.3", f"poisson_ratio = {row[3:]}")
    rep('element = "hex"', 'element = "tet"\nsize = 0.5')
    s = s.replace("divisions = [32, 16, 8]  # explicit: ceil(L/size) is a round-off cliff in m (see bar_m.toml)\n", "")
elif row.startswith("m"):
    rep("horizon = 1.0075", f"horizon = {0.5 * float(row[1:])}")
elif row.startswith("K"):
    rep("bulk_modulus = 140e3", f"bulk_modulus = {row[1:]}")
elif row.startswith("load"):
    rep('value = ["0.05 * x / 18"]', f'value = ["{row[4:]} * 0.05 * x / 18"]')
elif row == "thin":   # one lattice layer of free points: |x| = 2.25 only
    rep('where = "abs(x) > 2"', 'where = "abs(x) > 2 && abs(x) < 2.5"')
elif row == "thin_ctrl":   # one lattice layer inside eta_c: |x| = 4.75 only
    rep('where = "abs(x) > 2"', 'where = "abs(x) > 4.5"')
elif row == "wide":   # FE from |x| = 0.5: overlap 0.5 < |x| < 5, 4.5 horizons
    rep("max = [-2.0, 4.0, 2.0]", "max = [-0.5, 4.0, 2.0]")
    rep("min = [2.0, -4.0, -2.0]", "min = [0.5, -4.0, -2.0]")
    s = s.replace("divisions = [32, 16, 8]", "divisions = [35, 16, 8]")
    rep("where = { x = [-2.0, 2.0] }", "where = { x = [-0.5, 0.5] }")
    rep('where = "abs(x) > 2"', 'where = "abs(x) > 0.5"')
elif row != "base":
    sys.exit(f"unknown row {row}")
if row == "base" or row.startswith("K") or row.startswith("thin") or row == "wide":
    rep("horizon = 1.0075", f'horizon = 1.0075\nreference = "{reference}"')
open(dst, "w").write(s)
PY
  rm -rf "$out/$row"
  SECONDS=0
  timeout 900 "$obm" run "$scene" --out "$out/$row" --run-id "stab${row//[^A-Za-z0-9]/}" >"$out/$row.console" 2>&1
  echo "$row: exit $? after ${SECONDS} s: $(tail -n 1 "$out/$row.console" | cut -c1-160)"
done
$python "$studies/stability_table.py" --out "$out" --rows "${rows// /,}" | tee "$out/table.md"
