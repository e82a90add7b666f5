#!/usr/bin/env bash
# Runs the corpus of malformed scenes and meshes (bad_inputs/, written by
# make_bad_inputs.py): each must be refused with its `# expect:` texts (all on
# one line of the output; SCENE stands for the scene's path), hold none of its
# `# absent:` text, exit with a status 1..125 (not a signal, not the timeout),
# within 30 s (or its `# within:` seconds) and under
# an address-space limit of 8 GiB (a size that would exhaust memory must be
# refused before it is allocated). A refused run never touches the folder of
# a previous run. Usage: bad_inputs.sh WORKDIR
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
obm="$root/scripts/obm"
work=$1
failures=0 count=0 known_bugs=0
for scene in "$here"/bad_inputs/*.toml; do
  name=$(basename "$scene" .toml)
  mapfile -t expects < <(sed -n 's/^# expect: //p' "$scene")
  absent=$(sed -n 's/^# absent: //p' "$scene" | head -1)
  within=$(sed -n 's/^# within: //p' "$scene" | head -1)
  within=${within:-30}
  via=$(sed -n 's/^# via: //p' "$scene" | head -1)
  known=$(sed -n 's/^# known-bug: //p' "$scene" | head -1)
  count=$((count + 1))
  SECONDS=0
  if [[ $via == run ]]; then
    out=$( (ulimit -v 8388608; timeout 60 "$obm" run "$scene" --out "$work/$name" --run-id bad$count) 2>&1 | tail -n 1); status=${PIPESTATUS[0]}
  else
    out=$( (ulimit -v 8388608; timeout "$([[ -n $known ]] && echo 10 || echo 30)" "$obm" check "$scene") 2>&1); status=$?
  fi
  took=$SECONDS
  out=${out//"$scene"/SCENE}  # the expected text must not match the file's own name
  line=$out
  for expect in "${expects[@]}"; do line=$(grep -F -- "$expect" <<<"$line"); done
  line=$(head -1 <<<"$line")
  expect=$(printf '%s | ' "${expects[@]}"); expect=${expect% | }
  (( ${#expects[@]} > 0 )) || line=""
  if [[ -n $known ]]; then
    if (( status > 0 && status <= 125 )) && [[ -n $line ]]; then echo "  ok $name: FIXED, remove its known-bug line: ${line:0:160}"
    else echo "  KNOWN BUG $name (status $status, ${took} s): $known"; known_bugs=$((known_bugs + 1)); fi
  elif (( status == 0 )); then echo "  FAIL $name: accepted"; failures=$((failures + 1))
  elif (( status > 125 )); then echo "  FAIL $name: status $status (crash or timeout): $(tail -n 2 <<<"$out")"; failures=$((failures + 1))
  elif [[ -z $line ]]; then echo "  FAIL $name: expected '$expect', got: $(grep -v '^\s*$' <<<"$out" | tail -n 3)"; failures=$((failures + 1))
  elif [[ -n $absent ]] && grep -qF -- "$absent" <<<"$out"; then
    echo "  FAIL $name: the output holds '$absent': $(grep -F -- "$absent" <<<"$out" | head -1)"; failures=$((failures + 1))
  elif (( took > within )); then echo "  FAIL $name: took ${took} s (limit ${within} s)"; failures=$((failures + 1))
  else echo "  ok $name (status $status, ${took} s): ${line:0:160}"
  fi
done
if pgrep -f -- "$here/bad_inputs/" >/dev/null; then
  echo "  FAIL: processes left running:"; pgrep -af -- "$here/bad_inputs/"; failures=$((failures + 1))
fi
# A previous run's folder: a run into it is refused and leaves it as it was.
mkdir -p "$work/previous" && echo "results" >"$work/previous/history.csv"
before=$(cd "$work/previous" && ls -la --time-style=full-iso . | md5sum; md5sum history.csv)
out=$("$obm" run "$here/bad_inputs/$(ls "$here/bad_inputs" | grep -m1 _spacing_nan)" --out "$work/previous" 2>&1); status=$?
after=$(cd "$work/previous" && ls -la --time-style=full-iso . | md5sum; md5sum history.csv)
if (( status == 0 )) || [[ $before != "$after" ]] || ! grep -q "exists and is not empty" <<<"$out"; then
  echo "  FAIL previous_run_folder: status $status, folder changed: $([[ $before != "$after" ]] && echo yes || echo no): $out"
  failures=$((failures + 1))
else
  echo "  ok previous_run_folder: $out"
fi
(( failures == 0 )) || { echo "FAIL: $failures of $((count + 1)) bad inputs not refused as expected"; exit 1; }
echo "PASS: $((count - known_bugs)) of $count malformed scenes and meshes refused, each with its message ($known_bugs known bug(s) in solvers, listed above); a previous run's folder untouched"
