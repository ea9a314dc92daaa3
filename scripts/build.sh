#!/usr/bin/env bash
# Configure and build everything into ${FBSDF_BUILD_DIR:-build} (Ninja, Release).
# Used by run-tests.sh and render.sh; assumes the dependencies are installed.
#   FBSDF_BUILD_DIR   build folder (default: build)
#   FBSDF_BUILD_TYPE  CMake build type (default: Release)
#   FBSDF_JOBS        parallel jobs (default: 2)
#   FBSDF_CMAKE_ARGS  extra arguments for the configure step
#   FBSDF_TARGETS     build only these targets (default: all)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

BUILD_DIR="${FBSDF_BUILD_DIR:-build}"
BUILD_TYPE="${FBSDF_BUILD_TYPE:-Release}"
JOBS="${FBSDF_JOBS:-2}"

# A build folder configured with another generator cannot be reused: start it afresh.
if [ -f "$BUILD_DIR/CMakeCache.txt" ] &&
    ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' "$BUILD_DIR/CMakeCache.txt"; then
    echo "build: $BUILD_DIR was configured with another generator; clearing its CMake cache"
    rm -rf "$BUILD_DIR/CMakeCache.txt" "$BUILD_DIR/CMakeFiles"
fi

# shellcheck disable=SC2086
cmake -S . -B "$BUILD_DIR" -G Ninja \
    -DCMAKE_BUILD_TYPE="$BUILD_TYPE" \
    -DFBSDF_BUILD_EXAMPLES=ON \
    -DFBSDF_BUILD_TESTS=ON \
    -DFBSDF_BUILD_TOOLS=ON \
    -DFBSDF_BUILD_BENCH=ON \
    ${FBSDF_CMAKE_ARGS:-}

# shellcheck disable=SC2086
cmake --build "$BUILD_DIR" -j"$JOBS" ${FBSDF_TARGETS:+--target $FBSDF_TARGETS}
