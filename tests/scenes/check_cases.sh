#!/usr/bin/env bash
# What a new user meets first: the --help of every program and command, and
# `scripts/obm check` refusing what a run would refuse, with the run's own
# words, before any solve. Usage: check_cases.sh CASE. The bad scenes are
# edits of configs/linear_patch.toml in tests/scenes/check/ (each says what
# it changes); a run of them fails within seconds, in its set-up.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" check
fixtures="$here/check"
pd_solver="$build/pd_solver/pd_solver"
fe_solver="$build/fe_solver/fe_solver"
coordinator="$build/coordinator/coordinator"

# help OUTFILE COMMAND...: COMMAND exits 0 and prints its usage to OUTFILE.
help() {
  local out=$1; shift
  "$@" >"$out" 2>&1 || fail "'$*' exited with status $?: $(tail -n 3 "$out")"
  grep -q '^usage: ' "$out" || fail "'$*' printed no usage: $(head -n 3 "$out")"
}
# lists OUTFILE TEXT...: every TEXT is in the usage.
lists() {
  local out=$1 text; shift
  for text in "$@"; do grep -qF -- "$text" "$out" || fail "the usage does not list '$text': $(cat "$out")"; done
}
# The options scripts/obm parses (its case labels), to be listed by its help.
obm_options() {
  sed -n '/^while (( \$# > 0 )); do/,/^done/p' "$obm" | grep -oE '^ +(--[a-z-]+)(\|--[a-z-]+)*\)' |
    grep -oE -- '--[a-z-]+' | grep -vx -- '--network'
}

# check_refuses OUT SCENE [obm options]: obm check refuses SCENE, its last
# line an "obm: FAILED:" naming the scene; the refusal (the first program
# error) in OUT.error.
check_refuses() {
  local out=$1 scene=$2; shift 2
  local status=0
  timeout 60 "$obm" check "$scene" "$@" >"$out.check" 2>&1 || status=$?
  (( status != 0 && status < 124 )) || fail "obm check of $(basename "$scene") ended with status $status: $(tail -n 3 "$out.check")"
  local last
  last=$(tail -n 1 "$out.check")
  [[ $last == "obm: FAILED: $scene is not valid: "* ]] || fail "the last line of the check is not obm's verdict: $last"
  grep -m 1 -E '^[a-z_]+( rank [0-9]+)?: error: ' "$out.check" | sed 's/^[^:]*: error: //' >"$out.error"
  [[ -s $out.error ]] || fail "no program error in the check's output: $(cat "$out.check")"
  grep -qF -- "$(<"$out.error")" <<<"$last" || fail "the last line does not carry the refusal: $last"
  grep -qiE 'factorization in|LLT of K_FF in|assembled K|solved in' "$out.check" && fail "check factorized or solved: $(grep -iE 'factorization in|LLT of K_FF in|assembled K|solved in' "$out.check")"
  echo "check: $(<"$out.error")"
}
# run_fails_alike OUT SCENE [obm options]: a run of SCENE fails, and its
# logs hold the very refusal of the check (OUT.error).
run_fails_alike() {
  local out=$1 scene=$2; shift 2
  local status=0
  timeout 120 "$obm" run "$scene" --out "$out" --no-plots "$@" >"$out.console" 2>&1 || status=$?
  (( status != 0 && status < 124 )) || fail "the run of $(basename "$scene") ended with status $status: $(tail -n 3 "$out.console")"
  [[ $(tail -n 1 "$out.console") == "obm: FAILED: "* ]] || fail "the run's last line: $(tail -n 1 "$out.console")"
  grep -qF -- "$(<"$out.error")" "$out.console" "$out"/*.log \
    || fail "the run failed otherwise than the check said: $(tail -n 1 "$out.console")"
  echo "run:   $(tail -n 1 "$out.console")"
}

case ${1:-} in
  help_obm)
    help "$work/obm" "$obm" --help
    lists "$work/obm" "scripts/obm run SCENE" "scripts/obm check SCENE" "exit status"
    help "$work/obm-h" "$obm" -h
    cmp -s "$work/obm" "$work/obm-h" || fail "obm -h and obm --help differ"
    pass "obm --help lists run and check and the exit statuses" ;;

  help_obm_run)
    help "$work/run" "$obm" run --help
    mapfile -t options < <(obm_options)
    (( ${#options[@]} >= 14 )) || fail "found only ${#options[@]} options in scripts/obm's parser: ${options[*]}"
    for option in "${options[@]}"; do
      [[ $(grep -cE -- "^  $option( |$)" "$work/run") == 1 ]] || fail "obm run --help has no line of its own for $option"
    done
    lists "$work/run" "exit status" "NOT CONVERGED" "130" "143"
    # After the scene, too, and not as a scene file.
    help "$work/run2" "$obm" run "$root/configs/linear_patch.toml" --help
    cmp -s "$work/run" "$work/run2" || fail "obm run SCENE --help differs from obm run --help"
    pass "obm run --help: ${#options[@]} options, one line each, and the exit statuses" ;;

  help_obm_check)
    help "$work/check" "$obm" check --help
    for option in --nonlocal-bin --local-bin --coordinator-bin --nonlocal-arg --local-arg --np-nonlocal --np-local; do
      [[ $(grep -cE -- "^  $option( |$)" "$work/check") == 1 ]] || fail "obm check --help has no line of its own for $option"
    done
    grep -qE -- '^  --(out|record|with) ' "$work/check" && fail "obm check --help lists options of run"
    lists "$work/check" "exit status" "is valid"
    pass "obm check --help lists its options and exit statuses" ;;

  help_pd_solver | help_fe_solver)
    program=${1#help_}
    binary=$pd_solver
    [[ $program == fe_solver ]] && binary=$fe_solver
    help "$work/usage" "$binary" --help
    lists "$work/usage" "$program standalone SCENE" "$program check SCENE" "$program serve SCENE" \
      --run-dir --role --write-overlap-cloud --overlap-cloud --lcm-url --log-level "exit status"
    [[ $program == pd_solver ]] && lists "$work/usage" --constraints --constraint-mode
    # Each command's own --help, and a refusal that names the command and shows them all.
    help "$work/standalone" "$binary" standalone --help
    help "$work/check" "$binary" check --help
    "$binary" frobnicate >"$work/unknown" 2>&1 && fail "$program accepted the command frobnicate"
    lists "$work/unknown" "unknown command 'frobnicate'" "standalone, check, serve" "$program serve SCENE"
    pass "$program --help lists standalone, check and serve" ;;

  help_coordinator)
    help "$work/usage" "$coordinator" --help
    lists "$work/usage" "coordinator check|plan SCENE" "coordinator run SCENE" "  check " "  plan " "  run " \
      --run-dir --run-id --lcm-url --resume --log-level "exit status"
    pass "coordinator --help lists check, plan and run" ;;

  unknown_option)
    scene="$root/configs/linear_patch.toml"
    for program in "$obm run" "$obm check" "$pd_solver check" "$fe_solver check" "$coordinator check"; do
      status=0
      out=$($program "$scene" --frobnicate 2>&1) || status=$?
      (( status == 2 )) || fail "$program SCENE --frobnicate: status $status (expected 2)"
      grep -q "unknown option '--frobnicate'" <<<"$out" || fail "$program did not name --frobnicate: $out"
      grep -qE -- "--help|^usage: " <<<"$out" || fail "$program gave no usage hint: $out"
    done
    "$obm" check "$scene" --out "$work/x" >"$work/run-only" 2>&1 && fail "obm check accepted --out"
    lists "$work/run-only" "--out is an option of run, not of check"
    "$obm" frobnicate >"$work/command" 2>&1 && fail "obm accepted the command frobnicate"
    lists "$work/command" "obm: unknown command 'frobnicate'" "--help"
    pass "unknown options and commands are named, with the usage hint" ;;

  fe_hole)
    check_refuses "$work/hole" "$fixtures/fe_hole.toml"
    grep -qE '^[0-9]+ of [0-9]+ overlap points lie outside the FE mesh' "$work/hole.error" || fail "not the locator's refusal"
    run_fails_alike "$work/hole" "$fixtures/fe_hole.toml"
    pass "an overlap the FE mesh does not cover is refused by check as by the run" ;;

  bond_filter_outside)
    check_refuses "$work/filter" "$fixtures/bond_filter_outside.toml"
    lists "$work/filter.error" "the bond filter cuts no bond"
    run_fails_alike "$work/filter" "$fixtures/bond_filter_outside.toml"
    pass "a bond filter outside the body is refused by check as by the run" ;;

  local_bin_pd_solver)
    check_refuses "$work/role" "$root/configs/linear_patch.toml" --local-bin pd_solver
    lists "$work/role.error" "started with --role local, but pd_solver describes itself as the nonlocal participant"
    run_fails_alike "$work/role" "$root/configs/linear_patch.toml" --local-bin pd_solver
    # Asked through its own check: the program alone refuses, and accepts its own side.
    "$pd_solver" check "$root/configs/linear_patch.toml" --role local >"$work/alone" 2>&1 && fail "pd_solver check --role local passed"
    "$pd_solver" check "$root/configs/linear_patch.toml" --role nonlocal >"$work/alone" 2>&1 \
      || fail "pd_solver check --role nonlocal refused: $(tail -n 2 "$work/alone")"
    pass "a program that cannot play its side is refused by check as by the run" ;;

  eta_c_thin)
    check_refuses "$work/thin" "$fixtures/eta_c_thin.toml"
    lists "$work/thin.error" "the control region η_c is 0.05 wide, 0.5 δ" "narrower than δ"
    run_fails_alike "$work/thin" "$fixtures/eta_c_thin.toml"
    pass "an η_c narrower than δ is refused by check as by the run" ;;

  eta_c_narrow)
    out="$work/narrow"
    "$obm" check "$fixtures/eta_c_narrow.toml" >"$out" 2>&1 || fail "obm check refused a 1.5δ η_c: $(tail -n 2 "$out")"
    grep -q "^pd_solver: warning: pd.regions: the control region η_c is 0.15 wide, 1.5 δ .*narrower than 2δ" "$out" \
      || fail "no η_c warning: $(cat "$out")"
    [[ $(tail -n 1 "$out") == "obm: $fixtures/eta_c_narrow.toml is valid" ]] || fail "last line: $(tail -n 1 "$out")"
    # The shipped patch's η_c is 2δ: no warning.
    "$obm" check "$root/configs/linear_patch.toml" >"$work/patch" 2>&1 || fail "linear_patch.toml refused"
    grep -q "η_c" "$work/patch" && fail "a 2δ η_c was warned about: $(grep "η_c" "$work/patch")"
    pass "an η_c of 1.5δ is valid, with a warning; one of 2δ without" ;;

  valid_scenes)
    # Coupled (PD-FE, FE-FE swap) and one-model scenes pass, none factorized.
    for scene in linear_patch swap_fe_fe fe_whole_bar pd_whole_bar; do
      out="$work/$scene"
      timeout 60 "$obm" check "$root/configs/$scene.toml" >"$out" 2>&1 || fail "$scene.toml refused: $(tail -n 3 "$out")"
      [[ $(tail -n 1 "$out") == "obm: $root/configs/$scene.toml is valid" ]] || fail "$scene: last line $(tail -n 1 "$out")"
      grep -qiE 'factorization in|LLT of K_FF in|solved in' "$out" && fail "$scene: check factorized or solved"
    done
    # The coupled ones: the local side located the nonlocal side's cloud.
    for scene in linear_patch swap_fe_fe; do
      grep -qE "^fe_solver: the overlap cloud of .* \([0-9]+ points\) is taken" "$work/$scene" \
        || fail "$scene: the local side's check met no overlap cloud: $(cat "$work/$scene")"
    done
    grep -q "^pd_solver: families: " "$work/linear_patch" || fail "pd_solver's check built no families"
    pass "valid scenes pass check, with families built and the overlap located, nothing factorized" ;;

  surface_thin | surface_thick | surface_thin_corrected)
    # The same PD plate (δ/h = 3, smooth, full volumes), 2δ or 8δ thick: the
    # thin one is warned with the measured excess (docs/surface_effects.md:
    # c = 0.206, so 10.4 % at 6 layers, 1.99δ), the thick one (2.6 %) is not,
    # nor the thin one with the position-aware correction (measured within
    # 0.8 % of a thick body).
    layers=6; [[ $1 == surface_thick ]] && layers=24
    correction='"none"'; [[ $1 == surface_thin_corrected ]] && correction='"position_aware"'
    cat >"$work/plate.toml" <<TOML
[scene]
name = "plate"
mode = "nonlocal"
[material]
youngs_modulus = 100.0
poisson_ratio = 0.25
[pd]
spacing = 1.0
horizon = 3.015
surface_correction = $correction
[[pd.boxes]]
min = [-18.0, -24.0, 0.0]
max = [18.0, 24.0, $layers.0]
[[pd.regions]]
kind = "dirichlet"
where = "abs(x) > 18 - 2*delta"
u = ["1e-3*x", "-0.25e-3*y", "0"]
TOML
    out=$("$pd_solver" check "$work/plate.toml" 2>&1) || fail "check refused the plate: $out"
    if [[ $1 == surface_thin ]]; then
      grep -qF "the PD body is 6 thick along z (1.99 δ, through (" <<<"$out" \
        || fail "no surface-effect warning for the thin plate: $out"
      grep -qF "a PD plate that thin carries about 10.4 % more stress" <<<"$out" \
        || fail "the warning does not give the measured excess: $out"
      grep -qF "below 5 % it takes 4.1 δ" <<<"$out" || fail "the warning does not say how thick is enough: $out"
      grep -qF 'surface_correction = "position_aware"' <<<"$out" || fail "the warning does not name the correction: $out"
      pass "a 2δ plate is warned of its surface effect (10.4 %)"
    elif [[ $1 == surface_thin_corrected ]]; then
      grep -q "the PD body is" <<<"$out" && fail "a surface-effect warning for a corrected plate: $out"
      pass "a 2δ plate with the position-aware correction is not warned"
    else
      grep -q "the PD body is" <<<"$out" && fail "a surface-effect warning for an 8δ plate: $out"
      pass "an 8δ plate is not warned"
    fi ;;

  *) echo "unknown case '${1:-}'"; exit 2 ;;
esac
