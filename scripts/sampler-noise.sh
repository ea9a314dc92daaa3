#!/usr/bin/env bash
# The image noise of the two samplers where they differ: tables made by other
# tools (../shared/data) and a coated gold made by `fbsdf make layered`, one
# sphere each (bench/samplers.scene.in). minipt renders the scene with
# --sampler grid and with --sampler fourier, twice each (seeds 1 and 2) at
# the same sample count. Two unbiased renders differ by their noise alone, so
# a sampler's noise is RMSE(seed 1, seed 2) / sqrt(2), per sphere (a square
# inside it, fbsdf_imgerr --region) and over the whole image. Writes
# bench/results/sampler_noise.md and .csv, and the seed-1 renders as
# bench/results/sampler_grid.png and sampler_fourier.png.
#   FBSDF_SPP        samples per pixel (default 32)
#   FBSDF_BUILD_DIR  build folder (default build; minipt, fbsdf and
#                    fbsdf_imgerr are built there as needed)
#   FBSDF_SHARED_DATA_DIR  the reference tables (default ../shared/data)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
BUILD="${FBSDF_BUILD_DIR:-build}"
SPP="${FBSDF_SPP:-32}"
DATA="${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}"
OUT=bench/results
WORK="$BUILD/sampler-noise"

for f in roughgold_alpha_0.2 coated_gold rough_dielectric aniso_gold_rgb_a0.2_0.4; do
    if [ ! -f "$DATA/$f.bsdf" ]; then
        echo "sampler-noise: $DATA/$f.bsdf not found (set FBSDF_SHARED_DATA_DIR)" >&2
        exit 1
    fi
done
FBSDF_BUILD_DIR="$BUILD" FBSDF_TARGETS="minipt fbsdf fbsdf_imgerr" bash scripts/build.sh >/dev/null
mkdir -p "$WORK" "$OUT"
"$BUILD/tools/fbsdf" make layered --layer "dielectric eta=1.5 alpha=0.1 distribution=beckmann" \
    --layer "conductor material=Au alpha=0.1 distribution=beckmann" -o "$WORK/made.fbsdf" >/dev/null
sed -e "s#@DATA@#$(cd "$DATA" && pwd)#" -e "s#@MADE@#$(cd "$WORK" && pwd)/made.fbsdf#" \
    bench/samplers.scene.in >"$WORK/samplers.scene"

declare -A secs
for s in grid fourier; do
    for seed in 1 2; do
        log="$WORK/$s-$seed.log"
        "$BUILD/examples/minipt/minipt" --scene "$WORK/samplers.scene" --spp "$SPP" \
            --seed "$seed" --sampler "$s" -o "$WORK/$s-$seed.exr" >"$log" 2>&1 ||
            { cat "$log" >&2; exit 1; }
        secs[$s-$seed]=$(grep -Eo 'minipt: [0-9.]+ s' "$log" | grep -Eo '[0-9.]+' | tail -1)
    done
done

# The spheres' squares in the 640 x 200 image (centres 94-95 pixels apart).
regions=()
names=(roughgold_alpha_0.2 coated_gold rough_dielectric aniso_gold made_coated_gold)
cx=(131 226 320 414 509)
for k in 0 1 2 3 4; do
    regions+=(--region "${names[$k]}=$((cx[k] - 30)),62,$((cx[k] + 30)),122")
done
csv="$OUT/sampler_noise.csv"
echo "sampler,region,noise" >"$csv"
for s in grid fourier; do
    "$BUILD/bench/fbsdf_imgerr" "$WORK/$s-1.exr" "$s=$WORK/$s-2.exr" "${regions[@]}" |
        tail -n +2 | awk -F, -v s="$s" '{
            split($1, p, ":"); r = (p[2] == "" ? "image" : p[2]);
            printf "%s,%s,%.6g\n", s, r, $2 / sqrt(2) }' >>"$csv"
done
cp "$WORK/grid-1.png" "$OUT/sampler_grid.png"
cp "$WORK/fourier-1.png" "$OUT/sampler_fourier.png"

md="$OUT/sampler_noise.md"
{
    echo "Image noise at $SPP spp (bench/samplers.scene.in, 640 x 200, \`bash scripts/sampler-noise.sh\`,"
    echo "$(date -u +%Y-%m-%d) at $(git rev-parse --short HEAD)): RMSE between the renders of seeds 1 and 2 over"
    echo "sqrt(2), per sphere (a 60 x 60 square inside it) and over the image. Render time of seed 1:"
    echo "grid ${secs[grid-1]} s, Fourier ${secs[fourier-1]} s."
    echo
    echo "| region | grid | Fourier | Fourier / grid |"
    echo "|---|---|---|---|"
    awk -F, 'NR > 1 { v[$1 "," $2] = $3; if (!($2 in seen)) { seen[$2] = 1; order[n++] = $2 } }
        END { for (i = 0; i < n; ++i) { r = order[i]; g = v["grid," r]; f = v["fourier," r];
              printf "| %s | %.4g | %.4g | %.2f |\n", r, g, f, (g > 0 ? f / g : 0) } }' "$csv"
} >"$md"
cat "$md"
