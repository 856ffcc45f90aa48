# Times SPlisHSPlasH's DFSPH (pysplishsplash wheel) on scenes/plate.json's block onto a thin plate and counts the particles that end below the plate.
#
# Run it with the venv from setup.sh (it re-executes itself once with the system libGL.so.1 preloaded and
# OMP_NUM_THREADS set, as run.sh does for run.py):
#   target/splash-venv/bin/python bench-harness/splash/plate.py --dt 0.01
# Prints one JSON line on stdout; the simulator's own log goes to <out-dir>/simulator.log.
#
# Scene (metres), as scenes/plate.json:
#   particle radius r = 0.02 (spacing 0.04); fluid: 29 x 14 x 29 = 11,774 particles with centres on the lattice
#     Thinwall puts in [0.42,1.58] x [0.71,1.27] x [0.42,1.58]: first centre half a spacing inside the low corner,
#     i.e. centres 0.44..1.56 (x, z) and 0.73..1.25 (y); the count and bounds are checked after loading;
#   container: closed box (0,0,0)-(2,1.5,2) as a triangle mesh, static, fluid inside (inverted map);
#   plate: closed box (-0.04,0.5,-0.04)-(2.04,0.51,2.04) as a triangle mesh, static solid (it reaches into the walls);
#   gravity (0,-9.81,0); DFSPH (simulationMethod 4) at a fixed step --dt (cflMethod 0); 1 s simulated;
#   boundary: volume maps (boundaryHandlingMethod 2, Bender et al. 2019), map resolution the library's
#     default unless --map-resolution / --container-map-resolution are given;
#   everything else the library's defaults (read back and written to effective_params.json); no exporters.
# "Below the plate": fluid particles with y < 0.5 at the end.
import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.dont_write_bytecode = True  # importing run.py must not leave a __pycache__ in the tree
sys.path.insert(0, str(Path(__file__).resolve().parent))
from run import effective_settings, find_libgl, LIBGL  # noqa: E402  (helpers shared with the dam break)

RADIUS = 0.02
SPACING = 2.0 * RADIUS
BOX_MAX = (2.0, 1.5, 2.0)
PLATE = ((-0.04, 0.5, -0.04), (2.04, 0.51, 2.04))
# Thinwall's fluid block (scenes/plate.json) and the particles per axis it gets from it.
THINWALL_BLOCK = ((0.42, 0.71, 0.42), (1.58, 1.27, 1.58))
COUNTS = (29, 14, 29)
EXPECTED_PARTICLES = 11774


def parse_args(argv):
    p = argparse.ArgumentParser(description="Time SPlisHSPlasH DFSPH on the block-onto-a-thin-plate scene.")
    p.add_argument("--dt", type=float, required=True, help="fixed time step in s (e.g. 0.005, 0.01, 0.02, 0.03)")
    p.add_argument("--stop-at", type=float, default=1.0, help="simulated seconds (default 1.0)")
    p.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    p.add_argument("--map-resolution", default=None, metavar="NX,NY,NZ",
                   help="plate's volume-map resolution (default: leave the library's default)")
    p.add_argument("--container-map-resolution", default=None, metavar="NX,NY,NZ",
                   help="container's volume-map resolution (default: leave the library's default)")
    p.add_argument("--plate", default=None, metavar="X0,Y0,Z0,X1,Y1,Z1",
                   help="plate box (default the scene's -0.04,0.5,-0.04,2.04,0.51,2.04; for checks only)")
    p.add_argument("--out-dir", default=None,
                   help="where the scene, meshes and the simulator's log go (default target/splash-out/<run name>)")
    return p.parse_args(argv)


def ensure_environment(threads, script="plate.py"):
    """Re-exec once with the preload and thread count in place: both must be set before the library loads.

    ``script`` names the caller in the error (the floating-body script shares this)."""
    want = str(threads)
    preload_ok = LIBGL in os.environ.get("LD_PRELOAD", "")
    if preload_ok and os.environ.get("OMP_NUM_THREADS") == want:
        return
    if os.environ.get("SPLASH_PLATE_REEXEC"):
        sys.exit(f"{script}: could not set LD_PRELOAD/OMP_NUM_THREADS")
    env = dict(os.environ, OMP_NUM_THREADS=want, SPLASH_PLATE_REEXEC="1")
    if not preload_ok:
        env["LD_PRELOAD"] = find_libgl() + (":" + env["LD_PRELOAD"] if env.get("LD_PRELOAD") else "")
    os.execve(sys.executable, [sys.executable] + sys.argv, env)


def resolution(text):
    if text is None:
        return None
    parts = [int(s) for s in text.split(",")]
    if len(parts) != 3 or min(parts) < 1:
        sys.exit(f"plate.py: bad map resolution {text!r} (want NX,NY,NZ)")
    return parts


def write_box(path, lo, hi):
    """Closed box lo-hi, triangles wound counter-clockwise seen from outside (normals point out)."""
    (a, b, c), (x, y, z) = lo, hi
    v = [(a, b, c), (x, b, c), (x, y, c), (a, y, c), (a, b, z), (x, b, z), (x, y, z), (a, y, z)]
    quads = [(1, 4, 3, 2), (5, 6, 7, 8),  # z = lo, z = hi
             (1, 2, 6, 5), (4, 8, 7, 3),  # y = lo, y = hi
             (1, 5, 8, 4), (2, 3, 7, 6)]  # x = lo, x = hi
    lines = ["v %.9g %.9g %.9g" % p for p in v]
    for i, j, k, l in quads:
        lines += [f"f {i} {j} {k}", f"f {i} {k} {l}"]
    Path(path).write_text("\n".join(lines) + "\n")


def block_placement():
    """FluidBlock start/end that reproduce Thinwall's centres.

    Thinwall: first centre at min + spacing/2, then as many per axis as fit (29, 14, 29 here).
    SPlisHSPlasH (FluidBlock, denseMode 0): first centre at start + 2r, round((end - start) / 2r) - 1
    per axis, so start = first - 2r and end = start + (n + 1) * 2r.
    """
    lo, _ = THINWALL_BLOCK
    first = [lo[k] + 0.5 * SPACING for k in range(3)]
    last = [first[k] + (COUNTS[k] - 1) * SPACING for k in range(3)]
    start = [first[k] - SPACING for k in range(3)]
    end = [start[k] + (COUNTS[k] + 1) * SPACING for k in range(3)]
    return first, last, start, end


def rigid_body(mesh, invert, res):
    body = {
        "geometryFile": str(mesh),
        "translation": [0.0, 0.0, 0.0],
        "rotationAxis": [1.0, 0.0, 0.0],
        "rotationAngle": 0.0,
        "scale": [1.0, 1.0, 1.0],
        "isDynamic": False,
        "isWall": invert,  # only affects rendering
        "mapInvert": invert,
        "mapThickness": 0.0,
    }
    if res is not None:
        body["mapResolution"] = res
    return body


def build_scene(args, container_mesh, plate_mesh, start, end):
    config = {
        "particleRadius": RADIUS,
        "simulationMethod": 4,  # DFSPH
        "gravitation": [0.0, -9.81, 0.0],
        "stopAt": args.stop_at,
        "cflMethod": 0,  # fixed step
        "timeStepSize": args.dt,
        "boundaryHandlingMethod": 2,  # volume maps, Bender et al. 2019
        "enablePartioExport": False,
        "enableVTKExport": False,
        "enableRigidBodyExport": False,
        "enableRigidBodyVTKExport": False,
        "enableStateExport": False,
        "dataExportFPS": 25,
        "numberOfStepsPerRenderUpdate": 1,
    }
    return {
        "Configuration": config,
        "Materials": [{"id": "Fluid", "density0": 1000.0}],
        "RigidBodies": [rigid_body(container_mesh, True, resolution(args.container_map_resolution)),
                        rigid_body(plate_mesh, False, resolution(args.map_resolution))],
        "FluidBlocks": [{
            "id": "Fluid",
            "denseMode": 0,
            "start": start,
            "end": end,
            "translation": [0.0, 0.0, 0.0],
            "scale": [1.0, 1.0, 1.0],
        }],
    }


class StdoutToFile:
    """Sends the C++ side's console log (fd 1) to a file so stdout carries only the JSON line."""

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(self.fd, 1)
        return self

    def __exit__(self, *exc):
        try:
            import ctypes
            ctypes.CDLL(None).fflush(None)
        except OSError:
            pass
        os.dup2(self.saved, 1)
        os.close(self.saved)
        os.close(self.fd)
        return False


def positions(sph):
    import numpy as np
    model = sph.Simulation.getCurrent().getFluidModel(0)
    n = model.numActiveParticles()
    x = np.frombuffer(model.getFieldBuffer("position"), dtype=np.float32).reshape(-1, 3)[:n].copy()
    v = np.frombuffer(model.getFieldBuffer("velocity"), dtype=np.float32).reshape(-1, 3)[:n].copy()
    return x, v


def map_log(log_text):
    """The simulator's own lines about the volume maps (domain and resolution), to show what it used."""
    keys = ("Domain - min", "Domain - max", "Set SDF resolution")
    return [line.strip() for line in log_text.splitlines() if any(k in line for k in keys)][:20]


def construction_ms(log_text):
    """The simulator's own timings of the SDF and volume-map construction, in ms, summed over the bodies."""
    out = {}
    for line in log_text.splitlines():
        for key, label in (("time SDF Construction:", "sdf"), ("time Volume Map Construction:", "volume_map")):
            if key in line:
                try:
                    out[label] = round(out.get(label, 0.0) + float(line.split(key)[1].split()[0]), 1)
                except (IndexError, ValueError):
                    pass
    return out


def solver_iterations(log_text):
    """The simulator's own mean pressure (density) and divergence iterations per step."""
    out = {}
    for line in log_text.splitlines():
        for key, label in (("Average number: DFSPH - iterations:", "pressure"),
                           ("Average number: DFSPH - iterationsV:", "divergence")):
            if key in line:
                try:
                    out[label] = round(float(line.split(key)[1].split()[0]), 2)
                except (IndexError, ValueError):
                    pass
    return out


def cpu_busy_s():
    """Seconds of CPU time all processes on the machine have used since boot (user+nice+system+irq+softirq+steal)."""
    try:
        fields = [int(t) for t in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def main(argv):
    args = parse_args(argv)
    ensure_environment(args.threads)

    import numpy as np
    from importlib.metadata import version as pkg_version
    import pysplishsplash as sph

    name = f"plate_dt{args.dt:g}"
    root = Path(__file__).resolve().parents[2]
    out = (Path(args.out_dir) if args.out_dir else root / "target" / "splash-out" / name).resolve()
    out.mkdir(parents=True, exist_ok=True)
    container_mesh, plate_mesh = out / "container.obj", out / "plate.obj"
    write_box(container_mesh, (0.0, 0.0, 0.0), BOX_MAX)
    plate = PLATE
    if args.plate is not None:
        c = [float(t) for t in args.plate.split(",")]
        if len(c) != 6 or not all(c[k] < c[k + 3] for k in range(3)):
            sys.exit(f"plate.py: bad --plate {args.plate!r}")
        plate = (tuple(c[:3]), tuple(c[3:]))
    write_box(plate_mesh, *plate)
    first, last, start, end = block_placement()
    scene = build_scene(args, container_mesh, plate_mesh, start, end)
    scene_path = out / "scene.json"
    scene_path.write_text(json.dumps(scene, indent=2) + "\n")
    log_path = out / "simulator.log"

    times = []
    with StdoutToFile(log_path):
        base = sph.Exec.SimulatorBase()
        t0 = time.perf_counter()
        base.init(sceneFile=str(scene_path), useCache=False, outputDir=str(out / "output"),
                  initialPause=False, useGui=False, stopAt=args.stop_at)
        t1 = time.perf_counter()
        base.initSimulation()
        t2 = time.perf_counter()
        x0, _ = positions(sph)
        base.setTimeStepCB(lambda: times.append((time.perf_counter(), time.process_time(), cpu_busy_s())))
        base.runSimulation()
        t3 = time.perf_counter()
        sim_time = sph.TimeManager.getCurrent().getTime()
        eff = effective_settings(sph, base)
        x, v = positions(sph)
        base.cleanup()

    log_text = log_path.read_text(errors="replace")
    n0 = len(x0)
    want_first = np.array(first, dtype=np.float32)
    want_last = np.array(last, dtype=np.float32)
    got_first, got_last = x0.min(axis=0), x0.max(axis=0)
    placement_ok = (n0 == EXPECTED_PARTICLES and np.allclose(got_first, want_first, atol=1e-5)
                    and np.allclose(got_last, want_last, atol=1e-5))
    if not placement_ok:
        print(f"plate.py: fluid block mismatch: {n0} particles, centres {got_first} - {got_last}, "
              f"want {EXPECTED_PARTICLES}, {want_first} - {want_last}", file=sys.stderr)

    steps = len(times)
    if steps < 2:
        sys.exit(f"plate.py: only {steps} step(s) ran; see {log_path}")
    # Timed window as run.py's: end of step 1 to end of the last step (no loading, no volume maps,
    # no first step).
    timed_steps = steps - 1
    wall = times[-1][0] - times[0][0]
    cpu = times[-1][1] - times[0][1]
    n = len(x)
    y = x[:, 1]
    inside = np.all((x >= 0.0) & (x <= np.array(BOX_MAX, dtype=np.float32)), axis=1)
    ts = eff["time_step"]
    result = {
        "scene": "plate",
        "method": "dfsph",
        "boundary": "bender2019",
        "dt": args.dt,
        "stop_at": args.stop_at,
        "sim_time_s": sim_time,
        "particles": n,
        "steps": steps,
        "timed_steps": timed_steps,
        "wall_s": round(wall, 4),
        "cpu_s": round(cpu, 3),
        "cores_busy": round(cpu / wall, 2) if wall > 0 else None,
        "particle_steps_per_s": round(n * timed_steps / wall, 1) if wall > 0 else None,
        "below_plate": int(np.count_nonzero(y < plate[0][1])),
        # the same, only those still inside the container (the others left it through a wall and fell)
        "below_plate_inside_box": int(np.count_nonzero((y < plate[0][1]) & inside)),
        # of those, how many are within 0.1 m of a side wall (came down a wall) rather than in the middle
        "below_plate_inside_box_near_side_wall": int(np.count_nonzero(
            (y < plate[0][1]) & inside & ((np.minimum(x[:, 0], BOX_MAX[0] - x[:, 0]) < 0.1)
                                          | (np.minimum(x[:, 2], BOX_MAX[2] - x[:, 2]) < 0.1)))),
        "in_plate": int(np.count_nonzero((y >= plate[0][1]) & (y <= plate[1][1]))),
        "outside_box": int(n - inside.sum()),
        "outside_by_face": {name: int(np.count_nonzero(cond)) for name, cond in (
            ("x<0", x[:, 0] < 0), ("x>2", x[:, 0] > BOX_MAX[0]), ("y<0", y < 0), ("y>1.5", y > BOX_MAX[1]),
            ("z<0", x[:, 2] < 0), ("z>2", x[:, 2] > BOX_MAX[2]))},
        "min_y": round(float(y.min()), 5),
        "max_y": round(float(y.max()), 5),
        "speed_max": round(float(np.linalg.norm(v, axis=1).max()), 3),
        # The wheel builds the volume maps inside runSimulation, before its first step: init_s is the
        # scene loading plus everything runSimulation does up to the end of step 1, less one mean
        # timed step (an estimate of step 1).
        "init_s": round((t2 - t0) + (times[0][0] - t2) - wall / timed_steps, 3),
        "load_s": round(t2 - t0, 3),
        "to_end_of_step1_s": round(times[0][0] - t2, 3),
        "map_construction_ms": construction_ms(log_text),
        "mean_iterations": solver_iterations(log_text),
        "run_simulation_s": round(t3 - t2, 3),
        "threads": args.threads,
        # cores the rest of the machine (other users, and the hypervisor's steal) kept busy in the timed window
        "other_cores_busy": (round(((times[-1][2] - times[0][2]) - cpu) / wall, 2)
                             if times[0][2] is not None and wall > 0 else None),
        "version": pkg_version("pysplishsplash"),
        "plate": [list(plate[0]), list(plate[1])],
        "map_resolution": {"plate": resolution(args.map_resolution) or "library default",
                           "container": resolution(args.container_map_resolution) or "library default"},
        "dfsph_defaults": {k: ts[k] for k in ("maxIterations", "maxError", "maxIterationsV", "maxErrorV",
                                              "enableDivergenceSolver") if k in ts},
        "support_radius": eff["support_radius"],
        "placement": {"ok": bool(placement_ok), "particles_loaded": n0,
                      "first_centre": [round(float(c), 5) for c in got_first],
                      "last_centre": [round(float(c), 5) for c in got_last],
                      "block_start": [round(c, 6) for c in start], "block_end": [round(c, 6) for c in end]},
        "map_log": map_log(log_text),
    }
    (out / "effective_params.json").write_text(json.dumps(eff, indent=2, default=str) + "\n")
    (out / "result.json").write_text(json.dumps(result) + "\n")
    print(json.dumps(result), flush=True)
    if not placement_ok:
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
