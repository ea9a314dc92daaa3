#!/usr/bin/env bash
# Regenerates bench/results (docs/bench.md): the micro-benchmarks, the
# speed-against-error sweep and the minipt image-error study. About 15
# minutes on 2 cores. Timing figures need a quiet machine: the reports also
# give CPU time per call, which waiting for a core does not inflate.
#   FBSDF_BENCH_BUILD_DIR  build folder (default build-bench)
#   FBSDF_SHARED_DATA_DIR  reference tables (default ../shared/data); the
#                          tables read from there are skipped when it is absent
#   FBSDF_BENCH_QUICK=1    fewer queries and a smaller image study (a smoke run)
#   FBSDF_BENCH_STEPS      which steps (default "sweep headline micro image"); micro uses
#                          the tables the sweep step wrote
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
BUILD="${FBSDF_BUILD_DIR:-${FBSDF_BENCH_BUILD_DIR:-build-bench}}"
DATA="${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}"
OUT="$ROOT/bench/results"
WORK="$BUILD/bench-work"
QUICK="${FBSDF_BENCH_QUICK:-0}"
STEPS=" ${FBSDF_BENCH_STEPS:-sweep headline micro image} "
want() { [[ "$STEPS" == *" $1 "* ]]; }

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
    SPPS=(4)
    REF_SPP=64
else
    SWEEP_ARGS=(--queries 50000 --runs 3)
    HEAD_ARGS=(--queries 1000000 --runs 5 --plain-queries 20000)
    MICRO_ARGS=(--queries 100000 --runs 5 --plain-queries 2000)
    IMG=(--width 320 --height 180)
    SPPS=(16 64)
    REF_SPP=256
fi

# 1. Speed against error; also writes the fixed set of tables for step 3.
if want sweep; then
    step "speed against error (fbsdf_sweep)"
    "$SWEEP" --data "$DATA" --out "$OUT" --cache "$WORK/cache" --write-tables "$WORK/tables" \
        "${SWEEP_ARGS[@]}" | tee "$OUT/sweep.txt"
fi

# 2. The headline: issue 2's measurement on rough gold.
if want headline && [ -f "$DATA/roughgold_alpha_0.2.bsdf" ]; then
    step "headline: roughgold_alpha_0.2 (fbsdf_bench)"
    "$BENCH" --table "$DATA/roughgold_alpha_0.2.bsdf" --types f32,f64 --streams incoherent \
        --threads 1 "${HEAD_ARGS[@]}" --csv "$OUT/headline.csv" --markdown "$OUT/headline.md" |
        tee "$OUT/headline.txt"
fi

# 3. Micro-benchmarks on the fixed set: float/double, coherent/incoherent, 1 and 2 threads.
if want micro; then
    step "micro-benchmarks on the fixed set (fbsdf_bench)"
    TABLES=()
    for t in conductor_au_a0.2_mono roughgold_alpha_0.2 conductor_au_a0.05_rgb \
        dielectric_a0.2_eta1.5 aniso_gold_rgb_a0.2_0.4; do
        [ -f "$WORK/tables/$t.bsdf" ] && TABLES+=(--table "$WORK/tables/$t.bsdf")
    done
    "$BENCH" "${TABLES[@]}" "${MICRO_ARGS[@]}" --csv "$OUT/micro.csv" --markdown "$OUT/micro.md" \
        >"$OUT/micro.txt"
    grep -v '^BENCH' "$OUT/micro.txt" | grep -E '^==|check' || true
    # The transmissive table also with transmission queries (wo below the surface).
    if [ -f "$WORK/tables/dielectric_a0.2_eta1.5.bsdf" ]; then
        "$BENCH" --table "$WORK/tables/dielectric_a0.2_eta1.5.bsdf" --streams transmission \
            "${MICRO_ARGS[@]}" --csv "$OUT/micro_transmission.csv" \
            --markdown "$OUT/micro_transmission.md" >"$OUT/micro_transmission.txt"
        grep -E 'check' "$OUT/micro_transmission.txt" || true
    fi
fi

# 4. Image error against tolerance: the minipt default scene with each
# material's table cut to each tolerance, rendered at each sample count of
# SPPS (seed 2), against a REF_SPP render with the reference tables (seed
# 1000). The `noise` row is the reference tables rendered like the others:
# its RMSE is the Monte Carlo error at that sample count. The last column
# compares each image with that same-seed reference-table image, where most
# of the noise is shared and cancels: what is left is the tables' effect.
if want image; then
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
    echo "spp,tolerance,rmse,relative_rmse,rmse_over_noise,excess_over_noise,rmse_vs_same_seed" \
        >"$OUT/image_rmse.csv"
    for spp in "${SPPS[@]}"; do
        render ref "$spp" 2 "$WORK/img_${spp}_noise.exr"
        ARGS=("noise=$WORK/img_${spp}_noise.exr")
        for tol in 0.1 0.01 0.001 0.0001; do
            render "$tol" "$spp" 2 "$WORK/img_${spp}_$tol.exr"
            ARGS+=("$tol=$WORK/img_${spp}_$tol.exr")
        done
        "$IMGERR" "$WORK/img_reference.exr" "${ARGS[@]}" >"$WORK/err_ref.csv"
        "$IMGERR" "$WORK/img_${spp}_noise.exr" "${ARGS[@]}" >"$WORK/err_same.csv"
        # excess = sqrt(max(0, rmse^2 - noise^2)): the part of the error that is not noise.
        awk -F, -v spp="$spp" 'NR == FNR { same[$1] = $2; next }
            FNR == 1 { next }
            $1 == "noise" { n = $2 }
            { e = $2 * $2 - n * n; printf "%s,%s,%s,%s,%.4f,%.4g,%.4g\n", spp, $1, $2, $3, $2 / n,
              (e > 0 ? sqrt(e) : 0), same[$1] }' "$WORK/err_same.csv" "$WORK/err_ref.csv" \
            >>"$OUT/image_rmse.csv"
    done
    {
        echo "Image RMSE against tolerance: the minipt default scene (bench/tolerance.scene.in),"
        echo "${IMG[*]}, each sample count with seed 2, against $REF_SPP spp with the reference"
        echo "tables (tolerance 1e-5, seed 1000). \`noise\`: the reference tables rendered like the"
        echo "others, i.e. the Monte Carlo error at that sample count. Excess over noise:"
        echo "sqrt(max(0, RMSE^2 - noise^2)). Same seed: RMSE against the noise row's image (same"
        echo "seed and sample count, reference tables), where the shared noise cancels."
        echo "Made by scripts/bench-report.sh on $(date -u +%F)."
        echo
        echo "| spp | tolerance | RMSE | relative RMSE | RMSE / noise | excess over noise | RMSE vs same seed |"
        echo "|---|---|---|---|---|---|---|"
        awk -F, 'NR > 1 { printf "| %s | %s | %.4g | %.4g | %.3f | %.3g | %.3g |\n", $1, $2, $3, $4, $5, $6, $7 }' \
            "$OUT/image_rmse.csv"
    } >"$OUT/image_rmse.md"
    cat "$OUT/image_rmse.md"
    cp "$WORK/img_reference.png" "$OUT/image_reference.png" 2>/dev/null || true
fi

step "done: results in bench/results"
