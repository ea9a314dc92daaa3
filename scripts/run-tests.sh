#!/usr/bin/env bash
# Install what is missing, build everything, run every test with ctest, then
# the Python package's tests (scripts/run-python-tests.sh: a fresh venv,
# pip install ., pytest), the sanitizer runs (scripts/run-sanitizers.sh: ASan+UBSan
# suite, TSan threads test) and the bounded fuzzing runs (scripts/run-fuzz.sh).
# Exits non-zero if any of them fails. Same environment knobs as scripts/build.sh;
#   FBSDF_SKIP_PYTHON=1      skip the Python package's tests
#   FBSDF_SKIP_SANITIZERS=1  skip the sanitizer runs
#   FBSDF_SKIP_FUZZ=1        skip the fuzzing runs
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/install-deps.sh
bash scripts/build.sh

status=0
ctest --test-dir "${FBSDF_BUILD_DIR:-build}" --output-on-failure -j"${FBSDF_JOBS:-2}" || status=$?

if [ "${FBSDF_SKIP_PYTHON:-0}" != 1 ]; then
    t0=$(date +%s)
    bash scripts/run-python-tests.sh || status=1
    echo "run-tests: Python tests took $(($(date +%s) - t0)) s"
fi
if [ "${FBSDF_SKIP_SANITIZERS:-0}" != 1 ]; then
    t0=$(date +%s)
    bash scripts/run-sanitizers.sh || status=1
    echo "run-tests: sanitizer runs took $(($(date +%s) - t0)) s"
fi
if [ "${FBSDF_SKIP_FUZZ:-0}" != 1 ]; then
    t0=$(date +%s)
    bash scripts/run-fuzz.sh || status=1
    echo "run-tests: fuzzing runs took $(($(date +%s) - t0)) s"
fi
exit "$status"
