#!/usr/bin/env bash
# Install what is missing, build everything, run every test with ctest, then
# the Python package's tests (scripts/run-python-tests.sh: a fresh venv and
# pip install ., made in the background while the C++ builds, then pytest)
# beside the sanitizer runs (scripts/run-sanitizers.sh: ASan+UBSan suite, TSan
# threads test; their log is shown when they end), then the bounded fuzzing
# runs (scripts/run-fuzz.sh).
# Exits non-zero if any of them fails. Same environment knobs as scripts/build.sh;
#   FBSDF_SKIP_PYTHON=1      skip the Python package's tests
#   FBSDF_SKIP_SANITIZERS=1  skip the sanitizer runs
#   FBSDF_SKIP_FUZZ=1        skip the fuzzing runs
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/install-deps.sh

# The Python package's venv, downloads and build run in the background while
# the C++ builds and its tests run (most of it waits on the network, and it
# fills the cores the build's last long compiles leave idle).
BUILD_DIR="${FBSDF_BUILD_DIR:-build}"
py_pid=""
if [ "${FBSDF_SKIP_PYTHON:-0}" != 1 ]; then
    mkdir -p "$BUILD_DIR"
    bash scripts/run-python-tests.sh --prepare >"$BUILD_DIR/python-prepare.log" 2>&1 &
    py_pid=$!
fi

if ! bash scripts/build.sh; then
    [ -z "$py_pid" ] || kill "$py_pid" 2>/dev/null || true
    exit 1
fi

status=0
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"${FBSDF_JOBS:-2}" || status=$?

# The sanitizer runs start now, their output in a log shown when they end:
# the Python tests run in one process, and the sanitizer build takes the
# core they leave.
san_pid=""
san_log="$BUILD_DIR/sanitizers.log"
san_t0=$(date +%s)
if [ "${FBSDF_SKIP_SANITIZERS:-0}" != 1 ]; then
    bash scripts/run-sanitizers.sh >"$san_log" 2>&1 &
    san_pid=$!
fi
if [ -n "$py_pid" ]; then
    t0=$(date +%s)
    py_ok=1
    wait "$py_pid" || py_ok=0
    cat "$BUILD_DIR/python-prepare.log"
    if [ "$py_ok" = 1 ]; then
        FBSDF_PY_PREPARED=1 bash scripts/run-python-tests.sh || status=1
    else
        echo "run-tests: the Python package's venv or build failed (above)" >&2
        status=1
    fi
    echo "run-tests: Python tests took $(($(date +%s) - t0)) s after the C++ tests"
fi
if [ -n "$san_pid" ]; then
    san_ok=1
    wait "$san_pid" || san_ok=0
    cat "$san_log"
    [ "$san_ok" = 1 ] || status=1
    echo "run-tests: sanitizer runs took $(($(date +%s) - san_t0)) s (beside the Python tests)"
fi
if [ "${FBSDF_SKIP_FUZZ:-0}" != 1 ]; then
    t0=$(date +%s)
    bash scripts/run-fuzz.sh || status=1
    echo "run-tests: fuzzing runs took $(($(date +%s) - t0)) s"
fi
exit "$status"
