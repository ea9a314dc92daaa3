#!/usr/bin/env bash
# Times two revisions of the library side by side in one process
# (bench/fbsdf_ab.cpp): the headers of REV_A and REV_B (git revisions, or
# "worktree" for the include/ folder as it is now) are each compiled into one
# copy, and every round runs the same queries through both. A revision from
# before fbsdf::Density (b5dcfce and older) runs its own default path.
#   bash scripts/bench-ab.sh REV_A [REV_B] [-- fbsdf_ab options]
# REV_B defaults to worktree; without --table the options default to
# --table ../shared/data/roughgold_alpha_0.2.bsdf. Prints fbsdf_ab's AB lines
# (docs/bench.md). Environment:
#   FBSDF_AB_DIR       build folder (default build-ab)
#   CXX                compiler (default g++)
#   FBSDF_AB_CXXFLAGS  flags (default -O3 -DNDEBUG, as a Release build)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
usage() {
    sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}
[ $# -ge 1 ] || usage
REV_A=$1
shift
REV_B=worktree
if [ $# -ge 1 ] && [ "$1" != "--" ]; then
    REV_B=$1
    shift
fi
[ $# -eq 0 ] || { [ "$1" = "--" ] && shift; } || usage

DIR="${FBSDF_AB_DIR:-build-ab}"
[[ "$DIR" == /* ]] || DIR="$ROOT/$DIR"
CXX="${CXX:-g++}"
read -r -a FLAGS <<<"${FBSDF_AB_CXXFLAGS:--O3 -DNDEBUG}"
mkdir -p "$DIR"

# The include/ folder of a revision in $DIR/<copy>/include.
headers() {
    local rev=$1 out=$DIR/$2
    rm -rf "$out"
    mkdir -p "$out"
    if [ "$rev" = worktree ]; then
        cp -r "$ROOT/include" "$out/"
    else
        git -C "$ROOT" rev-parse --verify --quiet "$rev^{commit}" >/dev/null ||
            { echo "bench-ab: no revision '$rev'" >&2; exit 2; }
        git -C "$ROOT" archive "$rev" include | tar -x -C "$out"
    fi
}
headers "$REV_A" a
headers "$REV_B" b

pids=()
for c in a b; do
    # Headers without fbsdf::Density (b5dcfce and older): their default
    # BSDF(table) is the Fourier density (bench/ab_copy.cpp).
    old_api=()
    if ! grep -q "enum class Density" "$DIR/$c/include/fourierbsdf/bsdf.hpp"; then
        old_api=(-DFBSDF_AB_OLD_API)
        echo "# copy $c: headers from before fbsdf::Density, its default is the Fourier density"
    fi
    "$CXX" -std=c++17 "${FLAGS[@]}" "${old_api[@]+"${old_api[@]}"}" -DFBSDF_AB_COPY=$c \
        -I"$DIR/$c/include" -c "$ROOT/bench/ab_copy.cpp" -o "$DIR/copy_$c.o" &
    pids+=($!)
done
"$CXX" -std=c++17 "${FLAGS[@]}" -c "$ROOT/bench/fbsdf_ab.cpp" -o "$DIR/driver.o"
for p in "${pids[@]}"; do
    wait "$p"
done
"$CXX" "$DIR/copy_a.o" "$DIR/copy_b.o" "$DIR/driver.o" -o "$DIR/fbsdf_ab" -pthread
echo "# a = $REV_A ($(git -C "$ROOT" rev-parse --short "$REV_A" 2>/dev/null || echo worktree)), b = $REV_B"

args=("$@")
if ! printf '%s\n' "${args[@]+"${args[@]}"}" | grep -qx -- --table; then
    args+=(--table "${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}/roughgold_alpha_0.2.bsdf")
fi
exec "$DIR/fbsdf_ab" "${args[@]}"
