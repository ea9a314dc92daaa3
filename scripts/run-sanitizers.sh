#!/usr/bin/env bash
# Sanitizer runs of the test suite, called by scripts/run-tests.sh:
#  1. AddressSanitizer + UndefinedBehaviorSanitizer (Clang, every UB check
#     fatal, except pointer-overflow: address wrap-around in pointer
#     arithmetic, whose checks on the unrolled query kernels made the build
#     take 1.8x as long; ASan still checks every access): fbsdf_tests on the
#     tests that are fast enough under ASan
#     (FBSDF_ASAN_TESTS: Catch2 test specs, each run as its own process, the
#     processes side by side), and the dispatch test: Clang's AVX2 copy of
#     the queries against its default copy, bit for bit (ctest builds that
#     test with GCC only).
#     Then tests/bits/query_bits.cpp built by Clang with the default flags
#     and with -mavx2 -mfma: the same bits (docs/api.md).
#  2. ThreadSanitizer: tests/test_threads.cpp alone (many threads querying one
#     table), compiled directly with -fsanitize=thread.
# Exits non-zero on any failure or sanitizer report.
#   FBSDF_ASAN_DIR      build folder of step 1 (default build-asan)
#   FBSDF_TSAN_DIR      build folder of step 2 (default build-tsan)
#   FBSDF_ASAN_TESTS    what step 1 runs: Catch2 test specs separated by '|',
#                       each one process (default below)
#   FBSDF_JOBS          build jobs (default 2)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

ASAN_DIR="${FBSDF_ASAN_DIR:-build-asan}"
TSAN_DIR="${FBSDF_TSAN_DIR:-build-tsan}"
# Fast tests that exercise the readers and the numerics; the chi-square and
# big-table tests run unsanitized under ctest (ASan makes them minutes long).
# Two processes side by side, 38 s and 48 s here (one took 78 s).
SPEC="${FBSDF_ASAN_TESTS:-[robust],[threads]|[hostile],[hard]~[chi2]~[big],[solver],[spline],[fourier],[eval],[format]~[shared],[f16]}"
JOBS="${FBSDF_JOBS:-2}"
CLANG="${FBSDF_CLANG:-clang++}"

if ! command -v "$CLANG" >/dev/null 2>&1; then
    echo "run-sanitizers: $CLANG not found (scripts/install-deps.sh installs clang)" >&2
    exit 1
fi

# The test files with a test the spec may select: those that mention one of
# its terms' first tags (or a term that is a test name). The others are not
# compiled into the ASan build. Nothing found: all files.
files=()
while IFS= read -r term; do
    [ -n "$term" ] || continue
    key=$(printf '%s' "$term" | sed -E 's/^(\[[^]]*\]).*/\1/')
    for f in tests/test_*.cpp; do
        if grep -qF -- "$key" "$f"; then
            files+=("$(basename "$f")")
        fi
    done
done < <(printf '%s\n' "$SPEC" | tr ',|' '\n\n')
test_files=$(printf '%s\n' "${files[@]+"${files[@]}"}" | sort -u | paste -sd';' -)

status=0
start=$(date +%s)

# 1. ASan + UBSan.
mkdir -p "$ASAN_DIR"
cmake -S . -B "$ASAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_COMPILER="$CLANG" \
    -DFBSDF_SANITIZERS="address,undefined" \
    -DCMAKE_CXX_FLAGS="-fno-sanitize-recover=all -fno-sanitize=pointer-overflow -g1" \
    -DFBSDF_BUILD_TESTS=ON -DFBSDF_BUILD_TOOLS=OFF -DFBSDF_TEST_FILES="$test_files" \
    -DFBSDF_BUILD_EXAMPLES=OFF -DFBSDF_BUILD_BENCH=OFF >"$ASAN_DIR/configure.log" 2>&1 ||
    { cat "$ASAN_DIR/configure.log"; exit 1; }
# (The fbsdf tool is not built: none of these tests runs it; test_tool.cpp
# runs under ctest.)
cmake --build "$ASAN_DIR" --target fbsdf_tests fbsdf_dispatch_tests -j"$JOBS"
built=$(date +%s)
echo "run-sanitizers: ASan+UBSan build took $((built - start)) s (${test_files:-all test files})"
# Step 2's build, one compile, in the background while step 1's runs leave a
# core idle (the two shards end apart, the dispatch test runs alone).
tsan_build() {
    mkdir -p "$TSAN_DIR/output"
    # Catch2 and the main are single-threaded: compiled quickly without
    # instrumentation.
    for f in main catch_main; do
        if [ ! -f "$TSAN_DIR/$f.o" ] || [ "tests/$f.cpp" -nt "$TSAN_DIR/$f.o" ]; then
            "$CLANG" -std=c++17 -O0 -c "tests/$f.cpp" -o "$TSAN_DIR/$f.o"
        fi
    done
    "$CLANG" -std=c++17 -O1 -g -fsanitize=thread -fno-omit-frame-pointer \
        -Iinclude -DFBSDF_TEST_OUTPUT_DIR="\"$(cd "$TSAN_DIR/output" && pwd)\"" \
        "$TSAN_DIR/main.o" "$TSAN_DIR/catch_main.o" tests/test_threads.cpp \
        -o "$TSAN_DIR/threads_tsan" -pthread
}
mkdir -p "$TSAN_DIR"
tsan_build >"$TSAN_DIR/build.log" 2>&1 &
tsan_pid=$!
# asan_run NAME LOG SKIP -- CMD...: CMD in $ASAN_DIR/tests with every ASan and
# UBSan report fatal; exit code SKIP (0: none) counts as skipped, not failed.
# Returns 1 on failure.
asan_run() {
    local name=$1 log=$ASAN_DIR/$2 skip=$3 t0 rc=0
    shift 4
    t0=$(date +%s)
    (
        cd "$ASAN_DIR/tests"
        ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1" \
            UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
            "$@"
    ) >"$log" 2>&1 || rc=$?
    tail -4 "$log"
    echo "run-sanitizers: ASan+UBSan $name exit $rc in $(($(date +%s) - t0)) s"
    if [ "$rc" -ne 0 ] && { [ "$skip" -eq 0 ] || [ "$rc" -ne "$skip" ]; }; then
        echo "run-sanitizers: ASan+UBSan $name FAILED; first report lines of $log:" >&2
        grep -n -m5 -A30 -E 'ERROR: AddressSanitizer|runtime error|FAILED' "$log" >&2 || true
        return 1
    fi
}
# One process per '|'-separated spec, side by side (a spec that matches no
# test fails: --warn NoTests).
IFS='|' read -r -a shards <<<"$SPEC"
pids=()
for i in "${!shards[@]}"; do
    asan_run "fbsdf_tests \"${shards[$i]}\"" "asan-tests-$i.log" 0 -- \
        ./fbsdf_tests "${shards[$i]}" --order lex --warn NoTests &
    pids+=($!)
done
for pid in "${pids[@]}"; do
    wait "$pid" || status=1
done
asan_run "fbsdf_dispatch_tests (77: no AVX2 copy or CPU)" asan-dispatch.log 77 -- \
    ./fbsdf_dispatch_tests || status=1
# The same bits whatever the flags, built with Clang (ctest builds
# fma_build_same_bits with the project's compiler): the default flags against
# -mavx2 -mfma, no sanitizer; 77: the CPU has no AVX2 + FMA.
mkdir -p "$ASAN_DIR/bits"
rm -f "$ASAN_DIR/bits/query_bits" "$ASAN_DIR/bits/query_bits_fma"
"$CLANG" -std=c++17 -O2 -DFBSDF_NO_DISPATCH -Iinclude tests/bits/query_bits.cpp \
    -o "$ASAN_DIR/bits/query_bits" &
b1=$!
"$CLANG" -std=c++17 -O2 -mavx2 -mfma -mf16c -Iinclude tests/bits/query_bits.cpp \
    -o "$ASAN_DIR/bits/query_bits_fma" &
b2=$!
rc=0
if wait "$b1" && wait "$b2"; then
    "$ASAN_DIR/bits/query_bits" --compare "$ASAN_DIR/bits/query_bits_fma" || rc=$?
else
    rc=1
fi
if [ "$rc" -ne 0 ] && [ "$rc" -ne 77 ]; then
    echo "run-sanitizers: Clang's default and -mavx2 -mfma builds give different bits" >&2
    status=1
fi
ran=$(date +%s)

# 2. TSan on the threads test alone (built in the background during step
# 1's runs, above).
tsan_rc=0
wait "$tsan_pid" || tsan_rc=$?
tbuilt=$(date +%s)
if [ "$tsan_rc" -ne 0 ]; then
    cat "$TSAN_DIR/build.log" >&2
    echo "run-sanitizers: TSan build FAILED" >&2
    exit 1
fi
rc=0
TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1" \
    "$TSAN_DIR/threads_tsan" "[threads]" >"$TSAN_DIR/tsan.log" 2>&1 || rc=$?
tail -3 "$TSAN_DIR/tsan.log"
tran=$(date +%s)
echo "run-sanitizers: TSan threads test exit $rc (build done $((tbuilt - ran)) s after step 1, run $((tran - tbuilt)) s)"
if [ "$rc" -ne 0 ]; then
    echo "run-sanitizers: TSan run FAILED; see $TSAN_DIR/tsan.log:" >&2
    grep -n -m3 -A30 -E 'WARNING: ThreadSanitizer|FAILED' "$TSAN_DIR/tsan.log" >&2 || true
    status=1
fi
echo "run-sanitizers: total $((tran - start)) s"
exit "$status"
