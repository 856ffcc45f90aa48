# Runs scenes/floating_box_500.json or scenes/sinking_sphere.json in SPlisHSPlasH (pysplishsplash wheel) with the body as a dynamic rigid body, and reads both codes' body poses into one draft measure.
#
# Run it with the venv from setup.sh (it re-executes itself once with the system libGL.so.1 preloaded and
# OMP_NUM_THREADS set, as plate.py does):
#   target/splash-venv/bin/python bench-harness/splash/floating.py --scene box --dt 0.005
#   target/splash-venv/bin/python bench-harness/splash/floating.py --scene box --read-thinwall DIR
# The first runs the peer; the second measures a finished `thinwall run` directory (bodies.jsonl,
# summary.json) the same way. Each prints one JSON line; the simulator's own log goes to
# <out-dir>/simulator.log and the body's pose per frame (25 a second) to <out-dir>/poses.jsonl.
#
# Scene (metres), as the Thinwall scenes:
#   particle radius r = 0.005 (spacing 0.01); fluid: the lattice Thinwall puts in its fluid box (first centre
#     half a spacing inside each face): 60 x 20 x 40 = 48,000 particles (box), 40 x 20 x 40 = 32,000 (sphere),
#     checked after loading;
#   tank: closed box (0,0,0)-(0.6,0.5,0.4) (box) or (0.4,0.4,0.4) (sphere) as a triangle mesh, static wall;
#   body: box 0.24 x 0.12 x 0.24 centred at (0.30,0.265,0.20), 500 kg/m^3, or a sphere of radius 0.06 at
#     (0.2,0.31,0.2), 2000 kg/m^3 (a UV sphere of 32 rings, its vertices on the sphere), dynamic rigid body;
#   gravity (0,-9.81,0); DFSPH (simulationMethod 4) at a fixed step --dt (cflMethod 0); 3 s simulated;
#   boundary: the library's default (Akinci et al. 2012, particles sampled on the meshes);
#   rigid bodies: the wheel's position-based dynamics; body-tank contact needs collision objects, so the
#     tank is an inverted box and the body a box or sphere of its own size (without them the sphere
#     falls through the floor); everything else the library's defaults (effective_params.json).
#
# Draft (both codes, from the poses): the free surface L where the fluid's lattice volume N s^3 and the
# body's submerged volume fill the tank's floor area, A L = N s^3 + A_box (L - bottom) for the upright box
# (clamped to its height), minus the body's lowest point `bottom`; the mean over the frames of the last
# 0.5 s, with the largest tilt of the body's up axis there. The sphere: its lowest point's mean height
# above the floor over the same frames.
import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

sys.dont_write_bytecode = True  # importing plate.py must not leave a __pycache__ in the tree
sys.path.insert(0, str(Path(__file__).resolve().parent))
from plate import StdoutToFile, ensure_environment, solver_iterations  # noqa: E402  (helpers shared with the plate)
from run import effective_settings  # noqa: E402

RADIUS = 0.005
SPACING = 2.0 * RADIUS
FRAME = 1.0 / 25.0  # Thinwall's frame rate in both scenes
WINDOW = 0.5
LEFT_TANK = 0.01  # a run whose fluid is more than this fraction outside the tank has failed
RHO_FLUID = 1000.0
SCENES = {
    "box": {
        "thinwall_scene": "scenes/floating_box_500.json",
        "tank": (0.6, 0.5, 0.4),
        "depth": 0.2,
        "body": {"kind": "box", "center": (0.30, 0.265, 0.20), "size": (0.24, 0.12, 0.24)},
        "density": 500.0,
    },
    "sphere": {
        "thinwall_scene": "scenes/sinking_sphere.json",
        "tank": (0.4, 0.4, 0.4),
        "depth": 0.2,
        "body": {"kind": "sphere", "center": (0.2, 0.31, 0.2), "radius": 0.06},
        "density": 2000.0,
    },
}


def parse_args(argv):
    p = argparse.ArgumentParser(description="Float a box (or sink a sphere) in SPlisHSPlasH; measure the draft.")
    p.add_argument("--scene", choices=sorted(SCENES), default="box")
    p.add_argument("--dt", type=float, default=None, help="fixed time step in s (e.g. 0.005, 0.01, 0.02)")
    p.add_argument("--stop-at", type=float, default=3.0, help="simulated seconds (default 3.0)")
    p.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    p.add_argument("--max-wall", type=float, default=900.0,
                   help="stop the run after this many seconds of stepping and report how far it got (default 900)")
    p.add_argument("--stop-outside", type=float, default=LEFT_TANK,
                   help="stop the run as failed once this fraction of the fluid is outside the tank at a frame "
                        "(default 0.01; the fluid does not come back through the wall's particles)")
    p.add_argument("--out-dir", default=None,
                   help="where the scene, meshes, log and poses go (default target/splash-out/<run name>)")
    p.add_argument("--wall-offset", type=float, default=0.5 * SPACING,
                   help="first centres this far from the tank's walls and floor (default half a spacing, Thinwall's "
                        "lattice; one spacing is run.py's for this boundary); the particle count follows")
    p.add_argument("--read-thinwall", default=None, metavar="DIR",
                   help="measure this `thinwall run` directory instead of running the peer")
    args = p.parse_args(argv)
    if args.read_thinwall is None and args.dt is None:
        p.error("--dt is required to run the peer")
    return args


def write_obj(path, vertices, triangles):
    lines = ["v %.9g %.9g %.9g" % v for v in vertices]
    lines += ["f %d %d %d" % (a + 1, b + 1, c + 1) for a, b, c in triangles]
    Path(path).write_text("\n".join(lines) + "\n")


def box_mesh(half):
    """Closed box centred at the origin, counter-clockwise seen from outside; vertex 3 - vertex 0 is +y."""
    x, y, z = half
    v = [(-x, -y, -z), (x, -y, -z), (x, y, -z), (-x, y, -z), (-x, -y, z), (x, -y, z), (x, y, z), (-x, y, z)]
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)]
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return v, tris


def sphere_mesh(radius, rings=32, segments=64):
    """UV sphere centred at the origin with its poles on y (vertex 0 the top one), outward winding."""
    v = [(0.0, radius, 0.0)]
    for i in range(1, rings):
        theta = math.pi * i / rings
        for j in range(segments):
            phi = 2.0 * math.pi * j / segments
            v.append((radius * math.sin(theta) * math.cos(phi), radius * math.cos(theta),
                      radius * math.sin(theta) * math.sin(phi)))
    v.append((0.0, -radius, 0.0))
    bottom = len(v) - 1

    def ring(i, j):
        return 1 + (i - 1) * segments + j % segments

    tris = []
    for j in range(segments):
        tris.append((0, ring(1, j + 1), ring(1, j)))
        tris.append((bottom, ring(rings - 1, j), ring(rings - 1, j + 1)))
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)
            tris += [(a, b, c), (a, c, d)]
    return v, tris


def fluid_counts(spec, offset):
    """Particles per axis with the first centre `offset` from the walls, the top one at least s/2 below the
    scene's water depth: Thinwall's lattice at offset s/2."""
    tank, depth = spec["tank"], spec["depth"]
    n = [int(math.floor((tank[0] - 2 * offset) / SPACING + 1e-9)) + 1,
         int(math.floor((depth - offset - 0.5 * SPACING) / SPACING + 1e-9)) + 1,
         int(math.floor((tank[2] - 2 * offset) / SPACING + 1e-9)) + 1]
    return n


def fluid_block(counts, offset):
    """FluidBlock start/end that put the first centre at `offset` on every axis, then one every s.

    SPlisHSPlasH (denseMode 0) puts the first centre at start + 2r and fits round((end - start) / 2r) - 1
    per axis, so start = offset - 2r and end = start + (n + 1) * 2r.
    """
    first = offset
    start = [first - SPACING] * 3
    end = [start[k] + (counts[k] + 1) * SPACING for k in range(3)]
    last = [first + (counts[k] - 1) * SPACING for k in range(3)]
    return [first] * 3, last, start, end


def build_scene(args, spec, tank_mesh, body_mesh):
    tank = spec["tank"]
    body = spec["body"]
    _, _, start, end = fluid_block(fluid_counts(spec, args.wall_offset), args.wall_offset)
    if body["kind"] == "box":
        collision = {"collisionObjectType": 2, "collisionObjectScale": list(body["size"])}
    else:
        collision = {"collisionObjectType": 1, "collisionObjectScale": [body["radius"]] * 3}
    config = {
        "particleRadius": RADIUS,
        "simulationMethod": 4,  # DFSPH
        "gravitation": [0.0, -9.81, 0.0],
        "stopAt": args.stop_at,
        "cflMethod": 0,  # fixed step
        "timeStepSize": args.dt,
        "boundaryHandlingMethod": 0,  # the library's default, Akinci et al. 2012
        "enablePartioExport": False,
        "enableVTKExport": False,
        "enableRigidBodyExport": False,
        "enableRigidBodyVTKExport": False,
        "enableStateExport": False,
        "dataExportFPS": 25,
        "numberOfStepsPerRenderUpdate": 1,
    }
    common = {"rotationAxis": [1.0, 0.0, 0.0], "rotationAngle": 0.0, "scale": [1.0, 1.0, 1.0]}
    return {
        "Configuration": config,
        "Materials": [{"id": "Fluid", "density0": RHO_FLUID}],
        "RigidBodies": [
            dict(common, geometryFile=str(tank_mesh), translation=[0.5 * c for c in tank], isDynamic=False,
                 isWall=True, mapInvert=True, invertSDF=True, collisionObjectType=2,
                 collisionObjectScale=list(tank)),
            dict(common, geometryFile=str(body_mesh), translation=list(body["center"]), isDynamic=True,
                 density=spec["density"], isWall=False, **collision),
        ],
        "FluidBlocks": [{"id": "Fluid", "denseMode": 0, "start": start, "end": end,
                         "translation": [0.0, 0.0, 0.0], "scale": [1.0, 1.0, 1.0]}],
    }


def angle_deg(u):
    n = math.sqrt(sum(c * c for c in u))
    return math.degrees(math.acos(max(-1.0, min(1.0, u[1] / n)))) if n > 0 else 0.0


def quat_rotate(q, p):
    """p rotated by the unit quaternion q = [w, x, y, z]."""
    w, x, y, z = q
    px, py, pz = p
    # t = 2 q_v x p; p' = p + w t + q_v x t
    tx, ty, tz = 2 * (y * pz - z * py), 2 * (z * px - x * pz), 2 * (x * py - y * px)
    return (px + w * tx + (y * tz - z * ty), py + w * ty + (z * tx - x * tz), pz + w * tz + (x * ty - y * tx))


def submerged_level(fluid_volume, tank_area, box_area, box_height, bottom):
    """Level L with A L = V + A_box clamp(L - bottom, 0, H), by bisection (as the buoyancy study solves it)."""
    lo, hi = min(bottom, 0.0) - 1e3, fluid_volume / tank_area + 1e3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if tank_area * mid < fluid_volume + box_area * min(max(mid - bottom, 0.0), box_height):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def measure(spec, particles, poses, stop_at):
    """Draft (box) or height above the floor (sphere), means over the frames of the last WINDOW seconds."""
    end = poses[-1]["t"] if poses else 0.0
    window = [p for p in poses if p["t"] >= stop_at - WINDOW - 1e-6]
    if not window:
        return {"frames": 0}
    body = spec["body"]
    tilt = max(p["tilt_deg"] for p in window)
    bottom = sum(p["bottom"] for p in window) / len(window)
    out = {"frames": len(window), "bottom_m": round(bottom, 6), "max_tilt_deg": round(tilt, 3),
           "last_pose_time_s": round(end, 4)}
    if body["kind"] == "box":
        sx, sy, sz = body["size"]
        tank = spec["tank"]
        fluid = particles * SPACING ** 3
        levels = [submerged_level(fluid, tank[0] * tank[2], sx * sz, sy, p["bottom"]) for p in window]
        draft = sum(lv - p["bottom"] for lv, p in zip(levels, window)) / len(window)
        archimedes = spec["density"] / RHO_FLUID * sy
        out.update({"level_m": round(sum(levels) / len(levels), 6), "draft_m": round(draft, 6),
                    "archimedes_m": archimedes, "draft_error": round((draft - archimedes) / archimedes, 5)})
    else:
        out.update({"height_above_floor_m": round(bottom, 6)})
    return out


def read_thinwall(args, spec):
    """Poses of a finished `thinwall run` directory, measured as the peer's are (X = R x + T, x the scene's frame)."""
    run = Path(args.read_thinwall)
    summary = json.loads((run / "summary.json").read_text())
    scene = json.loads((run / "scene.json").read_text())
    stop_at = float(scene.get("duration", args.stop_at))
    body = spec["body"]
    c = body["center"]
    if body["kind"] == "box":
        h = [0.5 * s for s in body["size"]]
        corners = [(c[0] + sx * h[0], c[1] + sy * h[1], c[2] + sz * h[2])
                   for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    poses = []
    for line in (run / "bodies.jsonl").read_text().splitlines():
        f = json.loads(line)
        q, t = f["rotation"], f["translation"]
        if body["kind"] == "box":
            bottom = min(quat_rotate(q, p)[1] + t[1] for p in corners)
        else:
            bottom = f["center_of_mass"][1] - body["radius"]
        poses.append({"t": f["time"], "bottom": bottom, "tilt_deg": angle_deg(quat_rotate(q, (0.0, 1.0, 0.0))),
                      "com": f["center_of_mass"]})
    completed = summary.get("status") != "failed"
    result = {
        "code": "thinwall",
        "scene": args.scene,
        "dt": (scene.get("time_step") or {}).get("fixed"),  # a run that fails at step 0 reports no step
        "status": "completed" if completed else "failed",
        "error": summary.get("error"),
        "particles": summary.get("particles"),
        "steps": summary.get("steps"),
        "sim_time_s": summary.get("simulated_time"),
        "wall_s": summary.get("wall_time"),
        "leaked": summary.get("leaked_total"),
        "solver_iterations_mean": (summary.get("solver_iterations") or {}).get("mean"),
    }
    result.update(measure(spec, summary.get("particles", 0), poses, stop_at) if completed else {"frames": 0})
    print(json.dumps(result), flush=True)


def body_state(rb, kind):
    """Lowest point, up-axis tilt and centre of the rigid body from its world-space mesh vertices."""
    import numpy as np
    v = np.asarray(rb.getVertices(), dtype=np.float64)
    centre = [float(a) for a in rb.getPosition()]
    up = v[3] - v[0] if kind == "box" else v[0] - np.asarray(centre)
    return {"bottom": float(v[:, 1].min()), "tilt_deg": angle_deg([float(a) for a in up]), "com": centre}


def fluid_check(sph, spec, rb):
    """Fluid particles outside the tank, and inside the body, at the end (the peer's leaks)."""
    import numpy as np
    model = sph.Simulation.getCurrent().getFluidModel(0)
    n = model.numActiveParticles()
    x = np.frombuffer(model.getFieldBuffer("position"), dtype=np.float32).reshape(-1, 3)[:n].astype(np.float64)
    inside_tank = np.all((x >= 0.0) & (x <= np.array(spec["tank"])), axis=1)
    v = np.asarray(rb.getVertices(), dtype=np.float64)
    body = spec["body"]
    if body["kind"] == "box":
        o = v[0]
        axes = [v[1] - v[0], v[3] - v[0], v[4] - v[0]]  # +x, +y, +z edges
        local = np.stack([(x - o) @ a / (a @ a) for a in axes], axis=1)
        in_body = np.all((local > 0.0) & (local < 1.0), axis=1)
    else:
        centre = np.asarray(rb.getPosition(), dtype=np.float64)
        in_body = np.linalg.norm(x - centre, axis=1) < body["radius"]
    finite = bool(np.all(np.isfinite(x)))
    return n, int(n - inside_tank.sum()), int(in_body.sum()), finite, x


def main(argv):
    args = parse_args(argv)
    spec = SCENES[args.scene]
    if args.read_thinwall is not None:
        read_thinwall(args, spec)
        return
    ensure_environment(args.threads, "floating.py")

    import numpy as np
    from importlib.metadata import version as pkg_version
    import pysplishsplash as sph

    name = f"float_{args.scene}_dt{args.dt:g}_off{args.wall_offset:g}"
    root = Path(__file__).resolve().parents[2]
    out = (Path(args.out_dir) if args.out_dir else root / "target" / "splash-out" / name).resolve()
    out.mkdir(parents=True, exist_ok=True)
    tank_mesh, body_mesh = out / "tank.obj", out / "body.obj"
    write_obj(tank_mesh, *box_mesh([0.5 * c for c in spec["tank"]]))
    body = spec["body"]
    if body["kind"] == "box":
        write_obj(body_mesh, *box_mesh([0.5 * s for s in body["size"]]))
    else:
        write_obj(body_mesh, *sphere_mesh(body["radius"]))
    scene = build_scene(args, spec, tank_mesh, body_mesh)
    scene_path = out / "scene.json"
    scene_path.write_text(json.dumps(scene, indent=2) + "\n")
    log_path = out / "simulator.log"
    counts = fluid_counts(spec, args.wall_offset)
    first, last, start, end = fluid_block(counts, args.wall_offset)
    expected = counts[0] * counts[1] * counts[2]

    times, poses = [], []
    state = {"next_frame": FRAME, "stopped": None}
    pose_file = open(out / "poses.jsonl", "w")

    def finish(base, sim_time, status):
        """Measure and report; called at the end of the run or when the wall limit stops it."""
        rb = sph.Simulation.getCurrent().getBoundaryModel(1).getRigidBodyObject()
        n, outside, in_body, finite, x = fluid_check(sph, spec, rb)
        b = body_state(rb, body["kind"])
        sane = finite and all(math.isfinite(c) for c in b["com"]) and 0.0 <= b["com"][1] <= spec["tank"][1]
        steps = len(times)
        wall = times[-1][0] - times[0][0] if steps > 1 else 0.0
        cpu = times[-1][1] - times[0][1] if steps > 1 else 0.0
        if status == "completed" and (not sane or outside > LEFT_TANK * n):
            status = "failed"
        result = {
            "code": "splishsplash",
            "scene": args.scene,
            "dt": args.dt,
            "status": status,
            "particles": n,
            "steps": steps,
            "timed_steps": steps - 1,
            "sim_time_s": sim_time,
            # end of step 1 to the end of the last step (loading, sampling and the first step left out)
            "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3),
            "threads": args.threads,
            "outside_tank": outside,
            "inside_body": in_body,
            "final_com": [round(c, 5) for c in b["com"]],
            "wall_offset": args.wall_offset,
            "version": pkg_version("pysplishsplash"),
        }
        if status == "completed":
            result.update(measure(spec, n, poses, args.stop_at))
        return result

    with StdoutToFile(log_path) as redirect:
        base = sph.Exec.SimulatorBase()
        base.init(sceneFile=str(scene_path), useCache=False, outputDir=str(out / "output"),
                  initialPause=False, useGui=False, stopAt=args.stop_at)
        base.initSimulation()
        sim = sph.Simulation.getCurrent()
        model = sim.getFluidModel(0)
        n0 = model.numActiveParticles()
        x0 = np.frombuffer(model.getFieldBuffer("position"), dtype=np.float32).reshape(-1, 3)[:n0]
        placement_ok = (n0 == expected and np.allclose(x0.min(axis=0), first, atol=1e-5)
                        and np.allclose(x0.max(axis=0), last, atol=1e-5))
        placement = {"ok": bool(placement_ok), "particles_loaded": int(n0),
                     "first_centre": [round(float(c), 5) for c in x0.min(axis=0)],
                     "last_centre": [round(float(c), 5) for c in x0.max(axis=0)]}

        def on_step():
            times.append((time.perf_counter(), time.process_time()))
            t = sph.TimeManager.getCurrent().getTime()
            if t >= state["next_frame"] - 1e-6:
                state["next_frame"] += FRAME
                b = body_state(sim.getBoundaryModel(1).getRigidBodyObject(), body["kind"])
                b["t"] = t
                xs = np.frombuffer(model.getFieldBuffer("position"), dtype=np.float32).reshape(-1, 3)[:n0]
                gone = int(np.count_nonzero(~np.all((xs >= 0.0) & (xs <= np.array(spec["tank"])), axis=1)))
                b["outside_tank"] = gone
                poses.append(b)
                pose_file.write(json.dumps(b) + "\n")
                pose_file.flush()
                if gone > args.stop_outside * n0 and not state["stopped"]:
                    state["stopped"] = f"failed: {gone} particles outside the tank at t = {t:.3f} s"
            limit = len(times) > 1 and times[-1][0] - times[0][0] > args.max_wall
            if limit or state["stopped"]:
                # runSimulation cannot be left early from here: report how far it got and leave.
                result = finish(base, t, state["stopped"] or "stopped at the wall limit")
                result["placement"] = placement
                (out / "result.json").write_text(json.dumps(result) + "\n")
                os.write(redirect.saved, (json.dumps(result) + "\n").encode())
                os._exit(3)

        base.setTimeStepCB(on_step)
        base.runSimulation()
        sim_time = sph.TimeManager.getCurrent().getTime()
        eff = effective_settings(sph, base)
        result = finish(base, sim_time, "completed")
        base.cleanup()
    pose_file.close()

    result["placement"] = placement
    result["mean_iterations"] = solver_iterations(log_path.read_text(errors="replace"))
    (out / "effective_params.json").write_text(json.dumps(eff, indent=2, default=str) + "\n")
    (out / "result.json").write_text(json.dumps(result) + "\n")
    print(json.dumps(result), flush=True)
    if not placement_ok:
        print(f"floating.py: fluid block mismatch: {placement}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
