#!/usr/bin/env bash
# Robustness tests: the real programs on a private bus (scripts/obm)
# under faults, hostile bus traffic and malformed input, and the coupled
# prenotched bar in two systems of units. Usage: robustness_cases.sh CASE.
# Each case prints what it measured and exits non-zero on failure.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" robust

case ${1:-} in
  lossy_bus_30)
    scene=$(make_scene lossy 'bus|drop_probability = 0.3')
    run "$scene" "$work/out" --run-id lossy30 || fail "run failed: $(tail -n 3 "$work/out.console")"
    echo "$(grep -o '[0-9]* retries, [0-9]* rejected messages, [0-9]* dropped by fault injection' "$work/out/coordinator.log" | tail -1)"
    check_optimum "$scene" "$work/out" 1e-8
    no_orphans lossy30
    pass "same closed-form optimum with 30% of all messages dropped" ;;

  hang)
    scene=$(make_scene hang 'participant|fault_local = "hang"' "bus|request_timeout = ${REQ_TIMEOUT:-3.0}")
    SECONDS=0
    run "$scene" "$work/out" --run-id hang1 && fail "run succeeded"
    echo "failed after ${SECONDS} s; last line: $(last_line "$work/out")"
    grep -q "local participant 'affine_participant' did not answer a request within 3.0* s (request timeout)" \
      "$work/out/coordinator.log" || fail "hang not named: $(tail -n 2 "$work/out/coordinator.log")"
    detect=$(python3 -c "import os;print(round(os.path.getmtime('$work/out/coordinator.log') - os.path.getmtime('$work/out/history.csv'), 2))")
    echo "coordinator gave up ${detect} s after its last evaluation (request timeout 3 s)"
    python3 -c "import sys; sys.exit(0 if $detect <= 6.0 else 1)" || fail "detection took ${detect} s > 2 x request timeout"
    last_line "$work/out" | grep -q "FAILED: coordinator (exit status 4).*did not answer a request" \
      || fail "last line does not name the hang"
    no_orphans hang1
    pass "a hanging solver is named after the request timeout; nothing left running" ;;

  crash_at_setup)
    scene=$(make_scene setup 'participant|fault_nonlocal = "crash_at_setup"')
    SECONDS=0
    run "$scene" "$work/out" --run-id setup1 && fail "run succeeded"
    echo "failed after ${SECONDS} s; last line: $(last_line "$work/out")"
    last_line "$work/out" | grep -q "FAILED: nonlocal (killed by signal 6)" || fail "last line does not name the crash"
    (( SECONDS < 30 )) || fail "took ${SECONDS} s to give up"
    no_orphans setup1
    pass "crash at set-up named in the last line; nothing left running" ;;

  crash_mid_run)
    scene=$(make_scene mid 'participant|fault_local = "crash_mid_run"')
    run "$scene" "$work/out" --run-id mid1 && fail "run succeeded"
    echo "last line: $(last_line "$work/out")"
    last_line "$work/out" | grep -q "FAILED: local (exit status 70)" || fail "last line does not name the crash"
    grep -q "local participant 'affine_participant' has been silent" "$work/out/coordinator.log" \
      || fail "the coordinator did not notice: $(tail -n 2 "$work/out/coordinator.log")"
    grep -q "^obm: coordinator (exit status 4)" "$work/out/launcher.log" || fail "coordinator did not exit by itself"
    grep -q "it did not exit by itself" "$work/out/launcher.log" && fail "a process had to be stopped"
    no_orphans mid1
    pass "crash mid-run: the coordinator names the silent solver and exits; nothing left running" ;;

  coordinator_killed)
    scene=$(make_scene ckilled 'participant|forward_delay = 0.1' 'bus|heartbeat_timeout = 2.0' \
            'coordinator|max_evaluations = 100000' 'coordinator|gradient_tolerance = 1e-15' \
            'coordinator|objective_tolerance = 1e-30')
    timeout 60 "$obm" run "$scene" --out "$work/out" --run-id ckilled1 >"$work/out.console" 2>&1 &
    launcher=$!
    wait_for_history "$work/out" 3
    victim=$(pgrep -f -- "coordinator run .* --run-id ckilled1") || fail "coordinator not found"
    kill -9 $victim
    wait $launcher; status=$?
    echo "launcher exit status $status; last line: $(last_line "$work/out")"
    (( status != 0 )) || fail "the run did not fail"
    for role in nonlocal local; do
      grep -q "the coordinator has been silent" "$work/out/$role.log" || fail "$role did not notice: $(tail -n 1 "$work/out/$role.log")"
      grep -q "^obm: $role (exit status [1-9]" "$work/out/launcher.log" || fail "$role did not exit by itself"
    done
    grep -q "it did not exit by itself" "$work/out/launcher.log" && fail "a solver had to be stopped by the launcher"
    last_line "$work/out" | grep -q "FAILED: coordinator (killed by signal 9)" || fail "last line"
    no_orphans ckilled1
    pass "coordinator killed: both solvers noticed the heartbeat timeout and exited by themselves" ;;

  restart)
    # 21 overlap values for 21 controls: J* = 0, so the optimum is resolved to
    # round-off (with J* > 0 it is only resolved to ~sqrt(eps), about the 1e-8 asked).
    base=('participant|forward_delay = 0.05' 'participant|overlap_points = 7' 'coordinator|gradient_tolerance = 1e-12')
    scene=$(make_scene restart "${base[@]}")
    run "$scene" "$work/full" --run-id full1 || fail "uninterrupted run failed"
    full_evals=$(($(wc -l <"$work/full/history.csv") - 1))
    # The interrupted run: killed after a few evaluations.
    timeout 60 "$obm" run "$scene" --out "$work/cut" --run-id cut1 >"$work/cut.console" 2>&1 &
    launcher=$!
    wait_for_history "$work/cut" 6
    kill -9 $(pgrep -f -- "coordinator run .* --run-id cut1") || fail "coordinator not found"
    wait $launcher
    [[ -s $work/cut/checkpoint.txt ]] || fail "no checkpoint written"
    cut_evals=$(($(wc -l <"$work/cut/history.csv") - 1))
    run "$scene" "$work/resumed" --run-id resumed1 --resume "$work/cut/checkpoint.txt" \
      || fail "resumed run failed: $(last_line "$work/resumed")"
    grep -q "resuming from" "$work/resumed/coordinator.log" || fail "resume not logged"
    resumed_evals=$(($(wc -l <"$work/resumed/history.csv") - 1))
    echo "uninterrupted: $full_evals evaluations; killed after $cut_evals, resumed: $resumed_evals more"
    check_optimum "$scene" "$work/full" 1e-8
    check_optimum "$scene" "$work/resumed" 1e-8
    python3 - "$work/full/controls.txt" "$work/resumed/controls.txt" <<'PY' || fail "optima differ"
import sys
a = [float(l) for l in open(sys.argv[1]).read().split("\n")[2:] if l.strip()]
b = [float(l) for l in open(sys.argv[2]).read().split("\n")[2:] if l.strip()]
d = max(abs(x - y) for x, y in zip(a, b)) / max(abs(x) for x in a)
print(f"max |difference| / max |control| = {d:.2e}")
sys.exit(0 if len(a) == len(b) and d < 1e-8 else 1)
PY
    grep -q "keeping the scales of the resumed run" "$work/resumed/coordinator.log" || fail "the resumed run did not keep the scales"
    # Its J/J0 continues from where the killed run was (same J0), not from 1.
    python3 - "$work/cut/history.csv" "$work/resumed/history.csv" <<'PY' || fail "the resumed run's J/J0 does not continue the killed run's"
import csv, sys
cut = min(float(r["J_over_J0"]) for r in csv.DictReader(open(sys.argv[1])))
first = float(next(csv.DictReader(open(sys.argv[2])))["J_over_J0"])
print(f"best J/J0 of the killed run {cut:.6e}; first J/J0 of the resumed run {first:.6e}")
sys.exit(0 if abs(first - cut) <= 1e-6 * cut else 1)
PY
    no_orphans resumed1
    pass "a run resumed from the checkpoint of a killed coordinator reaches the uninterrupted optimum" ;;

  resume_budget | resume_settled)
    # A resumed run reports like any other: its budget (max_evaluations,
    # forward solves per side) counts what the run it continues spent, a
    # budget stop is NOT CONVERGED with exit 7, a stop by the rule exit 0.
    if [[ $1 == resume_budget ]]; then
      edits=('coordinator|max_evaluations = 16' 'coordinator|gradient_tolerance = 1e-15')
    else  # the field-change rule, not the gradient, is what stops it
      edits=('coordinator|change_tolerance = 1e-5' 'coordinator|gradient_tolerance = 1e-15')
    fi
    for method in lbfgs cgls subspace; do
      scene=$(make_scene "$1-$method" 'participant|forward_delay = 0.05' "coordinator|method = \"$method\"" "${edits[@]}")
      id="${1//_/}$method"
      run "$scene" "$work/full-$method" --run-id "${id}full"; full_status=$?
      timeout 60 "$obm" run "$scene" --out "$work/cut-$method" --run-id "${id}cut" >"$work/cut-$method.console" 2>&1 &
      launcher=$!
      wait_for_history "$work/cut-$method" 4
      kill -9 $(pgrep -f -- "coordinator run .* --run-id ${id}cut") || fail "$method: coordinator not found"
      wait $launcher
      [[ -s $work/cut-$method/checkpoint.txt ]] || fail "$method: no checkpoint written"
      grep -q "^spent " "$work/cut-$method/checkpoint.txt" || fail "$method: the checkpoint does not say what the run spent"
      run "$scene" "$work/resumed-$method" --run-id "${id}res" --resume "$work/cut-$method/checkpoint.txt"; status=$?
      spent=$(awk '/^spent /{print $3}' "$work/cut-$method/checkpoint.txt")
      solves=$(tail -n 1 "$work/resumed-$method/history.csv" | awk -F, '{print $(NF-2)}')
      echo "$method: uninterrupted exit $full_status ($(last_line "$work/full-$method")); killed after $spent forward solves; resumed: exit $status, $solves forward solves in all; $(last_line "$work/resumed-$method")"
      grep -q "the run it continues spent $spent of max_evaluations" "$work/resumed-$method/coordinator.log" \
        || fail "$method: the resume does not say what was spent"
      if [[ $1 == resume_budget ]]; then
        (( full_status == 7 )) || fail "$method: the uninterrupted run did not spend its budget (exit $full_status)"
        (( status == 7 )) || fail "$method: the resumed budget stop exited $status, expected 7"
        last_line "$work/resumed-$method" | grep -q "NOT CONVERGED" || fail "$method: last line: $(last_line "$work/resumed-$method")"
        grep -q "those before the resume included" "$work/resumed-$method/coordinator.log" || fail "$method: budget reason"
        (( solves <= 16 )) || fail "$method: $solves forward solves in all, beyond max_evaluations = 16"
      else
        (( full_status == 0 )) || fail "$method: the uninterrupted run did not settle (exit $full_status)"
        (( status == 0 )) || fail "$method: the resumed run exited $status, expected 0"
        grep -q "coupled field settled" "$work/resumed-$method/coordinator.log" \
          || fail "$method: not stopped by the field-change rule: $(grep finished "$work/resumed-$method/coordinator.log")"
        last_line "$work/resumed-$method" | grep -q "^obm: finished" || fail "$method: last line: $(last_line "$work/resumed-$method")"
      fi
      no_orphans "${id}res"
    done
    pass "resumed runs: budget counted across the resume, NOT CONVERGED / exit 7 and settled / exit 0 as without one" ;;

  bus_noise)
    scene=$(make_scene noise 'participant|forward_delay = 0.02')
    run "$scene" "$work/out" --run-id noise1 --with "$build/tests/robustness/bus_noise --rate 400 --seed ${OBM_NOISE_SEED:-3}" \
      || fail "run failed under bus noise: $(tail -n 3 "$work/out.console")"
    cat "$work/out/with.log"
    grep -q "published [1-9]" "$work/out/with.log" || fail "the noise publisher did not report"
    echo "coordinator: $(grep -o '[0-9]* rejected messages' "$work/out/coordinator.log" | tail -1); nonlocal: $(grep -c 'rejected' "$work/out/nonlocal.log") rejections logged; local: $(grep -c 'rejected' "$work/out/local.log")"
    # Batched requests whose vector count disagrees with their arrays: refused with the counts named.
    grep -hq "rejected: \(forward\|adjoint\) request carries .* for [0-9]* vectors" "$work/out/nonlocal.log" "$work/out/local.log" \
      || fail "no recounted batched request was refused with its counts named"
    check_optimum "$scene" "$work/out" 1e-8
    no_orphans noise1
    pass "random, truncated and mutated messages on every channel of a live run: same optimum" ;;

  bus_attacker)
    # An outsider without the run's key replays, alters, forges and moves
    # messages on every channel: all dropped by the bus, counted by kind, and
    # the run ends at the optimum of a clean run, to round-off.
    scene=$(make_scene attack 'participant|forward_delay = 0.02')
    mkdir -p "$work/keys"
    TMPDIR=$work/keys run "$scene" "$work/clean" --run-id attackclean || fail "clean run failed: $(tail -n 3 "$work/clean.console")"
    # The attacker's wrapper also records how the launcher handed over the key.
    {
      echo '#!/usr/bin/env bash'
      printf 'stat -c "%%a %%n" "$OBM_BUS_KEY_FILE" "$(dirname "$OBM_BUS_KEY_FILE")" >%q\n' "$work/key_modes"
      echo 'unset OBM_BUS_KEY_FILE'
      printf 'exec %q --rate 400 --seed %q\n' "$build/tests/robustness/bus_attacker" "${OBM_NOISE_SEED:-5}"
    } >"$work/attacker.sh"
    chmod +x "$work/attacker.sh"
    TMPDIR=$work/keys run "$scene" "$work/out" --run-id attack1 --with "$work/attacker.sh" \
      || fail "run failed under attack: $(tail -n 3 "$work/out.console")"
    cat "$work/out/with.log"
    grep -q "bus_attacker: [1-9][0-9]* replayed, [1-9][0-9]* altered, [1-9][0-9]* forged, [1-9][0-9]* moved" \
      "$work/out/with.log" || fail "the attacker did not send every kind"
    echo "key handed over as: $(tr '\n' ' ' <"$work/key_modes")"
    read -r key_mode key_file < <(sed -n 1p "$work/key_modes")
    read -r dir_mode _ < <(sed -n 2p "$work/key_modes")
    [[ $key_mode == 600 && $dir_mode == 700 ]] || fail "key file mode $key_mode, folder mode $dir_mode (expected 600, 700)"
    [[ -z $(ls -A "$work/keys") ]] || fail "the launcher left its key behind: $(ls -A "$work/keys")"
    grep -qF -- "$key_file" "$work/out/launcher.log" && fail "the key file is on a command line"
    last=$(tail -n 1 "$work/out/coordinator.log")
    echo "coordinator's last line: $last"
    [[ $last =~ dropped\ by\ the\ bus:\ ([0-9]+)\ unauthenticated,\ ([0-9]+)\ replayed ]] \
      || fail "no drop counts on the coordinator's last line"
    (( BASH_REMATCH[1] > 0 && BASH_REMATCH[2] > 0 )) || fail "a drop count is zero: $last"
    for role in nonlocal local; do
      done_line=$(grep "done (" "$work/out/$role.log" | tail -1)
      echo "$role: $done_line"
      [[ $done_line =~ dropped\ by\ the\ bus:\ [1-9][0-9]*\ unauthenticated,\ [1-9][0-9]*\ replayed ]] \
        || fail "$role did not count what it dropped"
      # Nothing of the attacker's reached the protocol: no message was rejected there.
      [[ $done_line == *" 0 rejected;"* ]] || fail "$role: a message of the attacker got past the bus"
    done
    grep -q " 0 rejected messages" "$work/out/coordinator.log" || fail "coordinator: a message of the attacker got past the bus"
    python3 - "$work/clean/controls.txt" "$work/out/controls.txt" <<'PY' || fail "the attacked run's optimum differs from the clean run's"
import sys
a = [float(l) for l in open(sys.argv[1]).read().split("\n")[2:] if l.strip()]
b = [float(l) for l in open(sys.argv[2]).read().split("\n")[2:] if l.strip()]
d = max(abs(x - y) for x, y in zip(a, b)) / max(abs(x) for x in a)
print(f"{len(a)} controls; max |attacked - clean| / max |clean| = {d:.2e}")
sys.exit(0 if len(a) == len(b) and d <= 1e-10 else 1)
PY
    no_orphans attack1
    pass "replayed, altered, forged and moved messages all dropped and counted; the clean run's optimum" ;;

  bus_key_missing)
    # A participant started without the run's key, or with a key file that is
    # not there: it says why and exits before joining the bus; the run fails
    # in bounded time with the cause on its last line.
    scene=$(make_scene nokey)
    participant="$build/tests/participants/affine_participant"
    printf '#!/usr/bin/env bash\nunset OBM_BUS_KEY_FILE\nexec %q "$@"\n' "$participant" >"$work/unset.sh"
    printf '#!/usr/bin/env bash\nOBM_BUS_KEY_FILE=%q exec %q "$@"\n' "$work/absent.key" "$participant" >"$work/absent.sh"
    chmod +x "$work/unset.sh" "$work/absent.sh"
    for wrapper in unset absent; do
      SECONDS=0
      run "$scene" "$work/$wrapper" --run-id nokey$wrapper --local-bin "$work/$wrapper.sh" && fail "$wrapper: the run succeeded"
      echo "$wrapper: failed after ${SECONDS} s; last line: $(last_line "$work/$wrapper")"
      (( SECONDS < 40 )) || fail "$wrapper: took ${SECONDS} s to give up"
      case $wrapper in
        unset) cause="no bus key: OBM_BUS_KEY_FILE is not set (scripts/obm creates" ;;
        absent) cause="bus key file '$work/absent.key': No such file or directory" ;;
      esac
      last_line "$work/$wrapper" | grep -qF "FAILED: local (exit status 2): affine_participant: error: $cause" \
        || fail "$wrapper: the last line does not name the cause"
      grep -q "serving run" "$work/$wrapper/local.log" && fail "$wrapper: the participant joined the bus"
      no_orphans nokey$wrapper
    done
    # The coordinator without a key: the same, on its side.
    printf '#!/usr/bin/env bash\nunset OBM_BUS_KEY_FILE\nexec %q "$@"\n' "$build/coordinator/coordinator" >"$work/coordinator.sh"
    chmod +x "$work/coordinator.sh"
    SECONDS=0
    run "$scene" "$work/coordinator" --run-id nokeycoord --coordinator-bin "$work/coordinator.sh" && fail "coordinator: the run succeeded"
    echo "coordinator: failed after ${SECONDS} s; last line: $(last_line "$work/coordinator")"
    (( SECONDS < 40 )) || fail "coordinator: took ${SECONDS} s to give up"
    last_line "$work/coordinator" | grep -qF "FAILED: coordinator (exit status 2): coordinator: error: no bus key: OBM_BUS_KEY_FILE is not set" \
      || fail "coordinator: the last line does not name the cause"
    no_orphans nokeycoord
    pass "no key, or a key file that is not there (participant or coordinator): named on the last line, exit status 2, in bounded time" ;;

  bus_key_wrong)
    # A participant with another key than the run's: its messages all fail
    # authentication, and the coordinator's wait report says so.
    scene=$(make_scene wrongkey 'bus|setup_timeout = 12')
    head -c 32 /dev/urandom >"$work/wrong.key" && chmod 600 "$work/wrong.key"
    printf '#!/usr/bin/env bash\nOBM_BUS_KEY_FILE=%q exec %q "$@"\n' "$work/wrong.key" \
      "$build/tests/participants/affine_participant" >"$work/wrong.sh"
    chmod +x "$work/wrong.sh"
    SECONDS=0
    run "$scene" "$work/out" --run-id wrongkey1 --local-bin "$work/wrong.sh" && fail "the run succeeded"
    echo "failed after ${SECONDS} s; last line: $(last_line "$work/out")"
    (( SECONDS < 60 )) || fail "took ${SECONDS} s to give up"
    report=$(grep "still waiting for the local participant" "$work/out/coordinator.log" | head -1)
    echo "wait report: $report"
    [[ $report =~ \;\ [1-9][0-9]*\ messages\ failed\ authentication ]] || fail "the wait report does not name the failed authentication"
    # Whichever side gives up first names the cause, not a plain timeout.
    last_line "$work/out" | grep -q "FAILED: .*(exit status 4).*[1-9][0-9]* messages failed authentication" \
      || fail "the last line does not name the failed authentication"
    grep -q "error: the coordinator has been silent .*; [1-9][0-9]* messages failed authentication" "$work/out/local.log" \
      || fail "the participant with the wrong key did not say that what it hears fails authentication"
    no_orphans wrongkey1
    pass "a participant with another key is named as failing authentication, not as a plain timeout" ;;

  interrupt_sigint|interrupt_sigterm)
    # A coupled run stopped from outside once it is under way: everything must
    # stop within 5 s, no process blamed, the last line saying why.
    # Slow forwards: the run would take more than 10 s by itself.
    scene=$(make_scene interrupt 'participant|forward_delay = 0.4')
    mkdir -p "$work/keys"   # where the launcher makes the run's bus key
    if [[ $1 == interrupt_sigint ]]; then
      id=sigint1 expected=130 said="INTERRUPTED by the user (SIGINT)"
      # What Ctrl-C does: SIGINT to the whole foreground process group (tee
      # included). The launcher gets a group of its own (setsid), and SIGINT
      # its default action back, as in a terminal's foreground (a script's
      # background job starts with SIGINT ignored).
      setsid env --default-signal=INT TMPDIR="$work/keys" "$obm" run "$scene" --out "$work/out" --run-id $id --record \
        >"$work/out.console" 2>&1 &
    else
      id=sigterm1 expected=143 said="TERMINATED by signal SIGTERM"
      TMPDIR="$work/keys" "$obm" run "$scene" --out "$work/out" --run-id $id --record >"$work/out.console" 2>&1 &
    fi
    launcher=$!
    wait_for_history "$work/out" 3
    [[ -f $work/out/history.csv ]] || { kill -KILL $(pgrep -P $launcher) $launcher; fail "the run did not get under way: $(tail -n 3 "$work/out.console")"; }
    sent=$(date +%s%N)
    if [[ $1 == interrupt_sigint ]]; then
      [[ $(ps -o pgid= -p $launcher | tr -d ' ') == "$launcher" ]] || fail "the launcher did not get a process group of its own"
      kill -INT -- -$launcher
    else
      kill -TERM $launcher
    fi
    deadline=$(( sent + 5000000000 ))
    while kill -0 $launcher 2>/dev/null && (( $(date +%s%N) < deadline )); do sleep 0.05; done
    if kill -0 $launcher 2>/dev/null; then
      # unshare (the launcher's child) takes its namespace down when killed.
      kill -KILL $(pgrep -P $launcher) $launcher
      fail "the launcher was still running 5 s after the signal"
    fi
    took_ms=$(( ($(date +%s%N) - sent) / 1000000 ))
    wait $launcher; status=$?
    took=$(printf '%d.%03d' $((took_ms / 1000)) $((took_ms % 1000)))
    echo "launcher exit status $status, ${took} s after the signal; last line: $(last_line "$work/out")"
    (( status == expected )) || fail "exit status $status, expected $expected"
    last_line "$work/out" | grep -qF "obm: $said" || fail "last line does not say: $said"
    no_orphans $id
    if pgrep -f -- "$work/out/" >/dev/null; then pgrep -af -- "$work/out/"; fail "processes writing to the run folder are still running"; fi
    if grep -n "signal 13\|SIGPIPE\|FAILED" "$work/out/launcher.log" "$work/out.console"; then
      fail "a process was blamed for the interruption"
    fi
    # The coordinator was stopped by the launcher (signal 15), not by a dead log copy.
    grep -q "^obm: coordinator (killed by signal 15)" "$work/out/launcher.log" \
      || fail "the coordinator did not end by the launcher's SIGTERM: $(grep '^obm: coordinator (' "$work/out/launcher.log")"
    # The coordinator's log holds everything its console copy showed, and
    # the console everything the log holds: one copy did not die before the other.
    grep -v '^obm: ' "$work/out.console" | diff -q - "$work/out/coordinator.log" >/dev/null \
      || fail "coordinator.log and the console differ: $(grep -v '^obm: ' "$work/out.console" | diff - "$work/out/coordinator.log" | head -5)"
    grep -q "obm: recorded [0-9]* bytes" "$work/out.console" || fail "the record's size was not reported"
    [[ -z $(ls -A "$work/keys") ]] || fail "the bus key was left behind: $(ls -A "$work/keys")"
    pass "$said: stopped in ${took} s with status $status; nothing left running; nobody blamed" ;;

  record_summary)
    # --record reports the record's size; scripts/lcmlog_summary.py names the
    # message types; --record-channels records only the channels matched.
    summary="$root/scripts/lcmlog_summary.py"
    scene=$(make_scene record)
    # A copy of the run's bus key (gone after the run) lets the summary check the MACs.
    run "$scene" "$work/all" --run-id recall --record --with "cp \"\$OBM_BUS_KEY_FILE\" $work/run.key" \
      || fail "run failed: $(tail -n 3 "$work/all.console")"
    size=$(stat -c %s "$work/all/bus.lcmlog")
    grep -q "^obm: recorded $size bytes" "$work/all.console" \
      || fail "recorded size not reported as $size bytes: $(grep 'recorded' "$work/all.console")"
    "$summary" "$work/all/bus.lcmlog" >"$work/all.summary" || fail "summary failed"
    cat "$work/all.summary"
    for t in hello_t setup_request_t forward_request_t forward_reply_t adjoint_request_t ack_t heartbeat_t finalize_request_t; do
      grep -q "obm_lcm\.$t" "$work/all.summary" || fail "type $t not named in the summary"
    done
    grep -qE '\b[0-9a-f]{16}\b' "$work/all.summary" && fail "a message shown by fingerprint, not by type"
    total=$(awk '$1 == "total" {print $3}' "$work/all.summary")
    "$summary" "$work/all/bus.lcmlog" --key "$work/run.key" >"$work/keyed.summary" || fail "summary with the key failed"
    grep -q unauthenticated "$work/keyed.summary" && fail "a recorded message fails its MAC under the run's key"
    head -c 32 /dev/urandom >"$work/other.key"
    "$summary" "$work/all/bus.lcmlog" --key "$work/other.key" >"$work/other.summary" || fail "summary with another key failed"
    grep -q "obm_lcm\." "$work/other.summary" && fail "under another key a message still verified"
    echo "with the run's key every message verifies; under another key: $(grep -o 'unauthenticated ([0-9]*)' "$work/other.summary" | head -3 | tr '\n' ' ')"
    (( total > 0 && total < size )) || fail "summary's total of $total bytes does not fit a log of $size bytes"
    run "$scene" "$work/hello" --run-id rechello --record-channels 'OBM_rechello_HELLO' \
      || fail "run failed: $(tail -n 3 "$work/hello.console")"
    "$summary" "$work/hello/bus.lcmlog" >"$work/hello.summary" || fail "summary failed"
    channels=$(awk 'NR > 1 && $1 != "total" {print $1}' "$work/hello.summary" | sort -u | tr '\n' ' ')
    [[ $channels == "OBM_rechello_HELLO " ]] || fail "--record-channels recorded channels: $channels"
    grep -q "obm_lcm.hello_t" "$work/hello.summary" || fail "no hello_t on the hello channel"
    filtered=$(stat -c %s "$work/hello/bus.lcmlog")
    echo "whole bus: $size bytes; hello channel only: $filtered bytes"
    pass "record size reported, message types named, channel filter applied" ;;

  lcmlog_summary_bad_files)
    # A missing, unreadable or foreign file: one line naming it and the cause, status 2.
    summary="$root/scripts/lcmlog_summary.py"
    printf 'not a log\n' >"$work/text.lcmlog"
    mkdir "$work/folder.lcmlog"
    for f in "$work/missing.lcmlog" "$work/text.lcmlog" "$work/folder.lcmlog"; do
      "$summary" "$f" >"$work/out" 2>"$work/err"; status=$?
      echo "$(basename "$f"): status $status: $(cat "$work/err")"
      (( status == 2 )) || fail "$f: exit status $status, expected 2"
      [[ $(wc -l <"$work/err") == 1 && ! -s $work/out ]] || fail "$f: not one line: $(cat "$work/out" "$work/err")"
      grep -q "Traceback" "$work/err" && fail "$f: a traceback"
      grep -qF "$f" "$work/err" || fail "$f: the file is not named"
    done
    grep -q "No such file" <("$summary" "$work/missing.lcmlog" 2>&1) || fail "missing file: cause not named"
    grep -q "not an LCM event log" <("$summary" "$work/text.lcmlog" 2>&1) || fail "text file: cause not named"
    pass "missing, foreign and folder files refused in one line with status 2" ;;

  bad_inputs)
    bash "$here/bad_inputs.sh" "$work" ;;

  unit_invariance)
    bash "$here/unit_invariance.sh" "$work" lbfgs ;;

  unit_invariance_optimum)
    bash "$here/unit_invariance.sh" "$work" least_squares ;;

  *)
    echo "usage: $0 lossy_bus_30|hang|crash_at_setup|crash_mid_run|coordinator_killed|restart|bus_noise|bus_attacker|bus_key_missing|bus_key_wrong|interrupt_sigint|interrupt_sigterm|record_summary|lcmlog_summary_bad_files|bad_inputs|unit_invariance|unit_invariance_optimum"
    exit 2 ;;
esac
