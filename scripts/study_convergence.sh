#!/usr/bin/env bash
# Convergence study of the coupled quadratic patch (paper §5.1, Figure 3):
# δ fixed (configs/quadratic_convergence.toml, δ = 0.1), h -> 0, FE size 2h.
# For every level runs the coupled scene, and prints h, error_n and error_l
# (plain ℓ2 as paper eq. 13 and volume-weighted), L-BFGS evaluations and wall
# time, then the observed rates; writes convergence.png (like Figure 3,
# volume-weighted and ℓ2) and convergence.csv into OUT.
#   scripts/study_convergence.sh [OUT] [h1 h2 ...]   (default h = δ/2, δ/3, δ/4, δ/5)
# The levels beyond δ/3 are large for the direct PD path (2δ-coupled K,
# 45k and 87k points): paper size, opt-in, minutes to hours.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/runs/convergence-$(date +%Y%m%d-%H%M%S)}; shift || true
levels=("$@"); (( ${#levels[@]} )) || levels=(0.05 0.0333333333333333 0.025 0.02)
mkdir -p "$out"
echo "h,evaluations,wall_time_s,J_over_J0,nonlocal_l2,nonlocal_weighted,local_l2,local_weighted" >"$out/convergence.csv"
for h in "${levels[@]}"; do
  scene="$out/level-$h.toml"
  fe=$(/usr/bin/python3 -c "print(2*$h)")
  sed "s/^spacing = .*/spacing = $h/; s/^size = .*/size = $fe/" "$root/configs/quadratic_convergence.toml" >"$scene"
  "$root/scripts/obm" run "$scene" --out "$out/run-$h" >"$out/run-$h.console" 2>&1 \
    || { echo "level h = $h failed: $(tail -n 2 "$out/run-$h.console")"; exit 1; }
  /usr/bin/python3 "$root/scripts/plot_scene.py" summary "$out/run-$h" >"$out/run-$h.summary"
  v() { awk -v k="$1" '$1 == k {print $3}' "$out/run-$h.summary"; }
  echo "$h,$(v evaluations),$(v wall_time_s),$(v J_over_J0_best),$(v nonlocal.error_l2),$(v nonlocal.error_weighted),$(v local.error_l2),$(v local.error_weighted)" >>"$out/convergence.csv"
done
/usr/bin/python3 "$root/scripts/plot_convergence.py" "$out/convergence.csv" "$out/convergence.png"
