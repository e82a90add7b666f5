#!/usr/bin/env bash
# Convergence study of the coupled quadratic patch (paper §5.1, Figure 3):
# δ fixed (configs/quadratic_convergence.toml, δ = 0.1), h -> 0, FE size 2h.
# For every level runs the coupled scene, and prints h, error_n and error_l
# (plain ℓ2 as paper eq. 13 and volume-weighted), L-BFGS evaluations and wall
# time, then the observed rates; writes convergence.png (like Figure 3,
# volume-weighted and ℓ2) and convergence.csv into OUT.
#   scripts/studies/study_convergence.sh [--out DIR] [--h "h1 h2 ..."] [--section W]
# --out: default runs/convergence-DATE. --h: default δ/2 … δ/4 (five levels).
# --section W shrinks the cross-section from the paper's [0,1]² to [0,W]²
# (the exact field (x², 0, 0) depends on x only, the lateral faces keep their
# exact volume constraints 2δ deep): a quicker study of the same rates with
# fewer free points.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out="" levels=() section=${OBM_CONVERGENCE_SECTION:-1}
[[ -z ${OBM_CONVERGENCE_SECTION:-} ]] || study_deprecated "OBM_CONVERGENCE_SECTION; use --section $section"
while (( $# )); do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --out) out=$2; shift 2 ;;
    --h) read -ra levels <<<"$2"; shift 2 ;;
    --section) section=$2; shift 2 ;;
    -*) study_usage_error "unknown option $1" ;;
    *) if [[ -z $out ]]; then study_deprecated "the positional OUT; use --out $1"; out=$1
       else study_deprecated "the positional h; use --h \"h1 h2 ...\""; levels+=("$1"); fi
       shift ;;
  esac
done
out=${out:-$root/runs/convergence-$(date +%Y%m%d-%H%M%S)}
(( ${#levels[@]} )) || levels=(0.05 0.04 0.0333333333333333 0.0285714285714286 0.025)
mkdir -p "$out"
echo "h,evaluations,wall_time_s,J_over_J0,nonlocal_l2,nonlocal_weighted,local_l2,local_weighted" >"$out/convergence.csv"
for h in "${levels[@]}"; do
  scene="$out/level-$h.toml"
  fe=$($python -c "print(2*$h)")
  $python - "$root/configs/quadratic_convergence.toml" "$scene" "$h" "$fe" "$section" <<'PY'
import re, sys
src, dst, h, fe, w = sys.argv[1:]
s = open(src).read()
def rep(old, new, count=1):
    global s
    assert s.count(old) == count, (old, s.count(old))
    s = s.replace(old, new)
s = re.sub(r"(?m)^spacing = .*$", f"spacing = {h}", s)
s = re.sub(r"(?m)^size = .*$", f"size = {fe}", s)
if float(w) != 1.0:
    rep("max = [0.7, 1.0, 1.0]", f"max = [0.7, {w}, {w}]")
    rep("max = [1.0, 1.0, 1.0]", f"max = [1.0, {w}, {w}]")
    rep("y < 1 - 2*delta", f"y < {w} - 2*delta")
    rep("z < 1 - 2*delta", f"z < {w} - 2*delta")
    rep("y > 0.999999", f"y > {w} - 1e-6")
    rep("z > 0.999999", f"z > {w} - 1e-6")
open(dst, "w").write(s)
PY
  "$obm" run "$scene" --out "$out/run-$h" >"$out/run-$h.console" 2>&1 \
    || { echo "level h = $h failed: $(tail -n 2 "$out/run-$h.console")"; exit 1; }
  $python "$studies/plot_scene.py" summary "$out/run-$h" >"$out/run-$h.summary"
  v() { awk -v k="$1" '$1 == k {print $3}' "$out/run-$h.summary"; }
  echo "$h,$(v evaluations),$(v wall_time_s),$(v J_over_J0_best),$(v nonlocal.error_l2),$(v nonlocal.error_weighted),$(v local.error_l2),$(v local.error_weighted)" >>"$out/convergence.csv"
done
$python "$studies/plot_convergence.py" --out "$out"
