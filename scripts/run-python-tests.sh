#!/usr/bin/env bash
# The Python package's tests: a fresh venv, `pip install .` (scikit-build-core +
# nanobind from PyPI), pytest and the test dependencies (numpy, matplotlib,
# mitsuba), then pytest on python/tests/. The tests compare the package with the
# fbsdf tool of the C++ build (${FBSDF_BUILD_DIR:-build}/tools/fbsdf; built here
# when missing). Exits with pytest's status (5, no test collected, is a failure).
#   FBSDF_PY_VENV   the venv folder (default: ${FBSDF_BUILD_DIR:-build}/python-venv; made afresh)
#   PYTHON          the interpreter that makes the venv (default: python3)
#   PYTEST_ARGS     extra pytest arguments
#   FBSDF_PY_PREPARED=1  the venv and the package are ready (an earlier
#                   `run-python-tests.sh --prepare`): only run pytest
# `--prepare`: make the venv and install the package, run no test
# (scripts/run-tests.sh does this in the background while the C++ builds).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

t0=$(date +%s)
BUILD_DIR="${FBSDF_BUILD_DIR:-build}"
VENV="${FBSDF_PY_VENV:-$BUILD_DIR/python-venv}"
PY="${PYTHON:-python3}"

prepare() {
    if ! "$PY" -m venv --help > /dev/null 2>&1; then
        echo "run-python-tests: $PY has no venv module" >&2
        exit 1
    fi
    rm -rf "$VENV"
    mkdir -p "$(dirname "$VENV")"
    "$PY" -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip
    "$VENV/bin/python" -m pip install -q pytest numpy matplotlib mitsuba
    "$VENV/bin/python" -m pip install -q .
    echo "run-python-tests: venv and package ready in $(($(date +%s) - t0)) s"
}

if [ "${1:-}" = --prepare ]; then
    prepare
    exit 0
fi
if [ "${FBSDF_PY_PREPARED:-0}" != 1 ]; then
    prepare
fi
if [ ! -x "$BUILD_DIR/tools/fbsdf" ]; then
    FBSDF_TARGETS=fbsdf bash scripts/build.sh
fi

# Dr.Jit looks for libLLVM.so, which Debian names by version: point it at
# the LLVM that scripts/install-deps.sh installs (the llvm_ad_rgb tests skip
# without one).
if [ -z "${DRJIT_LIBLLVM_PATH:-}" ]; then
    for lib in /usr/lib/x86_64-linux-gnu/libLLVM-19.so /usr/lib/llvm-19/lib/libLLVM.so; do
        if [ -f "$lib" ]; then
            export DRJIT_LIBLLVM_PATH=$lib
            break
        fi
    done
fi

status=0
# shellcheck disable=SC2086
FBSDF_CLI="$PWD/$BUILD_DIR/tools/fbsdf" MPLBACKEND=Agg \
    "$VENV/bin/python" -m pytest -p no:cacheprovider -q -rs python/tests ${PYTEST_ARGS:-} ||
    status=$?
if [ "$status" = 5 ]; then
    echo "run-python-tests: pytest collected no test" >&2
fi
echo "run-python-tests: took $(($(date +%s) - t0)) s (pytest exit $status)"
exit "$status"
