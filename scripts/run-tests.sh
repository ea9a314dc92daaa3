#!/usr/bin/env bash
# Install what is missing, build everything, run every test with ctest.
# Exits with ctest's status. Same environment knobs as scripts/build.sh.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/install-deps.sh
bash scripts/build.sh

status=0
ctest --test-dir "${FBSDF_BUILD_DIR:-build}" --output-on-failure -j"${FBSDF_JOBS:-2}" || status=$?
exit "$status"
