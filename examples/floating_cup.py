"""The cup that floats, fills and sinks (scenes/floating_cup.json), run and read back from
Python: its draft while empty against Archimedes, when its rim goes under, and where it
comes to rest.

    pip install ./python                   # from the repository root
    python examples/floating_cup.py        # runs into runs/floating_cup (a few minutes)
    python examples/floating_cup.py DIR    # reads a finished run in DIR instead

Units are SI: metres, seconds, kg. The free surface is where the fluid's volume puts it:
the particles' rest volume (N spacing³) and the cup's submerged volume (its footprint
times its depth under the surface, the cup upright) fill the tank up to that level.
"""

import json
import math
import pathlib
import sys

import numpy as np

import thinwall

ROOT = pathlib.Path(__file__).resolve().parents[1]
scene = thinwall.Scene.load(ROOT / "scenes" / "floating_cup.json")
desc = json.loads(scene.text)
if len(sys.argv) > 1:
    out = pathlib.Path(sys.argv[1])
else:
    out = ROOT / "runs" / "floating_cup"
    scene.run(out, overwrite=True, progress=True)
summary = thinwall.read_summary(out)

tank = next(b for b in desc["bodies"] if b["name"] == "tank")["shape"]
cup = next(b for b in desc["bodies"] if b["name"] == "cup")
rho, spacing = desc.get("rest_density", 1000.0), desc["spacing"]
floor = tank["min"][1]
tank_area = (tank["max"][0] - tank["min"][0]) * (tank["max"][2] - tank["min"][2])

# The cup's mesh: its shell area gives its mass, its bottom (the faces at its lowest height)
# its footprint.
vertices, faces = thinwall.load_mesh(ROOT / "scenes" / cup["shape"]["path"])
tri = vertices[faces]
areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
mass = cup["dynamic"]["areal_density"] * areas.sum()
lowest = vertices[:, 1].min()
footprint = areas[np.all(np.abs(tri[:, :, 1] - lowest) < 1e-9, axis=1)].sum()
height = vertices[:, 1].max() - lowest
archimedes = mass / (rho * footprint)


def rotate(q, v):
    """``v`` ``(k, 3)`` turned by the unit quaternion ``q`` ``[w, x, y, z]``."""
    w, u = q[0], np.asarray(q[1:])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


frames = thinwall.frame_files(out)
rows = []
for pose in thinwall.read_poses(out):
    bottom = (rotate(pose["rotation"], vertices) + pose["translation"])[:, 1].min()
    n = len(thinwall.read_frame(frames[pose["frame"]])["ids"])
    # tank_area (L - floor) = n spacing³ + footprint (L - bottom), solved for L.
    level = (n * spacing**3 + tank_area * floor - footprint * bottom) / (tank_area - footprint)
    up = rotate(pose["rotation"], np.array([[0.0, 1.0, 0.0]]))[0]
    tilt = math.degrees(math.acos(min(1.0, up[1])))
    rows.append((pose["time"], bottom, level - bottom, tilt))

start = next(e["start"] for e in desc["emitters"])
settled = [r for r in rows if start - 0.5 <= r[0] <= start]
draft = sum(r[2] for r in settled) / len(settled)
print(f"cup: {mass:.2f} kg, footprint {footprint:.4f} m², height {height:.2f} m")
print(f"empty, the {0.5:.1f} s before the nozzle opens: draft {1e3 * draft:.1f} mm, "
      f"Archimedes {1e3 * archimedes:.1f} mm ({100 * (draft / archimedes - 1):+.1f}%), "
      f"largest tilt {max(r[3] for r in settled):.2f}°")
under = next((r[0] for r in rows if r[2] > height), None)
print(f"the rim goes under at t = {under:.2f} s" if under is not None else "the rim stays above the surface")
last = [r for r in rows if r[0] >= rows[-1][0] - 0.5]
print(f"the last 0.5 s: bottom {1e3 * (sum(r[1] for r in last) / len(last) - floor):.1f} mm above the floor "
      f"({(sum(r[1] for r in last) / len(last) - floor) / spacing:.1f} spacings); "
      f"largest tilt over the run {max(r[3] for r in rows):.2f}°")
print(f"{summary['leaked_total']} leaked, {summary['emitted']} particles emitted, "
      f"momentum budget's relative residual {summary['momentum']['relative_residual']:.1e}")
