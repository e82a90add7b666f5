#!/usr/bin/env bash
# ccx_participant coupled with pd_solver through scripts/obm (private bus):
#   coupled  the prenotched bar with CalculiX in the local role (FE size 1,
#            test size) against the same scene with fe_solver: both stop by
#            their rule, the PD-region errors against the whole-bar PD within
#            0.1 percentage points, every solve a counted ccx run;
#   killed   ccx killed by SIGKILL in the middle of a coupled run: the run
#            fails naming the local participant and the signal, within the
#            heartbeat timeout, and nothing is left running.
# Usage: calculix_cases.sh CASE
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" calculix

# The test-size twin: FE hexahedra of size 1 (1530 nodes), the PD box as in
# the scene; relative file names are none.
small_bar() {  # small_bar NAME [sed expression]...
  local dst="$work/$1.toml"; shift
  sed -e 's/^size = 0.5$/size = 1.0/' "$root/configs/prenotched_bar_calculix.toml" >"$dst"
  for e in "$@"; do sed -i "$e" "$dst"; echo "test edit: $e" >&2; done
  grep -q '^size = 1.0$' "$dst" || fail "could not set the FE size"
  echo "$dst"
}

final() {  # final HISTORY KEY: the key's value in the last row that has one
  python3 -c "import csv,sys; print([r[sys.argv[2]] for r in csv.DictReader(open(sys.argv[1])) if r[sys.argv[2]] not in ('', 'nan')][-1])" "$1" "$2"
}

case ${1:-} in
  coupled)
    timeout 280 "$obm" run "$root/configs/pd_whole_bar.toml" --out "$work/ref" >"$work/ref.console" 2>&1 \
      || fail "whole-bar reference failed: $(tail -n 3 "$work/ref.console")"
    scene=$(small_bar bar "s#^horizon = .*#&\nreference = \"$work/ref/pd_solution.h5\"#")
    # The ccx side by the path of the program (the killed case takes the
    # scene's [launcher] local), the other by fe_solver's name.
    for side in ccx fe; do
      option=(--local-bin "$build/participants/calculix/ccx_participant")
      [[ $side == fe ]] && option=(--local-bin fe_solver)
      SECONDS=0
      timeout 280 "$obm" run "$scene" --out "$work/$side" "${option[@]}" >"$work/$side.console" 2>&1 \
        || fail "$side run failed: $(tail -n 3 "$work/$side.console")"
      echo "$side: $SECONDS s wall; $(grep 'coordinator: finished' "$work/$side/coordinator.log" | tail -n 1)"
      grep -q "^obm: finished" "$work/$side.console" || fail "$side run did not stop by its rule: $(tail -n 1 "$work/$side.console")"
    done
    grep -q "started local: .*/participants/calculix/ccx_participant serve" "$work/ccx/launcher.log" \
      || fail "the ccx run did not start ccx_participant"
    grep -q "started local: .*/fe_solver serve" "$work/fe/launcher.log" || fail "the fe run did not start fe_solver"
    # Every forward and adjoint was a ccx run, and the log counts them.
    runs=$(grep -c "ccx run [0-9]* (" "$work/ccx/local.log")
    summary=$(grep "ccx runs: " "$work/ccx/local.log") || fail "no ccx run count in the local log"
    echo "$summary; $runs runs logged"
    [[ $summary =~ ccx\ runs:\ ([0-9]+)\ in\ all:\ ([0-9]+)\ forward.*,\ ([0-9]+)\ refining.*,\ ([0-9]+)\ adjoint ]] \
      || fail "unreadable count: $summary"
    (( BASH_REMATCH[1] == runs && BASH_REMATCH[2] + BASH_REMATCH[3] + BASH_REMATCH[4] == runs && runs > 2 )) \
      || fail "$runs runs logged, the count says $summary"
    # The history's count at the last iterate: the final solve (3 runs) comes after it.
    in_history=$(final "$work/ccx/history.csv" local.ccx_runs)
    echo "history: local.ccx_runs = $in_history at the last iterate"
    (( ${in_history%.*} > 0 && ${in_history%.*} <= runs )) || fail "history counts $in_history ccx runs of $runs"
    grep -qE "cholmod|CHOLMOD|factoriz" "$work/ccx/local.log" && fail "ccx_participant factorized something itself"
    key=nonlocal.error_reference_l2_relative
    e_ccx=$(final "$work/ccx/history.csv" $key) e_fe=$(final "$work/fe/history.csv" $key)
    n_ccx=$(final "$work/ccx/history.csv" forward_solves) n_fe=$(final "$work/fe/history.csv" forward_solves)
    echo "PD-region error vs whole-bar PD: ccx $e_ccx after $n_ccx forward solves, fe_solver $e_fe after $n_fe"
    python3 -c "import sys; sys.exit(0 if abs($e_ccx - $e_fe) <= 1e-3 else 1)" \
      || fail "PD-region errors differ by more than 0.1 percentage points: $e_ccx vs $e_fe"
    pass "CalculiX coupled run stops by its rule with the PD-region error of fe_solver's within 0.1 points ($e_ccx vs $e_fe), $runs ccx runs" ;;

  killed)
    # A stand-in for ccx: the fourth run (the first adjoint) is the
    # real ccx, killed (SIGKILL) 0.02 s after it started if it still runs,
    # and then the stand-in kills itself alike, so that the participant sees
    # its ccx killed by signal 9. (The run is in its own PID namespace, so
    # the stand-in cannot watch itself through the host's /proc.)
    cat >"$work/ccx_killed.sh" <<'SH'
#!/bin/bash
count=$(( $(cat run_count 2>/dev/null || echo 0) + 1 )); echo $count >run_count
(( count == 4 )) || exec ccx "$@"
ccx "$@" & pid=$!
sleep 0.02
if kill -0 $pid 2>/dev/null; then date +%s.%N >killed_at; kill -KILL $pid; fi
wait $pid
kill -KILL $$
SH
    chmod +x "$work/ccx_killed.sh"
    scene=$(small_bar killed "s#^executable = \"ccx\"#executable = \"$work/ccx_killed.sh\"#")
    timeout 120 "$obm" run "$scene" --out "$work/out" --run-id ccxkilled1 >"$work/out.console" 2>&1 && fail "the run succeeded"
    ended=$(date +%s.%N)
    [[ -f $work/out/calculix/killed_at ]] || fail "ccx was never killed: $(tail -n 2 "$work/out.console")"
    took=$(python3 -c "print(round($ended - $(cat "$work/out/calculix/killed_at"), 2))")
    echo "last line: $(last_line "$work/out"); the run ended $took s after the kill"
    # Whichever exits first speaks: the participant itself, or the coordinator
    # relaying the participant's error; both name the local side and the signal.
    last_line "$work/out" |
      grep -qE "FAILED: (local \(exit status [0-9]+\): |coordinator \(exit status [0-9]+\): .*the local participant 'ccx_participant.*' failed: ).*ccx \(adjoint.inp .*\) was killed by signal 9" \
      || fail "the last line does not name the local participant and ccx's signal"
    # The usual heartbeat timeout (configs/prenotched_bar.toml), not the
    # longer one this scene allows for ccx's runs.
    heartbeat=$(sed -n 's/^heartbeat_timeout = //p' "$root/configs/prenotched_bar.toml")
    python3 -c "import sys; sys.exit(0 if $took <= $heartbeat else 1)" || fail "took $took s, above the heartbeat timeout $heartbeat s"
    no_orphans ccxkilled1
    pgrep -f "ccx_killed.sh|ccx -i forward|ccx -i adjoint" >/dev/null && fail "a ccx is still running"
    pass "ccx killed mid-run: named in the last line $took s later (heartbeat timeout $heartbeat s); nothing left running" ;;

  *)
    echo "usage: $0 coupled|killed"; exit 2 ;;
esac
