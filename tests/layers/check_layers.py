#!/usr/bin/python3
"""The include layers of docs/layers.toml, checked against the sources.

    check_layers.py ROOT            fails (exit 1) naming every include of a higher layer,
                                    of a higher part, and every source file in no layer
    check_layers.py ROOT --graph P  prints part P's include edges (file -> file)

A file may include headers of its own layer and of lower layers of its part,
and headers of lower parts; nothing above. Includes are resolved against the
part's include folders and the including file's folder; system and
third-party headers are not the project's and are skipped.
"""
import fnmatch
import glob
import os
import re
import sys
import tomllib

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
SOURCE_SUFFIXES = (".cpp", ".hpp", ".h")


def load(root):
    with open(os.path.join(root, "docs", "layers.toml"), "rb") as f:
        return tomllib.load(f)["part"]


def layer_of(parts, path):
    """(part index, layer index) of a repository-relative path, or None."""
    for p, part in enumerate(parts):
        for l, patterns in enumerate(part["layers"]):
            if any(fnmatch.fnmatch(path, pattern) for pattern in patterns):
                return p, l
    return None


def resolve(root, parts, including, name):
    """The repository-relative file `name` refers to, or None (not the project's)."""
    candidates = [os.path.join(os.path.dirname(including), name)]
    for part in parts:
        candidates += [os.path.join(folder, name) for folder in part.get("include", [])]
    for candidate in candidates:
        if os.path.isfile(os.path.join(root, candidate)):
            return os.path.normpath(candidate)
    return None


def sources(root, part):
    found = []
    for folder in part["folders"]:
        for path in glob.glob(os.path.join(root, folder, "**", "*"), recursive=True):
            if path.endswith(SOURCE_SUFFIXES):
                found.append(os.path.relpath(path, root))
    return sorted(found)


def edges(root, parts, part):
    for path in sources(root, part):
        with open(os.path.join(root, path), encoding="utf-8") as f:
            text = f.read()
        for name in INCLUDE.findall(text):
            target = resolve(root, parts, path, name)
            if target:
                yield path, target


def main():
    root = sys.argv[1]
    parts = load(root)
    if len(sys.argv) == 4 and sys.argv[2] == "--graph":
        part = next(p for p in parts if p["name"] == sys.argv[3])
        for a, b in edges(root, parts, part):
            print(f"{a} -> {b}")
        return 0
    problems = []
    checked = 0
    for part in parts:
        for path in sources(root, part):
            checked += 1
            if layer_of(parts, path) is None:
                problems.append(f"{path}: in no layer of docs/layers.toml (add it to the layer it belongs to)")
        for a, b in edges(root, parts, part):
            la, lb = layer_of(parts, a), layer_of(parts, b)
            if la is None or lb is None:
                continue
            part_a, part_b = parts[la[0]], parts[lb[0]]
            if la[0] == lb[0]:
                if lb[1] > la[1]:
                    problems.append(f"{a} (layer {la[1]}: {part_a['names'][la[1]]}) includes {b} "
                                    f"(layer {lb[1]}: {part_a['names'][lb[1]]}) of {part_a['name']}")
            elif part_b["rank"] >= part_a["rank"]:
                problems.append(f"{a} includes {b}: {part_b['name']} is not below {part_a['name']}")
    for problem in problems:
        print(problem)
    print(f"{checked} files in {len(parts)} parts: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
