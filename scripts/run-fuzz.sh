#!/usr/bin/env bash
# Build the libFuzzer targets (fuzz/fuzz_*.cpp, Clang, ASan + UBSan) and run
# each for a bounded time (side by side, FBSDF_JOBS at a time) from the
# committed seed corpus (fuzz/corpus/NAME/, copied so the committed seeds stay
# as they are). Exits non-zero if any target finds a crash, leak, sanitizer
# report or timeout; the reproducer is left in ${FBSDF_FUZZ_DIR}/artifacts/.
#   FBSDF_FUZZ_SECONDS  run time per target (default 45)
#   FBSDF_FUZZ_DIR      build and work folder (default build-fuzz)
#   FBSDF_JOBS          build jobs (default 2)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

SECONDS_PER_TARGET="${FBSDF_FUZZ_SECONDS:-45}"
DIR="${FBSDF_FUZZ_DIR:-build-fuzz}"
JOBS="${FBSDF_JOBS:-2}"
CXX_CLANG="${FBSDF_CLANG:-clang++}"

if ! command -v "$CXX_CLANG" >/dev/null 2>&1; then
    echo "run-fuzz: $CXX_CLANG not found (scripts/install-deps.sh installs clang)" >&2
    exit 1
fi

mkdir -p "$DIR"
cmake -S . -B "$DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER="$CXX_CLANG" \
    -DFBSDF_BUILD_FUZZ=ON -DFBSDF_BUILD_TESTS=OFF -DFBSDF_BUILD_TOOLS=OFF \
    -DFBSDF_BUILD_EXAMPLES=OFF -DFBSDF_BUILD_BENCH=OFF -DFBSDF_INSTALL=OFF >"$DIR/configure.log" 2>&1 ||
    { cat "$DIR/configure.log"; exit 1; }

targets=()
for src in fuzz/fuzz_*.cpp; do
    targets+=("$(basename "$src" .cpp)")
done
cmake --build "$DIR" --target "${targets[@]}" -j"$JOBS"

status=0
mkdir -p "$DIR/artifacts"
# fuzz_one TARGET: one libFuzzer run (one process, single-threaded); returns 1
# on a finding.
fuzz_one() {
    local t=$1 name=${1#fuzz_} seeds work log rc=0 runs cov
    seeds="fuzz/corpus/$name"
    work="$DIR/corpus/$name"
    mkdir -p "$work"
    if [ -d "$seeds" ]; then
        cp -n "$seeds"/* "$work"/ 2>/dev/null || true
    fi
    local dict=()
    if [ -f "fuzz/$name.dict" ]; then
        dict=("-dict=fuzz/$name.dict")
    fi
    echo "run-fuzz: $t for ${SECONDS_PER_TARGET} s from $(ls "$work" | wc -l) inputs"
    log="$DIR/$t.log"
    ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1" \
        "$DIR/fuzz/$t" "$work" "${dict[@]}" -max_total_time="$SECONDS_PER_TARGET" \
        -max_len=16384 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$DIR/artifacts/$t-" >"$log" 2>&1 || rc=$?
    runs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || echo "?")
    cov=$(grep -Eo 'cov: [0-9]+' "$log" | tail -1 || true)
    echo "run-fuzz: $t: $runs executions, $cov, corpus $(ls "$work" | wc -l) inputs, exit $rc"
    if [ "$rc" -ne 0 ]; then
        echo "run-fuzz: $t FAILED; last lines of $log:" >&2
        tail -40 "$log" >&2
        return 1
    fi
}
# The targets side by side, FBSDF_JOBS at a time: each still runs its full
# time, the step takes about SECONDS_PER_TARGET instead of the sum.
pids=()
for t in "${targets[@]}"; do
    if [ "${#pids[@]}" -ge "$JOBS" ]; then
        wait "${pids[0]}" || status=1
        pids=("${pids[@]:1}")
    fi
    fuzz_one "$t" &
    pids+=($!)
done
for pid in "${pids[@]}"; do
    wait "$pid" || status=1
done
exit "$status"
