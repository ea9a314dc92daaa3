#!/usr/bin/env bash
# Install what is missing, build minipt, and render its default scene to
# out/minipt.exr and out/minipt.png. Extra arguments go to minipt, e.g.
#   bash scripts/render.sh --spp 256 --width 1280 --height 720
#   bash scripts/render.sh --scene my.scene -o out/my.exr
# Same environment knobs as scripts/build.sh (FBSDF_BUILD_DIR, FBSDF_JOBS, ...).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

start=$(date +%s)
bash scripts/install-deps.sh
# Only what rendering needs: the other targets are built by scripts/run-tests.sh.
FBSDF_TARGETS="${FBSDF_TARGETS:-minipt}" bash scripts/build.sh

BUILD_DIR="${FBSDF_BUILD_DIR:-build}"
MINIPT="$BUILD_DIR/examples/minipt/minipt"
if [ ! -x "$MINIPT" ]; then
    echo "render: $MINIPT was not built (see the CMake messages above: minipt needs" \
        "Embree 3, OpenEXR, libpng and GLM)" >&2
    exit 1
fi

mkdir -p out
"$MINIPT" -o out/minipt.exr "$@"
echo "render: done in $(($(date +%s) - start)) s (install + build + render)"
