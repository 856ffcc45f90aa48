"""Rain into a cup: the distance field of an open mesh, then particles falling under
gravity and bounced off it by one collision step per time step.

    pip install ./python            # from the repository root
    python examples/cup_rain.py     # prints what stayed in the cup; cup_rain.png if matplotlib is installed

Units are SI: metres, seconds, m/s.
"""

import pathlib

import numpy as np

import thinwall

HERE = pathlib.Path(__file__).resolve().parent
vertices, faces = thinwall.load_mesh(HERE.parent / "scenes" / "cup.obj")  # radius 0.15 m, height 0.2 m
# An open cup has no inside: its field is unsigned (shell=True), with fluid on both sides.
grid = thinwall.mesh_sdf(vertices, faces, cell_size=0.01, shell=True)
body = thinwall.Body.from_dict({"shape": {"kind": "mesh", "path": str(HERE.parent / "scenes" / "cup.obj")},
                                "shell": True, "thickness": 0.01, "cell_size": 0.01, "restitution": 0.3})
print(grid, "| distance from the cup's centre to its wall:", body.grid.distance([[0.0, 0.1, 0.0]])[0], "m")

rng = np.random.default_rng(1)
positions = rng.uniform([-0.25, 0.3, -0.25], [0.25, 0.6, 0.25], size=(2000, 3))
velocities = np.zeros_like(positions)
gravity, dt = np.array([0.0, -9.81, 0.0]), 0.005
trace = [positions]
for step in range(200):
    velocities = velocities + gravity * dt
    positions, velocities, hits = thinwall.collide(body, positions, velocities, dt)
    trace.append(positions)

r = np.hypot(positions[:, 0], positions[:, 2])
inside = (r < 0.15) & (positions[:, 1] > 0.0) & (positions[:, 1] < 0.2)
print(f"{inside.sum()} of {len(positions)} particles are in the cup after {200 * dt:.1f} s")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot")
else:
    fig, ax = plt.subplots(figsize=(5, 5))
    nz, ny, nx = grid.shape
    k = nz // 2  # the field's slice through the cup's axis, z = 0
    (x0, y0, _), h = grid.origin, grid.cell_size
    extent = (x0, x0 + h * (nx - 1), y0, y0 + h * (ny - 1))
    ax.contour(grid.values[k], levels=[0.01], extent=extent, colors="k")
    ax.scatter(positions[:, 0], positions[:, 1], s=2, c=np.where(inside, "tab:blue", "tab:orange"))
    # The cup and what is in it; the particles that missed it have fallen out of the picture.
    ax.set(xlim=(-0.3, 0.3), ylim=(-0.1, 0.4), xlabel="x (m)", ylabel="y (m)", aspect="equal",
           title="after 1 s: in the cup (blue), cup wall at 10 mm")
    fig.savefig(HERE / "cup_rain.png", dpi=100)
    print("wrote", HERE / "cup_rain.png")
