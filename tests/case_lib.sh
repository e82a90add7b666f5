# Shared by the integration-test drivers (tests/*/..._cases.sh): paths, a
# scratch folder, verdicts, and helpers to edit and run scenes through
# scripts/obm. Source it as: source "$here/../case_lib.sh" PREFIX
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${OBM_BUILD_DIR:-$root/build}
export OBM_BUILD_DIR=$build
obm="$root/scripts/obm"
optimum="$build/tests/participants/affine_optimum"
work=$(mktemp -d "/tmp/obm-${1:-tests}-XXXXXX")
trap '[[ -n ${KEEP:-} ]] || rm -rf "$work"' EXIT

fail() { echo "FAIL: $*"; exit 1; }
pass() { echo "PASS: $*"; exit 0; }

# make_scene NAME 'section|key = value' ...: tests/framework/affine.toml with
# edits (a key is replaced in its section, or the section is added), in $work.
make_scene() {
  local name=$1; shift
  python3 - "$root/tests/framework/affine.toml" "$work/$name.toml" "$@" <<'PY'
import sys, re
src, dst, *edits = sys.argv[1:]
text = open(src).read()
for edit in edits:
    section, line = edit.split("|", 1)
    key = line.split("=")[0].strip()
    pattern = re.compile(r"(^\[" + re.escape(section) + r"\]\n(?:(?!\[).*\n)*)", re.M)
    m = pattern.search(text)
    if m is None:
        text += f"\n[{section}]\n{line}\n"
        continue
    block = re.sub(r"^" + re.escape(key) + r"\s*=.*\n", "", m.group(1), flags=re.M)
    text = text[:m.start()] + block.rstrip("\n") + "\n" + line + "\n\n" + text[m.end():]
open(dst, "w").write(text)
PY
  echo "$work/$name.toml"
}

run() {  # run SCENE OUTDIR [obm options] -> exit status of obm; console in OUTDIR.console
  local scene=$1 out=$2; shift 2
  timeout 150 "$obm" run "$scene" --out "$out" "$@" >"$out.console" 2>&1
}

no_orphans() {  # no process may still carry the run id
  sleep 0.5
  if pgrep -f -- "--run-id $1" >/dev/null; then
    pgrep -af -- "--run-id $1"
    fail "processes of run $1 are still running"
  fi
}

last_line() { tail -n 1 "$1.console"; }

wait_for_history() {  # OUTDIR ROWS: until OUTDIR/history.csv has more than ROWS lines, at most 10 s
  for _ in $(seq 200); do
    [[ -f $1/history.csv ]] && (( $(wc -l <"$1/history.csv") > $2 )) && return 0
    sleep 0.05
  done
}

check_optimum() {  # SCENE OUTDIR TOLERANCE: controls.txt against the closed form
  "$optimum" "$1" "$2/controls.txt" "$3" || fail "optimum not reached"
}
