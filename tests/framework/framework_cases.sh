#!/usr/bin/env bash
# Integration tests of the coupling framework: the real coordinator and two
# affine test participants as separate processes on a private bus, started by
# scripts/obm. Usage: framework_cases.sh CASE (see the case list at the end).
# Each case prints what it measured and exits non-zero on failure.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" framework

# Row 0 of history.csv is the start; row 1 must be a new point, not the
# start again (J in column 3 differs).
check_history_start() {
  local history=$1/history.csv j0 j1
  j0=$(sed -n 2p "$history" | cut -d, -f3)
  j1=$(sed -n 3p "$history" | cut -d, -f3)
  [[ -n $j0 && -n $j1 ]] || fail "history.csv has fewer than two rows"
  [[ $j0 != "$j1" ]] || fail "history.csv rows 0 and 1 are the same point (J = $j0)"
  echo "history: row 0 J = $j0, row 1 J = $j1"
}

case ${1:-} in
  exact_optimum)
    scene="$here/affine.toml"
    run "$scene" "$work/out" --run-id exact1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep -q "^iter" "$work/out/coordinator.log" || fail "no iteration lines in the log"
    echo "iterations: $(grep -c '^iter' "$work/out/coordinator.log")"
    [[ -s $work/out/history.csv ]] || fail "no history.csv"
    head -1 "$work/out/history.csv" | grep -q "evaluation,wall_time_s,J,J_over_J0,grad_norm_over_initial" || fail "history header"
    check_optimum "$scene" "$work/out" 1e-8
    check_history_start "$work/out"
    no_orphans exact1
    pass "closed-form optimum reached with exact adjoints" ;;

  lossy_bus)
    scene=$(make_scene lossy 'bus|drop_probability = 0.2')
    run "$scene" "$work/out" --run-id lossy1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    retries=$(grep -o '[0-9]\+ retries' "$work/out/coordinator.log" | tail -1 | cut -d' ' -f1)
    echo "retries: $retries; $(grep -o '[0-9]* dropped by fault injection' "$work/out/coordinator.log" | tail -1)"
    (( retries > 0 )) || fail "no retries counted although 20% of messages were dropped"
    check_optimum "$scene" "$work/out" 1e-8
    no_orphans lossy1
    pass "same optimum with 20% of all messages dropped" ;;

  participant_killed)
    scene=$(make_scene killed 'participant|forward_delay = 0.2' 'bus|heartbeat_timeout = 2.0' \
            'coordinator|max_evaluations = 100000' 'coordinator|gradient_tolerance = 1e-15' \
            'coordinator|objective_tolerance = 1e-30')
    timeout 60 "$obm" run "$scene" --out "$work/out" --run-id killed1 >"$work/out.console" 2>&1 &
    launcher=$!
    wait_for_history "$work/out" 3
    victim=$(pgrep -f -- "--run-id killed1.*--role local") || fail "local participant not found"
    kill -9 $victim
    killed_at=$(date +%s.%N)
    wait $launcher; status=$?
    detected=$(python3 -c "import os;print(os.path.getmtime('$work/out/coordinator.log'))")
    elapsed=$(python3 -c "print(round($detected - $killed_at, 2))")
    echo "launcher exit status $status; coordinator reported after ${elapsed} s (timeout 2 s)"
    (( status != 0 )) || fail "the run did not fail"
    grep -q "local participant 'affine_participant' has been silent" "$work/out/coordinator.log" \
      || fail "the coordinator did not name the dead participant: $(tail -n 2 "$work/out/coordinator.log")"
    grep -q "coordinator (exit status 4)" "$work/out/launcher.log" || fail "coordinator exit status: $(cat "$work/out/launcher.log")"
    python3 -c "import sys; sys.exit(0 if $elapsed <= 4.0 else 1)" || fail "detection took ${elapsed} s > 2 x timeout"
    tail -n 1 "$work/out.console" | grep -q "FAILED: local (killed by signal 9)" || fail "last line: $(tail -n 1 "$work/out.console")"
    no_orphans killed1
    pass "killed participant named by the coordinator within 2 x timeout; nothing left running" ;;

  wrong_version)
    run "$here/affine.toml" "$work/out" --run-id version1 --local-arg --fault-protocol-version --local-arg 99 && fail "run succeeded"
    tail -n 1 "$work/out.console" | grep -q "speaks protocol version 99" || fail "message: $(tail -n 1 "$work/out.console")"
    no_orphans version1
    pass "wrong protocol version rejected: $(tail -n 1 "$work/out.console")" ;;

  foreign_run_id)
    scene=$(make_scene foreign 'bus|setup_timeout = 3.0')
    run "$scene" "$work/out" --run-id foreign1 --local-arg --fault-run-id --local-arg intruder && fail "run succeeded"
    grep -q "carries run id 'intruder'" "$work/out/coordinator.log" || fail "no rejection logged: $(tail -n 2 "$work/out/coordinator.log")"
    no_orphans foreign1
    pass "foreign run id rejected: $(grep -m1 "intruder" "$work/out/coordinator.log")" ;;

  wrong_control_count)
    scene=$(make_scene count 'participant|fault_local = "wrong_gradient_size"')
    run "$scene" "$work/out" --run-id count1 && fail "run succeeded"
    # The SDK catches it in the participant itself, before it goes on the bus
    # (the coordinator checks again for participants written without the SDK).
    tail -n 1 "$work/out.console" | grep -q "local .*adjoint() returned 10 values for 9 controls" \
      || fail "message: $(tail -n 1 "$work/out.console")"
    no_orphans count1
    pass "wrong control count rejected" ;;

  non_finite)
    scene=$(make_scene nan 'participant|fault_nonlocal = "nan"')
    run "$scene" "$work/out" --run-id nan1 && fail "run succeeded"
    tail -n 1 "$work/out.console" | grep -q "non-finite forward result: overlap value\[1\] is not finite" \
      || fail "message: $(tail -n 1 "$work/out.console")"
    no_orphans nan1
    pass "non-finite value rejected" ;;

  derivative_free)
    scene=$(make_scene dfree 'participant|overlap_points = 4' 'participant|nonlocal_controls = 3' \
            'participant|local_controls = 2' 'coordinator|gradient = "none"' 'coordinator|step_tolerance = 1e-13')
    run "$scene" "$work/out" --run-id dfree1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep -q "LN_BOBYQA (derivative-free)" "$work/out/coordinator.log" || fail "algorithm not logged"
    # J* > 0 here, and J is flat to second order at its minimum: from values of J
    # alone the minimizer is resolved to about sqrt(machine epsilon), not 1e-8.
    check_optimum "$scene" "$work/out" 1e-7
    pass "derivative-free run reaches the closed-form optimum" ;;

  no_adjoint_fallback)
    scene=$(make_scene noadj 'participant|adjoint_local = false')
    run "$scene" "$work/out" --run-id noadj1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep -q "has no adjoint; using finite differences" "$work/out/coordinator.log" || fail "fallback not logged"
    check_optimum "$scene" "$work/out" 1e-8
    pass "a participant without adjoint: finite differences, same optimum" ;;

  least_squares)
    # The exact minimizer without iterations, and without any adjoint.
    scene=$(make_scene lsq 'coordinator|method = "least_squares"' 'participant|adjoint_local = false')
    run "$scene" "$work/out" --run-id lsq1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep -E "affine check|QR|minimizer" "$work/out/coordinator.log"
    check_optimum "$scene" "$work/out" 1e-10
    no_orphans lsq1
    pass "least squares: the closed-form optimum from forward solves only" ;;

  cgls|lbfgs)
    # The other iterative methods reach the same closed-form optimum.
    scene=$(make_scene "$1" "coordinator|method = \"$1\"")
    run "$scene" "$work/out" --run-id "${1}1" || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep -q "with NLopt LD_LBFGS\|CGLS over" "$work/out/coordinator.log" || fail "method $1 did not run"
    check_optimum "$scene" "$work/out" 1e-8
    check_history_start "$work/out"
    no_orphans "${1}1"
    pass "$1: the closed-form optimum" ;;

  budget_exhausted)
    # A run that spends its budget before its stopping rule: outputs
    # written, "NOT CONVERGED" in the last line, exit status 7.
    scene=$(make_scene budget 'coordinator|max_evaluations = 5')
    run "$scene" "$work/out" --run-id budget1; status=$?
    (( status == 7 )) || fail "exit status $status, expected 7: $(tail -n 2 "$work/out.console")"
    last_line "$work/out" | grep -q "NOT CONVERGED" || fail "last line: $(last_line "$work/out")"
    grep -q "NOT CONVERGED" "$work/out/coordinator.log" || fail "coordinator's last line does not say it"
    [[ -s $work/out/controls.txt ]] || fail "no controls written"
    no_orphans budget1
    pass "budget exhausted: outputs written, NOT CONVERGED, exit 7" ;;

  least_squares_nonlinear)
    scene=$(make_scene lsqnl 'coordinator|method = "least_squares"' 'participant|fault_local = "nonlinear"')
    run "$scene" "$work/out" --run-id lsqnl1 && fail "a non-affine participant was accepted"
    grep -q "local participant.s overlap values are not affine" "$work/out/coordinator.log" || fail "message: $(tail -n 2 "$work/out/coordinator.log")"
    tail -n 1 "$work/out.console" | grep -q "FAILED: coordinator" || fail "last line: $(tail -n 1 "$work/out.console")"
    no_orphans lsqnl1
    pass "least squares refused a participant that is not affine: $(grep -o 'midpoint test: [^ )]* relative' "$work/out/coordinator.log")" ;;

  gradient_check)
    scene=$(make_scene gcheck 'coordinator|check_gradient = true')
    run "$scene" "$work/out" --run-id gcheck1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep "gradient check" "$work/out/coordinator.log" || fail "no gradient check in the log"
    pass "assembled gradient agrees with central differences" ;;

  method_tables)
    # Each method's keys in [coordinator.<method>]; the flat keys of before
    # still work, with a line saying where they go, and a flat key the
    # scene's method does not use is named with the method that would.
    nl=$'\n'
    base=$(cat "$here/affine.toml")
    printf '%s\n' "${base/gradient_tolerance = 1e-11/method = \"lbfgs\"${nl}lbfgs_memory = 7${nl}gradient_every = 2${nl}gradient_tolerance = 1e-11}" >"$work/flat.toml"
    out=$("$obm" check "$work/flat.toml" 2>&1) || fail "check refused flat keys: $out"
    echo "$out"
    grep -qF "coordinator.lbfgs_memory: deprecated; write it as memory in [coordinator.lbfgs]" <<<"$out" || fail "no deprecation line"
    grep -qF "coordinator.gradient_every: a key of method \"subspace\", which this scene does not use (method = \"lbfgs\")" <<<"$out" \
      || fail "no warning for a key the method does not use"
    printf '%s\n' "${base/\[bus\]/[coordinator.subspace]${nl}memory = 9${nl}gradient_every = 2${nl}${nl}[bus]}" >"$work/table.toml"
    run "$work/table.toml" "$work/out" --run-id mtab1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    grep -q "warning" "$work/out/coordinator.log" && fail "warnings for a scene without flat keys: $(grep warning "$work/out/coordinator.log")"
    grep -q "^ *memory = 9" "$work/out/resolved_coordinator.toml" || fail "the resolved scene lacks [coordinator.subspace] memory = 9"
    grep -q "^ *\[coordinator.lbfgs\]" "$work/out/resolved_coordinator.toml" || fail "the resolved scene lacks the other methods' defaults"
    check_optimum "$work/table.toml" "$work/out" 1e-8
    no_orphans mtab1
    pass "method tables read, flat keys deprecated and named" ;;

  inexact_solves)
    # The coordinator asks the participants to loosen their solves to
    # min(loosest, factor x mismatch), once per decade; the affine models keep
    # differing by about their own size (J*/J0 = 0.54), so one request at
    # the loosest tolerance is all, and the exact affine answers still give
    # the closed-form optimum.
    scene=$(make_scene inexact 'coordinator|solve_tolerance_factor = 0.1' 'coordinator|loosest_solve_tolerance = 1e-2')
    run "$scene" "$work/out" --run-id inexact1 || fail "run failed: $(tail -n 3 "$work/out.console")"
    for side in nonlocal local; do
      requests=$(grep -c "solve tolerance requested: 0.01$" "$work/out/$side.log")
      (( requests == 1 )) || fail "the $side side got $requests accuracy requests of 0.01, expected 1"
    done
    grep -q "inexact solves: the participants' iterative solves stop at relative residual 0.01" \
      "$work/out/coordinator.log" || fail "the coordinator does not say which tolerance it asked for"
    check_optimum "$scene" "$work/out" 1e-8
    no_orphans inexact1
    pass "one accuracy request to each side; the optimum is unchanged" ;;

  bad_scenes)
    status=0
    expect() {  # name expected-message toml-text
      printf '%s\n' "$3" >"$work/$1.toml"
      out=$("$obm" check "$work/$1.toml" 2>&1) && { echo "  $1: check passed unexpectedly"; status=1; return; }
      if grep -qF -- "$2" <<<"$out"; then echo "  $1: $(grep -F -- "$2" <<<"$out" | head -1)"
      else echo "  $1: expected '$2', got: $out"; status=1; fi
    }
    base=$(cat "$here/affine.toml")
    expect missing_key "scene.name: required key is missing" "${base/name = \"affine\"/}"
    expect unknown_key "coordinator.gradient_tolerence: unknown key" "${base/gradient_tolerance/gradient_tolerence}"
    expect wrong_type "bus.heartbeat_timeout: expected a number, found a string" "${base/heartbeat_timeout = 3.0/heartbeat_timeout = \"fast\"}"
    expect negative_tolerance "coordinator.gradient_tolerance: must be positive" "${base/gradient_tolerance = 1e-11/gradient_tolerance = -1e-11}"
    expect unknown_section "coordinatr: unknown section" "${base/\[coordinator\]/[coordinatr]}"
    expect bad_choice "coordinator.gradient: 'exact' is not one of" "${base/gradient_tolerance = 1e-11/gradient = \"exact\"}"
    expect participant_key "participant.sede: unknown key" "${base/seed = 7/sede = 7}"
    expect bad_method "coordinator.method: 'newton' is not one of" "${base/gradient_tolerance = 1e-11/method = \"newton\"}"
    expect bad_rcond "coordinator.least_squares_rcond: must be below 1" "${base/gradient_tolerance = 1e-11/least_squares_rcond = 2.0}"
    nl=$'\n'
    expect foreign_method_key "coordinator.lbfgs.rigid_motions: is a key of method \"subspace\" ([coordinator.subspace]), not of \"lbfgs\"" \
      "${base/\[bus\]/[coordinator.lbfgs]${nl}rigid_motions = true${nl}${nl}[bus]}"
    expect foreign_flat_name "coordinator.subspace.lbfgs_memory: is a key of method \"lbfgs\"" \
      "${base/\[bus\]/[coordinator.subspace]${nl}lbfgs_memory = 5${nl}${nl}[bus]}"
    expect own_flat_name "coordinator.subspace.subspace_memory: write it as 'memory' in [coordinator.subspace]" \
      "${base/\[bus\]/[coordinator.subspace]${nl}subspace_memory = 5${nl}${nl}[bus]}"
    expect given_twice "coordinator.lbfgs_memory: given twice" \
      "${base/\[bus\]/lbfgs_memory = 4${nl}[coordinator.lbfgs]${nl}memory = 5${nl}${nl}[bus]}"
    expect small_memory "coordinator.subspace.memory: must be at least 4" \
      "${base/\[bus\]/[coordinator.subspace]${nl}memory = 2${nl}${nl}[bus]}"
    expect unknown_method_table "coordinator.newton: unknown key" "${base/\[bus\]/[coordinator.newton]${nl}memory = 2${nl}${nl}[bus]}"
    expect rigid_not_flag "coordinator.rigid_motions" "${base/gradient_tolerance = 1e-11/rigid_motions = 3}"
    expect negative_solve_factor "coordinator.solve_tolerance_factor: must be a finite number, not negative" \
      "${base/gradient_tolerance = 1e-11/solve_tolerance_factor = -1e-4}"
    expect loose_solves "coordinator.loosest_solve_tolerance: must be at most 1e-2" \
      "${base/gradient_tolerance = 1e-11/solve_tolerance_factor = 1e-4${nl}loosest_solve_tolerance = 0.5}"
    expect loosest_without_factor "coordinator.loosest_solve_tolerance: only with solve_tolerance_factor > 0" \
      "${base/gradient_tolerance = 1e-11/loosest_solve_tolerance = 1e-7}"
    (( status == 0 )) || fail "some malformed scenes were not refused with the right message"
    pass "malformed scenes refused by check, each naming the key" ;;

  *)
    echo "usage: $0 exact_optimum|cgls|lbfgs|budget_exhausted|lossy_bus|participant_killed|wrong_version|foreign_run_id|wrong_control_count|non_finite|derivative_free|no_adjoint_fallback|gradient_check|bad_scenes|method_tables|least_squares|least_squares_nonlinear"
    exit 2 ;;
esac
