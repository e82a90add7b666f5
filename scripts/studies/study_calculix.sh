#!/usr/bin/env bash
# CalculiX in the local role against fe_solver (docs/calculix.md): one
# forward and one adjoint on the bar's and the C(T)'s meshes at pd_solver's
# overlap points (calculix_compare, as printed and refined), then the
# coupled bar (configs/prenotched_bar_calculix.toml, the whole-bar PD as
# [pd] reference) with ccx_participant refined, with fe_solver, and with
# [calculix] refine = false; each with the machine's load.
#   scripts/studies/study_calculix.sh [--out DIR] [--fe-size S]
# --out: default runs/calculix-DATE. --fe-size: the bar's FE size (default
# 0.5, the scene's; 1.0 is the test size, a few minutes in all).
# Writes DIR/calculix.md (the tables) and keeps every run folder.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out="" fe_size=0.5
while (( $# )); do
  case $1 in
    -h|--help) study_help; exit 0 ;;
    --out) out=$2; shift 2 ;;
    --fe-size) fe_size=$2; shift 2 ;;
    *) study_usage_error "unknown argument $1" ;;
  esac
done
out=${out:-$root/runs/calculix-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out"
compare=$build/tests/calculix/calculix_compare
pd_solver=$(study_program pd_solver)
[[ -x $compare ]] || { echo "$study: $compare is not built" >&2; exit 2; }
load() { echo "$1: $(uptime | sed 's/.*load average: //')" >>"$out/load.txt"; }

# One forward and one adjoint against fe_solver, on each scene's own mesh.
sed 's/^timeout = .*/&\nrefine = false/' "$root/configs/prenotched_bar_calculix.toml" >"$out/bar_printed.toml"
sed -e 's#^file = "ct_specimen.geo"#file = "'"$root"'/configs/ct_specimen.geo"#' -e '$a\\n[calculix]\nrefine = false' \
  "$root/configs/compact_tension.toml" >"$out/ct_printed.toml"
for c in "bar_printed $out/bar_printed.toml" "bar_refined $root/configs/prenotched_bar_calculix.toml" \
         "ct_printed $out/ct_printed.toml" "ct_refined $root/configs/compact_tension.toml"; do
  set -- $c
  "$pd_solver" check "$2" --role nonlocal --write-overlap-cloud "$out/$1_cloud.csv" >/dev/null 2>&1
  load "compare $1 (start)"
  OBM_LOG_LEVEL=error "$compare" "$2" "$out/$1_cloud.csv" >"$out/compare_$1.txt" 2>&1 || true
  load "compare $1 (end)"
done

# The coupled bar, three ways.
"$obm" run "$root/configs/pd_whole_bar.toml" --out "$out/reference" >"$out/reference.console" 2>&1
sed -e "s/^size = 0.5$/size = $fe_size/" -e "s#^horizon = .*#&\nreference = \"$out/reference/pd_solution.h5\"#" \
  "$root/configs/prenotched_bar_calculix.toml" >"$out/bar.toml"
sed 's/^timeout = .*/&\nrefine = false/' "$out/bar.toml" >"$out/bar_coupled_printed.toml"
for run in "ccx_refined $out/bar.toml" "fe_solver $out/bar.toml --local-bin fe_solver" \
           "ccx_printed $out/bar_coupled_printed.toml"; do
  set -- $run
  name=$1 scene=$2; shift 2
  load "$name (start)"
  t0=$(date +%s.%N)
  status=0
  "$obm" run "$scene" --out "$out/$name" "$@" >"$out/$name.console" 2>&1 || status=$?
  echo "$name exit $status wall $($python -c "import time; print(round(time.time() - $t0, 1))")" >>"$out/walls.txt"
  load "$name (end)"
done

$python - "$out" <<'PY'
import csv, os, re, sys
out = sys.argv[1]
def value(text, key):
    m = re.search(rf"^{key} = (\S+)", text, re.M)
    return m.group(1) if m else "—"
lines = ["# CalculiX against fe_solver", "", "## One forward and one adjoint", "",
         "| case | forward max (l2) | adjoint vs fe_solver max (l2) | vs central differences | ccx forward s | fe_solver forward s |",
         "|---|---|---|---|---|---|"]
for case in ("bar_printed", "bar_refined", "ct_printed", "ct_refined"):
    text = open(os.path.join(out, f"compare_{case}.txt")).read()
    lines.append(f"| {case} | {value(text, 'forward_relative_difference_max')} ({value(text, 'forward_relative_difference_l2')}) "
                 f"| {value(text, 'adjoint_relative_difference_max')} ({value(text, 'adjoint_relative_difference_l2')}) "
                 f"| {value(text, 'fd_relative_difference_worst')} | {value(text, 'ccx_forward_seconds')} "
                 f"| {value(text, 'fe_solver_forward_seconds')} |")
walls = dict((l.split()[0], l.split(" ", 1)[1].strip()) for l in open(os.path.join(out, "walls.txt")))
lines += ["", "## The coupled bar", "",
          "| local participant | evaluations | forward + adjoint | J/J0 | PD-region error | stop | exit, wall s | ccx runs |",
          "|---|---|---|---|---|---|---|---|"]
key = "nonlocal.error_reference_l2_relative"
for name in ("fe_solver", "ccx_refined", "ccx_printed"):
    rows = list(csv.DictReader(open(os.path.join(out, name, "history.csv"))))
    err = [r[key] for r in rows if r[key] not in ("", "nan")]
    log = open(os.path.join(out, name, "coordinator.log")).read()
    stop = re.findall(r"coordinator: finished \((.*?)\);", log) or re.findall(r"coordinator: error: (.*)", log) or ["—"]
    local = open(os.path.join(out, name, "local.log")).read()
    runs = re.findall(r"ccx runs: (\d+) in all", local) or [str(len(re.findall(r"ccx run \d+ \(", local)) or "—")]
    last = rows[-1]
    lines.append(f"| {name} | {len(rows) - 1} | {last['forward_solves']} + {last['adjoint_solves']} | {float(last['J_over_J0']):.4g} "
                 f"| {100 * float(err[-1]):.3f} % | {stop[-1][:90]} | {walls[name]} | {runs[-1]} |")
lines += ["", "## Load (uptime)", ""] + ["    " + l.rstrip() for l in open(os.path.join(out, "load.txt"))]
open(os.path.join(out, "calculix.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
