#!/usr/bin/env bash
# Install what is missing, build, and render the default minipt scene to
# out/minipt.exr (+ out/minipt.png). Extra arguments are passed to minipt.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/install-deps.sh
bash scripts/build.sh

BUILD_DIR="${FBSDF_BUILD_DIR:-build}"
mkdir -p out

if [ -x "$BUILD_DIR/examples/minipt/minipt" ]; then
    "$BUILD_DIR/examples/minipt/minipt" -o out/minipt.exr "$@"
    ls -l out/minipt.* 2>/dev/null || true
    exit 0
fi

# TEMPORARY fallback until examples/minipt exists: inspect a table with the fbsdf tool.
echo "render: $BUILD_DIR/examples/minipt/minipt not built yet; nothing rendered." >&2
if [ -x "$BUILD_DIR/tools/fbsdf" ]; then
    table="$(ls ../shared/data/*.bsdf data/*.bsdf 2>/dev/null | head -n 1 || true)"
    if [ -n "$table" ]; then
        echo "render: fallback: $BUILD_DIR/tools/fbsdf info $table" >&2
        exec "$BUILD_DIR/tools/fbsdf" info "$table"
    fi
    echo "render: fallback: no .bsdf table found to inspect" >&2
else
    echo "render: fallback: $BUILD_DIR/tools/fbsdf not built either" >&2
fi
exit 1
