#!/usr/bin/env bash
# Regenerates bench/results (docs/bench.md): the micro-benchmarks, the
# speed-against-error sweep and the minipt image-error study. Prints the
# elapsed (wall) time of every stage and the total at the end, with the CPU
# time of its processes (also written to bench/results/report_time.txt). Timing figures need a quiet machine: the
# reports also give CPU time per call, which waiting for a core does not
# inflate.
#   FBSDF_BENCH_BUILD_DIR  build folder (default build-bench)
#   FBSDF_BENCH_JOBS       parallel build jobs (default 2)
#   FBSDF_SHARED_DATA_DIR  reference tables (default ../shared/data); the
#                          tables read from there are skipped when it is absent
#   FBSDF_BENCH_OUT        results folder (default bench/results)
#   FBSDF_BENCH_QUICK=1    fewer queries and a smaller image study (a smoke run)
#   FBSDF_BENCH_STEPS      which stages (default "tables image sweep headline micro");
#                          micro uses the tables the sweep stage wrote
# Only work that is not timed runs on both cores at once (projecting the
# reference tables, making the sweep's tables, rendering); every timed
# measurement runs alone, on the threads it states.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
BUILD="${FBSDF_BUILD_DIR:-${FBSDF_BENCH_BUILD_DIR:-build-bench}}"
[[ "$BUILD" == /* ]] || BUILD="$ROOT/$BUILD"
JOBS="${FBSDF_BENCH_JOBS:-2}"
DATA="${FBSDF_SHARED_DATA_DIR:-$ROOT/../shared/data}"
OUT="${FBSDF_BENCH_OUT:-$ROOT/bench/results}"
WORK="$BUILD/bench-work"
QUICK="${FBSDF_BENCH_QUICK:-0}"
STEPS=" ${FBSDF_BENCH_STEPS:-tables image sweep headline micro} "
want() { [[ "$STEPS" == *" $1 "* ]]; }

mkdir -p "$OUT" "$WORK"
start=$(date +%s)
load_start=$(cut -d' ' -f1-3 /proc/loadavg)
STAGES=()
stage_name=""
stage_t0=0
stage_cpu0=0
# CHILD_CPU = CPU seconds (user + system) of all finished child processes so
# far. `times` must run in this shell: in a pipeline or $(...) it would run in
# a subshell, which has no children.
child_cpu() {
    local u s
    times >"$WORK/.times"
    { read -r _ _ && read -r u s; } <"$WORK/.times"
    CHILD_CPU=$(awk -v u="$u" -v s="$s" 'function sec(t, m) { m = t; sub(/m.*/, "", m);
        sub(/^[0-9]+m/, "", t); sub(/s$/, "", t); return m * 60 + t }
        BEGIN { printf "%.0f", sec(u) + sec(s) }')
}
# stage NAME: ends the running stage (recording its wall and CPU time) and starts NAME.
stage() {
    local now cpu
    now=$(date +%s)
    child_cpu
    cpu=$CHILD_CPU
    if [ -n "$stage_name" ]; then
        STAGES+=("$(printf '%-11s %5d s wall %6d s CPU' "$stage_name" $((now - stage_t0)) \
            $((cpu - stage_cpu0)))")
    fi
    stage_name="$1"
    stage_t0=$now
    stage_cpu0=$cpu
    [ -n "$1" ] && echo "== [$((now - start)) s] $1: $2"
    return 0
}

stage deps "packages (scripts/install-deps.sh)"
bash scripts/install-deps.sh
stage build "$BUILD, -j$JOBS"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DFBSDF_BUILD_BENCH=ON -DFBSDF_BUILD_EXAMPLES=ON -DFBSDF_BUILD_TOOLS=OFF \
    -DFBSDF_BUILD_TESTS=OFF >/dev/null
cmake --build "$BUILD" --target fbsdf_bench fbsdf_sweep fbsdf_imgerr minipt -j"$JOBS"

BENCH="$BUILD/bench/fbsdf_bench"
SWEEP="$BUILD/bench/fbsdf_sweep"
IMGERR="$BUILD/bench/fbsdf_imgerr"
MINIPT="$BUILD/examples/minipt/minipt"

# Library runs of the sweep and the micro-benchmarks are sized by time
# (--run-time: each run covers the first queries that take about that long,
# at least --min-queries): a slow call does not cost minutes, a fast one
# still runs long enough for a stable median. The headline keeps its fixed
# one million queries, comparable with docs/bench.md's headline history.
if [ "$QUICK" = 1 ]; then
    SWEEP_ARGS=(--queries 20000 --runs 3 --run-time 0.01 --min-queries 2000
        --tolerances 1e-1,1e-3,1e-5)
    HEAD_ARGS=(--queries 200000 --runs 5 --plain-queries 5000)
    MICRO_ARGS=(--queries 20000 --runs 3 --run-time 0.01 --min-queries 2000
        --plain-queries 500 --plain-runs 3 --load-threads 2)
    IMG=(--width 160 --height 90)
    SPPS=(4)
    REF_SPP=64
else
    SWEEP_ARGS=(--queries 50000 --runs 3 --run-time 0.03 --min-queries 10000
        --tolerances 1e-1,1e-2,1e-3,1e-4,1e-5)
    HEAD_ARGS=(--queries 1000000 --runs 5 --plain-queries 20000)
    MICRO_ARGS=(--queries 100000 --runs 5 --run-time 0.05 --min-queries 20000
        --plain-queries 2000 --plain-runs 3 --load-threads 2)
    IMG=(--width 320 --height 180)
    SPPS=(16 64)
    REF_SPP=256
fi

# 1. Tables that are not timed: the reference projections (cached in
# $WORK/cache; on a first run the fixed set's are made in the background,
# two at a time, while the image study renders) and the image study's
# tables, cut from its references.
PREP_PID=""
if want tables; then
    stage tables "reference projections (fbsdf_sweep --prepare) and image-study tables"
    "$SWEEP" --prepare --cache "$WORK/cache" --threads 2 \
        --only conductor_au_a0.2_mono,conductor_au_a0.05_rgb,dielectric_a0.2_eta1.5 \
        >"$WORK/prepare.log" 2>&1 &
    PREP_PID=$!
    "$SWEEP" --prepare --cache "$WORK/cache" --threads 2 --only gold,brushed,glass,matte
    "$SWEEP" --image-tables "$WORK/image-tables" --cache "$WORK/cache" \
        --image-tolerances 1e-1,1e-2,1e-3,1e-4 --image-reference-tolerance 1e-5 >/dev/null
fi
# Waits for the background projections (before anything is timed).
wait_tables() {
    if [ -n "$PREP_PID" ]; then
        stage tables-wait "waiting for the reference projections"
        wait "$PREP_PID" || {
            cat "$WORK/prepare.log" >&2
            exit 1
        }
        cat "$WORK/prepare.log"
        PREP_PID=""
    fi
}

# 2. Image error against tolerance: the minipt default scene with each
# material's table cut to each tolerance, rendered at each sample count of
# SPPS (seed 2), against a REF_SPP render with the reference tables (seed
# 1000). The `noise` row is the reference tables rendered like the others:
# its RMSE is the Monte Carlo error at that sample count. The last column
# compares each image with that same-seed reference-table image, where most
# of the noise is shared and cancels: what is left is the tables' effect.
# Rendering is not timed, so it uses both cores.
if want image; then
    stage image "image error against tolerance (minipt, ${IMG[*]}, spp ${SPPS[*]}, reference $REF_SPP)"
    [ -d "$WORK/image-tables" ] || {
        echo "bench-report: $WORK/image-tables missing: run the tables stage" >&2
        exit 1
    }
    scene() { # $1: table suffix -> scene file on stdout (the default scene of minipt)
        sed -e "s|@T@|$1|g" -e "s|@DIR@|$WORK/image-tables|g" bench/tolerance.scene.in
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

wait_tables

# 3. Speed against error; also writes the fixed set of tables for stage 5.
# The truncated tables are made two at a time between the timings, which
# run on one thread with nothing else running.
if want sweep; then
    stage sweep "speed against error (fbsdf_sweep)"
    "$SWEEP" --data "$DATA" --out "$OUT" --cache "$WORK/cache" --write-tables "$WORK/tables" \
        --threads 2 "${SWEEP_ARGS[@]}" | tee "$OUT/sweep.txt"
fi

# 4. The headline measurement on rough gold: the library's default path
# (impl library, the table's own grid) and the opt-in Fourier density's rows
# (impl fourier) beside it.
if want headline && [ -f "$DATA/roughgold_alpha_0.2.bsdf" ]; then
    stage headline "roughgold_alpha_0.2 (fbsdf_bench)"
    "$BENCH" --table "$DATA/roughgold_alpha_0.2.bsdf" --types f32,f64 --streams incoherent \
        --threads 1 --fourier "${HEAD_ARGS[@]}" --csv "$OUT/headline.csv" --markdown "$OUT/headline.md" |
        tee "$OUT/headline.txt"
fi

# 5. Micro-benchmarks on the fixed set: float/double, coherent/incoherent, 1 and 2 threads.
if want micro; then
    stage micro "micro-benchmarks on the fixed set (fbsdf_bench)"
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

stage "" ""
end=$(date +%s)
child_cpu
{
    echo "scripts/bench-report.sh on $(date -u '+%F %H:%M') UTC, stages ${STEPS# }"
    [ "$QUICK" = 1 ] && echo "FBSDF_BENCH_QUICK=1 (smoke run)"
    echo "load average at start $load_start, at end $(cut -d' ' -f1-3 /proc/loadavg)" \
        "($(nproc) hardware threads)"
    printf '%s\n' "${STAGES[@]}"
    printf '%-11s %5d s wall %6d s CPU\n' total $((end - start)) "$CHILD_CPU"
} >"$WORK/report_time.txt"
cp "$WORK/report_time.txt" "$OUT/report_time.txt"
echo "== elapsed time per stage (results in $OUT)"
cat "$WORK/report_time.txt"
