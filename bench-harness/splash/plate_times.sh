#!/usr/bin/env bash
# Times the block onto a thin plate (scenes/plate.json, predictive mode) against
# SPlisHSPlasH's run of the same scene (plate.py), interleaved (peer, ours, peer, ours, ...)
# so both see the same machine load.
#
# Standard output is one Markdown table, the one docs/benchmarks.md quotes: per step length,
# the median stepping seconds of each side, the ratio of simulated seconds per wall second
# (from the medians; a halved step can end Thinwall's run a little before the peer's:
# 1.005 s against 1.02 s at 0.03 s) and the most particles Thinwall leaked in any round.
# Each run's raw numbers (dt, peer wall s, peer simulated s, ours wall s, ours simulated s,
# leaked) go to standard error as they finish.
#
# Usage: bench-harness/splash/plate_times.sh [ROUNDS (3)] [DT ... (0.005 0.01 0.02 0.03)]
# Needs target/release/thinwall (cargo build --release -p thinwall) and the venv from setup.sh.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
python="$root/target/splash-venv/bin/python"
thinwall="$root/target/release/thinwall"
for f in "$python" "$thinwall"; do
    if [ ! -x "$f" ]; then
        echo "plate_times.sh: $f is missing (see the usage above)" >&2
        exit 1
    fi
done
rounds="${1:-3}"
shift || true
steps=("$@")
if [ ${#steps[@]} -eq 0 ]; then steps=(0.005 0.01 0.02 0.03); fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

field() { "$python" -c "import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$@"; }

for dt in "${steps[@]}"; do
    sed "s/\"fixed\": 0.005/\"fixed\": $dt/" "$root/scenes/plate.json" >"$work/plate-$dt.json"
done
for r in $(seq "$rounds"); do
    for dt in "${steps[@]}"; do
        "$python" "$here/plate.py" --dt "$dt" --threads 2 --out-dir "$work/peer-$dt" >"$work/peer.json"
        peer="$(tail -n 1 "$work/peer.json" | "$python" -c "import json, sys; d = json.loads(sys.stdin.read()); print(d['wall_s'], d['sim_time_s'])")"
        if ! "$thinwall" run "$work/plate-$dt.json" --out "$work/ours-$dt" --overwrite --quiet >"$work/ours.log" 2>&1; then
            cat "$work/ours.log" >&2
            exit 1
        fi
        ours="$(field "$work/ours-$dt/summary.json" wall_time) $(field "$work/ours-$dt/summary.json" simulated_time)"
        leaked="$(field "$work/ours-$dt/summary.json" leaked_total)"
        echo "$dt $peer $ours $leaked" | tee -a "$work/times" >&2
    done
done
"$python" - "$work/times" <<'EOF'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    dt, peer, peer_sim, ours, ours_sim, leaked = line.split()
    runs.setdefault(dt, []).append((float(peer), float(peer_sim), float(ours), float(ours_sim), int(leaked)))
print("| dt (s) | SPlisHSPlasH (s) | Thinwall predictive (s) | Thinwall faster by | Thinwall leaked (max) |")
print("|---|---|---|---|---|")
for dt, r in runs.items():
    p = statistics.median(x[0] for x in r)
    o = statistics.median(x[2] for x in r)
    # Simulated seconds per wall second, from the medians.
    ratio = (r[0][3] / o) / (r[0][1] / p)
    print(f"| {dt} | {p:.2f} | {o:.2f} | {ratio:.2f}x | {max(x[4] for x in r)} |")
EOF
