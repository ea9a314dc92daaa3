#!/usr/bin/env bash
# Times an older revision's fbsdf_bench against this tree's, runs
# alternating (old new, then new old), for revisions that bench-ab.sh cannot
# compile side by side (their API differs). Every round runs both programs
# once (--runs 1) per table and call, back to back on the same queries;
# prints per table and call the median ns of each side and the median of the
# per-round ratios new / old, the new side also with BSDF(table,
# Density::fourier) against the old default.
#   bash scripts/bench-against.sh REV [ROUNDS] [-- fbsdf_bench options]
# ROUNDS defaults to 10; the options default to --table
# ../shared/data/roughgold_alpha_0.2.bsdf --types f32 --streams incoherent
# --threads 1 --no-plain --queries 200000. Environment:
#   FBSDF_AGAINST_DIR  build folder of the old revision (default build-against)
#   FBSDF_BUILD_DIR    this tree's build folder (default build)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
usage() {
    sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}
[ $# -ge 1 ] || usage
REV=$1
shift
ROUNDS=10
if [ $# -ge 1 ] && [ "$1" != "--" ]; then
    ROUNDS=$1
    shift
fi
[ $# -eq 0 ] || { [ "$1" = "--" ] && shift; } || usage
git -C "$ROOT" rev-parse --verify --quiet "$REV^{commit}" >/dev/null ||
    { echo "bench-against: no revision '$REV'" >&2; exit 2; }

OLD="${FBSDF_AGAINST_DIR:-build-against}"
[[ "$OLD" == /* ]] || OLD="$ROOT/$OLD"
NEW="${FBSDF_BUILD_DIR:-build}"
[[ "$NEW" == /* ]] || NEW="$ROOT/$NEW"

# The old revision's sources, built with only its benchmarks.
rm -rf "$OLD/src"
mkdir -p "$OLD/src"
git -C "$ROOT" archive "$REV" | tar -x -C "$OLD/src"
cmake -S "$OLD/src" -B "$OLD/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DFBSDF_BUILD_TESTS=OFF -DFBSDF_BUILD_EXAMPLES=OFF -DFBSDF_BUILD_TOOLS=OFF \
    -DFBSDF_BUILD_BENCH=ON >/dev/null
cmake --build "$OLD/build" --target fbsdf_bench >/dev/null
[ -f "$NEW/build.ninja" ] || [ -f "$NEW/Makefile" ] ||
    cmake -S "$ROOT" -B "$NEW" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$NEW" --target fbsdf_bench >/dev/null

args=("$@")
if [ ${#args[@]} -eq 0 ]; then
    args=(--table "${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}/roughgold_alpha_0.2.bsdf"
          --types f32 --streams incoherent --threads 1 --no-plain --queries 200000)
fi
# The tables and calls are taken one at a time (both sides of a pair then run
# within a second or two of each other); the other options go to every run.
tables=()
calls=(eval pdf eval_pdf sample)
rest=()
for ((k = 0; k < ${#args[@]}; ++k)); do
    case "${args[k]}" in
    --table) tables+=("${args[k + 1]}"); k=$((k + 1)) ;;
    --calls) IFS=, read -r -a calls <<<"${args[k + 1]}"; k=$((k + 1)) ;;
    *) rest+=("${args[k]}") ;;
    esac
done
[ ${#tables[@]} -gt 0 ] || tables=("${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}/roughgold_alpha_0.2.bsdf")
echo "# old = $REV ($(git -C "$ROOT" rev-parse --short "$REV")), new = this tree" \
     "($(git -C "$ROOT" rev-parse --short HEAD)$(git -C "$ROOT" diff --quiet HEAD -- include || echo '+changes')), $ROUNDS rounds, load $(cut -d' ' -f1-3 /proc/loadavg)"
out=$(mktemp)
trap 'rm -f "$out"' EXIT
for ((i = 0; i < ROUNDS; ++i)); do
    if ((i % 2 == 0)); then order="old new"; else order="new old"; fi
    for t in "${tables[@]}"; do
        for c in "${calls[@]}"; do
            for side in $order; do
                if [ "$side" = old ]; then
                    "$OLD/build/bench/fbsdf_bench" --table "$t" --calls "$c" "${rest[@]}" --runs 1
                else
                    "$NEW/bench/fbsdf_bench" --table "$t" --calls "$c" "${rest[@]}" --runs 1 \
                        --fourier
                fi | grep '^BENCH' | sed "s/^/$i $side /" >>"$out"
            done
        done
    done
done
# Lines "round side BENCH table call/type/stream impl threads ns".
awk '
function median(list,    n, a, k, j, t) {
    n = split(list, a, " ")
    for (k = 2; k <= n; ++k)
        for (j = k; j > 1 && a[j - 1] + 0 > a[j] + 0; --j) { t = a[j]; a[j] = a[j - 1]; a[j - 1] = t }
    return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2
}
{
    key = $4 " " $5 " " $7 "thr"
    ns[$2 " " $6 " " key " " $1] = $8
    if (!(key in seen)) { seen[key] = 1; keys[++nk] = key }
    rounds[$1] = 1
}
END {
    print "# table call threads: old ns, new ns, median new/old; new fourier ns, median fourier/old"
    for (k = 1; k <= nk; ++k) {
        key = keys[k]; lo = ln = lr = lf = lq = ""
        for (r in rounds) {
            o = ns["old library " key " " r]; n = ns["new library " key " " r]
            f = ns["new fourier " key " " r]
            if (o == "" || n == "") continue
            lo = lo " " o; ln = ln " " n; lr = lr " " n / o
            if (f != "") { lf = lf " " f; lq = lq " " f / o }
        }
        if (lo == "") continue
        printf "AGAINST %s %.1f %.1f %.3f", key, median(lo), median(ln), median(lr)
        if (lf != "") printf " %.1f %.3f", median(lf), median(lq)
        printf "\n"
    }
}' "$out"
