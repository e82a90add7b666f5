#!/usr/bin/env bash
# The coupled solve's methods side by side on the prenotched bar
# (configs/prenotched_bar.toml, regularized as the scene is, and without):
# the PD-region error against a whole-bar pure-PD reference on the same
# lattice (configs/pd_whole_bar.toml) after at most 30 forward solves per
# side and at the end, the solves, the stop, and wall time.
#   scripts/studies/study_methods.sh [--out DIR] [--h 0.5] [--hogs N] [--methods "subspace cgls"] [--exact-from DIR]
# --out: default runs/methods-DATE.
# --hogs N runs N busy-looping processes alongside (a loaded machine);
# --methods runs only those rows; --exact-from takes the two exact
# minimizers' errors from an earlier --out DIR at the same h instead of solving them.
# Writes DIR/methods.csv and DIR/methods.md.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out=""
h=0.5 hogs=0 methods="exact exact_reg subspace_noreg subspace cgls lbfgs lbfgs_zero" exact_from=""
while (( $# )); do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --out) out=$2; shift 2 ;;
    --h) h=$2; shift 2 ;;
    --hogs) hogs=$2; shift 2 ;;
    --methods) methods=$2; shift 2 ;;
    --exact-from) exact_from=$2; shift 2 ;;
    -*) study_usage_error "unknown option $1" ;;
    *) [[ -z $out ]] || study_usage_error "unexpected argument $1"
       study_deprecated "the positional OUT; use --out $1"; out=$1; shift ;;
  esac
done
out=${out:-$root/runs/methods-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out"
obm="$obm"
hog_pids=()
cleanup() { for p in "${hog_pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
for _ in $(seq "$hogs"); do (while :; do :; done) & hog_pids+=($!); done

sed "s/^spacing = .*/spacing = $h/" "$root/configs/pd_whole_bar.toml" >"$out/pd.toml"
t0=$(date +%s.%N)
"$obm" run "$out/pd.toml" --out "$out/pure_pd" >"$out/pure_pd.console" 2>&1
echo "pure_pd,$($python -c "print(f'{$(date +%s.%N) - $t0:.2f}')")" >"$out/wall.csv"
w=$($python -c "import math; print(round(18 - $h * math.floor(13 / $h + 1e-9), 9))")
base="$out/base.toml"
sed "s/^spacing = .*/spacing = $h/; s/^size = .*/size = $h/; s#^horizon = .*#&\nreference = \"$out/pure_pd/pd_solution.h5\"#; s/^min = \[-5.0, -4.0, -2.0\]/min = [-$w, -4.0, -2.0]/; s/^max = \[5.0, 4.0, 2.0\]/max = [$w, 4.0, 2.0]/" \
  "$root/configs/prenotched_bar.toml" >"$base"

variant() {  # name 'key = value'...
  local name=$1; shift
  cp "$base" "$out/$name.toml"
  for kv in "$@"; do  # replace the key where the scene has it, else add it to [coordinator]
    local key=${kv%% =*}
    if grep -q "^$key = " "$out/$name.toml"; then sed -i "s/^$key = .*/$kv/" "$out/$name.toml"
    else sed -i "s/^\[coordinator\]$/&\n$kv/" "$out/$name.toml"; fi
  done
  local t0; t0=$(date +%s.%N)
  "$obm" run "$out/$name.toml" --out "$out/$name" >"$out/$name.console" 2>&1 || true
  echo "$name,$($python -c "print(f'{$(date +%s.%N) - $t0:.2f}')")" >>"$out/wall.csv"
  echo "$name: $(tail -n 1 "$out/$name.console")"
}
for m in $methods; do
  case $m in
    exact) variant exact 'method = "least_squares"' 'regularization = 0' ;;
    exact_reg) variant exact_reg 'method = "least_squares"' ;;
    subspace_noreg) variant subspace_noreg 'regularization = 0' ;;
    subspace) variant subspace ;;
    cgls) variant cgls 'method = "cgls"' ;;
    lbfgs) variant lbfgs 'method = "lbfgs"' 'max_evaluations = 600' ;;
    lbfgs_zero) variant lbfgs_zero 'method = "lbfgs"' 'start = "zero"' 'max_evaluations = 600' ;;
    *) echo "unknown method row $m" >&2; exit 2 ;;
  esac
done

$python - "$out" "$h" "$hogs" "$exact_from" <<'PY'
import csv, os, subprocess, sys
out, h, hogs, exact_from = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
key = "nonlocal.error_reference_l2_relative"
wall = dict(l.strip().split(",") for l in open(os.path.join(out, "wall.csv")))
def rows(name, folder=None):
    return list(csv.DictReader(open(os.path.join(folder or out, name, "history.csv"))))
def last_line(name):
    lines = open(os.path.join(out, name, "coordinator.log")).read().strip().split("\n")
    return lines[-1]
source = exact_from or out
exact = float(rows("exact", source)[-1][key]); exact_reg = float(rows("exact_reg", source)[-1][key])
table = []
names = [n for n in ["exact", "exact_reg", "subspace_noreg", "subspace", "cgls", "lbfgs", "lbfgs_zero"] if n in wall]
for name in names:
    r = rows(name)
    measured = [x for x in r if x[key] not in ("", "nan")]
    at30 = [x for x in measured if int(x["forward_solves"]) <= 30 and int(x["adjoint_solves"]) <= 30]
    target = exact if name.endswith("noreg") or name == "exact" else exact_reg
    first_within = next((x for x in measured if float(x[key]) <= 1.1 * target), None)
    end = r[-1]
    line = last_line(name)
    messaging = line[line.find("messaging"):] if "messaging" in line else ""
    table.append(dict(method=name, error_at_30=(f"{float(at30[-1][key]):.4f}" if at30 else ""),
                      first_within_10pct=(f"{first_within['forward_solves']}+{first_within['adjoint_solves']}" if first_within else "never"),
                      error_end=f"{float(measured[-1][key]):.4f}", J_over_J0=f"{float(end['J_over_J0']):.3e}",
                      solves_end=f"{end['forward_solves']}+{end['adjoint_solves']}",
                      stop=("NOT CONVERGED" if "NOT CONVERGED" in line else "settled/converged"),
                      wall_s=wall[name], messaging=messaging.split(";")[0]))
with open(os.path.join(out, "methods.csv"), "w") as f:
    w = csv.DictWriter(f, fieldnames=list(table[0])); w.writeheader(); w.writerows(table)
load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
with open(os.path.join(out, "methods.md"), "w") as f:
    f.write(f"Prenotched bar, h = {h}, {hogs} CPU-hog processes; pure PD of the whole bar {wall['pure_pd']} s wall; "
            f"exact minimizer's PD error {exact:.4f} (regularized: {exact_reg:.4f}). Load at the end: {load}\n\n")
    f.write("| method | PD error at ≤ 30 + 30 solves | first within 10 % of the exact (solves f+a) | PD error at the end | J/J0 | solves at the end (f+a) | stop | wall s | messaging |\n|---|---|---|---|---|---|---|---|---|\n")
    for t in table:
        f.write("| " + " | ".join(t.values()) + " |\n")
print(open(os.path.join(out, "methods.md")).read())
PY
