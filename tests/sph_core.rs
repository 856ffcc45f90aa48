//! The fluid solver through its public API: dam breaks that stay bounded, blow-ups that
//! are named, particles that start inside walls, wall density, sources, determinism.

use harness::stability::{self, StabilityConfig, StabilityRun};
use rstest::rstest;
use scene::Mode;
use scene::SolverChoice;
use scene::dam_break::DamBreak;
use sph_core::{
    BlowUpReason, Bounds, DfsphParams, Emitter, Limits, Muller2003Params, Point, PressureSolver, Real,
    Simulation, SimulationConfig, Solver, SolverContext, SolverStats, SphError, TimeStep, Vector, Wcsph,
    WcsphParams,
};

use crate::committed::assert_close;

fn small_dam(solver: SolverChoice, dt: Real) -> DamBreak {
    DamBreak {
        container: Vector::new(0.64, 0.64, 0.32),
        solver,
        time_step: TimeStep::Fixed(dt),
        ..DamBreak::cube(8)
    }
}

fn muller() -> SolverChoice {
    SolverChoice::Muller2003(Muller2003Params::default())
}

fn wcsph() -> SolverChoice {
    SolverChoice::Wcsph(WcsphParams::default())
}

fn dfsph() -> SolverChoice {
    SolverChoice::Dfsph(DfsphParams::default())
}

/// The largest stable step of `solver` on the stability study's dam break, seconds: the
/// bound this suite holds the solvers to. A constant, so that a regression of the study
/// fails here instead of loosening the test; `committed_stability_study_is_current`
/// checks that the committed study still finds these limits.
fn stable_limit(solver: &SolverChoice) -> Real {
    match solver {
        SolverChoice::Muller2003(_) => 0.003,
        SolverChoice::Wcsph(_) => 0.002,
        SolverChoice::Dfsph(_) => 0.015,
    }
}

/// The study's dam break at fractions of the stable step, up to the limit itself: it must
/// stay in its box and settle.
#[rstest]
#[case::muller_eighth(muller(), 0.125)]
#[case::muller_half(muller(), 0.5)]
#[case::muller_limit(muller(), 1.0)]
#[case::wcsph_eighth(wcsph(), 0.125)]
#[case::wcsph_half(wcsph(), 0.5)]
#[case::wcsph_limit(wcsph(), 1.0)]
#[case::dfsph_eighth(dfsph(), 0.125)]
#[case::dfsph_half(dfsph(), 0.5)]
#[case::dfsph_limit(dfsph(), 1.0)]
fn dam_break_stays_in_its_box(#[case] solver: SolverChoice, #[case] fraction: Real) {
    let dt = stable_limit(&solver) * fraction;
    let config = StabilityConfig {
        duration: 0.6,
        ..StabilityConfig::default()
    };
    let scene = config.scene(solver, dt);
    let mut sim = scene.build().unwrap();
    let n = sim.fluid().len();
    let mut errors = Vec::new();
    sim.run_until(config.duration, |_, r| {
        assert_eq!(r.escaped, 0, "step {}", r.step);
        errors.push(r.density_error);
        Ok(())
    })
    .unwrap_or_else(|e| panic!("{} at dt {dt}: {e}", solver.name()));
    let f = sim.fluid();
    assert_eq!(f.len(), n);
    let container = scene.container_bounds();
    assert!(
        f.positions.iter().all(|p| container.contains(p)),
        "a particle left the box"
    );
    // Settling: the mean compression over the last tenth of the run stays below 1%.
    let tail = &errors[errors.len() * 9 / 10..];
    let mean = tail.iter().sum::<Real>() / tail.len() as Real;
    assert!(
        mean < 0.01,
        "{}: mean density error {:.3}% at dt {dt}",
        solver.name(),
        mean * 100.0
    );
}

/// The committed stability study is what `cargo xtask stability` gives now: its limits
/// are the bounds this suite holds the solvers to, the runs at each solver's limit and at
/// the first step beyond it reproduce within the stated tolerance, and the docs quote the
/// committed table.
#[test]
fn committed_stability_study_is_current() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let read = |p: &str| std::fs::read_to_string(root.join(p)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&read("results/stability.json")).unwrap();
    let config = StabilityConfig::default();
    assert_eq!(
        json["config"],
        serde_json::to_value(&config).unwrap(),
        "run `cargo xtask stability`"
    );
    let runs: Vec<StabilityRun> = serde_json::from_value(json["runs"].clone()).unwrap();
    let committed_limits: Vec<(String, Real)> = serde_json::from_value(json["stable_limit"].clone()).unwrap();
    for solver in &config.solvers {
        assert!(
            committed_limits.contains(&(solver.name().to_string(), stable_limit(solver))),
            "the study's limits {committed_limits:?} moved from this suite's bounds"
        );
    }
    for solver in &config.solvers {
        let limit = stable_limit(solver);
        let next = config.steps.iter().copied().find(|&dt| dt > limit);
        for dt in std::iter::once(limit).chain(next) {
            let committed = runs
                .iter()
                .find(|r| r.solver == solver.name() && r.dt == dt)
                .unwrap();
            let now = stability::run_one(&config, *solver, dt).unwrap();
            assert_close(&now, committed, "cargo xtask stability");
        }
    }
    let md = read("results/stability.md");
    assert!(
        read("docs/results.md").contains(md.trim_end()),
        "run `cargo xtask stability`"
    );
}

#[rstest]
#[case::muller(muller())]
#[case::wcsph(wcsph())]
fn a_step_far_beyond_the_limit_is_a_named_blow_up(#[case] solver: SolverChoice) {
    let mut sim = small_dam(solver, 2e-2).build().unwrap();
    let err = sim.run_until(1.0, |_, _| Ok(())).unwrap_err();
    let SphError::BlowUp {
        step,
        cfl,
        particle,
        reason,
        ..
    } = err
    else {
        panic!("expected a blow-up, got {err}");
    };
    assert!(step < 50, "detected late, at step {step}");
    assert!(cfl > 0.0);
    assert!(sim.fluid().ids.contains(&particle) || particle < 512);
    assert!(matches!(
        reason,
        BlowUpReason::Speed { .. } | BlowUpReason::DensityError { .. }
    ));
    let msg = err.to_string();
    assert!(
        msg.contains(&format!("step {step}")) && msg.contains(&format!("particle {particle}")),
        "{msg}"
    );
    assert!(msg.contains("CFL"), "{msg}");
}

#[test]
fn an_implicit_solve_that_cannot_converge_stops_the_run_with_its_residual() {
    let solver = SolverChoice::Dfsph(DfsphParams {
        density_tolerance: 1e-12,
        max_iterations: 3,
        ..DfsphParams::default()
    });
    let mut sim = small_dam(solver, 5e-3).build().unwrap();
    let err = sim.run_until(1.0, |_, _| Ok(())).unwrap_err();
    let SphError::NotConverged {
        step,
        iterations,
        residual,
        ..
    } = err
    else {
        panic!("expected a failed solve, got {err}");
    };
    assert_eq!(iterations, 3);
    assert!(residual > 1e-12, "{residual}");
    assert_eq!(sim.steps(), step, "the failed step is not taken");
    assert!(err.to_string().contains("did not converge"), "{err}");
}

/// DFSPH at the two density tolerances the solver is specified for, 0.1% and 0.01%: every
/// step's solves end within tolerance and report their iterations, and the density the
/// next step measures from the moved particles stays close to it.
#[rstest]
#[case::jacobi_tenth_percent(PressureSolver::Jacobi, 1e-3)]
#[case::jacobi_hundredth_percent(PressureSolver::Jacobi, 1e-4)]
#[case::cg_tenth_percent(PressureSolver::ConjugateGradient, 1e-3)]
#[case::cg_hundredth_percent(PressureSolver::ConjugateGradient, 1e-4)]
fn dfsph_holds_its_density_tolerance(#[case] pressure_solver: PressureSolver, #[case] tolerance: Real) {
    let params = DfsphParams {
        density_tolerance: tolerance,
        pressure_solver,
        ..DfsphParams::default()
    };
    let mut sim = small_dam(SolverChoice::Dfsph(params), 5e-3).build().unwrap();
    let mut measured = Vec::new();
    sim.run_until(0.5, |_, r| {
        // Jacobi runs its minimum; conjugate gradients stop as soon as they are within.
        if pressure_solver == PressureSolver::Jacobi {
            assert!(
                r.solver.iterations >= 2 && r.solver.divergence_iterations >= 2,
                "{:?}",
                r.solver
            );
        }
        assert!(r.solver.residual <= tolerance, "{:?}", r.solver);
        assert!(
            r.solver.divergence_residual <= params.divergence_tolerance,
            "{:?}",
            r.solver
        );
        measured.push(r.density_error);
        Ok(())
    })
    .unwrap();
    let mean = measured.iter().sum::<Real>() / measured.len() as Real;
    assert!(
        mean < 10.0 * tolerance,
        "mean measured compression {:.4}% at tolerance {tolerance}",
        mean * 100.0
    );
}

#[test]
fn dfsph_takes_adaptive_steps_at_a_cfl_number_of_one_half() {
    let mut scene = small_dam(dfsph(), 1e-3);
    scene.time_step = TimeStep::Cfl {
        number: 0.5,
        min: 1e-5,
        // The largest fixed step the stability study found stable for DFSPH.
        max: stable_limit(&dfsph()),
    };
    let mut sim = scene.build().unwrap();
    let mut longest: Real = 0.0;
    sim.run_until(0.6, |_, r| {
        assert_eq!(r.escaped, 0);
        longest = longest.max(r.dt);
        Ok(())
    })
    .unwrap();
    // No speed of sound bounds DFSPH: the step grows past four times WCSPH's acoustic limit.
    assert!(longest > 4.0 * 0.4 * 0.08 / 40.0, "longest step {longest}");
    let container = scene.container_bounds();
    assert!(sim.fluid().positions.iter().all(|p| container.contains(p)));
}

#[test]
fn a_density_error_beyond_its_bound_stops_the_run() {
    let mut scene = small_dam(wcsph(), 5e-4);
    scene.limits = Limits {
        max_density_error: 1e-9,
        ..Limits::default()
    };
    let err = scene.build().unwrap().run_until(1.0, |_, _| Ok(())).unwrap_err();
    assert!(
        matches!(
            err,
            SphError::BlowUp {
                reason: BlowUpReason::DensityError { .. },
                ..
            }
        ),
        "{err}"
    );
}

/// A solver that writes a NaN into one particle's velocity: the driver must name it.
struct Poison(u32);

impl Solver for Poison {
    fn name(&self) -> &'static str {
        "poison"
    }
    fn density_kernel(&self) -> sph_core::DensityKernel {
        sph_core::DensityKernel::CubicSpline
    }
    fn sound_speed(&self) -> Option<Real> {
        None
    }
    fn max_time_step(&self, _: &sph_core::FluidParams, _: Real) -> Real {
        Real::INFINITY
    }
    fn update_velocities(&mut self, ctx: SolverContext<'_>) -> sph_core::Result<SolverStats> {
        if ctx.step == 3 {
            ctx.velocities[self.0 as usize].y = Real::NAN;
        }
        Ok(SolverStats::default())
    }
}

#[test]
fn a_nan_is_reported_with_its_step_and_particle() {
    let domain = Bounds::new(Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0));
    let mut sim =
        Simulation::without_walls(SimulationConfig::new(domain, 1e-3), Box::new(Poison(5))).unwrap();
    sim.add_block(
        &Bounds::new(Point::origin(), Point::new(0.2, 0.2, 0.2)),
        Vector::zeros(),
    )
    .unwrap();
    let err = sim.run_until(1.0, |_, _| Ok(())).unwrap_err();
    let SphError::BlowUp {
        step,
        particle,
        reason,
        ..
    } = &err
    else {
        panic!("{err}")
    };
    assert_eq!((*step, *reason), (3, BlowUpReason::NonFinite));
    // The sorted slot 5 holds some particle; the error names its stable id.
    assert!(*particle < 125, "{err}");
    assert_eq!(sim.steps(), 3, "the failed step is not counted");
}

#[test]
fn particles_that_start_inside_a_wall_are_projected_and_counted() {
    let scene = small_dam(wcsph(), 5e-4);
    let mut sim = scene.build().unwrap();
    // Three particles below the floor and beyond the far wall.
    let outside = [
        Point::new(0.3, -0.05, 0.1),
        Point::new(0.32, -0.1, 0.1),
        Point::new(0.7, 0.3, 0.1),
    ];
    sim.add_particles(&outside, Vector::zeros()).unwrap();
    let r = sim.step().unwrap();
    assert_eq!(r.projected, 3);
    let container = scene.container_bounds();
    assert!(sim.fluid().positions.iter().all(|p| container.contains(p)));
    assert_eq!(sim.step().unwrap().projected, 0);
}

#[rstest]
#[case::muller(muller())]
#[case::wcsph(wcsph())]
fn fluid_resting_on_the_floor_has_rest_density_at_the_wall(#[case] solver: SolverChoice) {
    // A layer that fills the box's floor: after settling, the particles touching the floor
    // must be neither deficient (no wall term) nor packed (wall term counted twice).
    let mut scene = small_dam(solver, 5e-4);
    scene.container = Vector::new(0.32, 0.64, 0.32);
    let mut sim = scene.build().unwrap();
    sim.run_until(0.5, |_, _| Ok(())).unwrap();
    let f = sim.fluid();
    let rho0 = 1000.0;
    let layer = |lo: Real, hi: Real| {
        // Away from the side walls, whose corners the distance field sees only in part.
        let picked: Vec<Real> = (0..f.len())
            .filter(|&i| {
                let p = f.positions[i];
                p.y >= lo && p.y < hi && (0.08..0.24).contains(&p.x) && (0.08..0.24).contains(&p.z)
            })
            .map(|i| f.densities[i])
            .collect();
        assert!(!picked.is_empty());
        picked.iter().sum::<Real>() / picked.len() as Real
    };
    let floor = layer(0.0, 0.04);
    let bulk = layer(0.1, 0.2);
    assert!(
        (floor / rho0 - 1.0).abs() < 0.03,
        "{}: floor layer {floor:.1} kg/m³",
        solver.name()
    );
    assert!(
        (floor / bulk - 1.0).abs() < 0.03,
        "{}: floor {floor:.1} vs bulk {bulk:.1}",
        solver.name()
    );
}

#[test]
fn fluid_resting_on_a_membrane_has_rest_density_and_stays_above_it() {
    // A zero-thickness membrane (an unsigned field, contact at 0.018 m from it) across the
    // box at y = 0.2 m, and a
    // block resting on it: the membrane's wall term must hold it at rest density.
    let text = r#"{"shape": {"kind": "plane", "point": [0, 0.2, 0], "normal": [0, 1, 0]},
        "shell": true, "thickness": 0.018, "cell_size": 0.02, "restitution": 0.0,
        "domain": {"min": [-0.1, -0.1, -0.1], "max": [0.42, 0.74, 0.42]}}"#;
    let path = std::path::Path::new("membrane.json");
    let body = scene::body::build_body(
        scene::body::parse_body(text, path).unwrap(),
        path.parent().unwrap(),
        path,
    )
    .unwrap();
    let scene = DamBreak {
        container: Vector::new(0.32, 0.74, 0.32),
        block_origin: Point::new(0.0, 0.2, 0.0),
        ..small_dam(wcsph(), 5e-4)
    };
    let mut sim = scene.build_with(vec![body.wall().unwrap()]).unwrap();
    sim.run_until(0.5, |_, _| Ok(())).unwrap();
    let f = sim.fluid();
    assert!(
        f.positions.iter().all(|p| p.y > 0.2),
        "a particle crossed the membrane"
    );
    let picked: Vec<Real> = (0..f.len())
        .filter(|&i| {
            let p = f.positions[i];
            p.y < 0.24 && (0.08..0.24).contains(&p.x) && (0.08..0.24).contains(&p.z)
        })
        .map(|i| f.densities[i])
        .collect();
    assert!(!picked.is_empty());
    let mean = picked.iter().sum::<Real>() / picked.len() as Real;
    assert!(
        (mean / 1000.0 - 1.0).abs() < 0.03,
        "layer on the membrane: {mean:.1} kg/m³"
    );
}

#[test]
fn an_emitter_pours_at_its_rate() {
    let domain = Bounds::new(Point::new(-1.0, -2.0, -1.0), Point::new(1.0, 1.0, 1.0));
    let mut config = SimulationConfig::new(domain, 1e-3);
    config.gravity = Vector::zeros();
    let mut sim =
        Simulation::without_walls(config, Box::new(Wcsph::new(WcsphParams::default()).unwrap())).unwrap();
    let nozzle = Emitter {
        center: Point::new(0.0, 0.5, 0.0),
        direction: -Vector::y(),
        radius: 0.1,
        speed: 1.0,
        start: 0.0,
        stop: 0.2,
    };
    sim.add_emitter(nozzle).unwrap();
    let mut emitted = 0;
    sim.run_until(0.3, |_, r| {
        emitted += r.emitted;
        Ok(())
    })
    .unwrap();
    let expected = nozzle.rate(0.04) * 0.2;
    assert!(
        (emitted as Real - expected).abs() <= nozzle.disc_size(0.04) as Real,
        "{emitted} vs {expected}"
    );
    assert_eq!(sim.fluid().len(), emitted);
    // The jet moves down at its speed, give or take its own pressure.
    let f = sim.fluid();
    let mean_vy = f.velocities.iter().map(|v| v.y).sum::<Real>() / f.len() as Real;
    assert!((mean_vy + 1.0).abs() < 0.2, "{mean_vy}");
}

#[test]
fn a_step_without_fluid_does_nothing_and_bad_settings_are_refused() {
    let domain = Bounds::new(Point::origin(), Point::new(1.0, 1.0, 1.0));
    let solver = || Box::new(Wcsph::new(WcsphParams::default()).unwrap());
    let mut sim = Simulation::without_walls(SimulationConfig::new(domain, 1e-3), solver()).unwrap();
    let r = sim.step().unwrap();
    assert_eq!(
        (r.particles, r.timings.neighbours, r.timings.forces),
        (0, 0.0, 0.0)
    );
    assert!(Simulation::without_walls(SimulationConfig::new(domain, -1.0), solver()).is_err());
    assert!(Simulation::without_walls(SimulationConfig::new(domain, Real::NAN), solver()).is_err());
    let huge = Bounds::new(Point::origin(), Point::new(1e4, 1e4, 1e4));
    assert!(matches!(
        Simulation::without_walls(SimulationConfig::new(huge, 1e-3), solver()),
        Err(SphError::TooLarge { .. })
    ));
    let mut config = SimulationConfig::new(domain, 1e-3);
    config.max_particles = 100;
    let mut sim = Simulation::without_walls(config, solver()).unwrap();
    let err = sim.add_block(&domain, Vector::zeros()).unwrap_err();
    assert!(err.to_string().contains("exceeds the limit of 100"), "{err}");
    assert!(
        Wcsph::new(WcsphParams {
            sound_speed: 0.0,
            ..WcsphParams::default()
        })
        .is_err()
    );
    assert!(
        sph_core::Muller2003::new(Muller2003Params {
            viscosity: -1.0,
            ..Muller2003Params::default()
        })
        .is_err()
    );
}

#[test]
fn adaptive_steps_follow_the_cfl_number() {
    let mut scene = small_dam(wcsph(), 1e-3);
    scene.time_step = TimeStep::Cfl {
        number: 0.4,
        min: 1e-6,
        max: 5e-3,
    };
    let mut sim = scene.build().unwrap();
    sim.run_until(0.3, |_, r| {
        // The acoustic bound of WCSPH is tighter than the CFL bound here.
        assert!(r.dt <= 0.4 * 0.08 / 40.0 + 1e-15, "dt {}", r.dt);
        assert!(r.cfl <= 0.4 + 1e-9, "cfl {}", r.cfl);
        Ok(())
    })
    .unwrap();
}

fn final_state(threads: usize, mode: Mode) -> Vec<(u32, [u64; 6])> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut scene = small_dam(wcsph(), 5e-4);
        scene.mode = mode;
        let mut sim = scene.build().unwrap();
        sim.run_until(0.05, |_, _| Ok(())).unwrap();
        let f = sim.fluid();
        let mut out: Vec<(u32, [u64; 6])> = (0..f.len())
            .map(|i| {
                let (p, v) = (f.positions[i], f.velocities[i]);
                (f.ids[i], [p.x, p.y, p.z, v.x, v.y, v.z].map(f64::to_bits))
            })
            .collect();
        out.sort_unstable_by_key(|e| e.0);
        out
    })
}

#[rstest]
#[case(Mode::Predictive)]
#[case(Mode::Penetration)]
fn runs_are_bitwise_reproducible_for_any_thread_count(#[case] mode: Mode) {
    let one = final_state(1, mode);
    assert_eq!(one, final_state(2, mode), "1 vs 2 threads");
    assert_eq!(one, final_state(2, mode), "the same run twice");
}

/// A DFSPH dam break with a nozzle pouring into it: warm starts and nozzle state both
/// matter for a bitwise resume.
fn poured_dam() -> Simulation {
    let mut sim = small_dam(dfsph(), 2e-3).build().unwrap();
    sim.add_emitter(Emitter {
        center: Point::new(0.45, 0.5, 0.16),
        direction: Vector::new(0.0, -1.0, 0.0),
        radius: 0.04,
        speed: 1.0,
        start: 0.0,
        stop: Real::INFINITY,
    })
    .unwrap();
    sim
}

fn bits(sim: &Simulation) -> Vec<(u32, [u64; 6])> {
    let f = sim.fluid();
    (0..f.len())
        .map(|i| {
            let (p, v) = (f.positions[i], f.velocities[i]);
            (f.ids[i], [p.x, p.y, p.z, v.x, v.y, v.z].map(f64::to_bits))
        })
        .collect()
}

#[test]
fn a_restored_snapshot_continues_bitwise() {
    let mut straight = poured_dam();
    for _ in 0..40 {
        straight.step().unwrap();
    }
    let mut first = poured_dam();
    for _ in 0..20 {
        first.step().unwrap();
    }
    let snapshot = first.snapshot();
    assert!(
        snapshot
            .solver_state
            .iter()
            .all(|a| a.len() == snapshot.positions.len())
    );
    let mut resumed = poured_dam();
    resumed.restore(snapshot).unwrap();
    for _ in 0..20 {
        resumed.step().unwrap();
    }
    assert_eq!(resumed.steps(), straight.steps());
    assert_eq!(resumed.time().to_bits(), straight.time().to_bits());
    assert!(
        straight.fluid().len() > first.fluid().len(),
        "the nozzle kept pouring"
    );
    assert_eq!(bits(&resumed), bits(&straight));
}

#[test]
fn snapshots_that_do_not_fit_are_refused() {
    let mut sim = poured_dam();
    sim.step().unwrap();
    let good = sim.snapshot();
    let mut other = small_dam(wcsph(), 5e-4).build().unwrap();
    let e = other.restore(good.clone()).unwrap_err().to_string();
    assert!(e.contains("solver"), "{e}");
    let mut fresh = poured_dam();
    let mut s = good.clone();
    s.velocities.pop();
    assert!(fresh.restore(s).unwrap_err().to_string().contains("velocities"));
    let mut s = good.clone();
    s.ids[1] = s.ids[0];
    assert!(fresh.restore(s).unwrap_err().to_string().contains("unique"));
    let mut s = good.clone();
    s.positions[3].x = Real::NAN;
    assert!(fresh.restore(s).unwrap_err().to_string().contains("finite"));
    let mut s = good.clone();
    s.solver_state[0].push(0.0);
    assert!(fresh.restore(s).is_err());
    let mut s = good.clone();
    s.hold = Some(sph_core::Hold {
        dt: 1e-3,
        halvings: 1,
        until: 1.0,
        compression: Real::NAN,
    });
    let e = fresh.restore(s).unwrap_err().to_string();
    assert!(e.contains("hold compression"), "{e}");
    let mut s = good;
    s.emitters.clear();
    assert!(fresh.restore(s).unwrap_err().to_string().contains("nozzles"));
    // A refused snapshot leaves the simulation as it was.
    assert_eq!(fresh.steps(), 0);
    assert!(fresh.fluid().len() == 512);
}

#[test]
fn motion_start_is_where_each_particle_began_its_move() {
    let mut sim = poured_dam();
    assert!(sim.motion_start().is_none());
    sim.track_motion(true);
    for _ in 0..5 {
        sim.step().unwrap();
    }
    let start = sim.motion_start().unwrap().to_vec();
    let f = sim.fluid();
    assert_eq!(start.len(), f.len());
    let dt = 2e-3;
    // Without a wall in the way a particle moves by v dt; next to one it moves less.
    let moved = (0..f.len())
        .filter(|&i| ((f.positions[i] - start[i]) - f.velocities[i] * dt).norm() < 1e-12)
        .count();
    assert!(moved > f.len() / 2, "{moved} of {}", f.len());
    sim.track_motion(false);
    assert!(sim.motion_start().is_none());
}

/// A dam break whose pressure solve may run only a few iterations: its steps at
/// 0.02 s do not converge, halves of them do.
fn hasty_dfsph(dt: Real, halvings: u32) -> DamBreak {
    let mut scene = small_dam(
        SolverChoice::Dfsph(DfsphParams {
            max_iterations: 6,
            ..DfsphParams::default()
        }),
        dt,
    );
    scene.limits.max_step_halvings = halvings;
    scene
}

/// With halvings allowed, the steps that fail are taken again in halves and the run
/// completes, in steps that still add up to the simulated time.
#[test]
fn failed_steps_are_halved_when_the_limits_allow() {
    let err = hasty_dfsph(2e-2, 0)
        .build()
        .unwrap()
        .run_until(0.5, |_, _| Ok(()))
        .unwrap_err();
    assert!(matches!(err, SphError::NotConverged { .. }), "{err}");

    let mut sim = hasty_dfsph(2e-2, 4).build().unwrap();
    let mut total = 0.0;
    let mut halved = 0;
    let mut deepest = 0;
    let mut redone = 0;
    sim.run_until(0.5, |_, r| {
        total += r.dt;
        halved += usize::from(r.halvings > 0);
        // A thrown-away attempt leaves its step to be taken in halves.
        assert!(r.redone == 0 || r.halvings > 0, "{r:?}");
        redone += r.redone;
        deepest = deepest.max(r.halvings);
        assert!(
            (r.dt - 2e-2 / Real::from(1u32 << r.halvings)).abs() < 1e-15,
            "{r:?}"
        );
        Ok(())
    })
    .unwrap();
    assert!(halved > 0 && deepest <= 4, "{halved} halved, deepest {deepest}");
    assert!(redone > 0, "failed steps were counted as redone");
    assert!((total - sim.time()).abs() < 1e-12 && sim.time() >= 0.5 * (1.0 - 1e-12));
    let container = Bounds::new(Point::origin(), Point::new(0.64, 0.64, 0.32));
    assert!(sim.fluid().positions.iter().all(|p| container.contains(p)));
}

/// The step after one whose compression, grown once more as it grew, would pass
/// `halve_above` is taken at half length without a failed step first; a halved length is
/// held while the compression stays above half of `halve_above`.
#[test]
fn a_growing_compression_shortens_the_next_step_before_it_fails() {
    let bound = 0.02;
    let mut scene = small_dam(dfsph(), 2e-2);
    scene.limits.max_step_halvings = 3;
    scene.limits.halve_above = bound;
    let mut sim = scene.build().unwrap();
    // (report, the hold and pending halves after it)
    let mut steps = Vec::new();
    while sim.time() < 0.6 {
        let r = sim.step().unwrap();
        let s = sim.snapshot();
        steps.push((r, s.hold, s.pending_steps.is_empty()));
    }
    let mut foreseen = 0;
    for w in steps.windows(2) {
        let ((r, hold, _), (next, _, _)) = (&w[0], &w[1]);
        // The next step starts from this one's result.
        let (before, after) = (r.density_error, next.density_error);
        if r.halvings < 3 && after + (after - before).max(0.0) > bound {
            foreseen += 1;
            let h = hold.expect("a hold after a foreseen growth");
            assert_eq!(h.dt.to_bits(), (0.5 * r.dt).to_bits(), "{r:?} {h:?}");
            assert_eq!(h.halvings, r.halvings + 1);
        }
        let released = r.halvings > 0 && next.halvings == 0 && w[0].2;
        if released {
            // Unless it has held for six full steps past its end.
            let h = hold.expect("a hold before its release");
            let full = h.dt * Real::from(1u32 << h.halvings);
            let capped = r.time >= (h.until + 6.0 * full) * (1.0 - 1e-12);
            assert!(after <= 0.5 * bound || capped, "released from a hold at {after}");
        }
    }
    assert!(foreseen > 0, "no growth foreseen in {} steps", steps.len());
}

/// A fluid that stays compressed above half of `halve_above` still returns to full steps:
/// a hold lasts at most six full steps past its end.
#[test]
fn a_hold_ends_even_where_the_fluid_stays_compressed() {
    let bound = 2e-6;
    let mut scene = small_dam(dfsph(), 2e-2);
    scene.limits.max_step_halvings = 2;
    // Far below the solver's tolerance: once the column has slumped, the fluid never
    // relaxes to half of it.
    scene.limits.halve_above = bound;
    let mut sim = scene.build().unwrap();
    let (mut least, mut full_again) = (Real::INFINITY, 0);
    while sim.time() < 1.5 {
        let r = sim.step().unwrap();
        if r.time > 0.75 {
            least = least.min(r.density_error);
            // A full step taken, or tried and taken in halves (as many attempts thrown
            // away as halvings: the first was full length).
            full_again += usize::from(r.halvings == 0 || r.redone >= r.halvings);
        }
    }
    assert!(least > 0.5 * bound, "the fluid relaxed to {least}");
    assert!(full_again > 0, "no full step tried after 0.75 s");
}

/// A snapshot taken between the two halves of a failed step continues bitwise: the
/// halves still to take are part of the state.
#[test]
fn a_snapshot_between_halves_continues_bitwise() {
    let scene = hasty_dfsph(2e-2, 4);
    let mut sim = scene.build().unwrap();
    let mut snapshot = None;
    while snapshot.is_none() {
        let r = sim.step().unwrap();
        if r.halvings > 0 && !sim.snapshot().pending_steps.is_empty() {
            snapshot = Some(sim.snapshot());
        }
    }
    let snapshot = snapshot.unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    assert!(
        snapshot.hold.is_some(),
        "a halving holds the shorter step for a while"
    );
    let mut again = scene.build().unwrap();
    again.restore(snapshot.clone()).unwrap();
    assert_eq!(
        again.snapshot(),
        snapshot,
        "restore then snapshot is the identity"
    );
    for _ in 0..20 {
        again.step().unwrap();
    }
    assert_eq!(again.time().to_bits(), sim.time().to_bits());
    assert_eq!(again.fluid().positions, sim.fluid().positions);
    assert_eq!(again.fluid().velocities, sim.fluid().velocities);
}
