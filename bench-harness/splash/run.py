# Times a SPlisHSPlasH dam break (WCSPH or DFSPH, via the pysplishsplash wheel) for the speed comparison with sph-core.
#
# Run it through run.sh (which preloads the system libGL.so.1 and sets OMP_NUM_THREADS);
# the venv comes from setup.sh. Prints one JSON line on stdout; the simulator's own log goes to stderr.
#
# Scene (all lengths in metres, particle radius r, spacing 2r):
#   container: closed box (0,0,0)-(4.0,3.0,1.6), written as a triangle mesh, static wall;
#   fluid: N^3 (or --block NX NY NZ) particles on a cubic lattice of spacing 2r, centres at d + 2r*i on every axis,
#          d = --wall-offset (default 2r = one spacing) from the walls x=0, y=0, z=0;
#   gravity (0,-9.81,0); support radius 4r (library default); cubic spline kernel (3D forces the precomputed cubic);
#   WCSPH: p = k((rho/rho0)^7 - 1), k = --stiffness (default 50000 Pa; the library's own default of 50 Pa lets
#          the column sink through the floor), fixed step --dt (default 5e-4 s);
#   DFSPH: library defaults, adaptive CFL step unless --dt is given;
#   viscosity: library default (standard SPH viscosity, 0.01 m^2/s), XSPH off unless --xsph;
#   boundary: library default (Akinci et al. 2012: wall particles sampled on the box's triangles).
# A first centre only r from the wall particles overlaps them enough to blow a stiff WCSPH run apart.
import argparse
import json
import os
import sys
import time
from pathlib import Path

BOX_MAX = (4.0, 3.0, 1.6)
METHODS = {"wcsph": 0, "dfsph": 4}
BOUNDARY = {"akinci2012": 0, "koschier2017": 1, "bender2019": 2}
LIBGL = "libGL.so.1"


def parse_args(argv):
    p = argparse.ArgumentParser(description="Time a SPlisHSPlasH dam break.")
    p.add_argument("--method", choices=sorted(METHODS), default="wcsph")
    p.add_argument("--particles-per-side", type=int, default=34, metavar="N",
                   help="fluid block of N^3 particles (default 34 = 39,304)")
    p.add_argument("--block", type=int, nargs=3, default=None, metavar=("NX", "NY", "NZ"),
                   help="fluid block of NX x NY x NZ particles instead of N^3 (e.g. 80 64 38 = 194,560)")
    p.add_argument("--radius", type=float, default=0.02, help="particle radius r in m (default 0.02)")
    p.add_argument("--dt", type=float, default=None,
                   help="fixed time step in s (default 5e-4 for WCSPH; DFSPH defaults to adaptive)")
    p.add_argument("--cfl", default=None, metavar="FACTOR|default",
                   help="adaptive time step with this CFL factor ('default' = library's factor); "
                        "--dt then is the first step and the cap")
    p.add_argument("--stop-at", type=float, default=0.5, help="simulated seconds (default 0.5)")
    p.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    p.add_argument("--boundary", choices=sorted(BOUNDARY), default="akinci2012",
                   help="boundary handling (default akinci2012 = library default, wall particles)")
    p.add_argument("--stiffness", type=float, default=50000.0,
                   help="WCSPH EOS stiffness k in Pa (default 50000; 0 = leave the library default, 50)")
    p.add_argument("--xsph", type=float, default=0.0,
                   help="XSPH coefficient among fluid particles (default 0 = library default, off)")
    p.add_argument("--wall-offset", type=float, default=None,
                   help="distance from the walls to the first particle centres (default 2r)")
    p.add_argument("--out-dir", default=None,
                   help="where the scene, mesh and the simulator's log go (default target/splash-out/<run name>)")
    return p.parse_args(argv)


def ensure_environment(args):
    """Re-exec once with the preload and thread count in place: both must be set before the library loads."""
    want_threads = str(args.threads)
    preload_ok = LIBGL in os.environ.get("LD_PRELOAD", "")
    if preload_ok and os.environ.get("OMP_NUM_THREADS") == want_threads:
        return
    if os.environ.get("SPLASH_BENCH_REEXEC"):
        sys.exit("run.py: could not set LD_PRELOAD/OMP_NUM_THREADS; use run.sh")
    env = dict(os.environ, OMP_NUM_THREADS=want_threads, SPLASH_BENCH_REEXEC="1")
    if not preload_ok:
        env["LD_PRELOAD"] = find_libgl()
    os.execve(sys.executable, [sys.executable] + sys.argv, env)


def find_libgl():
    for d in ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib"):
        path = os.path.join(d, LIBGL)
        if os.path.exists(path):
            return path
    sys.exit("run.py: libGL.so.1 not found; on Debian: apt-get install -y libgl1")


def write_box_obj(path, hi):
    """Closed box (0,0,0)-hi, triangles wound counter-clockwise seen from outside."""
    x, y, z = hi
    v = [(0, 0, 0), (x, 0, 0), (x, y, 0), (0, y, 0), (0, 0, z), (x, 0, z), (x, y, z), (0, y, z)]
    quads = [(1, 4, 3, 2),  # z = 0
             (5, 6, 7, 8),  # z = max
             (1, 2, 6, 5),  # y = 0
             (4, 8, 7, 3),  # y = max
             (1, 5, 8, 4),  # x = 0
             (2, 3, 7, 6)]  # x = max
    lines = ["v %.9g %.9g %.9g" % p for p in v]
    for a, b, c, d in quads:
        lines.append(f"f {a} {b} {c}")
        lines.append(f"f {a} {c} {d}")
    Path(path).write_text("\n".join(lines) + "\n")


def fluid_block(counts, r, offset):
    """FluidBlock bounds that give counts[k] particles along axis k with the first centre at `offset`.

    The library puts the first particle at start + 2r and fits round(extent / 2r) - 1 per axis,
    so start = offset - 2r and extent = (n + 1) * 2r.
    """
    lo = offset - 2.0 * r
    return [lo] * 3, [lo + (n + 1) * 2.0 * r for n in counts]


def block_counts(args):
    """Particles per axis: --block, or --particles-per-side on every axis."""
    return list(args.block) if args.block else [args.particles_per_side] * 3


def build_scene(args, mesh_path, dt, cfl):
    r = args.radius
    offset = 2.0 * r if args.wall_offset is None else args.wall_offset
    counts = block_counts(args)
    if min(counts) < 1:
        sys.exit(f"run.py: particle counts must be positive, got {counts}")
    start, end = fluid_block(counts, r, offset)
    for axis, (n, top) in enumerate(zip(counts, BOX_MAX)):
        if offset + (n - 1) * 2.0 * r + offset > top + 1e-12:
            sys.exit(f"run.py: {n} particles do not fit in the box along axis {axis}")
    last_centre = [offset + (n - 1) * 2.0 * r for n in counts]
    config = {
        "particleRadius": r,
        "simulationMethod": METHODS[args.method],
        "gravitation": [0.0, -9.81, 0.0],
        "stopAt": args.stop_at,
        "boundaryHandlingMethod": BOUNDARY[args.boundary],
        # nothing is written while stepping: every exporter off, state export off
        "enablePartioExport": False,
        "enableVTKExport": False,
        "enableRigidBodyExport": False,
        "enableRigidBodyVTKExport": False,
        "enableStateExport": False,
        "dataExportFPS": 25,
        "numberOfStepsPerRenderUpdate": 1,
    }
    if cfl is None:
        config["cflMethod"] = 0  # fixed step
        config["timeStepSize"] = dt
    else:
        config["cflMethod"] = 1  # standard CFL
        if dt is not None:  # first step and cap; otherwise the library's (1e-3 s first, 5e-3 s cap)
            config["timeStepSize"] = dt
            config["cflMaxTimeStepSize"] = dt
        if cfl != "default":
            config["cflFactor"] = float(cfl)
    if args.method == "wcsph" and args.stiffness:
        # the time-step method's parameters are read from a block named after the method
        config["WCSPH"] = {"stiffness": args.stiffness}
    material = {"id": "Fluid", "density0": 1000.0}
    if args.xsph:
        material["XSPH"] = {"xsph": args.xsph}  # sub-model parameters sit in a block named after it
    scene = {
        "Configuration": config,
        "Materials": [material],
        "RigidBodies": [{
            "geometryFile": str(mesh_path),
            "translation": [0.0, 0.0, 0.0],
            "rotationAxis": [1.0, 0.0, 0.0],
            "rotationAngle": 0.0,
            "scale": [1.0, 1.0, 1.0],
            "isDynamic": False,
            "isWall": True,
            "mapInvert": True,
            "mapThickness": 0.0,
            "mapResolution": [40, 30, 16],
        }],
        "FluidBlocks": [{
            "id": "Fluid",
            "denseMode": 0,
            "start": start,
            "end": end,
            "translation": [0.0, 0.0, 0.0],
            "scale": [1.0, 1.0, 1.0],
        }],
    }
    placement = {"first_centre": offset, "last_centre": last_centre,
                 "block_start": start[0], "block_end": end[0]}
    return scene, placement


def read_params(obj):
    """name -> value of every numeric/bool/string parameter of a ParameterObject."""
    out = {}
    for i in range(obj.numParameters()):
        name = obj.getName(i)
        t = obj.getType(i)
        try:
            if t in (obj.FLOAT, obj.DOUBLE):
                out[name] = obj.getValueFloat(i)
            elif t == obj.BOOL:
                out[name] = obj.getValueBool(i)
            elif t in (obj.UINT8, obj.UINT16, obj.UINT32):
                out[name] = obj.getValueUInt(i)
            elif t in (obj.INT8, obj.INT16, obj.INT32, obj.ENUM):
                out[name] = obj.getValueInt(i)
            elif t == obj.STRING:
                out[name] = obj.getValueString(i)
            elif t in (obj.VEC_FLOAT, obj.VEC_DOUBLE):
                out[name] = [float(c) for c in obj.getVec3ValueReal(i)]
        except Exception:  # write-only or odd-sized vectors: not needed for the report
            pass
    return out


def final_state(sph):
    """Where the fluid ended up, to tell a settled dam break from a blown-up or collapsed one."""
    import numpy as np
    model = sph.Simulation.getCurrent().getFluidModel(0)
    n = model.numActiveParticles()
    x = np.frombuffer(model.getFieldBuffer("position"), dtype=np.float32).reshape(-1, 3)[:n]
    v = np.frombuffer(model.getFieldBuffer("velocity"), dtype=np.float32).reshape(-1, 3)[:n]
    rho = np.frombuffer(model.getFieldBuffer("density"), dtype=np.float32)[:n]
    inside = np.all((x >= 0.0) & (x <= np.array(BOX_MAX, dtype=np.float32)), axis=1)
    return {"min": [round(float(a), 4) for a in x.min(axis=0)],
            "max": [round(float(a), 4) for a in x.max(axis=0)],
            "density_mean": round(float(rho.mean()), 2), "density_max": round(float(rho.max()), 2),
            "speed_max": round(float(np.linalg.norm(v, axis=1).max()), 3),
            "outside_box": int(n - inside.sum())}


def effective_settings(sph, base):
    sim = sph.Simulation.getCurrent()
    model = sim.getFluidModel(0)
    eff = {"simulation": read_params(sim), "time_step": read_params(sim.getTimeStep()),
           "fluid": read_params(model), "support_radius": sim.getSupportRadius(),
           "time_manager": read_params(sph.TimeManager.getCurrent()),
           "simulator": read_params(base)}
    for key, getter in (("viscosity", "getViscosityBase"), ("xsph", "getXSPH")):
        sub = getattr(model, getter, lambda: None)()
        if sub is not None:
            eff[key] = read_params(sub)
    return eff


class StdoutToStderr:
    """Sends the C++ side's console log (fd 1) to stderr so stdout carries only the JSON line."""

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        os.dup2(2, 1)
        return self

    def __exit__(self, *exc):
        try:
            import ctypes
            ctypes.CDLL(None).fflush(None)
        except OSError:
            pass
        os.dup2(self.saved, 1)
        os.close(self.saved)
        return False


def main(argv):
    args = parse_args(argv)
    ensure_environment(args)

    if args.method == "wcsph" and args.cfl is not None:
        sys.exit("run.py: --cfl is for dfsph; WCSPH runs with a fixed --dt")
    cfl = args.cfl
    if args.method == "dfsph" and args.dt is None and cfl is None:
        cfl = "default"
    dt = args.dt
    if dt is None and cfl is None:
        dt = 5e-4

    from importlib.metadata import version as pkg_version
    import pysplishsplash as sph

    n = "x".join(str(c) for c in block_counts(args))
    name = f"{args.method}_n{n}_{'cfl' if cfl is not None else 'dt' + format(dt, 'g')}_{args.boundary}"
    root = Path(__file__).resolve().parents[2]
    out = Path(args.out_dir) if args.out_dir else root / "target" / "splash-out" / name
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    mesh = out / "container.obj"
    write_box_obj(mesh, BOX_MAX)
    scene, placement = build_scene(args, mesh, dt, cfl)
    scene_path = out / "scene.json"
    scene_path.write_text(json.dumps(scene, indent=2) + "\n")

    times = []
    with StdoutToStderr():
        base = sph.Exec.SimulatorBase()
        t0 = time.perf_counter()
        base.init(sceneFile=str(scene_path), useCache=False, outputDir=str(out / "output"),
                  initialPause=False, useGui=False, stopAt=args.stop_at)
        base.initSimulation()
        t1 = time.perf_counter()
        base.setTimeStepCB(lambda: times.append((time.perf_counter(), time.process_time())))
        base.runSimulation()
        t2 = time.perf_counter()
        sim_time = sph.TimeManager.getCurrent().getTime()
        sim = sph.Simulation.getCurrent()
        particles = sim.getFluidModel(0).numActiveParticles()
        eff = effective_settings(sph, base)
        final = final_state(sph)
        base.cleanup()

    steps = len(times)
    if steps < 2:
        sys.exit(f"run.py: only {steps} step(s) ran; raise --stop-at")
    # The timed window runs from the end of step 1 to the end of the last step, which leaves out
    # scene loading, boundary sampling, the boundary-data set-up that runSimulation does before
    # its first step, and the first step itself.
    timed_steps = steps - 1
    wall = times[-1][0] - times[0][0]
    cpu = times[-1][1] - times[0][1]  # all threads of this process
    result = {
        "method": args.method,
        "particles": particles,
        "dt": dt if cfl is None else None,
        "stiffness": eff["time_step"].get("stiffness") if args.method == "wcsph" else None,
        "mean_dt": sim_time / steps,
        "cfl": cfl,
        "steps": steps,
        "timed_steps": timed_steps,
        "wall_s": round(wall, 4),
        "cpu_s": round(cpu, 3),
        "cores_busy": round(cpu / wall, 2),
        "particle_steps_per_s": round(particles * timed_steps / wall, 1),
        "threads": args.threads,
        "version": pkg_version("pysplishsplash"),
        "boundary": args.boundary,
        "sim_time_s": sim_time,
        "init_s": round(t1 - t0, 3),
        "run_simulation_s": round(t2 - t1, 3),
        "placement": placement,
        "final": final,
    }
    (out / "effective_params.json").write_text(json.dumps(eff, indent=2, default=str) + "\n")
    (out / "result.json").write_text(json.dumps(result) + "\n")
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
