//! The DFSPH dam break of `scene::dam_break::DamBreak::cube`, run by Thinwall or by the
//! `salva3d` crate on the same particles, printing one JSON line of throughput (feature
//! `salva`).
//!
//! `cargo run --release -p bench-harness --features salva --bin dfsph_salva -- ENGINE BLOCK DT SECONDS [TOLERANCE] [THREADS]`
//!
//! - `ENGINE`: `salva` or `thinwall`.
//! - `BLOCK`: particles per axis, `37` for 37³ or `74x66x40`.
//! - `DT`: the fixed step, seconds; `SECONDS`: the simulated time.
//! - `TOLERANCE`: the density tolerance, the mean relative compression (default 1e-3).
//! - `THREADS`: the size of the rayon pool both engines run on (default 2).
//!
//! The scene: particles of radius 0.02 m (spacing `s` = 0.04 m) on the lattice
//! `(i + 1/2) s` from the origin, at rest, in a 4 m x 3 m x 1.6 m box, gravity 9.81 m/s²
//! along -y, cubic spline kernel of support 0.08 m, rest density 1000 kg/m³, particle
//! mass `1000 s³` kg, XSPH smoothing 0.5 and divergence tolerance 1%.
//!
//! Thinwall runs `DamBreak` with DFSPH (its SDF walls, predictive collision mode). salva
//! gets the same fluid particles and, for the box, one layer of boundary particles at
//! spacing `s` on the six faces of the box grown by `s/2`, where Thinwall's wall model puts
//! its first layer of virtual particles, so that the first fluid layer sits at the rest
//! spacing from the boundary. salva's compression is computed here at each check, with
//! its own kernel, masses and boundary volumes (salva keeps its densities private); the
//! simulated-time checkpoints (every 0.1 s) are outside the timed part.
//!
//! The timed part is the stepping only; building the scene is not timed. Besides its wall
//! time the line gives the processor time of the same part (`cpu_s`, all threads), which
//! a loaded machine disturbs less. A run that blows up (Thinwall's checks) or turns
//! non-finite (salva's) stops there and says so in `failure`.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use salva3d::LiquidWorld;
use salva3d::kernel::{CubicSplineKernel, Kernel};
use salva3d::math::Vector as SVector;
use salva3d::object::interaction_groups::InteractionGroups;
use salva3d::object::{Boundary, Fluid};
use salva3d::solver::{DFSPHSolver, DfsphParameters, XSPHViscosity};
use scene::SolverChoice;
use scene::dam_break::DamBreak;
use sph_core::{DfsphParams, TimeStep};

/// Particle spacing, metres (twice the radius).
const SPACING: f64 = 0.04;
/// Rest density, kg/m³.
const REST_DENSITY: f64 = 1000.0;
/// Kernel support in spacings (0.08 m).
const SUPPORT_FACTOR: f64 = 2.0;
/// XSPH coefficient, as `DfsphParams::default().xsph`.
const XSPH: f64 = 0.5;
/// Divergence tolerance as a fraction, as `DfsphParams::default().divergence_tolerance`.
const DIVERGENCE_TOLERANCE: f64 = 1e-2;
/// Iteration cap of each solve, as `DfsphParams::default().max_iterations`.
const MAX_ITERATIONS: usize = 100;
/// Simulated seconds between density checks.
const CHECK_EVERY: f64 = 0.1;

/// One run's outcome.
struct Outcome {
    engine: &'static str,
    particles: usize,
    boundary_particles: usize,
    steps: u64,
    simulated: f64,
    wall: Duration,
    /// Processor time of the whole process over the timed part, seconds (all threads).
    cpu: f64,
    /// Mean relative compression at the last check and the largest over the checks.
    density_error: f64,
    density_error_max: f64,
    max_speed: f64,
    /// Highest particle centre at the end, metres.
    top: f64,
    /// Particles outside the container at the end (or lost), and the deepest excursion
    /// beyond its walls, metres.
    outside: usize,
    excursion: f64,
    /// The error that stopped the run early, if any.
    failure: Option<String>,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: dfsph_salva salva|thinwall BLOCK DT SECONDS [TOLERANCE] [THREADS]";
    if args.len() < 4 {
        bail!("{usage}");
    }
    let block = parse_block(&args[1])?;
    let dt: f64 = args[2]
        .parse()
        .with_context(|| format!("DT, got {:?}", args[2]))?;
    let seconds: f64 = args[3]
        .parse()
        .with_context(|| format!("SECONDS, got {:?}", args[3]))?;
    let tolerance: f64 = match args.get(4) {
        Some(a) => a.parse().with_context(|| format!("TOLERANCE, got {a:?}"))?,
        None => 1e-3,
    };
    let threads: usize = match args.get(5) {
        Some(a) => a.parse().with_context(|| format!("THREADS, got {a:?}"))?,
        None => 2,
    };
    if !(dt > 0.0 && seconds > 0.0 && tolerance > 0.0 && threads > 0) {
        bail!("DT, SECONDS, TOLERANCE and THREADS must be positive");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let scene = DamBreak {
        block,
        solver: SolverChoice::Dfsph(DfsphParams {
            density_tolerance: tolerance,
            ..DfsphParams::default()
        }),
        time_step: TimeStep::Fixed(dt),
        ..DamBreak::cube(block[0])
    };
    check_scene(&scene)?;
    let out = match args[0].as_str() {
        "salva" => pool.install(|| run_salva(&scene, dt, seconds, tolerance))?,
        "thinwall" => pool.install(|| run_thinwall(&scene, seconds))?,
        other => bail!("unknown engine {other:?}; {usage}"),
    };
    print_json(&out, dt, tolerance, threads, block);
    Ok(())
}

/// `37` or `74x66x40`.
fn parse_block(a: &str) -> anyhow::Result<[usize; 3]> {
    let parts = a
        .split('x')
        .map(|p| p.parse::<usize>().with_context(|| format!("BLOCK, got {a:?}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    match parts[..] {
        [n] => Ok([n; 3]),
        [x, y, z] => Ok([x, y, z]),
        _ => bail!("BLOCK is N or NXxNYxNZ, got {a:?}"),
    }
}

/// The constants above must be the scene's own.
fn check_scene(scene: &DamBreak) -> anyhow::Result<()> {
    let d = DfsphParams::default();
    if scene.spacing != SPACING || d.xsph != XSPH || d.divergence_tolerance != DIVERGENCE_TOLERANCE {
        bail!("the dam break's defaults changed; update dfsph_salva's constants");
    }
    if d.max_iterations != MAX_ITERATIONS {
        bail!("DFSPH's iteration cap changed; update dfsph_salva's constants");
    }
    Ok(())
}

fn run_thinwall(scene: &DamBreak, seconds: f64) -> anyhow::Result<Outcome> {
    let mut sim = scene.build()?;
    let particles = sim.fluid().len();
    let (mut wall, mut cpu) = (Duration::ZERO, 0.0);
    let (mut err, mut err_max, mut speed) = (0.0f64, 0.0f64, 0.0f64);
    let mut next = CHECK_EVERY;
    let mut failure = None;
    while !sph_core::time_reached(sim.time(), seconds) {
        let (t, c) = (Instant::now(), cpu_seconds());
        let r = sim.step();
        wall += t.elapsed();
        cpu += cpu_seconds() - c;
        match r {
            Ok(r) => {
                speed = r.max_speed;
                if r.time >= next - 1e-12 || sph_core::time_reached(r.time, seconds) {
                    next += CHECK_EVERY;
                    err = r.density_error;
                    err_max = err_max.max(err);
                }
            }
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
    }
    let c = scene.container;
    let (mut outside, mut excursion, mut top) = (particles - sim.fluid().len(), 0.0f64, f64::MIN);
    for p in &sim.fluid().positions {
        top = top.max(p.y);
        let e = (0..3).map(|k| (-p[k]).max(p[k] - c[k])).fold(f64::MIN, f64::max);
        if e > 1e-9 {
            outside += 1;
        }
        excursion = excursion.max(e);
    }
    Ok(Outcome {
        engine: "thinwall",
        particles,
        boundary_particles: 0,
        steps: sim.steps(),
        simulated: sim.time(),
        wall,
        cpu,
        density_error: err,
        density_error_max: err_max,
        max_speed: speed,
        top,
        outside,
        excursion: excursion.max(0.0),
        failure,
    })
}

fn run_salva(scene: &DamBreak, dt: f64, seconds: f64, tolerance: f64) -> anyhow::Result<Outcome> {
    let s = SPACING as f32;
    let radius = s / 2.0;
    let rho0 = REST_DENSITY as f32;
    // salva's support is `2 * radius * smoothing_factor` = `s * smoothing_factor`.
    let smoothing_factor = SUPPORT_FACTOR as f32;
    let solver: DFSPHSolver = DFSPHSolver::with_parameters(DfsphParameters {
        // salva's minimum (at least one correction per solve) is kept.
        min_pressure_iter: 1,
        max_pressure_iter: MAX_ITERATIONS,
        // A fraction: its code compares mean(max(rho*/rho0 - 1, 0)) with it.
        max_density_error: tolerance as f32,
        min_divergence_iter: 1,
        max_divergence_iter: MAX_ITERATIONS,
        // In percent of rho0 per step: mean(max(Drho/Dt, 0)) / rho0 <= value * 0.01 / dt.
        max_divergence_error: (DIVERGENCE_TOLERANCE * 100.0) as f32,
    });
    let mut world = LiquidWorld::new(solver, radius, smoothing_factor, 1.0);
    let h = world.h();
    if (f64::from(h) - SUPPORT_FACTOR * SPACING).abs() > 1e-6 {
        bail!("salva's support is {h} m, expected {}", SUPPORT_FACTOR * SPACING);
    }

    let positions = fluid_lattice(scene.block);
    let particles = positions.len();
    let mut fluid = Fluid::new(positions, radius, rho0, InteractionGroups::default());
    // salva's default volume is 0.8 (2r)³, which leaves a rest lattice at 0.8 rho0; the
    // scene's particles carry the lattice's full volume, as Thinwall's do.
    fluid.volumes.iter_mut().for_each(|v| *v = s * s * s);
    fluid
        .nonpressure_forces
        .push(Box::new(XSPHViscosity::new(XSPH as f32, 0.0)));
    let _ = world.add_fluid(fluid);
    let shell = boundary_shell(scene);
    let boundary_particles = shell.len();
    let _ = world.add_boundary(Boundary::new(shell, InteractionGroups::default()));

    let gravity = SVector::new(0.0, -9.81, 0.0);
    let steps_total = (seconds / dt - 1e-9).ceil().max(1.0) as u64;
    let check_every = ((CHECK_EVERY / dt).round() as u64).max(1);
    let (mut wall, mut cpu) = (Duration::ZERO, 0.0);
    let (mut err, mut err_max) = (0.0f64, 0.0f64);
    let mut failure = None;
    let mut steps = 0;
    for step in 1..=steps_total {
        let (t, c) = (Instant::now(), cpu_seconds());
        world.step(dt as f32, &gravity);
        wall += t.elapsed();
        cpu += cpu_seconds() - c;
        steps = step;
        let f = &world.fluids().as_slice()[0];
        if step % check_every == 0 || step == steps_total {
            if f.positions.iter().any(|p| !p.iter().all(|x| x.is_finite())) {
                failure = Some(format!("non-finite position at step {step}"));
                break;
            }
            err = salva_density_error(&world);
            err_max = err_max.max(err);
        }
    }
    let f = &world.fluids().as_slice()[0];
    let c = scene.container;
    // salva's container is the boundary layer, s/2 outside the walls: centres between the
    // walls and that layer count as inside, and the excursion is measured from the walls.
    let (mut outside, mut excursion, mut top, mut speed) = (0, 0.0f64, f64::MIN, 0.0f64);
    for (p, v) in f.positions.iter().zip(&f.velocities) {
        let p = [f64::from(p.x), f64::from(p.y), f64::from(p.z)];
        top = top.max(p[1]);
        speed = speed.max(f64::from(v.norm()));
        let e = (0..3).map(|k| (-p[k]).max(p[k] - c[k])).fold(f64::MIN, f64::max);
        if !e.is_finite() || e > 0.5 * SPACING {
            outside += 1;
        }
        excursion = excursion.max(e);
    }
    Ok(Outcome {
        engine: "salva3d",
        particles,
        boundary_particles,
        steps,
        simulated: steps as f64 * dt,
        wall,
        cpu,
        density_error: err,
        density_error_max: err_max,
        max_speed: speed,
        top,
        outside,
        excursion: excursion.max(0.0),
        failure,
    })
}

/// The dam break's particles, x fastest, at `(i + 1/2) s` from the origin (as
/// `sph_core::block` places them).
fn fluid_lattice(block: [usize; 3]) -> Vec<SVector<f32>> {
    let mut out = Vec::with_capacity(block.iter().product());
    for z in 0..block[2] {
        for y in 0..block[1] {
            for x in 0..block[0] {
                let p = |i: usize| ((i as f64 + 0.5) * SPACING) as f32;
                out.push(SVector::new(p(x), p(y), p(z)));
            }
        }
    }
    out
}

/// One layer of particles at spacing `s` on the faces of the box `[-s/2, c + s/2]`:
/// the nodes of that box's lattice with an index on its first or last plane.
fn boundary_shell(scene: &DamBreak) -> Vec<SVector<f32>> {
    let c = scene.container;
    let n: Vec<usize> = (0..3).map(|k| (c[k] / SPACING).round() as usize + 1).collect();
    let mut out = Vec::new();
    for z in 0..=n[2] {
        for y in 0..=n[1] {
            for x in 0..=n[0] {
                let on_face = [x, y, z].iter().zip(&n).any(|(&i, &m)| i == 0 || i == m);
                if on_face {
                    let p = |i: usize| ((i as f64 - 0.5) * SPACING) as f32;
                    out.push(SVector::new(p(x), p(y), p(z)));
                }
            }
        }
    }
    out
}

/// salva's density measure on its current positions: `rho_i = Σ m_j W_ij + Σ rho0 V_b W_ib`
/// with its cubic spline, masses and boundary volumes (as its `compute_densities`), and
/// the mean of `max(rho_i / rho0 - 1, 0)` over the fluid.
fn salva_density_error(world: &LiquidWorld) -> f64 {
    let h = world.h();
    let fluid = &world.fluids().as_slice()[0];
    let boundary = &world.boundaries().as_slice()[0];
    let cell = |p: &SVector<f32>| {
        [
            (p.x / h).floor() as i32,
            (p.y / h).floor() as i32,
            (p.z / h).floor() as i32,
        ]
    };
    let mut grid: HashMap<[i32; 3], (Vec<u32>, Vec<u32>)> = HashMap::new();
    for (i, p) in fluid.positions.iter().enumerate() {
        grid.entry(cell(p)).or_default().0.push(i as u32);
    }
    for (i, p) in boundary.positions.iter().enumerate() {
        grid.entry(cell(p)).or_default().1.push(i as u32);
    }
    let rho0 = f64::from(fluid.density0);
    let mut sum = 0.0;
    for p in &fluid.positions {
        let c = cell(p);
        let mut rho = 0.0f64;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some((fl, bd)) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                        continue;
                    };
                    for &j in fl {
                        let j = j as usize;
                        let w = CubicSplineKernel::points_apply(p, &fluid.positions[j], h);
                        rho += f64::from(fluid.particle_mass(j) * w);
                    }
                    for &b in bd {
                        let b = b as usize;
                        let w = CubicSplineKernel::points_apply(p, &boundary.positions[b], h);
                        rho += rho0 * f64::from(boundary.volumes[b] * w);
                    }
                }
            }
        }
        sum += (rho / rho0 - 1.0).max(0.0);
    }
    sum / fluid.positions.len().max(1) as f64
}

/// User and system time of this process so far, seconds, from `/proc/self/stat` (Linux,
/// in ticks of 1/100 s); 0 where it cannot be read. Differences over many steps average
/// out the tick.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name, which is in parentheses: utime and stime are the
    // 12th and 13th of those.
    let Some(rest) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
        return 0.0;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn print_json(o: &Outcome, dt: f64, tolerance: f64, threads: usize, block: [usize; 3]) {
    let wall = o.wall.as_secs_f64();
    let failure = match &o.failure {
        Some(f) => format!("\"{}\"", f.replace('\\', "\\\\").replace('"', "\\\"")),
        None => "null".into(),
    };
    println!(
        "{{\"engine\":\"{}\",\"block\":[{},{},{}],\"particles\":{},\"boundary_particles\":{},\
         \"threads\":{threads},\"dt\":{dt:e},\"density_tolerance\":{tolerance:e},\"steps\":{},\
         \"simulated_s\":{:.4},\"wall_s\":{wall:.3},\"cpu_s\":{:.2},\"particle_steps_per_s\":{:.0},\
         \"sim_s_per_wall_s\":{:.5},\"density_error\":{:.3e},\"density_error_max\":{:.3e},\
         \"max_speed\":{:.3},\"top\":{:.3},\"outside\":{},\"excursion\":{:.4},\
         \"in_box\":{},\"failure\":{failure}}}",
        o.engine,
        block[0],
        block[1],
        block[2],
        o.particles,
        o.boundary_particles,
        o.steps,
        o.simulated,
        o.cpu,
        o.steps as f64 * o.particles as f64 / wall,
        o.simulated / wall,
        o.density_error,
        o.density_error_max,
        o.max_speed,
        o.top,
        o.outside,
        o.excursion,
        o.outside == 0 && o.failure.is_none(),
    );
}
