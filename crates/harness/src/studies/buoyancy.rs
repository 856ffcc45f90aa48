//! Bodies the fluid carries: the shipped floating and sinking scenes (boxes of three
//! densities dropped into a tank of water, a sphere that sinks to the floor and one that
//! rises and floats) at a ladder of fixed steps with the predictive mode, measuring where
//! each body settles against Archimedes' principle.
//!
//! A floating body settles where the water it displaces weighs what it does: its draft
//! (the depth of its lowest point below the free surface) is `d` with
//! `V_submerged(d) = m / ρ_fluid`, `(ρ_body / ρ_fluid) H` for an upright box of height `H`
//! and a spherical cap's depth for a sphere. A body denser than the water rests on the
//! floor.
//!
//! The free surface is where the fluid's volume puts it: the particles' rest volume
//! `N m / ρ_fluid` and the body's submerged volume fill the tank's floor area up to the
//! level `L` with `A L = N m / ρ_fluid + V_submerged(L - bottom)`, solved for `L` from
//! the body's lowest point. The fluid is held at its rest density to the solver's
//! tolerance, so this reads the body's position against the water it displaces without
//! assuming where it should float. Beside it the study reports the surface as the
//! particles show it: the top particle of each column of one spacing away from the body,
//! plus half a spacing. The free surface's top layers are squeezed (a particle there has
//! neighbours only below it, and the solver removes compression only), so that reading
//! lies up to about half a spacing below the volume's level. Each run reports the means
//! over the last `window` seconds and the body's largest tilt and speed there, with the
//! particles that leaked through any body.
//!
//! `cargo xtask buoyancy` (or `cargo xtask studies`) writes `results/buoyancy.{json,md}`
//! and its section of `docs/results.md`.

use std::path::PathBuf;
use std::time::Instant;

use fluid_walls::SdfWalls;
use scene::leaks::LeakOptions;
use scene::{LoadedScene, Mode};
use sdf_grid::Shape;
use sdf_grid::math::{Point, Real, Vector};
use sph_core::Fluid;

pub use super::LadderScene;
use super::{cell_text, fmt_dt, load_scene, step_counting_leaks};
use crate::error::{HarnessError, Result};
use crate::table::Table;

/// What the study runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuoyancyConfig {
    /// The directory of the scene files.
    pub scenes_dir: PathBuf,
    /// The scenes and their steps.
    pub cases: Vec<LadderScene>,
    /// The closing interval the means are taken over, seconds.
    pub window: Real,
    /// Run each scene this long instead of its own duration, seconds (the quick size).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<Real>,
}

const FLOATING: [&str; 5] = [
    "floating_box_250.json",
    "floating_box_500.json",
    "floating_box_750.json",
    "rising_sphere.json",
    "sinking_sphere.json",
];

impl Default for BuoyancyConfig {
    fn default() -> Self {
        Self {
            scenes_dir: PathBuf::from("scenes"),
            cases: FLOATING
                .iter()
                .map(|f| LadderScene {
                    file: (*f).into(),
                    steps: vec![1.25e-3, 2.5e-3, 5e-3],
                })
                .collect(),
            window: 0.5,
            duration: None,
        }
    }
}

impl BuoyancyConfig {
    /// A size that runs in seconds, for the tests: the half-density box and the sinking
    /// sphere at one step for their first 0.3 s, the means over the last 0.1 s.
    pub fn quick() -> Self {
        Self {
            cases: ["floating_box_500.json", "sinking_sphere.json"]
                .iter()
                .map(|f| LadderScene {
                    file: (*f).into(),
                    steps: vec![2.5e-3],
                })
                .collect(),
            window: 0.1,
            duration: Some(0.3),
            ..Self::default()
        }
    }

    /// The same study with the scene files read from `dir`.
    pub fn with_scenes_dir(self, dir: impl Into<PathBuf>) -> Self {
        Self {
            scenes_dir: dir.into(),
            ..self
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |message: String| {
            Err(HarnessError::Invalid {
                context: "buoyancy study config".into(),
                message,
            })
        };
        if self.cases.is_empty() {
            return bad("needs at least one scene".into());
        }
        if let Some(d) = self.duration
            && !(d.is_finite() && d > self.window)
        {
            return bad(format!("duration must be longer than the window, got {d} s"));
        }
        if !(self.window.is_finite() && self.window > 0.0) {
            return bad(format!(
                "window must be a positive number of seconds, got {}",
                self.window
            ));
        }
        if let Some(fault) = self.cases.iter().find_map(LadderScene::fault) {
            return bad(fault);
        }
        Ok(())
    }
}

/// Where the body should settle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Settles {
    /// Afloat, its lowest point this far below the free surface, metres.
    Draft(Real),
    /// On the floor at this height, metres.
    Floor(Real),
}

/// One run of a scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuoyancyRun {
    /// The fixed step, seconds.
    pub dt: Real,
    /// Whether the run reached the scene's duration.
    pub completed: bool,
    /// The named failure of a run that did not.
    pub failure: Option<String>,
    /// Mean free-surface height over the window by the fluid's volume, metres.
    pub level: Real,
    /// Mean free-surface height over the window as the top particles show it, metres.
    pub surface_particles: Real,
    /// Mean height of the body's lowest point over the window, metres.
    pub bottom: Real,
    /// `level - bottom`, metres.
    pub draft: Real,
    /// `surface_particles - bottom`, metres.
    pub draft_particles: Real,
    /// The error against where the body should settle: the draft's relative error
    /// afloat, the bottom's height above the floor (metres) on it; `None` for a run that
    /// ended before the window.
    pub error: Option<Real>,
    /// The largest tilt of the body from its start over the window, degrees.
    pub tilt: Real,
    /// The body's largest speed over the window, m/s.
    pub speed: Real,
    /// The deepest overlap of the body with a still wall, metres.
    pub deepest_contact: Real,
    /// Particles that leaked through any body.
    pub leaked: usize,
    /// Wall-clock seconds of the steps.
    pub wall_time: Real,
}

/// One scene's runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuoyancyScene {
    /// The scene file's name.
    pub file: String,
    /// Its title.
    pub title: String,
    /// The body's density over the fluid's.
    pub density_ratio: Real,
    /// Where it should settle.
    pub settles: Settles,
    /// Particle spacing, metres.
    pub spacing: Real,
    /// Particles at the start.
    pub particles: usize,
    /// Every run, by step.
    pub runs: Vec<BuoyancyRun>,
}

/// The study's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuoyancyStudy {
    /// What was run.
    pub config: BuoyancyConfig,
    /// One entry per scene.
    pub scenes: Vec<BuoyancyScene>,
}

/// The body of a buoyancy scene, and what it stands in.
struct Setup {
    /// Index of the dynamic body among the scene's walls.
    body: usize,
    /// Its surface's vertices, body frame.
    vertices: Vec<Point>,
    /// Its footprint in x and z at the start, widened by a few spacings: the free surface
    /// is measured outside it.
    keep_out: ([Real; 2], [Real; 2]),
    settles: Settles,
    density_ratio: Real,
    hull: Hull,
    /// The tank's floor area, m².
    tank_area: Real,
}

/// The body's volume below a depth, for the level its displacement sets.
#[derive(Clone, Copy)]
enum Hull {
    /// An upright box: footprint (m²) and height (m).
    Box { area: Real, height: Real },
    /// A sphere of this radius, metres.
    Sphere { radius: Real },
}

impl Hull {
    /// The volume below depth `d` under the body's top, m³ (the body upright).
    fn submerged(self, d: Real) -> Real {
        match self {
            Hull::Box { area, height } => area * d.clamp(0.0, height),
            Hull::Sphere { radius } => {
                let d = d.clamp(0.0, 2.0 * radius);
                std::f64::consts::PI * d * d * (3.0 * radius - d) / 3.0
            }
        }
    }
}

/// The level `L` at which the fluid's volume and the body's submerged volume below it
/// fill the tank: `A L = fluid + V_submerged(L - bottom)`, by bisection (the left side
/// grows faster than the right wherever the body is narrower than the tank).
fn volume_level(fluid: Real, tank_area: Real, hull: Hull, bottom: Real) -> Real {
    let (mut lo, mut hi) = (bottom.min(0.0) - 1e3, fluid / tank_area + 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if tank_area * mid < fluid + hull.submerged(mid - bottom) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn invalid(file: &str, message: String) -> HarnessError {
    HarnessError::Invalid {
        context: format!("buoyancy study: {file}"),
        message,
    }
}

/// Finds the one dynamic body of `scene` and where it should settle: a box or a sphere in
/// a tank that is an inverted box.
fn setup(file: &str, scene: &LoadedScene) -> Result<Setup> {
    let body = scene
        .bodies
        .iter()
        .position(scene::body::LoadedBody::is_dynamic)
        .ok_or_else(|| invalid(file, "the scene has no dynamic body".into()))?;
    let b = &scene.bodies[body];
    let rigid = b
        .rigid_body()?
        .ok_or_else(|| invalid(file, "the dynamic body has no rigid body".into()))?;
    let rho = scene.scene.rest_density.0;
    let mass = rigid.mass();
    let (floor, tank_area) = scene
        .bodies
        .iter()
        .find_map(|t| match (t.desc.invert, t.geometry.surface()) {
            (true, sdf_grid::Surface::Shape(Shape::Cuboid { min, max })) => {
                Some((min.y, (max.x - min.x) * (max.z - min.z)))
            }
            _ => None,
        })
        .ok_or_else(|| {
            invalid(
                file,
                "the tank must be an inverted box (its floor is its lowest face)".into(),
            )
        })?;
    let (settles, volume, hull) = match b.geometry.surface() {
        sdf_grid::Surface::Shape(Shape::Cuboid { min, max }) => {
            let e = max - min;
            let (area, volume) = (e.x * e.z, e.x * e.y * e.z);
            let d = mass / (rho * area);
            let settles = if d < e.y {
                Settles::Draft(d)
            } else {
                Settles::Floor(floor)
            };
            (settles, volume, Hull::Box { area, height: e.y })
        }
        sdf_grid::Surface::Shape(Shape::Sphere { radius, .. }) => {
            let r = *radius;
            let volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            let displaced = mass / rho;
            let hull = Hull::Sphere { radius: r };
            if displaced >= volume {
                (Settles::Floor(floor), volume, hull)
            } else {
                // The cap of depth d holds π d² (3r - d) / 3, increasing on [0, 2r].
                let cap = |d: Real| std::f64::consts::PI * d * d * (3.0 * r - d) / 3.0;
                let (mut lo, mut hi) = (0.0, 2.0 * r);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if cap(mid) < displaced {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                (Settles::Draft(0.5 * (lo + hi)), volume, hull)
            }
        }
        _ => return Err(invalid(file, "the dynamic body must be a box or a sphere".into())),
    };
    let grid_box = b.grid.spec().bounds();
    let vertices = scene::surface::triangulate(b.geometry.surface(), &grid_box).vertices;
    let s = scene.scene.spacing.0;
    let (lo, hi) = vertices
        .iter()
        .fold(([Real::MAX; 2], [Real::MIN; 2]), |(lo, hi), v| {
            ([lo[0].min(v.x), lo[1].min(v.z)], [hi[0].max(v.x), hi[1].max(v.z)])
        });
    let margin = 3.0 * s;
    Ok(Setup {
        body,
        vertices,
        keep_out: ([lo[0] - margin, lo[1] - margin], [hi[0] + margin, hi[1] + margin]),
        settles,
        density_ratio: mass / volume / rho,
        hull,
        tank_area,
    })
}

/// The free surface away from the body: per column of one spacing outside `keep_out`,
/// the top particle's height plus half a spacing, averaged over the columns.
fn free_surface(fluid: &Fluid, spacing: Real, keep_out: &([Real; 2], [Real; 2])) -> Option<Real> {
    let mut tops: std::collections::BTreeMap<(i64, i64), Real> = std::collections::BTreeMap::new();
    let (lo, hi) = keep_out;
    for p in &fluid.positions {
        if p.x > lo[0] && p.x < hi[0] && p.z > lo[1] && p.z < hi[1] {
            continue;
        }
        let key = ((p.x / spacing).floor() as i64, (p.z / spacing).floor() as i64);
        let top = tops.entry(key).or_insert(Real::MIN);
        *top = top.max(p.y);
    }
    (!tops.is_empty()).then(|| tops.values().sum::<Real>() / tops.len() as Real + 0.5 * spacing)
}

/// Runs the study, one run at a time.
///
/// # Errors
/// A scene that does not load or is not a buoyancy scene (one dynamic box or sphere in a
/// tank); a blow-up is a result.
pub fn run(config: &BuoyancyConfig) -> Result<BuoyancyStudy> {
    config.validate()?;
    let mut scenes = Vec::with_capacity(config.cases.len());
    for case in &config.cases {
        let scene = load_scene(&config.scenes_dir, &case.file)?;
        let setup = setup(&case.file, &scene)?;
        let mut runs = Vec::with_capacity(case.steps.len());
        let mut particles = 0;
        for &dt in &case.steps {
            let mut variant = scene.with_step_and_mode(dt, Mode::Predictive)?;
            if let Some(d) = config.duration {
                variant.scene.duration = scene::body::Positive(d);
            }
            let (run, n) = run_once(&variant, &setup, dt, config.window)?;
            particles = n;
            runs.push(run);
        }
        scenes.push(BuoyancyScene {
            file: case.file.clone(),
            title: scene.title(),
            density_ratio: setup.density_ratio,
            settles: setup.settles,
            spacing: scene.scene.spacing.0,
            particles,
            runs,
        });
    }
    Ok(BuoyancyStudy {
        config: config.clone(),
        scenes,
    })
}

/// One run; returns it with the particle count at the start.
fn run_once(scene: &LoadedScene, setup: &Setup, dt: Real, window: Real) -> Result<(BuoyancyRun, usize)> {
    let duration = scene.scene.duration.0;
    let spacing = scene.scene.spacing.0;
    let mut sim = scene.build()?;
    sim.track_motion(true);
    let mut counter = scene.leak_counter(LeakOptions::default())?;
    sim.prepare()?;
    let particles = sim.fluid().len();
    let (mut level, mut surface, mut bottom, mut samples) = (0.0, 0.0, 0.0, 0usize);
    let (mut tilt, mut speed): (Real, Real) = (0.0, 0.0);
    let clock = Instant::now();
    // Seconds spent measuring, taken off the wall time.
    let mut measuring = 0.0;
    let failure = step_counting_leaks(&mut sim, &mut counter, duration, |sim, _| {
        if sim.time() < duration - window - 1e-9 {
            return Ok(());
        }
        let measure = Instant::now();
        let walls = sim
            .boundary()
            .as_any()
            .downcast_ref::<SdfWalls>()
            .expect("a scene's walls are SdfWalls");
        let body = walls.walls()[setup.body]
            .dynamic
            .as_ref()
            .expect("the setup's body is dynamic");
        let pose = body.pose();
        let low = setup
            .vertices
            .iter()
            .map(|v| pose.to_world(v).y)
            .fold(Real::MAX, Real::min);
        if let Some(top) = free_surface(sim.fluid(), spacing, &setup.keep_out) {
            let fluid = sim.fluid().len() as Real * sim.config().fluid.volume();
            level += volume_level(fluid, setup.tank_area, setup.hull, low);
            surface += top;
            bottom += low;
            samples += 1;
        }
        tilt = tilt.max((pose.rotation * Vector::y()).angle(&Vector::y()).to_degrees());
        speed = speed.max(body.linear_velocity().norm());
        measuring += measure.elapsed().as_secs_f64();
        Ok(())
    })?;
    let wall = clock.elapsed().as_secs_f64() - measuring;
    let walls = sim
        .boundary()
        .as_any()
        .downcast_ref::<SdfWalls>()
        .expect("a scene's walls are SdfWalls");
    let n = samples.max(1) as Real;
    let (level, surface, bottom) = (level / n, surface / n, bottom / n);
    let draft = level - bottom;
    let error = match setup.settles {
        Settles::Draft(d) => (draft - d) / d,
        Settles::Floor(f) => bottom - f,
    };
    let completed = failure.is_none();
    Ok((
        BuoyancyRun {
            dt,
            completed,
            failure,
            level,
            surface_particles: surface,
            bottom,
            draft,
            draft_particles: surface - bottom,
            error: (samples > 0).then_some(error),
            tilt,
            speed,
            deepest_contact: walls.deepest_contact(),
            leaked: counter.total(),
            wall_time: wall,
        },
        particles,
    ))
}

impl BuoyancyStudy {
    /// The study as Markdown: one table of every scene and step.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Means over the last {} s of each run, predictive collisions, fixed steps. Draft: \
             the free surface where the fluid's rest volume and the body's submerged volume \
             put it, minus the body's lowest point; beside it, from the surface the top \
             particles show (half a spacing above each column's top particle, away from the \
             body). Archimedes: where the displaced water weighs what the body does. On the \
             floor, the error is the bottom's height above it.\n\n",
            self.config.window
        );
        let mut t = Table::new([
            "scene",
            "ρ_body/ρ_fluid",
            "dt (s)",
            "draft (mm)",
            "draft, top particles (mm)",
            "Archimedes (mm)",
            "error",
            "max tilt (°)",
            "max speed (m/s)",
            "deepest contact (mm)",
            "leaked",
            "wall (s)",
        ]);
        let mut failures = Vec::new();
        for sc in &self.scenes {
            for r in &sc.runs {
                let (want, error) = match (sc.settles, r.error) {
                    (Settles::Draft(d), e) => (
                        format!("{:.1}", d * 1e3),
                        e.map(|e| format!("{:+.1}%", e * 100.0)),
                    ),
                    (Settles::Floor(_), e) => {
                        ("on the floor".into(), e.map(|e| format!("{:+.2} mm", e * 1e3)))
                    }
                };
                let error = error.unwrap_or_else(|| "-".into());
                let done = |v: String| if r.completed { v } else { format!("{v} (failed)") };
                t.row(vec![
                    sc.title.clone(),
                    format!("{:.2}", sc.density_ratio),
                    fmt_dt(r.dt),
                    done(format!("{:.1}", r.draft * 1e3)),
                    done(format!("{:.1}", r.draft_particles * 1e3)),
                    want,
                    done(error),
                    done(format!("{:.2}", r.tilt)),
                    done(format!("{:.3}", r.speed)),
                    format!("{:.3}", r.deepest_contact * 1e3),
                    r.leaked.to_string(),
                    format!("{:.1}", r.wall_time),
                ]);
                if let Some(f) = &r.failure {
                    failures.push(format!("- {} at dt {}: {}", sc.title, fmt_dt(r.dt), cell_text(f)));
                }
            }
        }
        s.push_str(&t.to_markdown());
        if !failures.is_empty() {
            s.push_str("\nRuns that failed (means over what they reached):\n\n");
            s.push_str(&failures.join("\n"));
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_a_bad_config() {
        let mut c = BuoyancyConfig::quick();
        c.window = 0.0;
        assert!(run(&c).unwrap_err().to_string().contains("window"));
        let mut c = BuoyancyConfig::quick();
        c.cases[0].steps = vec![0.02, 0.01];
        assert!(run(&c).unwrap_err().to_string().contains("ascending"));
    }
}
