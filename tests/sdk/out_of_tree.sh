#!/usr/bin/env bash
# The participant SDK as a solver author gets it: `cmake --install` of this
# build tree into a fresh prefix, then tests/sdk/example_participant (a copy,
# so nothing of this tree is within reach) configured with CMAKE_PREFIX_PATH
# = that prefix and nothing else, built, and run: `check` on its scene, a
# wrong key refused, and a coupled run of two instances with the coordinator
# that must reach the closed-form optimum. Also: every SDK header installed
# and compiling on its own, no path into the source or build tree in the
# installed files, and the pkg-config file usable.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/../case_lib.sh" sdk

prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >"$work/install.log" 2>&1 || fail "cmake --install: $(tail -n 3 "$work/install.log")"

# The headers a participant may include: all of protocol/include/obm, no more.
expected=$(cd "$root/protocol/include" && find obm -name '*.hpp' | sort)
installed=$(cd "$prefix/include" && find obm -type f | sort)
[[ $installed == "$expected" ]] || fail "installed headers differ from protocol/include/obm: $(diff <(echo "$expected") <(echo "$installed") | grep '^[<>]' | tr '\n' ' ')"
[[ -f $prefix/share/obm/obm_messages.lcm ]] || fail "the LCM schema is not installed in share/obm"
if leaks=$(grep -rlIF -e "$root" -e "$build" "$prefix"); then
  fail "installed files name the source or build tree: $leaks"
fi

configure() {  # SOURCE BINARY: against the prefix only
  cmake -S "$1" -B "$2" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON -DCMAKE_CXX_FLAGS="-Wall -Wextra" \
    ${OBM_CXX_COMPILER:+-DCMAKE_CXX_COMPILER="$OBM_CXX_COMPILER"} \
    ${OBM_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER="$OBM_CXX_COMPILER_LAUNCHER"} >"$2.log" 2>&1 \
    && cmake --build "$2" -j2 >>"$2.log" 2>&1
}

cp -r "$here/example_participant" "$work/example"
configure "$work/example" "$work/example-build" || fail "example participant: $(grep -m3 -E 'Error|error' "$work/example-build.log")"
bin=$work/example-build/spring_chain
grep -q "obm_DIR:PATH=$prefix/" "$work/example-build/CMakeCache.txt" || fail "obm was not found in the prefix: $(grep obm_DIR "$work/example-build/CMakeCache.txt")"
echo "example participant built against $prefix"

# Every installed header compiles on its own (it includes what it uses).
# A header for participants built with MPI (it includes <mpi.h>) compiles
# with MPI's flags, as in such a participant; where MPI is not installed it
# cannot, and the test says it skipped it.
mkdir -p "$work/headers"
sources=() mpi_sources=()
for header in $installed; do
  name=$(basename "$header" .hpp)
  echo "#include <$header>" >"$work/headers/$name.cpp"
  if grep -q '^#include <mpi.h>' "$prefix/include/$header"; then mpi_sources+=("$name.cpp"); else sources+=("$name.cpp"); fi
done
cat >"$work/headers/CMakeLists.txt" <<EOF
cmake_minimum_required(VERSION 3.25)
project(obm_headers LANGUAGES CXX)
find_package(obm 0.1 REQUIRED)
add_library(headers STATIC ${sources[*]})
target_link_libraries(headers PRIVATE obm::protocol obm::common)
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  add_library(mpi_headers STATIC ${mpi_sources[*]})
  target_link_libraries(mpi_headers PRIVATE obm::protocol obm::common MPI::MPI_CXX)
  message(STATUS "compiled with MPI: ${mpi_sources[*]}")
else()
  message(STATUS "MPI not found, skipped (they need <mpi.h>): ${mpi_sources[*]}")
endif()
EOF
configure "$work/headers" "$work/headers-build" || fail "an installed header does not compile on its own: $(grep -m3 'error' "$work/headers-build.log")"
echo "headers: ${#sources[@]} compiled on their own; $(grep -o 'compiled with MPI: .*\|MPI not found, skipped.*' "$work/headers-build.log")"

# check: no bus; a valid scene passes for both roles, a wrong key is refused.
scene=$work/example/spring_chain.toml
for role in nonlocal local; do
  "$bin" check "$scene" --role $role >"$work/check.log" 2>&1 || fail "check --role $role: $(cat "$work/check.log")"
  grep -q "scene is valid" "$work/check.log" || fail "check --role $role said: $(cat "$work/check.log")"
done
sed 's/^cells =/cels =/' "$scene" >"$work/typo.toml"
"$bin" check "$work/typo.toml" --role local >"$work/typo.log" 2>&1 && fail "a scene with participant.cels passed check"
grep -q "typo.toml:[0-9]*: participant.cels: unknown key" "$work/typo.log" || fail "the error does not name file, line and key: $(cat "$work/typo.log")"
echo "check: valid scene accepted; wrong key refused: $(tail -n 1 "$work/typo.log")"

# pkg-config: the same program built with the flags of obm.pc alone.
pc_dir=$(dirname "$(find "$prefix" -name obm.pc)")
flags=$(PKG_CONFIG_PATH=$pc_dir pkg-config --cflags --libs obm) || fail "pkg-config obm failed"
${OBM_CXX_COMPILER:-c++} -std=c++20 -O1 "$work/example/main.cpp" -o "$work/spring_chain_pc" $flags >"$work/pc.log" 2>&1 \
  || fail "build with pkg-config flags ($flags): $(grep -m3 error "$work/pc.log")"
"$work/spring_chain_pc" check "$scene" --role nonlocal >/dev/null || fail "the pkg-config build does not run check"
echo "pkg-config: $flags"

# Coupled: the installed SDK's participant on both sides, the coordinator of
# this build tree, on a private bus.
run "$scene" "$work/out" --run-id sdk1 --nonlocal-bin "$bin" --local-bin "$bin" \
  || fail "coupled run failed: $(tail -n 3 "$work/out.console")"
no_orphans sdk1
python3 - "$scene" "$work/out/controls.txt" <<'PY' || fail "the coupled run did not reach the whole bar's solution"
import sys, tomllib
bar = tomllib.load(open(sys.argv[1], "rb"))["participant"]
EA, b, U = bar["stiffness"], bar["load"], bar["end_displacement"]
u = lambda x: [U[c] * x + b[c] * x * (1 - x) / (2 * EA) for c in range(3)]
start, end = bar["overlap"]
exact = u(end) + u(start)  # nonlocal controls u(end), then local u(start)
lines = [l for l in open(sys.argv[2]) if not l.startswith("#")]
found = [float(v) for v in lines[1:]]
assert int(lines[0]) == len(exact), f"{lines[0].strip()} controls, expected {len(exact)}"
error = max(abs(f - e) for f, e in zip(found, exact)) / max(abs(e) for e in exact)
print(f"coupled controls against u(x) = U x + b x (1 - x) / (2 EA): relative error {error:.2e}")
sys.exit(0 if error <= 1e-8 else 1)
PY
[[ -s $work/out/spring_chain_nonlocal.csv && -s $work/out/spring_chain_local.csv ]] || fail "finalize wrote no field"
pass "installed SDK: example participant built from the prefix alone, checked, coupled to the optimum"
