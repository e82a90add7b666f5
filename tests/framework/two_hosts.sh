#!/usr/bin/env bash
# "Several hosts" on one machine: two network namespaces, A and B, joined by
# a veth pair with link-local addresses and nothing routed to the host. The
# bus (LCM multicast, ttl=1) is routed on the veth only, in both namespaces;
# the coordinator and the nonlocal solver run in A, the local solver's two
# ranks under one mpirun started in B, rank 0 (the one on the bus) in B and
# rank 1 in A, so that both the bus and MPI cross the link (mpirun reaches A
# through a launch agent that enters A with `ip netns exec`, as ssh would
# reach another host; MPI's traffic between the ranks and its control
# channel are restricted to the veth). The coupled run must reach the same
# optimum as the one-host run (scripts/obm --np-local 2) to 1e-10.
#
#   two_hosts.sh [affine|solvers]
# affine (default): the parallel affine test participant on both sides.
# solvers: the real programs on the linear patch, pd_solver (serial) in A and
# fe_solver's two ranks across A and B with [fe] solver = "mumps".
#
# Needs root (ip netns); without it, or where the sandbox refuses network
# namespaces, the test is skipped (exit 77) with the exact error.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" twohosts
case ${1:-affine} in
  affine)
    scene="$here/parallel_affine.toml"
    nonlocal_program="$build/tests/participants/parallel_affine_participant"
    local_program=$nonlocal_program ;;
  solvers)
    scene="$work/linear_patch_mumps.toml"
    { cat "$root/configs/linear_patch.toml"; printf '\n[fe]\nsolver = "mumps"\n'; } >"$scene"
    nonlocal_program="$build/pd_solver/pd_solver"
    local_program="$build/fe_solver/fe_solver" ;;
  *) fail "unknown case '$1' (affine or solvers)" ;;
esac
coordinator="$build/coordinator/coordinator"

tag=$$
ns_a=obm-a-$tag ns_b=obm-b-$tag
veth_a=obma$tag veth_b=obmb$tag
address_a=169.254.77.1 address_b=169.254.77.2 link=169.254.77.0/30
# Multicast ttl=1: the datagrams cross the veth (one hop) and no router.
lcm_url="udpm://239.255.76.67:7667?ttl=1"
export OBM_MULTI_HOST=1  # the programs refuse ttl=1 without it
run_id=twohosts$tag

reference=""
cleanup() {
  local ns
  if [[ -n $reference ]]; then kill -TERM "$reference" 2>/dev/null; wait "$reference" 2>/dev/null; fi
  for ns in "$ns_a" "$ns_b"; do
    if ip netns list 2>/dev/null | grep -qw "$ns"; then
      # Every process still in the namespace, then the namespace (and with
      # it the veth pair).
      ip netns pids "$ns" 2>/dev/null | xargs -r kill -KILL 2>/dev/null
      ip netns del "$ns" 2>/dev/null
    fi
  done
  [[ -n ${KEEP:-} ]] || rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

skip() { echo "SKIPPED: $*"; exit 77; }
if ! error=$(ip netns add "$ns_a" 2>&1); then skip "ip netns add $ns_a: $error"; fi
ip netns add "$ns_b" || fail "ip netns add $ns_b"
ip link add "$veth_a" netns "$ns_a" type veth peer name "$veth_b" netns "$ns_b" || fail "cannot create the veth pair"
for side in a b; do
  ns_var=ns_$side veth_var=veth_$side address_var=address_$side
  ns=${!ns_var} veth=${!veth_var} address=${!address_var}
  ip -n "$ns" link set lo up
  ip -n "$ns" addr add "$address/30" dev "$veth"
  ip -n "$ns" link set "$veth" up multicast on
  ip -n "$ns" route add 224.0.0.0/4 dev "$veth" || fail "no multicast route in $ns"
done
echo "namespaces $ns_a ($address_a) and $ns_b ($address_b) joined by $veth_a-$veth_b"

# The one-host reference: the same scene, local solver on 2 ranks.
# (In the background, so that a signal to this test stops it at once: the
# launcher stops its run on SIGTERM.)
timeout 150 "$obm" run "$scene" --out "$work/one" --run-id onehost$tag --np-local 2 --no-plots >"$work/one.console" 2>&1 &
reference=$!
wait $reference || fail "one-host run failed: $(tail -n 3 "$work/one.console")"
reference=""

# mpirun's launch agent: "AGENT [options] HOST COMMAND" like ssh; it enters
# the namespace that plays HOST and runs the command there with a shell.
agent=$work/netns-agent
cat >"$agent" <<EOF
#!/usr/bin/env bash
while [[ \$1 == -* ]]; do shift; done
host=\$1; shift
case \$host in
  $address_a) ns=$ns_a ;;
  $address_b) ns=$ns_b ;;
  *) echo "netns-agent: unknown host '\$host'" >&2; exit 255 ;;
esac
exec ip netns exec "\$ns" sh -c "\$*"
EOF
chmod +x "$agent"
# Rank 0 on mpirun's own host (B), rank 1 on the other.
printf '%s slots=1\n%s slots=1\n' "$address_b" "$address_a" >"$work/hostfile"
mkdir -p "$work/mpi"  # Open MPI's session folders, this test's own
# The run's bus key, as the launcher makes it: 32 random bytes, mode 0600, in
# this test's own 0700 folder, named in the environment of every program.
(umask 077 && head -c 32 /dev/urandom >"$work/bus.key")
chmod 700 "$work"
export OBM_BUS_KEY_FILE=$work/bus.key

out=$work/two
mkdir -p "$out"
common=(--run-dir "$out" --run-id "$run_id" --lcm-url "$lcm_url" --heartbeat-timeout 3 --retry-interval 0.1)
# No program outlives the test.
in_a() { ip netns exec "$ns_a" timeout 120 "$@"; }
in_b() { ip netns exec "$ns_b" timeout 120 "$@"; }
in_a "$coordinator" run "$scene" --run-dir "$out" --run-id "$run_id" --lcm-url "$lcm_url" >"$out/coordinator.log" 2>&1 &
coordinator_pid=$!
in_a "$nonlocal_program" serve "$scene" --role nonlocal "${common[@]}" >"$out/nonlocal.log" 2>&1 &
nonlocal_pid=$!
in_b mpirun --allow-run-as-root --oversubscribe --bind-to none -n 2 --hostfile "$work/hostfile" --map-by node \
  --mca plm_rsh_agent "$agent" \
  --mca btl self,vader,tcp --mca btl_tcp_if_include "$link" --mca oob_tcp_if_include "$link" \
  --mca orte_tmpdir_base "$work/mpi" --mca btl_vader_backing_directory "$work/mpi" \
  -x OBM_BUS_KEY_FILE -x OBM_MULTI_HOST \
  sh -c 'echo "rank $OMPI_COMM_WORLD_RANK in namespace $(ip netns identify $$)"; exec "$0" "$@"' \
  "$local_program" serve "$scene" --role local "${common[@]}" >"$out/local.log" 2>&1 &
local_pid=$!

wait $coordinator_pid; coordinator_status=$?
wait $nonlocal_pid; nonlocal_status=$?
wait $local_pid; local_status=$?
echo "exit status: coordinator $coordinator_status, nonlocal $nonlocal_status, local $local_status"
grep -h "^rank .* in namespace" "$out/local.log"
(( coordinator_status == 0 && nonlocal_status == 0 && local_status == 0 )) \
  || fail "the two-host run failed: $(tail -n 3 "$out"/*.log)"
grep -q "^rank 0 in namespace $ns_b" "$out/local.log" || fail "rank 0 of the local solver did not run in $ns_b"
grep -q "^rank 1 in namespace $ns_a" "$out/local.log" || fail "rank 1 of the local solver did not run in $ns_a"

[[ ${1:-affine} == affine ]] && check_optimum "$scene" "$out" 1e-8
python3 - "$work/one/controls.txt" "$out/controls.txt" <<'PY' || fail "the two-host optimum differs from the one-host optimum"
import sys
def read(path):
    rows = [line for line in open(path) if not line.startswith("#")]
    return [float(v) for v in rows[1:]]
one, two = read(sys.argv[1]), read(sys.argv[2])
assert len(one) == len(two)
difference = max(abs(x - y) for x, y in zip(one, two)) / max(abs(x) for x in one)
print(f"two hosts against one host: controls differ by {difference:.3e} (relative, largest entry)")
sys.exit(0 if difference <= 1e-10 else 1)
PY
pass "coupled over two namespaces, local solver's ranks split across them: the one-host optimum"
