#!/usr/bin/env bash
# Floats the box of scenes/floating_box_500.json (and sinks the sphere of scenes/sinking_sphere.json) in
# SPlisHSPlasH (floating.py) and in Thinwall at a ladder of fixed steps, peer then ours at each step so
# both see the same machine load, and prints the Markdown table docs/benchmarks.md quotes.
#
# Each run's JSON line (floating.py's, for ours floating.py --read-thinwall on the run directory, with the
# process's wall seconds added) goes to standard error and to $OUT/runs.jsonl as it finishes.
#
# Usage: bench-harness/splash/floating_times.sh [SCENES ("box sphere")] [DT ... (0.0025 0.005 0.01 0.02)]
# Environment: OUT (target/splash-out/floating), MAX_WALL (peer's stepping seconds before it is stopped, 900),
#   THINWALL (target/release/thinwall). Needs the venv from setup.sh.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
python="$root/target/splash-venv/bin/python"
thinwall="${THINWALL:-$root/target/release/thinwall}"
for f in "$python" "$thinwall"; do
    if [ ! -x "$f" ]; then
        echo "floating_times.sh: $f is missing (bash bench-harness/splash/setup.sh; cargo build --release -p thinwall)" >&2
        exit 1
    fi
done
scenes="${1:-box sphere}"
shift || true
steps=("$@")
if [ ${#steps[@]} -eq 0 ]; then steps=(0.0025 0.005 0.01 0.02); fi
out="${OUT:-$root/target/splash-out/floating}"
mkdir -p "$out"
: >"$out/runs.jsonl"

for scene in $scenes; do
    case "$scene" in
        box) file="$root/scenes/floating_box_500.json" ;;
        sphere) file="$root/scenes/sinking_sphere.json" ;;
        *) echo "floating_times.sh: unknown scene $scene (box, sphere)" >&2; exit 1 ;;
    esac
    for dt in "${steps[@]}"; do
        # The peer: a failed run (fluid out of the tank, or the wall limit) is a result, not an error.
        "$python" "$here/floating.py" --scene "$scene" --dt "$dt" --threads 2 --max-wall "${MAX_WALL:-900}" \
            --out-dir "$out/peer-$scene-$dt" >"$out/peer.json" || true
        tail -n 1 "$out/peer.json" | tee -a "$out/runs.jsonl" >&2
        # Ours: the scene at this fixed step, no frames or checkpoints (bodies.jsonl is still written).
        "$python" - "$file" "$dt" "$out/ours-$scene-$dt.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["time_step"] = {"fixed": float(sys.argv[2])}
s["output"] = dict(s.get("output", {}), formats=[], checkpoint=False)
json.dump(s, open(sys.argv[3], "w"), indent=1)
PY
        start=$(date +%s.%N)
        "$thinwall" run "$out/ours-$scene-$dt.json" --out "$out/ours-$scene-$dt" --overwrite --quiet \
            >"$out/ours.log" 2>&1 || true
        end=$(date +%s.%N)
        "$python" "$here/floating.py" --scene "$scene" --read-thinwall "$out/ours-$scene-$dt" \
            | "$python" -c "import json, sys; d = json.loads(sys.stdin.read()); d['process_wall_s'] = round($end - $start, 2); print(json.dumps(d))" \
            | tee -a "$out/runs.jsonl" >&2
    done
done

"$python" - "$out/runs.jsonl" <<'PY'
import json, sys
runs = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
print("| scene | dt (s) | code | run | draft or height (mm) | vs Archimedes | max tilt (°) | leaked | wall (s) | Thinwall faster by |")
print("|---|---|---|---|---|---|---|---|---|---|")
by = {}
for r in runs:
    by.setdefault((r["scene"], r["dt"]), {})[r["code"]] = r
for (scene, dt), pair in by.items():
    for code in ("splishsplash", "thinwall"):
        r = pair.get(code)
        if r is None:
            continue
        ok = r["status"] == "completed"
        if code == "thinwall":
            leaked = r["leaked"]
            run = "completed" if ok else f"failed: {r['error']}"
            wall = r["wall_s"] if ok else r["process_wall_s"]
        else:
            leaked = f"{r['outside_tank']} out, {r['inside_body']} in"
            run = "completed" if ok else f"{r['status']} ({r['sim_time_s']:.3f} s reached)"
            wall = r["wall_s"]
        if ok and scene == "box":
            value, err = f"{1e3 * r['draft_m']:.1f}", f"{100 * r['draft_error']:+.1f}%"
        elif ok:
            value, err = f"{1e3 * r['height_above_floor_m']:.2f}", "on the floor"
        else:
            value, err = "-", "-"
        tilt = f"{r['max_tilt_deg']:.2f}" if ok else "-"
        ratio = "-"
        if code == "thinwall" and ok and pair.get("splishsplash", {}).get("status") == "completed":
            p = pair["splishsplash"]
            ratio = f"{(r['sim_time_s'] / wall) / (p['sim_time_s'] / p['wall_s']):.2f}x"
        name = "SPlisHSPlasH" if code == "splishsplash" else "Thinwall"
        print(f"| {scene} | {dt:g} | {name} | {run} | {value} | {err} | {tilt} | {leaked} | {wall:.1f} | {ratio} |")
PY
