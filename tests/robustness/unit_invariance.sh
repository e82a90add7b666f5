#!/usr/bin/env bash
# Unit invariance: the coupled prenotched bar in mm–MPa
# (bar_mm.toml) and in m–Pa (bar_m.toml) must build the same discretization,
# stop by the same relative criterion after the same number of evaluations,
# and give the same controls up to the unit factor (1e-3), to 1e-8 relative.
#
# Measured here (docs/stability.md): the two J/J0 histories agree to the last
# printed digit for ~20 evaluations, then L-BFGS amplifies the 1e-16 round-off
# difference of the two unit systems (1e-6 by evaluation 28, 1e-2 by 35). So
# the scenes stop at J/J0 <= 0.03 (about evaluation 20), not at convergence.
# With METHOD = least_squares the same comparison is made at the optimum
# itself (coordinator.method = "least_squares": the exact minimizer, no
# iteration path to amplify round-off), on the bar at half the resolution.
# Usage: unit_invariance.sh WORKDIR [lbfgs|least_squares]
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
work=$1 method=${2:-lbfgs}
fail() { echo "FAIL: $*"; exit 1; }
# The exact minimizer costs one forward solve per control, so its comparison
# runs on the bar at half the resolution (PD h = 1 mm, δ = 1.5h, η_c two
# layers, |x| > 3, as wide as set-up requires (δ) and more; FE 16 × 8 × 4 per
# half from |x| = 1, Γ_c there, the overlap |x| > 1, so that its 768 values
# decide the 654 controls, instead of 3222); L-BFGS's keeps the test bar.
coarser='s/^spacing = 0\.5$/spacing = 1.0/; s/^horizon = 1\.0075$/horizon = 1.5/;
         s/^spacing = 0\.0005$/spacing = 0.001/; s/^horizon = 0\.0010075$/horizon = 0.0015/;
         s/divisions = \[32, 16, 8\]/divisions = [16, 8, 4]/;
         s/^where = "abs(x) >= 3\.5"$/where = "abs(x) >= 3.0"/; s/^where = "abs(x) >= 0\.0035"$/where = "abs(x) >= 0.003"/'
wider_overlap='s/^where = "abs(x) > 2"$/where = "abs(x) > 1"/; s/^where = "abs(x) > 0\.002"$/where = "abs(x) > 0.001"/;
         s/^max = \[-2\.0, 4\.0, 2\.0\]$/max = [-1.0, 4.0, 2.0]/; s/^min = \[2\.0, -4\.0, -2\.0\]$/min = [1.0, -4.0, -2.0]/;
         s/^max = \[-0\.002, 0\.004, 0\.002\]$/max = [-0.001, 0.004, 0.002]/; s/^min = \[0\.002, -0\.004, -0\.002\]$/min = [0.001, -0.004, -0.002]/;
         s/^where = { x = \[-2\.0, 2\.0\] }$/where = { x = [-1.0, 1.0] }/; s/^where = { x = \[-0\.002, 0\.002\] }$/where = { x = [-0.001, 0.001] }/'
for u in mm m; do
  scene="$work/bar_$u.toml"
  sed "s/^\[coordinator\]$/&\nmethod = \"$method\"/" "$here/bar_$u.toml" >"$scene"
  if [[ $method == least_squares ]]; then
    sed -i "$coarser" "$scene"
    [[ $(grep -cE '^(spacing = (1\.0|0\.001)|horizon = (1\.5|0\.0015))$|divisions = \[16, 8, 4\]|^where = "abs\(x\) >= (3\.0|0\.003)"$' "$scene") == 5 ]] \
      || fail "could not coarsen $scene"
    sed -i "$wider_overlap" "$scene"
    [[ $(grep -cE '^where = "abs\(x\) > (1|0\.001)"$|^(max = \[-|min = \[)(1\.0|0\.001), |^where = \{ x = \[-(1\.0|0\.001), ' "$scene") == 4 ]] \
      || fail "could not widen the overlap of $scene"
  fi
  grep -q "^method = \"$method\"" "$scene" || fail "could not set coordinator.method in $scene"
  timeout 150 "$root/scripts/obm" run "$scene" --out "$work/$u" --run-id units$u >"$work/$u.console" 2>&1 \
    || fail "bar_$u run failed: $(tail -n 2 "$work/$u.console")"
  grep "after" "$work/$u/coordinator.log" | sed "s/^/  $u: /"
done
python3 - "$work" "$method" <<'PY'
import csv, re, sys
work, method = sys.argv[1:]
def counts(u):  # discretization lines of the solver logs, numbers only
    out = []
    for f, pat in (("nonlocal.log", r"^pd_solver: (points|families)"), ("local.log", r"^fe_solver: (mesh|dofs)")):
        for line in open(f"{work}/{u}/{f}"):
            if re.match(pat, line):
                out.append(re.findall(r"\b\d+\b(?![.e])", line.split(" in ")[0].split(", h =")[0].split(", volume")[0]))
    return out
if len(counts("mm")) != 4 or counts("mm") != counts("m"):
    print("FAIL: the discretizations differ:", counts("mm"), counts("m")); sys.exit(1)
stop = {u: re.search(r"coordinator: (.*) after (\d+) evaluations", open(f"{work}/{u}/coordinator.log").read()) for u in ("mm", "m")}
print(f"  stop: mm '{stop['mm'].group(1)}' after {stop['mm'].group(2)}, m '{stop['m'].group(1)}' after {stop['m'].group(2)}")
expected_stop = "objective_tolerance" if method == "lbfgs" else "least-squares minimizer"
if stop["mm"].groups() != stop["m"].groups() or expected_stop not in stop["mm"].group(1):
    print("FAIL: not the same relative stop after the same number of evaluations"); sys.exit(1)
h = {u: list(csv.DictReader(open(f"{work}/{u}/history.csv"))) for u in ("mm", "m")}
worst_J = max(abs(float(a["J_over_J0"]) - float(b["J_over_J0"])) / float(a["J_over_J0"]) for a, b in zip(h["mm"], h["m"]))
def controls(u):
    return [float(x) for x in open(f"{work}/{u}/controls.txt").read().split("\n")[2:] if x.strip()]
a, b = controls("mm"), controls("m")
scale = max(abs(x) for x in a)
worst_c = max(abs(1e-3 * x - y) for x, y in zip(a, b)) / (1e-3 * scale)
print(f"  {len(a)} controls; max |1e-3 nu_mm - nu_m| / max |1e-3 nu_mm| = {worst_c:.2e}; J/J0 histories agree to {worst_J:.2e}")
if len(a) != len(b) or worst_c > 1e-8 or worst_J > 1e-8:
    print("FAIL: not unit invariant to 1e-8"); sys.exit(1)
PY
[[ $? == 0 ]] || exit 1
echo "PASS: same discretization, same stop after the same evaluations, controls equal up to the unit factor to 1e-8"
