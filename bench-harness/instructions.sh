#!/bin/sh
# Counts the instructions one collision pass of the `collide` benchmark executes, under
# callgrind: repeatable where wall time on a shared machine is not. Prints, per case, the
# instructions executed inside `collide_core::pass::run_pass` divided by its calls.
# Usage: bench-harness/instructions.sh CASE...   (CASE as in the benchmark's ids, e.g.
# predictive/far or predictive-rotating/all_approaching); needs valgrind.
set -eu
cargo bench -p bench-harness --bench collide --no-run 2>/dev/null
dir="${CARGO_TARGET_DIR:-target}/release/deps"
bench=$(ls -t "$dir"/collide-* | grep -v '\.d$' | head -n 1)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for case in "$@"; do
    out="$work/callgrind.out"
    valgrind --tool=callgrind --callgrind-out-file="$out" \
        --toggle-collect='collide_core::pass::run_pass*' \
        "$bench" --bench --profile-time 1 "collide_1M_particles_128/$case\$" \
        >"$work/log" 2>&1
    total=$(grep -h 'Collected' "$work/log" | awk '{ s += $4 } END { print s }')
    # callgrind names a function in full once, then by its number: find the number, then
    # add up the calls made to it from every caller.
    id=$(grep -m 1 -o 'fn=([0-9]*) collide_core::pass::run_pass$' "$out" | grep -o '([0-9]*)')
    calls=$(awk -v id="cfn=$id" 'index($0, id) == 1 { getline; split($1, a, "="); c += a[2] } END { print c }' "$out")
    awk -v c="$case" -v t="$total" -v n="$calls" \
        'BEGIN { printf "%-45s %12.0f instructions a pass (%d passes)\n", c, t / n, n }'
done
