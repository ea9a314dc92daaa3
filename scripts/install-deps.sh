#!/usr/bin/env bash
# Install the Debian/Ubuntu packages fourierbsdf needs to build, test and render.
# Fast path: when every package is already installed, apt is not touched at all.
#   FBSDF_EXTRA_PACKAGES="pkg1 pkg2" adds packages to the list.
set -euo pipefail

PACKAGES=(
    build-essential # g++, make
    cmake
    ninja-build
    catch2         # Catch2 v2 (tests)
    libembree-dev  # Embree 3 (examples/minipt)
    libglm-dev     # GLM (examples, optional vector type)
    libopenexr-dev # OpenEXR output (examples/minipt)
    libpng-dev     # PNG output (examples/minipt)
    zlib1g-dev
    clang # sanitizer / fuzz builds
    libclang-rt-14-dev # clang sanitizer and libFuzzer runtimes (scripts/run-sanitizers.sh, run-fuzz.sh)
    python3-venv # the Python package's tests run in a fresh venv (scripts/run-python-tests.sh)
    python3-dev  # Python headers for building the package's extension
    libllvm19    # Dr.Jit's LLVM backend (Mitsuba 3's llvm_ad_rgb) needs LLVM >= 17; clang here is 14
)
# shellcheck disable=SC2206
PACKAGES+=(${FBSDF_EXTRA_PACKAGES:-})

is_installed() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "install-deps: dpkg-query not found (not a Debian-like system); install these yourself:" >&2
    echo "  ${PACKAGES[*]}" >&2
    exit 1
fi

missing=()
for p in "${PACKAGES[@]}"; do
    is_installed "$p" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
    echo "install-deps: all ${#PACKAGES[@]} packages already installed"
    exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=()
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        echo "install-deps: not root and no sudo; install these yourself: ${missing[*]}" >&2
        exit 1
    fi
fi

"${SUDO[@]}" apt-get update
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y --no-install-recommends "${missing[@]}"

for p in "${missing[@]}"; do
    if ! is_installed "$p"; then
        echo "install-deps: $p is still not installed" >&2
        exit 1
    fi
done
echo "install-deps: done"
