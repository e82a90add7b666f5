#!/usr/bin/python3
"""docs/scene_keys.md, the reference of every scene key, made from what the
programs themselves read.

    scripts/scene_keys.py [--build DIR]           writes docs/scene_keys.md
    scripts/scene_keys.py [--build DIR] --check   fails (exit 1) when it is not what the code reads

Every key a program reads goes through obm::scene::Table, which notes its
kind, its default and its choices when OBM_SCENE_KEYS_FILE names a file (the
notes are written there at exit). This script runs each program's `check`
(no bus, nothing solved) on every scene of configs/ and tests/ and merges
the notes; a key another solver path would read is declared by the reader
of the path chosen ("(with solver = ...)"). A key added in code appears here
as soon as one of those scenes reaches it.
"""
import concurrent.futures
import glob
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(ROOT, "docs", "scene_keys.md")
# (program, its path in the build, the arguments after SCENE)
PROGRAMS = [
    ("coordinator", "coordinator/coordinator", []),
    ("pd_solver", "pd_solver/pd_solver", ["--role", "nonlocal"]),
    ("fe_solver", "fe_solver/fe_solver", ["--role", "local"]),
    ("fe_solver", "fe_solver/fe_solver", ["--role", "nonlocal"]),
]
SECTION_ORDER = ["scene", "material", "exact", "coordinator", "bus", "launcher", "pd", "fe", "participant"]


def scenes():
    found = sorted(glob.glob(os.path.join(ROOT, "configs", "*.toml")))
    found += sorted(glob.glob(os.path.join(ROOT, "tests", "**", "*.toml"), recursive=True))
    return found


def run_check(build, folder, job):
    """One program's check of one scene; the file of its notes (None if none)."""
    n, scene, program, binary, extra = job
    out = os.path.join(folder, f"{n}-{program}-{'-'.join(extra)}.tsv")
    env = dict(os.environ, OBM_SCENE_KEYS_FILE=out, OBM_LOG_LEVEL="error")
    try:
        subprocess.run([os.path.join(build, binary), "check", scene, *extra], env=env, cwd=folder,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
    except subprocess.TimeoutExpired:
        print(f"scene_keys: {program} check {scene} took more than 120 s; its keys are left out", file=sys.stderr)
    return (out, program) if os.path.exists(out) else None


def run_checks(build):
    notes = {}  # (table, key) -> dict
    jobs = [(n, scene, program, binary, extra) for n, scene in enumerate(scenes())
            for program, binary, extra in PROGRAMS]
    with tempfile.TemporaryDirectory() as folder:
        # Two at a time (the machines have two cores); merged in a fixed order.
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            results = list(pool.map(lambda job: run_check(build, folder, job), jobs))
        for result in results:
            if result:
                merge(notes, *result)
    return notes


def shortest(text):
    """A number as Python writes it shortest (1e-06, not 9.9999999999999995e-07)."""
    try:
        if any(c in text for c in ".eE") and not text.startswith(("'", '"', "[")):
            return repr(float(text))
    except ValueError:
        pass
    return text


def merge(notes, tsv, program):
    with open(tsv, encoding="utf-8") as f:
        for line in f:
            table, key, kind, optional, fallback, choices = line.rstrip("\n").split("\t")
            entry = notes.setdefault((table, key), dict(kind="", optional=False, fallback="", choices="",
                                                        programs=set()))
            if kind and (not entry["kind"] or entry["kind"].startswith("(")):
                entry["kind"] = kind
            entry["optional"] |= optional == "optional"
            if fallback:
                entry.setdefault("fallbacks", set()).add(shortest(fallback))
                # A default computed from the scene (a tolerance in units of h) differs between scenes.
                entry["fallback"] = (shortest(fallback) if len(entry["fallbacks"]) == 1
                                     else "(computed from the scene)")
            if len(choices) > len(entry["choices"]):
                entry["choices"] = choices
            if not kind.startswith("("):
                entry["programs"].add(program)


def section_rank(table):
    head = table.split(".")[0].split("[")[0]
    return (SECTION_ORDER.index(head) if head in SECTION_ORDER else len(SECTION_ORDER), table)


def page(notes):
    lines = ["# Scene keys", "",
             "Every key of every section, as the programs read it: made by `scripts/scene_keys.py` from the",
             "programs' own reads (each program's `check` on every scene of `configs/` and `tests/`), so it",
             "cannot drift from the code; CTest `docs.scene_keys` fails when it has. What the keys mean:",
             "`README.md` (shared sections), `pd_solver/README.md`, `fe_solver/README.md`, docs/design.md;",
             "how to write a scene: docs/scenes.md. `[x]` after a table name is one entry of an array of",
             "tables (`[[x]]`). A default of `''` is an empty string. \"no default\": the reader asks for the",
             "key where it needs it, and a scene without it is refused naming it (some are one of a set: the",
             "material's pairs, the box or the file of a mesh).", ""]
    tables = sorted({table for table, _ in notes}, key=section_rank)
    for table in tables:
        lines += [f"## `[{table}]`", "", "| key | kind | default | choices | read by |", "|---|---|---|---|---|"]
        for (t, key), e in sorted(notes.items()):
            if t != table:
                continue
            default = e["fallback"] if e["optional"] else "no default"
            if e["optional"] and not e["fallback"]:
                default = "no default" if "(required)" in e["kind"] else "(none)"
            choices = ", ".join(f"`{c}`" for c in e["choices"].split(", ")) if e["choices"] else ""
            programs = ", ".join(sorted(e["programs"])) or "—"
            lines.append(f"| `{key}` | {e['kind']} | {default.replace('|', '&#124;')} | {choices} | {programs} |")
        lines.append("")
    return "\n".join(lines)


def main():
    args = sys.argv[1:]
    build = os.environ.get("OBM_BUILD_DIR", os.path.join(ROOT, "build"))
    if "--build" in args:
        build = args[args.index("--build") + 1]
    text = page(run_checks(build))
    if "--check" in args:
        current = open(PAGE, encoding="utf-8").read() if os.path.exists(PAGE) else ""
        if current == text:
            print(f"scene_keys: {PAGE} lists what the code reads")
            return 0
        old, new = set(current.splitlines()), set(text.splitlines())
        for line in sorted(new - old):
            print(f"missing from the page: {line}")
        for line in sorted(old - new):
            print(f"no longer read:        {line}")
        print("scene_keys: docs/scene_keys.md is stale: run scripts/scene_keys.py and commit it")
        return 1
    with open(PAGE, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"scene_keys: wrote {PAGE} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
