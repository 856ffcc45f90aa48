#!/bin/sh
# Prints the median of every criterion benchmark under a criterion output folder, in ms,
# and, for query benchmarks, millions of queries per second (1,000,000 per iteration).
# Usage: bench-harness/medians.sh [${CARGO_TARGET_DIR:-target}/criterion]
dir="${1:-${CARGO_TARGET_DIR:-target}/criterion}"
find "$dir" -path '*/new/estimates.json' | sort | while read -r f; do
    id="${f#"$dir"/}"
    id="${id%/new/estimates.json}"
    med=$(jq '.median.point_estimate' "$f")
    case "$id" in
    sdf_query*) awk -v id="$id" -v m="$med" 'BEGIN { printf "%-55s %10.3f ms %8.1f M/s\n", id, m / 1e6, 1e9 / m }' ;;
    *) awk -v id="$id" -v m="$med" 'BEGIN { printf "%-55s %10.3f ms\n", id, m / 1e6 }' ;;
    esac
done
