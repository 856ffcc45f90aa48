//! Runs a dam break and prints its state every tenth of a simulated second.
//!
//! `cargo run --release -p scene --example dam_break -- [N] [muller2003|wcsph|dfsph|dfsph-cg] [DT] [SECONDS] [TOLERANCE]`
//! runs an N³ block (default 15) of particles of radius 0.02 m in a 1.6 m x 1.6 m x 1 m box
//! (`dfsph-cg`: DFSPH with conjugate-gradient pressure solves; TOLERANCE: its density
//! tolerance, default 1e-3).

use scene::SolverChoice;
use scene::dam_break::DamBreak;
use sph_core::{Muller2003Params, StepTimings, TimeStep, Vector, WcsphParams};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).map(String::as_str);
    let n: usize = arg(1).map(str::parse).transpose()?.unwrap_or(15);
    let dt: f64 = arg(3).map(str::parse).transpose()?.unwrap_or(5e-4);
    let t_end: f64 = arg(4).map(str::parse).transpose()?.unwrap_or(1.0);
    let solver = match arg(2).unwrap_or("wcsph") {
        "muller2003" => SolverChoice::Muller2003(Muller2003Params::default()),
        "wcsph" => SolverChoice::Wcsph(WcsphParams::default()),
        "dfsph" | "dfsph-cg" => SolverChoice::Dfsph(sph_core::DfsphParams {
            pressure_solver: if arg(2) == Some("dfsph-cg") {
                sph_core::PressureSolver::ConjugateGradient
            } else {
                sph_core::PressureSolver::Jacobi
            },
            density_tolerance: arg(5).map(str::parse).transpose()?.unwrap_or(1e-3),
            ..sph_core::DfsphParams::default()
        }),
        other => anyhow::bail!("unknown solver `{other}` (expected muller2003, wcsph, dfsph or dfsph-cg)"),
    };
    let scene = DamBreak {
        container: Vector::new(1.6, 1.6, 1.0),
        solver,
        time_step: TimeStep::Fixed(dt),
        ..DamBreak::cube(n)
    };
    let mut sim = scene.build()?;
    let start = std::time::Instant::now();
    let mut next = 0.1;
    let mut timings = StepTimings::default();
    sim.run_until(t_end, |sim, r| {
        timings.add(&r.timings);
        if r.time >= next - 1e-12 {
            next += 0.1;
            let top = sim.fluid().positions.iter().map(|p| p.y).fold(f64::MIN, f64::max);
            println!(
                "t {:.2} s  step {}  density error {:.3}% (max {:.1}%)  max speed {:.2} m/s  CFL {:.3}  top {top:.3} m  wall hits {}  iterations {}+{}",
                r.time,
                r.step,
                r.density_error * 100.0,
                r.max_density_error * 100.0,
                r.max_speed,
                r.cfl,
                r.boundary.hits,
                r.solver.divergence_iterations,
                r.solver.iterations
            );
        }
        Ok(())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let total = timings.total();
    println!(
        "{} particles, {} steps in {wall:.2} s: {:.3} M particle-steps/s; neighbours {:.0}%, density {:.0}%, forces {:.0}%, collision {:.0}%",
        sim.fluid().len(),
        sim.steps(),
        (sim.steps() as f64 * sim.fluid().len() as f64) / wall / 1e6,
        100.0 * timings.neighbours / total,
        100.0 * timings.density / total,
        100.0 * timings.forces / total,
        100.0 * timings.collision / total,
    );
    Ok(())
}
