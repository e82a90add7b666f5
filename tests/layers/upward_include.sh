#!/usr/bin/env bash
# check_layers.py on a tree of three files: low.hpp includes high.hpp (a
# higher layer), and stray.cpp is in no layer. Both must be named.
set -uo pipefail
checker=$1
tree=$(mktemp -d)
trap 'rm -rf -- "$tree"' EXIT
mkdir -p "$tree/docs" "$tree/part"
cat >"$tree/docs/layers.toml" <<'TOML'
[[part]]
name = "part"
rank = 0
folders = ["part"]
include = ["part"]
names = ["low", "high"]
layers = [["part/low.hpp"], ["part/high.hpp"]]
TOML
printf '#pragma once\n#include "high.hpp"\n' >"$tree/part/low.hpp"
printf '#pragma once\n#include "low.hpp"\n' >"$tree/part/high.hpp"
printf '#include "low.hpp"\n' >"$tree/part/stray.cpp"
out=$(/usr/bin/python3 "$checker" "$tree") && { echo "FAIL: the check passed: $out"; exit 1; }
echo "$out"
grep -qF "part/low.hpp (layer 0: low) includes part/high.hpp (layer 1: high) of part" <<<"$out" \
  || { echo "FAIL: the upward include is not named"; exit 1; }
grep -qF "part/stray.cpp: in no layer" <<<"$out" || { echo "FAIL: the file in no layer is not named"; exit 1; }
grep -q "high.hpp (layer 1" <<<"$(grep "^part/high.hpp" <<<"$out")" && { echo "FAIL: a downward include was refused"; exit 1; }
echo "PASS: an upward include and a file in no layer are named"
