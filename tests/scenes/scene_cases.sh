#!/usr/bin/env bash
# Integration tests of the paper's scenes (docs/design.md §5) at test size: the real
# programs over a private bus, started by scripts/obm. Usage:
# scene_cases.sh CASE. Each case prints what it measured and exits non-zero
# when a number misses its acceptance threshold. Test-size edits of
# a scene (coarser settings, fewer evaluations) are made on a copy, printed.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" scenes
post="/usr/bin/python3 $root/scripts/studies/plot_scene.py"

# test_copy SRC NAME 'sed expression'...: a copy of a scene with edits, in $work.
# Relative file names (a .geo) are made absolute: the copy lives in $work,
# away from configs/, so they would not resolve from there.
test_copy() {
  local src=$1 name=$2; shift 2
  local dst="$work/$name.toml"
  sed "s#file = \"\([^/\"][^\"]*\)\"#file = \"$root/configs/\1\"#" "$src" >"$dst"
  for e in "$@"; do sed -i "$e" "$dst"; echo "test edit of $name: $e" >&2; done
  echo "$dst"
}

run() {  # run SCENE OUTDIR [obm options]
  local scene=$1 out=$2; shift 2
  timeout 280 "$obm" run "$scene" --out "$out" "$@" >"$out.console" 2>&1 \
    || fail "run of $(basename "$scene") failed: $(tail -n 3 "$out.console")"
}

value() {  # value FILE KEY -> the number after "KEY = "
  awk -v k="$2" '$1 == k && $2 == "=" {print $3}' "$1" | tail -1
}
below() { /usr/bin/python3 -c "import sys; sys.exit(0 if float('$1') <= float('$2') else 1)"; }
above() { /usr/bin/python3 -c "import sys; sys.exit(0 if float('$1') >= float('$2') else 1)"; }

# The log must say what was started and built, and that nothing unneeded was.
check_log() {  # out expected-pattern...
  local out=$1; shift
  for p in "$@"; do
    grep -rqE -- "$p" "$out"/*.log "$out.console" || fail "log does not say: $p"
  done
}

case ${1:-} in
  linear_patch | linear_patch_lattice_fft | linear_patch_rigid_motions)
    # The second: the same scene with the PD side on the lattice FFT operator
    # (CG, warm starts) instead of CHOLMOD; the third with the rigid motions
    # of the control sites in the subspace method's span, and a memory of 10
    # points, so that they are re-based on the iterate at almost every
    # iteration. The same round-off is required.
    scene="$root/configs/linear_patch.toml" out="$work/lp"
    [[ $1 == linear_patch_lattice_fft ]] && out="$work/lp_fft" &&
      scene=$(test_copy "$scene" lp-fft 's/^horizon = 0.1$/&\nsolver = "lattice_fft"\ncg_tolerance = 1e-13/')
    [[ $1 == linear_patch_rigid_motions ]] && out="$work/lp_rigid" &&
      scene=$(test_copy "$scene" lp-rigid 's/^\[coordinator\]$/[coordinator.subspace]\nrigid_motions = true\nmemory = 10\n\n&/')
    run "$scene" "$out"
    [[ $1 == linear_patch_lattice_fft ]] && check_log "$out" "lattice FFT operator"
    [[ $1 == linear_patch_rigid_motions ]] && check_log "$out" "6 rigid motions of all control sites kept in the span"
    $post summary "$out" | tee "$out.summary"
    check_log "$out" "no bond filter built" "started coordinator" "started nonlocal" "started local"
    check_log "$out" "no traction assembled"
    for k in nonlocal.error_l2_relative local.error_l2_relative nonlocal.error_weighted_relative local.error_weighted_relative; do
      v=$(value "$out.summary" $k); [[ -n $v ]] || fail "no $k in history"
      below "$v" 1e-10 || fail "$k = $v above 1e-10"
    done
    j=$(value "$out.summary" J_over_J0_best)
    below "$j" 1e-20 || fail "J/J0 = $j not at round-off (threshold 1e-20)"
    pass "affine field reproduced: errors relative <= 1e-10, J/J0 = $j" ;;

  traction_conversion)
    # Test size: 200 evaluations (the reload must reproduce whatever ν the
    # coupled run ends with; the paper size runs to convergence in scripts).
    scene=$(test_copy "$root/configs/traction_conversion.toml" traction 's/^max_evaluations = .*/max_evaluations = 200/')
    out="$work/tr"
    run "$scene" "$out"
    $post summary "$out" | tee "$out.summary"
    [[ -s $out/pd_constraints.csv ]] || fail "no pd_constraints.csv"
    rows=$(grep -c '^[-0-9]' "$out/pd_constraints.csv")
    echo "volume constraints written: $rows points of η_c (both ends)"
    $post constraints "$out" "$out/left.png" "x < 0" >/dev/null || fail "constraint plot"
    for m in displacement force; do
      run "$root/configs/traction_reload_$m.toml" "$work/re_$m" \
        --nonlocal-arg --constraints --nonlocal-arg "$out/pd_constraints.csv"
      grep -q "starting only the nonlocal model" "$work/re_$m.console" || fail "reload started more than pd_solver"
      [[ -e $work/re_$m/coordinator.log || -e $work/re_$m/local.log ]] && fail "reload started a coordinator or fe_solver"
      $post compare "$work/re_$m" "$out" | tee "$work/re_$m.cmp"
      d=$(value "$work/re_$m.cmp" relative_difference)
      echo "reload with $m constraints: max |u - u_coupled| / max |u| = $d"
      below "$d" 1e-8 || fail "$m reload differs by $d (threshold 1e-8)"
    done
    pass "volume constraints written and reproduced by both pure-PD reloads" ;;

  prenotched_bar|compact_tension)
    # Test size: h = 0.5 (bar) / h = 1/7, FE size 0.5 (C(T)), 600 / 300
    # evaluations. Checks outputs, PNG, symmetry; the J/J0 <= 1e-8
    # acceptance is not reachable (J* > 0): see the case *_optimum.
    if [[ $1 == prenotched_bar ]]; then
      scene=$(test_copy "$root/configs/prenotched_bar.toml" bar 's/^gradient_tolerance = .*/&\nmax_evaluations = 600/')
      axis=x odd=x scale=15 limit=1e-3 built="bond filter .*: [0-9]+ directed bonds cut"
    else
      scene=$(test_copy "$root/configs/compact_tension.toml" ct 's/^max_evaluations = .*/max_evaluations = 300/')
      axis=y odd=y scale=100 limit=5e-2 built="no bond filter built"
    fi
    out="$work/$1"
    run "$scene" "$out"
    $post summary "$out" | tee "$out.summary"
    check_log "$out" "$built" "no traction assembled" "started coordinator"
    for f in pd_solution.h5 pd_solution.xdmf fe_solution.h5 fe_solution.xdmf history.csv; do
      [[ -s $out/$f ]] || fail "no $f (ParaView output)"
    done
    $post deformed "$out" "$out/deformed.png" $scale || fail "deformed-shape plot"
    [[ -s $out/deformed.png ]] || fail "no PNG"
    $post symmetry "$out" $axis $odd | tee "$out.sym"
    worst=$(awk '/asymmetry/ {print $3}' "$out.sym" | sort -g | tail -1)
    below "$worst" $limit || fail "symmetry under $axis -> -$axis broken: $worst > $limit"
    pass "$1: J/J0 = $(value "$out.summary" J_over_J0_best), worst relative asymmetry $worst (<= $limit)" ;;

  prenotched_bar_optimum|compact_tension_optimum)
    # The minimizer itself (coordinator.method = "least_squares"): the
    # overlap maps are checked to be affine, A is of full rank, and the
    # adjoint gradient at the result is at round-off. J*/J0 is what the
    # coupling can reach at all: PD and FE differ in the overlap, so J* > 0
    # (bar at h = 0.5: 4.85e-6, see docs/scenes.md); no optimizer gets below it.
    name=${1%_optimum}
    scene=$(test_copy "$root/configs/$name.toml" "$name-opt" 's/^\[coordinator\]$/&\nmethod = "least_squares"/')
    grep -q '^method = "least_squares"' "$scene" || fail "could not set coordinator.method"
    out="$work/$1"
    run "$scene" "$out"
    $post summary "$out" | tee "$out.summary"
    log="$out/coordinator.log"
    misfit=$(sed -n 's/.*affine check, relative misfit \([^ ]*\).*/\1/p' "$log")
    rank=$(sed -n 's/.*numerical rank \([0-9]*\) of \([0-9]*\).*/\1 \2/p' "$log")
    g=$(tail -n 1 "$out/history.csv" | cut -d, -f5)
    echo "affine misfit $misfit, rank $rank, |g|/|g0| at the result $g"
    below "$misfit" 1e-10 || fail "overlap maps not affine to 1e-10: $misfit"
    [[ -n $rank && ${rank% *} == "${rank#* }" ]] || fail "rank-deficient least-squares problem: $rank"
    below "$g" 1e-9 || fail "|g|/|g0| = $g at the least-squares result, above 1e-9: not the minimizer"
    pass "$name: minimizer reached, |g|/|g0| = $g, J*/J0 = $(value "$out.summary" J_over_J0_best)" ;;

  prenotched_bar_methods)
    # Every method stops by the same rule on the test-size bar: lbfgs (the
    # paper's) and cgls after the substitution start settle by the field
    # change (exit 0), and the change the rule reads moves over their own
    # iterates, not only over the start's.
    for method in lbfgs cgls; do
      scene=$(test_copy "$root/configs/prenotched_bar.toml" "bar-$method" "s/^\[coordinator\]$/&\nmethod = \"$method\"\nmax_evaluations = 100/")
      run "$scene" "$work/$method"
      grep -q "^obm: finished" "$work/$method.console" || fail "$method did not stop by its rule: $(tail -n 1 "$work/$method.console")"
      grep -q "the coupled field settled" "$work/$method/coordinator.log" || fail "$method: not stopped by the field change"
      /usr/bin/python3 - "$work/$method/history.csv" "$method" <<'PY' || fail "$method: field_change did not move over its iterates"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
change = [float(r["field_change"]) for r in rows]
# The substitution start ends where the rule restarts: the change is 1 again
# until the method's own window has filled (before the fix, the start's last
# value stood to the end of the run).
start_end = next(k for k in range(1, len(change)) if change[k] == 1 and change[k - 1] < 1)
print(f"{sys.argv[2]}: {len(rows) - 1} evaluations; field_change {change[start_end - 1]:.3g} at the start's end, "
      f"then {change[start_end:]}")
sys.exit(0 if len(rows) - 1 <= 100 and change[-1] <= 1e-3 and change[-1] != change[start_end - 1] else 1)
PY
    done
    pass "lbfgs and cgls settle by the field-change rule on the bar" ;;

  prenotched_bar_default)
    # The default method (cgls from the substitution start) against the exact
    # minimizer (least_squares), both with the whole-bar pure-PD reference
    # (configs/pd_whole_bar.toml, same lattice at h = 0.5): the PD-region
    # error must come within 10 % of the minimizer's in at most 30 forward
    # and 30 adjoint solves per side, as the history records them, and the
    # run must stop by its own rule (exit 0, "finished").
    run "$root/configs/pd_whole_bar.toml" "$work/ref"
    ref="$work/ref/pd_solution.h5"
    [[ -s $ref ]] || fail "no reference pd_solution.h5"
    scene=$(test_copy "$root/configs/prenotched_bar.toml" bar-default "s#^horizon = .*#&\nreference = \"$ref\"#")
    exact=$(test_copy "$scene" bar-exact 's/^\[coordinator\]$/&\nmethod = "least_squares"/')
    run "$exact" "$work/exact"
    run "$scene" "$work/default"
    grep -q "^obm: finished" "$work/default.console" || fail "the default run did not stop by its own rule: $(tail -n 1 "$work/default.console")"
    # Its last line says where the time went: each role's compute time, both
    # positive and each no more than the run's wall time (the two compute at once).
    last=$(grep "coordinator: finished" "$work/default/coordinator.log" | tail -n 1)
    [[ $last =~ of\ ([0-9.]+)\ s\).*compute:\ nonlocal\ ([0-9.]+)\ s,\ local\ ([0-9.]+)\ s ]] \
      || fail "no compute times in the coordinator's last line: $last"
    /usr/bin/python3 -c "import sys; w, n, l = map(float, sys.argv[1:]); sys.exit(0 if n > 0 and l > 0 and max(n, l) <= w else 1)" \
      "${BASH_REMATCH[1]}" "${BASH_REMATCH[2]}" "${BASH_REMATCH[3]}" \
      || fail "compute times not positive or above the wall time: $last"
    /usr/bin/python3 - "$work/exact/history.csv" "$work/default/history.csv" <<'PY' || fail "the default method missed the count"
import csv, sys
key = "nonlocal.error_reference_l2_relative"
exact = float(list(csv.DictReader(open(sys.argv[1])))[-1][key])
rows = list(csv.DictReader(open(sys.argv[2])))
hit = next((r for r in rows if r[key] not in ("", "nan") and float(r[key]) <= 1.1 * exact), None)
print(f"exact minimizer's PD error {exact:.4f}; default method's final {float(rows[-1][key]):.4f} "
      f"after {rows[-1]['forward_solves']} forward and {rows[-1]['adjoint_solves']} adjoint solves per side")
if hit is None:
    sys.exit("never within 10 % of the exact minimizer's error")
f, a = int(hit["forward_solves"]), int(hit["adjoint_solves"])
print(f"within 10 %: error {float(hit[key]):.4f} at evaluation {hit['evaluation']}, {f} forward and {a} adjoint solves per side")
sys.exit(0 if f <= 30 and a <= 30 else f"needed {f} forward and {a} adjoint solves (at most 30 each)")
PY
    pass "default method within 10 % of the exact minimizer's PD error in at most 30 + 30 solves per side" ;;

  quadratic_convergence)
    # Test size: two levels at δ = 0.1, h = δ/2 and δ/3 (the script's
    # default is four levels); acceptance on the volume-weighted norm.
    "$root/scripts/studies/study_convergence.sh" --out "$work/conv" --h "0.05 0.0333333333333333" | tee "$work/conv.out" \
      || fail "study failed"
    [[ -s $work/conv/convergence.png ]] || fail "no convergence.png"
    rn=$(awk '/^rate nonlocal_weighted/ {print $NF}' "$work/conv.out")
    rl=$(awk '/^rate local_weighted/ {print $NF}' "$work/conv.out")
    above "$rn" 0.9 || fail "nonlocal rate (volume-weighted) $rn below 0.9"
    above "$rl" 1.8 || fail "local rate (volume-weighted) $rl below 1.8"
    pass "observed rates (volume-weighted, 2 levels): nonlocal $rn, local $rl" ;;

  swap_fe_fe)
    # Swap the binary: fe_solver (--role nonlocal) in the place of pd_solver;
    # both sides the same Q1 discretization on matching meshes, so the
    # coupled solution must be one FE solve of the whole bar.
    # Tolerance (relative, nodal displacements, max and l2, both sides vs the
    # whole-bar solve): the scene stops at J/J0 <= objective_tolerance = 1e-24
    # (or |g|/|g0| <= 1e-12), i.e. an overlap mismatch ||d_n - d_l||_W <=
    # sqrt(1e-24) = 1e-12 of the initial one (which is O(max |u|)); allowing a
    # factor 1e4 for the amplification from overlap mismatch to the field (the
    # conditioning of the coupled problem) gives 1e-8.
    tol=1e-8
    out="$work/swap"
    # check, too, tells each side its role: without nonlocal_args, fe_solver
    # must still validate [participant] (a typo there is refused), not [fe].
    typo=$(test_copy "$root/configs/swap_fe_fe.toml" swap-typo '/^nonlocal_args = /d' 's/^\[participant\]$/&\nbody_forse = ["0", "0", "0"]/')
    if "$obm" check "$typo" >"$work/typo.console" 2>&1; then fail "obm check accepted participant.body_forse"; fi
    grep -q "participant.body_forse: unknown key" "$work/typo.console" \
      || fail "obm check did not name participant.body_forse: $(tail -n 2 "$work/typo.console")"
    "$obm" check "$root/configs/swap_fe_fe.toml" >/dev/null 2>&1 || fail "obm check refused swap_fe_fe.toml"
    run "$root/configs/swap_fe_fe.toml" "$out"
    run "$root/configs/swap_fe_whole.toml" "$work/whole"
    check_log "$out" "started nonlocal: .*fe_solver serve .* --role nonlocal" "started local: .*fe_solver serve"
    grep -q "pd_solver" "$out/launcher.log" && fail "pd_solver was started"
    grep -q "serving run .* as nonlocal" "$out/nonlocal.log" || fail "fe_solver did not serve as nonlocal"
    $post summary "$out" | tee "$out.summary"
    $post swap "$out" "$work/whole" | tee "$out.cmp" || fail "comparison failed"
    worst=$(value "$out.cmp" worst_relative)
    [[ -n $worst ]] || fail "no comparison result"
    below "$worst" $tol || fail "coupled FE-FE differs from the whole-bar FE solve by $worst (relative) > $tol"
    pass "FE-FE swap: coupled = whole-bar FE to $worst relative (tolerance $tol), J/J0 = $(value "$out.summary" J_over_J0_best)" ;;

  run_outputs)
    # The end of a run that wrote its outputs: the standard PNGs (< 3 s) and
    # one line per file of the run folder; plotting never fails a run.
    is_png() { [[ $(head -c 8 "$1" 2>/dev/null | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]]; }
    lists_every_file() {  # OUT: each file of the folder on a line "  NAME SIZE  WHAT"
      local f
      for f in "$1"/*; do
        grep -qE "^  $(basename "$f") +[0-9.]+ (B|KiB|MiB|GiB)  [a-zA-Z]" "$1.console" \
          || fail "the summary does not list $(basename "$f"): $(sed -n '/the run folder/,$p' "$1.console")"
      done
    }
    out="$work/lp"
    run "$root/configs/linear_patch.toml" "$out"
    sed -n '/^obm: plotted/,$p' "$out.console"
    for png in deformed.png history.png; do
      is_png "$out/$png" || fail "no $png"
      grep -qE "^  $png .*  plot: " "$out.console" || fail "$png not described in the summary"
    done
    lists_every_file "$out"
    # CPU time: the wall time of a shared test machine says little about the plots.
    secs=$(sed -n 's/^obm: plotted deformed.png, history.png in [0-9.]* s (\([0-9.]*\) s of CPU)$/\1/p' "$out.console")
    [[ -n $secs ]] || fail "no line says the plots were made"
    below "$secs" 3 || fail "plotting took $secs s of CPU (more than 3 s)"
    tail -n 1 "$out.console" | grep -q "^obm: finished" || fail "the last line is not the launcher's: $(tail -n 1 "$out.console")"
    # Without matplotlib: one line, the listing, and the run still succeeds.
    mkdir -p "$work/no-matplotlib/matplotlib"
    echo 'raise ModuleNotFoundError("No module named matplotlib", name="matplotlib")' \
      >"$work/no-matplotlib/matplotlib/__init__.py"
    PYTHONPATH="$work/no-matplotlib" run "$root/configs/fe_whole_bar.toml" "$work/nompl"
    [[ $(grep -c "^obm: no plots: matplotlib is not installed" "$work/nompl.console") == 1 ]] \
      || fail "a missing matplotlib is not said in one line: $(sed -n '/no plots/,$p' "$work/nompl.console")"
    ls "$work/nompl"/*.png 2>/dev/null && fail "PNGs without matplotlib"
    lists_every_file "$work/nompl"
    # --no-plots: the listing only.
    run "$root/configs/fe_whole_bar.toml" "$work/noplots" --no-plots
    ls "$work/noplots"/*.png 2>/dev/null && fail "PNGs written with --no-plots"
    grep -q "plotted\|no plots" "$work/noplots.console" && fail "--no-plots still plotted"
    lists_every_file "$work/noplots"
    pass "deformed.png and history.png in $secs s of CPU, every file of the run folder described; no matplotlib or --no-plots: listing only" ;;

  plate_slit)
    # The worked example of docs/scenes.md: the coupled plate with a central
    # slit (configs/plate_slit.toml) against its pure-PD twin
    # (configs/plate_slit_pd.toml: the whole plate on the same lattice, the
    # same slit and grip data). Test edit: change_tolerance = 1e-2 (the
    # scene's 1e-3 stopped after 107 evaluations, 1e-2 after 26; measured
    # crack opening at the centre -0.10 % and -0.20 % from pure PD). The
    # crack opening: the jump of u_y between the lattice rows y = +-h/2,
    # averaged through the thickness, at the two columns x = +-h/2 next to
    # the slit's centre. Acceptance: within 2 % of pure PD, as documented.
    scene=$(test_copy "$root/configs/plate_slit.toml" plate-slit 's/^objective_tolerance = .*/&\nchange_tolerance = 1e-2/')
    grep -q '^change_tolerance = 1e-2' "$scene" || fail "could not set coordinator.change_tolerance"
    run "$root/configs/plate_slit_pd.toml" "$work/slit_pd" --no-plots
    run "$scene" "$work/slit" --no-plots
    check_log "$work/slit" "started coordinator" "started nonlocal" "started local"
    cut_pd=$(sed -n 's/.*pd.bond_filters\[0\]: \([0-9]*\) directed bonds cut.*/\1/p' "$work/slit_pd/standalone.log")
    cut_cp=$(sed -n 's/.*pd.bond_filters\[0\]: \([0-9]*\) directed bonds cut.*/\1/p' "$work/slit/nonlocal.log")
    [[ -n $cut_pd && $cut_pd == "$cut_cp" ]] || fail "the slit cuts $cut_cp bonds coupled, $cut_pd pure PD: not the same slit"
    /usr/bin/python3 - "$work/slit/pd_solution.h5" "$work/slit_pd/pd_solution.h5" <<'PY' || fail "crack openings differ by more than 2 %"
import sys
import h5py
import numpy as np
h = 1.0 / 3.0  # lattice spacing of both scenes
def opening(path):
    with h5py.File(path, "r") as f:
        x, u = f["mesh/coordinates"][()], f["fields/displacement"][()]
    near = np.isclose(np.abs(x[:, 0]), h / 2, atol=1e-6)
    up = near & np.isclose(x[:, 1], h / 2, atol=1e-6)
    lo = near & np.isclose(x[:, 1], -h / 2, atol=1e-6)
    if up.sum() == 0 or up.sum() != lo.sum():
        sys.exit(f"{path}: no lattice rows at y = +-h/2 next to the centre")
    return u[up, 1].mean() - u[lo, 1].mean()
coupled, pure = opening(sys.argv[1]), opening(sys.argv[2])
d = coupled / pure - 1
print(f"crack opening at the centre: coupled {coupled:.6e} mm, pure PD {pure:.6e} mm, difference {100 * d:+.3f} %")
sys.exit(0 if abs(d) <= 0.02 else 1)
PY
    pass "plate_slit: coupled crack opening within 2 % of pure PD ($cut_pd directed bonds cut by the slit in both)" ;;

  *) echo "usage: $0 CASE"; exit 2 ;;
esac
