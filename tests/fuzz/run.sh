#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Runs every io and model library fuzzer for SECONDS each on a freshly generated seed corpus; fails on any crash,
# leak, sanitizer report, timeout or out-of-memory (-rss_limit_mb=2048).
# usage: tests/fuzz/run.sh <build dir> [seconds per target, default 60]
set -uo pipefail
build=${1:?usage: run.sh <build dir> [seconds]}
seconds=${2:-60}
fuzz_bin="$build/tests/fuzz"
work="$build/fuzz-work"
rm -rf "$work/seeds"
mkdir -p "$work/seeds" "$work/artifacts"
"$fuzz_bin/fuzz_make_seeds" "$work/seeds" || { echo "seed generation failed"; exit 1; }

status=0
run() {  # target, seed dir, max_len
    local target=$1 seeds=$2 max_len=$3
    local corpus="$work/corpus-$target"
    mkdir -p "$corpus"
    echo "== fuzz_$target for ${seconds}s (max_len $max_len)"
    if ! "$fuzz_bin/fuzz_$target" -max_total_time="$seconds" -max_len="$max_len" \
        -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
        -artifact_prefix="$work/artifacts/$target-" "$corpus" "$seeds" \
        >"$work/$target.log" 2>&1; then
        echo "!! fuzz_$target found a problem; see $work/$target.log and $work/artifacts/"
        tail -40 "$work/$target.log"
        status=1
    else
        grep -E "stat::number_of_executed_runs|cov:" "$work/$target.log" | tail -2
    fi
}
run pcd "$work/seeds/pcd" 65536
run ply "$work/seeds/ply" 65536
run mesh "$work/seeds/mesh" 16384
run model_library "$work/seeds/pkdb" 65536
exit $status
