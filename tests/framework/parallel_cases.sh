#!/usr/bin/env bash
# Integration tests of solvers under mpirun (scripts/obm --np-nonlocal /
# --np-local): the parallel affine test participant, whose forward and
# adjoint are collective over its ranks, coupled through scripts/obm.
# Usage: parallel_cases.sh CASE. Each case prints what it measured and exits
# non-zero on failure.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" parallel
scene="$here/parallel_affine.toml"

# same_controls A B TOLERANCE: the two runs' controls agree to TOLERANCE
# (largest difference relative to the largest control).
same_controls() {
  python3 - "$1/controls.txt" "$2/controls.txt" "$3" <<'PY' || fail "the runs' controls differ"
import sys
def read(path):
    rows = [line for line in open(path) if not line.startswith("#")]
    return [float(v) for v in rows[1:]]
a, b, tolerance = read(sys.argv[1]), read(sys.argv[2]), float(sys.argv[3])
assert len(a) == len(b), f"{len(a)} controls against {len(b)}"
difference = max(abs(x - y) for x, y in zip(a, b)) / max(abs(x) for x in a)
print(f"controls of the two runs differ by {difference:.3e} (relative, largest entry)")
sys.exit(0 if difference <= tolerance else 1)
PY
}

# The processes of a run, whatever pgrep pattern they match (mpirun, ranks).
no_process_left() {  # RUN_ID
  no_orphans "$1"
  if pgrep -f -- "parallel_affine_participant serve .*--run-id $1" >/dev/null; then
    pgrep -af -- "parallel_affine_participant"
    fail "ranks of run $1 are still running"
  fi
}

case ${1:-} in
  same_optimum_1_and_2_ranks)
    run "$scene" "$work/one" --run-id npone --np-nonlocal 1 --np-local 1 --no-plots \
      || fail "1-rank run failed: $(tail -n 3 "$work/one.console")"
    run "$scene" "$work/two" --run-id nptwo --np-nonlocal 2 --np-local 2 --no-plots \
      || fail "2-rank run failed: $(tail -n 3 "$work/two.console")"
    grep -q "started local: mpirun .* -n 2 " "$work/two/launcher.log" || fail "the local solver was not started on 2 ranks"
    check_optimum "$scene" "$work/one" 1e-8
    check_optimum "$scene" "$work/two" 1e-8
    same_controls "$work/one" "$work/two" 1e-10
    no_process_left npone
    no_process_left nptwo
    pass "1 and 2 ranks reach the same optimum" ;;

  scene_keys)
    # [launcher] np_local in the scene starts the solver under mpirun; the
    # command line overrides it.
    keyed=$(make_scene keyed 'launcher|nonlocal = "parallel_affine_participant"' \
            'launcher|local = "parallel_affine_participant"' 'launcher|np_local = 2')
    run "$keyed" "$work/keyed" --run-id npkeyed --np-nonlocal 1 --no-plots \
      || fail "run failed: $(tail -n 3 "$work/keyed.console")"
    grep -q "started local: mpirun .* -n 2 " "$work/keyed/launcher.log" || fail "np_local = 2 not applied: $(cat "$work/keyed/launcher.log")"
    grep -q "started nonlocal: mpirun .* -n 1 " "$work/keyed/launcher.log" || fail "--np-nonlocal 1 not applied"
    check_optimum "$keyed" "$work/keyed" 1e-8
    bad=$(make_scene bad 'launcher|np_local = 0')
    "$obm" check "$bad" >"$work/bad.console" 2>&1 && fail "np_local = 0 accepted"
    grep -q "np_local" "$work/bad.console" || fail "the error does not name np_local: $(cat "$work/bad.console")"
    "$obm" run "$scene" --out "$work/badopt" --np-local two >"$work/badopt.console" 2>&1 && fail "--np-local two accepted"
    grep -q -- "--np-local needs a positive number of ranks, got 'two'" "$work/badopt.console" \
      || fail "message: $(cat "$work/badopt.console")"
    no_process_left npkeyed
    pass "np_local from the scene, --np-nonlocal from the command line; bad counts refused" ;;

  rank_killed)
    # Rank 1 of the local solver raises SIGKILL in its 3rd forward().
    killed=$(make_scene killed 'launcher|nonlocal = "parallel_affine_participant"' \
             'launcher|local = "parallel_affine_participant"' 'bus|heartbeat_timeout = 2.0' \
             'participant|fault_rank = 1' 'participant|fault_at_forward = 3')
    timeout 60 "$obm" run "$killed" --out "$work/out" --run-id npkill --np-local 2 --no-plots \
      >"$work/out.console" 2>&1 &
    launcher=$!
    for _ in $(seq 400); do
      grep -q "exited on signal" "$work/out/local.log" 2>/dev/null && break
      sleep 0.05
    done
    died_at=$(date +%s.%N)
    wait $launcher; status=$?
    elapsed=$(python3 -c "print(round($(date +%s.%N) - $died_at, 2))")
    echo "launcher exit status $status, ${elapsed} s after mpirun reported the dead rank (heartbeat timeout 2 s)"
    echo "last line: $(tail -n 1 "$work/out.console")"
    (( status != 0 )) || fail "the run did not fail"
    tail -n 1 "$work/out.console" |
      grep -q "FAILED: local (.*parallel_affine_participant rank 1 of 2 exited on signal 9" \
      || fail "the last line does not name the solver and rank 1"
    python3 -c "import sys; sys.exit(0 if $elapsed <= 4.0 else 1)" || fail "the run took ${elapsed} s > 2 x timeout to fail"
    no_process_left npkill
    pass "the killed rank is named in the last line; nothing left running" ;;

  rank_error)
    # A follower's forward() throws: it ends the job, naming itself and the cause.
    faulty=$(make_scene faulty 'launcher|nonlocal = "parallel_affine_participant"' \
             'launcher|local = "parallel_affine_participant"' 'bus|heartbeat_timeout = 2.0' \
             'participant|fault_rank = 1' 'participant|fault = "error"')
    run "$faulty" "$work/out" --run-id nperrorone --np-local 2 --no-plots && fail "the run succeeded"
    echo "last line: $(last_line "$work/out")"
    last_line "$work/out" | grep -q "FAILED: local (.*parallel_affine_participant rank 1 of 2 ended the job.*: forward[A-Za-z]*() failed on rank 1 of 2: injected fault: forward 3 diverged on rank 1" \
      || fail "the last line does not name rank 1 and its error"
    no_process_left nperrorone
    pass "a follower's error ends the job, named with its cause" ;;

  rank0_error)
    # Rank 0's forward() throws while rank 1 waits for it in MPI_Allreduce:
    # the coordinator hears the error, and no rank is left waiting.
    faulty=$(make_scene faulty 'launcher|nonlocal = "parallel_affine_participant"' \
             'launcher|local = "parallel_affine_participant"' 'bus|heartbeat_timeout = 2.0' \
             'participant|fault_rank = 0' 'participant|fault = "error"')
    started=$SECONDS
    run "$faulty" "$work/out" --run-id npzeroerror --np-local 2 --no-plots && fail "the run succeeded"
    echo "failed after $(( SECONDS - started )) s; last line: $(last_line "$work/out")"
    grep -q "local participant 'parallel_affine_participant' failed: injected fault: forward 3 diverged on rank 0" \
      "$work/out/coordinator.log" || fail "the coordinator did not report rank 0's error: $(tail -n 2 "$work/out/coordinator.log")"
    # Whether the coordinator or mpirun ends first is a race; the launcher
    # names the rank either way.
    grep -q "local (.*parallel_affine_participant rank 0 of 2 ended the job.*: injected fault: forward 3 diverged on rank 0" \
      "$work/out/launcher.log" || fail "the launcher does not name rank 0: $(cat "$work/out/launcher.log")"
    no_process_left npzeroerror
    pass "rank 0's error reaches the coordinator and ends every rank" ;;

  *) echo "unknown case '${1:-}'"; exit 2 ;;
esac
