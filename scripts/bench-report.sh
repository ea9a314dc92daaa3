#!/usr/bin/env bash
# Regenerates bench/results (docs/bench.md): the micro-benchmarks, the
# speed-against-error sweep and the minipt image-error study. About 15
# minutes on 2 cores. Timing figures need a quiet machine: the reports also
# give CPU time per call, which waiting for a core does not inflate.
#   FBSDF_BENCH_BUILD_DIR  build folder (default build-bench)
#   FBSDF_SHARED_DATA_DIR  reference tables (default ../shared/data); the
#                          tables read from there are skipped when it is absent
#   FBSDF_BENCH_QUICK=1    fewer queries and a smaller image study (a smoke run)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
BUILD="${FBSDF_BUILD_DIR:-${FBSDF_BENCH_BUILD_DIR:-build-bench}}"
DATA="${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}"
OUT="$ROOT/bench/results"
WORK="$BUILD/bench-work"
QUICK="${FBSDF_BENCH_QUICK:-0}"

start=$(date +%s)
step() { echo "== [$(($(date +%s) - start)) s] $*"; }

bash scripts/install-deps.sh
step "build ($BUILD)"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DFBSDF_BUILD_BENCH=ON -DFBSDF_BUILD_EXAMPLES=ON -DFBSDF_BUILD_TOOLS=OFF \
    -DFBSDF_BUILD_TESTS=OFF >/dev/null
cmake --build "$BUILD" --target fbsdf_bench fbsdf_sweep fbsdf_imgerr minipt -j2

BENCH="$BUILD/bench/fbsdf_bench"
SWEEP="$BUILD/bench/fbsdf_sweep"
IMGERR="$BUILD/bench/fbsdf_imgerr"
MINIPT="$BUILD/examples/minipt/minipt"
mkdir -p "$OUT" "$WORK"

if [ "$QUICK" = 1 ]; then
    SWEEP_ARGS=(--queries 20000 --runs 3 --tolerances 1e-1,1e-2,1e-3,1e-4,1e-5)
    HEAD_ARGS=(--queries 200000 --runs 5 --plain-queries 5000)
    MICRO_ARGS=(--queries 20000 --runs 3 --plain-queries 500)
    IMG=(--width 160 --height 90)
    SPP=4
    REF_SPP=64
else
    SWEEP_ARGS=(--queries 50000 --runs 3)
    HEAD_ARGS=(--queries 1000000 --runs 5 --plain-queries 20000)
    MICRO_ARGS=(--queries 100000 --runs 5 --plain-queries 2000)
    IMG=(--width 320 --height 180)
    SPP=16
    REF_SPP=256
fi

# 1. Speed against error; also writes the fixed set of tables for step 3.
step "speed against error (fbsdf_sweep)"
"$SWEEP" --data "$DATA" --out "$OUT" --cache "$WORK/cache" --write-tables "$WORK/tables" \
    "${SWEEP_ARGS[@]}" | tee "$OUT/sweep.txt"

# 2. The headline: issue 2's measurement on rough gold.
if [ -f "$DATA/roughgold_alpha_0.2.bsdf" ]; then
    step "headline: roughgold_alpha_0.2 (fbsdf_bench)"
    "$BENCH" --table "$DATA/roughgold_alpha_0.2.bsdf" --types f32,f64 --streams incoherent \
        --threads 1 "${HEAD_ARGS[@]}" --csv "$OUT/headline.csv" --markdown "$OUT/headline.md" |
        tee "$OUT/headline.txt"
fi

# 3. Micro-benchmarks on the fixed set: float/double, coherent/incoherent, 1 and 2 threads.
step "micro-benchmarks on the fixed set (fbsdf_bench)"
TABLES=()
for t in conductor_au_a0.2_mono roughgold_alpha_0.2 conductor_au_a0.05_rgb \
    dielectric_a0.2_eta1.5 aniso_gold_rgb_a0.2_0.4; do
    [ -f "$WORK/tables/$t.bsdf" ] && TABLES+=(--table "$WORK/tables/$t.bsdf")
done
"$BENCH" "${TABLES[@]}" "${MICRO_ARGS[@]}" --csv "$OUT/micro.csv" --markdown "$OUT/micro.md" \
    >"$OUT/micro.txt"
grep -v '^BENCH' "$OUT/micro.txt" | grep -E '^==|check' || true

# 4. Image error against tolerance: the minipt default scene with each
# material's table cut to each tolerance, at SPP samples per pixel, against a
# REF_SPP render with the reference tables; the noise level is the same
# comparison for a SPP render with the reference tables and another seed.
step "image error against tolerance (minipt)"
"$SWEEP" --image-tables "$WORK/image-tables" --cache "$WORK/cache" \
    --image-tolerances 1e-1,1e-2,1e-3,1e-4 --image-reference-tolerance 1e-5
scene() { # $1: table suffix -> scene file on stdout (the default scene of minipt)
    sed -e "s|@T@|$1|g" -e "s|@DIR@|$ROOT/$WORK/image-tables|g" bench/tolerance.scene.in
}
render() { # $1: suffix, $2: spp, $3: seed, $4: output
    scene "$1" >"$WORK/scene_$1.txt"
    MINIPT_CACHE_DIR="$WORK/minipt-cache" "$MINIPT" --scene "$WORK/scene_$1.txt" "${IMG[@]}" \
        --spp "$2" --seed "$3" --threads 2 -o "$4" 2>"$4.log"
}
render ref "$REF_SPP" 1000 "$WORK/img_reference.exr"
render ref "$SPP" 2 "$WORK/img_noise.exr"
ARGS=("noise=$WORK/img_noise.exr")
for tol in 0.1 0.01 0.001 0.0001; do
    render "$tol" "$SPP" 2 "$WORK/img_$tol.exr"
    ARGS+=("$tol=$WORK/img_$tol.exr")
done
"$IMGERR" "$WORK/img_reference.exr" "${ARGS[@]}" >"$OUT/image_rmse.csv"
{
    echo "Image RMSE against tolerance: minipt default scene (bench/tolerance.scene.in),"
    echo "${IMG[*]}, $SPP spp (seed 2) against $REF_SPP spp with the reference tables"
    echo "(tolerance 1e-5, seed 1000). \`noise\`: the reference tables at $SPP spp, i.e. the"
    echo "Monte Carlo noise at that sample count. Made by scripts/bench-report.sh on $(date -u +%F)."
    echo
    echo "| tolerance | RMSE | relative RMSE | RMSE / noise |"
    echo "|---|---|---|---|"
    noise=$(awk -F, '$1=="noise"{print $2}' "$OUT/image_rmse.csv")
    awk -F, -v n="$noise" 'NR>1{printf "| %s | %.4g | %.4g | %.3f |\n", $1, $2, $3, $2/n}' \
        "$OUT/image_rmse.csv"
} >"$OUT/image_rmse.md"
cat "$OUT/image_rmse.md"
cp "$WORK/img_reference.png" "$OUT/image_reference.png" 2>/dev/null || true

step "done: results in bench/results"
