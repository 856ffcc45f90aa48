//! The collision accuracy study against moving bodies: position error after one step
//! against the analytic answer in the body's frame, per case (a body and how it moves),
//! per collision mode and per step length, and how many particles end inside the solid or
//! across the shell.
//!
//! Every body starts the step at the same pose, turned and shifted from the frame its
//! grid was generated in ([`START_ROTATION`], [`START_TRANSLATION`]), so every answer
//! passes through the map between the two frames. A translating body moves at
//! [`MovingAccuracyConfig::body_speed`] along a fixed oblique direction of its frame; a
//! turning body turns about its frame's z axis through the plane's true surface, with
//! that surface speed at [`TURN_RADIUS`] cells from the axis. The analytic answers
//! ([`crate::reference`]) are written from the motion's definition, independently of the
//! collision crates:
//!
//! * translating bodies: the path relative to the body is straight, so it is taken into
//!   the body's frame, reflected elastically off the offset surface in closed form
//!   ([`reflect_translating`]) and carried back to the world at the step's end;
//! * turning planes: each contact is the first root of the particle's distance from the
//!   turning plane, from the trigonometric equation for a particle at rest and by
//!   conservative advancement otherwise ([`reflect_off_moving_plane`]); at each contact
//!   the velocity relative to the surface is reflected.
//!
//! Flat cases draw a contact point on the offset face (within 6 h of its centre, or 12 h
//! to 36 h from the axis), a contact time in 5%-95% of the step and a velocity (none, or
//! the particle speed in a uniform direction) approaching the surface there, and start the
//! particle where its straight world path meets that point; the answer follows from the
//! start alone. The sphere draws starts in a shell around it and uniform directions. Each
//! (case, step) gets a grid that holds every path in the body's frame plus two cells, 3
//! nodes thin along an axis its field does not depend on; a plate's open edges lie beyond
//! every path's reach.
//!
//! `cargo xtask moving-accuracy` writes the default-size table to
//! `results/moving_accuracy.{json,md}` and `docs/results.md`.

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles, Pose, StepMotion, rotation_vector};
use collide_predictive::{Predictive, PredictiveOptions, Variant};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use scene::Mode;
use sdf_grid::generate::sample_shape;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape};

use crate::collide_accuracy::{MODES, fmt_fraction, fmt_h};
use crate::error::{HarnessError, Result};
use crate::reference::{
    MovingPath, PlaneSurface, ScrewMotion, SphereSurface, grid_from_fn, random_unit_vector,
    reflect_off_moving_plane, reflect_translating, sorted_quantile,
};
use crate::table::Table;

/// The rotation vector (axis times radians) of every body's pose at the step's start.
pub const START_ROTATION: [Real; 3] = [0.3, -0.2, 0.5];

/// The translation of every body's pose at the step's start, metres.
pub const START_TRANSLATION: [Real; 3] = [0.05, -0.03, 0.02];

/// The direction a translating body moves in, in its own frame (a unit vector, 0.8 of it
/// along the plane's normal).
pub const TRANSLATION_DIRECTION: [Real; 3] = [0.8, 0.48, -0.36];

/// The distance from the axis, in cells, at which a turning body's surface moves at the
/// body speed; contacts are drawn from half to one and a half times it.
pub const TURN_RADIUS: Real = 24.0;

/// The least cosine between a flat case's drawn particle velocity relative to the surface
/// and the surface's inward normal at the drawn contact: paths closer to grazing are
/// drawn again.
pub const MIN_INCIDENCE_COSINE: Real = 0.02;

/// The true surface of the flat bodies, `x = X0 h` in the body's frame (off the nodes).
const X0: Real = 0.685;

/// A body of the study and how it moves. Sizes are in cell sizes `h`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MovingCase {
    /// The solid half-space `x < 0.685 h`, thickness 0.3 h, translating; moving particles.
    TranslatingPlane,
    /// A solid ball of radius 24 h, thickness 0.5 h, translating; moving particles.
    TranslatingSphere,
    /// An open plate in the plane `x = 0.685 h` (an unsigned field, thickness 1.2 h),
    /// translating; every other particle at rest, hit from both sides.
    TranslatingPlate,
    /// The solid half-space of [`MovingCase::TranslatingPlane`] turning about an axis in
    /// its surface; moving particles.
    RotatingPlane,
    /// The same turning half-space sweeping into particles at rest.
    RotatingPlaneAtRest,
    /// The open plate of [`MovingCase::TranslatingPlate`] turning about an axis in its
    /// mid-plane; every other particle at rest, hit from both sides.
    RotatingPlate,
}

/// How a case's particles move at the start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    Moving,
    AtRest,
    /// Every other particle at rest.
    Mixed,
}

impl MovingCase {
    /// Every case, in table order.
    pub const ALL: [MovingCase; 6] = [
        MovingCase::TranslatingPlane,
        MovingCase::TranslatingSphere,
        MovingCase::TranslatingPlate,
        MovingCase::RotatingPlane,
        MovingCase::RotatingPlaneAtRest,
        MovingCase::RotatingPlate,
    ];

    /// The name used in tables.
    pub fn name(self) -> &'static str {
        match self {
            MovingCase::TranslatingPlane => "translating plane",
            MovingCase::TranslatingSphere => "translating sphere",
            MovingCase::TranslatingPlate => "translating plate",
            MovingCase::RotatingPlane => "rotating plane",
            MovingCase::RotatingPlaneAtRest => "rotating plane, particles at rest",
            MovingCase::RotatingPlate => "rotating plate",
        }
    }

    /// Collision thickness, in cell sizes.
    pub fn thickness_cells(self) -> Real {
        match self {
            MovingCase::TranslatingPlane | MovingCase::RotatingPlane | MovingCase::RotatingPlaneAtRest => 0.3,
            MovingCase::TranslatingSphere => 0.5,
            MovingCase::TranslatingPlate | MovingCase::RotatingPlate => 1.2,
        }
    }

    /// Whether the body turns.
    pub fn is_rotating(self) -> bool {
        matches!(
            self,
            MovingCase::RotatingPlane | MovingCase::RotatingPlaneAtRest | MovingCase::RotatingPlate
        )
    }

    /// Whether the body is flat: the analytic answer is then reproduced by a linear
    /// field, up to rounding (translating) or up to the curve tolerance (turning).
    pub fn is_flat(self) -> bool {
        self != MovingCase::TranslatingSphere
    }

    /// Whether the body is a shell (an open plate), hit from both sides.
    pub fn is_shell(self) -> bool {
        matches!(self, MovingCase::TranslatingPlate | MovingCase::RotatingPlate)
    }

    /// Whether every particle starts at rest.
    pub fn starts_at_rest(self) -> bool {
        self.start() == Start::AtRest
    }

    fn start(self) -> Start {
        match self {
            MovingCase::RotatingPlaneAtRest => Start::AtRest,
            MovingCase::TranslatingPlate | MovingCase::RotatingPlate => Start::Mixed,
            _ => Start::Moving,
        }
    }

    /// A number of its own for the seed of its draws: its place in [`MovingCase::ALL`].
    fn id(self) -> u64 {
        self as u64 + 1
    }
}

/// What to measure.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MovingAccuracyConfig {
    /// Grid cell size `h`, metres.
    pub cell_size: Real,
    /// Speed of the moving particles, m/s.
    pub speed: Real,
    /// Speed of a translating body, and of a turning body's surface at [`TURN_RADIUS`]
    /// cells from its axis, m/s.
    pub body_speed: Real,
    /// Step lengths in cell sizes, one row each: `(speed + body_speed) dt / h`, the
    /// longest path relative to a translating body.
    pub steps_cells: Vec<Real>,
    /// The cases.
    pub cases: Vec<MovingCase>,
    /// The collision modes.
    pub modes: Vec<Mode>,
    /// Paths per (case, step); every mode moves the same ones.
    pub paths: usize,
    /// Most reflections per analytic path, and the exact variant's bound on contacts per
    /// step; paths that need more are left out.
    pub max_bounces: u32,
    /// The exact variant's chord tolerance against a turning body, cell sizes
    /// (`PredictiveOptions::curve_tolerance`, its default unless set).
    pub curve_tolerance: Real,
    /// Seed of the random draws; each (case, step) draws from its own stream derived
    /// from it.
    pub seed: u64,
}

impl Default for MovingAccuracyConfig {
    fn default() -> Self {
        Self {
            cell_size: 0.02,
            speed: 2.0,
            body_speed: 1.0,
            steps_cells: vec![0.5, 2.0, 10.0, 30.0, 100.0],
            cases: MovingCase::ALL.to_vec(),
            modes: MODES.to_vec(),
            paths: 20_000,
            max_bounces: 64,
            curve_tolerance: PredictiveOptions::default().curve_tolerance,
            seed: 2014,
        }
    }
}

impl MovingAccuracyConfig {
    /// A size that runs in seconds, for tests: the same rows with fewer paths.
    pub fn quick() -> Self {
        Self {
            paths: 1500,
            ..Self::default()
        }
    }

    /// The time step of a row of `step` cells, seconds.
    pub fn dt(&self, step: Real) -> Real {
        step * self.cell_size / (self.speed + self.body_speed)
    }

    fn validate(&self) -> Result<()> {
        let bad = |field: &str, message: String| {
            Err(HarnessError::Invalid {
                context: format!("moving accuracy config: {field}"),
                message,
            })
        };
        if !(self.cell_size.is_finite() && self.cell_size > 0.0) {
            return bad("cell_size", format!("must be positive, got {}", self.cell_size));
        }
        for (field, value) in [("speed", self.speed), ("body_speed", self.body_speed)] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, format!("must be positive, got {value}"));
            }
        }
        if let Some(s) = self.steps_cells.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return bad("steps_cells", format!("must be positive, got {s}"));
        }
        if self.paths == 0 {
            return bad("paths", "must be at least 1".into());
        }
        if self.max_bounces == 0 {
            return bad("max_bounces", "must be at least 1".into());
        }
        if !(self.curve_tolerance > 0.0 && self.curve_tolerance <= 0.1) {
            return bad(
                "curve_tolerance",
                format!("must be in (0, 0.1] cell sizes, got {}", self.curve_tolerance),
            );
        }
        Ok(())
    }

    /// The mode as the study runs it: the exact variant with at most `max_bounces`
    /// contacts a step and the configured chord tolerance, the others with their defaults.
    fn mode(&self, mode: Mode) -> Box<dyn CollisionMode> {
        match mode {
            Mode::Predictive => Box::new(Predictive::new(
                PredictiveOptions::default()
                    .with_variant(Variant::Exact)
                    .with_max_bounces(self.max_bounces)
                    .with_curve_tolerance(self.curve_tolerance),
            )),
            other => other.build(),
        }
    }
}

/// The result of one (case, mode, step).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MovingAccuracyRow {
    /// The body and its motion.
    pub case: MovingCase,
    /// The collision mode.
    pub mode: Mode,
    /// Step length, cell sizes (see [`MovingAccuracyConfig::steps_cells`]).
    pub step_cells: Real,
    /// Time step, seconds.
    pub dt: Real,
    /// The angle the body turns in the step, radians (0 for a translating body).
    pub turn: Real,
    /// Collision thickness, cell sizes.
    pub thickness_cells: Real,
    /// Paths compared (each meets the surface at least once).
    pub paths: usize,
    /// Paths drawn but left out: they need more than `max_bounces` reflections, or graze
    /// a turning plane too closely to settle.
    pub left_out: usize,
    /// Analytic reflections over all paths.
    pub analytic_contacts: usize,
    /// Contacts the mode reported over all paths.
    pub mode_contacts: usize,
    /// Median distance between the mode's and the analytic end position, cell sizes.
    pub median_error_h: Real,
    /// 99th percentile of the same, cell sizes.
    pub p99_error_h: Real,
    /// Largest of the same, cell sizes.
    pub max_error_h: Real,
    /// Largest of the same, metres.
    pub max_error_m: Real,
    /// Paths that end on the wrong side, judged in the body's frame at the step's end:
    /// more than 1e-9 m inside the true solid, or across the plate's mid-plane from
    /// where they started.
    pub leaked: usize,
    /// `leaked / paths` (dimensionless, in [0, 1]).
    pub leaked_fraction: Real,
    /// Paths the mode reported no contact for (every path has an analytic one).
    pub missed: usize,
    /// Paths the mode stopped at its bound on contacts per step (`max_bounces`), left at
    /// the last contact point.
    pub stopped: usize,
    /// Nodes of the row's grid.
    pub grid_nodes: usize,
}

/// All results of the study.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MovingAccuracy {
    /// What was measured.
    pub config: MovingAccuracyConfig,
    /// One row per (case, step, mode), in the order of the config's lists.
    pub rows: Vec<MovingAccuracyRow>,
}

impl MovingAccuracy {
    /// The row of (`case`, `mode`, `step_cells`), if it was measured.
    pub fn row(&self, case: MovingCase, mode: Mode, step_cells: Real) -> Option<&MovingAccuracyRow> {
        self.rows
            .iter()
            .find(|r| r.case == case && r.mode == mode && r.step_cells == step_cells)
    }

    /// The study as Markdown: one table per case, rows by step and mode.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let [a, b, d] = TRANSLATION_DIRECTION;
        let mut s = format!(
            "Position error after one step against the analytic answer in the moving body's \
             frame (restitution 1, friction 0), in cell sizes h = {h} m. Particles move at \
             {speed} m/s or rest; a translating body moves at {body} m/s along ({a}, {b}, {d}) \
             of its frame, a turning body turns about an axis in its surface (the plate's \
             mid-plane) with its surface at {radius} h from the axis moving at {body} m/s; \
             step: ({speed} + {body}) m/s x dt, in cells; turn: the angle a turning body turns \
             in the step; the exact variant walks a turning body's curved relative path as \
             chords within {tolerance} h of it. Up to {paths} paths per row, seed {seed}; leaked: paths ending \
             inside the true solid (by more than 1e-9 m) or across the plate, judged in the \
             body's frame; missed: paths the mode saw no contact for; stopped: paths the \
             mode stopped at its bound of {bounces} contacts a step; left out: paths that need \
             more than {bounces} reflections or graze a turning plane too closely to settle.\n",
            h = c.cell_size,
            speed = c.speed,
            body = c.body_speed,
            radius = TURN_RADIUS,
            tolerance = c.curve_tolerance,
            paths = c.paths,
            seed = c.seed,
            bounces = c.max_bounces,
        );
        for &case in &c.cases {
            let rows: Vec<&MovingAccuracyRow> = self.rows.iter().filter(|r| r.case == case).collect();
            let Some(first) = rows.first() else { continue };
            s += &format!(
                "\n### {} (thickness {} h, {} paths)\n\n",
                case.name(),
                first.thickness_cells,
                first.paths
            );
            let mut head = vec!["step (cells)"];
            if case.is_rotating() {
                head.push("turn (rad)");
            }
            head.extend([
                "mode",
                "median (h)",
                "p99 (h)",
                "max (h)",
                "max (m)",
                "leaked",
                "missed",
                "stopped",
                "left out",
            ]);
            let mut t = Table::new(head);
            for r in rows {
                let mut cells = vec![format!("{}", r.step_cells)];
                if case.is_rotating() {
                    cells.push(format!("{:.3}", r.turn));
                }
                cells.extend([
                    r.mode.name().to_string(),
                    fmt_h(r.median_error_h),
                    fmt_h(r.p99_error_h),
                    fmt_h(r.max_error_h),
                    format!("{:.1e}", r.max_error_m),
                    fmt_fraction(r.leaked_fraction),
                    fmt_fraction(r.missed as Real / r.paths as Real),
                    r.stopped.to_string(),
                    r.left_out.to_string(),
                ]);
                t.row(cells);
            }
            s += &t.to_markdown();
        }
        s
    }
}

/// Runs the study: the (case, step) pairs run in parallel, each on its own grid and from
/// its own seeded stream, so the result does not depend on the number of threads.
pub fn run(config: &MovingAccuracyConfig) -> Result<MovingAccuracy> {
    config.validate()?;
    let jobs: Vec<(MovingCase, Real)> = config
        .cases
        .iter()
        .flat_map(|&case| config.steps_cells.iter().map(move |&s| (case, s)))
        .collect();
    let rows = jobs
        .par_iter()
        .map(|&(case, step)| rows(config, case, step))
        .collect::<Result<Vec<_>>>()?;
    Ok(MovingAccuracy {
        config: config.clone(),
        rows: rows.into_iter().flatten().collect(),
    })
}

/// One analytic path: the world start state and the analytic answer.
struct Path {
    start: Point,
    velocity: Vector,
    answer: MovingPath,
}

/// One (case, step): the body's motion, both as the reference writes it and as the
/// collision crates take it, and the drawn paths.
struct Setup {
    case: MovingCase,
    h: Real,
    thickness: Real,
    dt: Real,
    reference: ScrewMotion,
    motion: StepMotion,
    paths: Vec<Path>,
    left_out: usize,
}

fn rows(config: &MovingAccuracyConfig, case: MovingCase, step: Real) -> Result<Vec<MovingAccuracyRow>> {
    let setup = Setup::draw(config, case, step)?;
    let grid = setup.grid()?;
    let body = Body::new(&grid)
        .with_thickness(setup.thickness)
        .with_motion(setup.motion);
    let h = setup.h;
    let analytic_contacts = setup.paths.iter().map(|p| p.answer.contacts.len()).sum();
    config
        .modes
        .iter()
        .map(|&mode| {
            let mut pos: Vec<Point> = setup.paths.iter().map(|p| p.start).collect();
            let mut vel: Vec<Vector> = setup.paths.iter().map(|p| p.velocity).collect();
            let mut hits = vec![0u32; pos.len()];
            let particles = Particles::new(&mut pos, &mut vel).with_hits(&mut hits);
            let report = config
                .mode(mode)
                .resolve(&body, particles, setup.dt)
                .map_err(|e| HarnessError::Invalid {
                    context: format!("moving accuracy: {} with {}", case.name(), mode.name()),
                    message: e.to_string(),
                })?;
            let mut err: Vec<Real> = pos
                .iter()
                .zip(&setup.paths)
                .map(|(p, path)| (p - path.answer.end).norm())
                .collect();
            err.sort_by(Real::total_cmp);
            let leaked = pos
                .iter()
                .zip(&setup.paths)
                .filter(|(p, path)| setup.wrong_side(p, &path.start))
                .count();
            let n = err.len();
            Ok(MovingAccuracyRow {
                case,
                mode,
                step_cells: step,
                dt: setup.dt,
                turn: setup.reference.angular.norm() * setup.dt,
                thickness_cells: case.thickness_cells(),
                paths: n,
                left_out: setup.left_out,
                analytic_contacts,
                mode_contacts: report.bounces,
                median_error_h: sorted_quantile(&err, 0.5) / h,
                p99_error_h: sorted_quantile(&err, 0.99) / h,
                max_error_h: sorted_quantile(&err, 1.0) / h,
                max_error_m: sorted_quantile(&err, 1.0),
                leaked,
                leaked_fraction: leaked as Real / n as Real,
                missed: hits.iter().filter(|&&c| c == 0).count(),
                stopped: report.bounce_limit_reached,
                grid_nodes: grid.spec().node_count(),
            })
        })
        .collect()
}

/// Tolerance of the wrong-side test for solids, metres.
const LEAK_TOLERANCE: Real = 1e-9;

/// The sphere's centre, in cells (off the nodes).
const SPHERE_CENTER: [Real; 3] = [0.15, -0.1, 0.05];

/// The sphere's radius, in cells.
const SPHERE_RADIUS: Real = 24.0;

impl Setup {
    /// The motion of `case` and `config.paths` paths at a step of `step` cells.
    fn draw(config: &MovingAccuracyConfig, case: MovingCase, step: Real) -> Result<Setup> {
        let h = config.cell_size;
        let dt = config.dt(step);
        let rotation = rotation_vector(&Vector::from(START_ROTATION));
        let translation = Vector::from(START_TRANSLATION);
        // A turning body turns about its z axis through the plane's true surface.
        let pivot = Point::new(X0 * h, 0.0, 0.0);
        let w = rotation * Vector::z() * (config.body_speed / (TURN_RADIUS * h));
        let v = rotation * Vector::from(TRANSLATION_DIRECTION) * config.body_speed;
        let (linear, angular) = if case.is_rotating() {
            (Vector::zeros(), w)
        } else {
            (v, Vector::zeros())
        };
        let reference = ScrewMotion {
            rotation,
            translation,
            pivot,
            linear,
            angular,
        };
        let motion =
            StepMotion::new(Pose::new(rotation, translation), pivot, linear, angular).map_err(|e| {
                HarnessError::Invalid {
                    context: format!("moving accuracy: {}", case.name()),
                    message: e.to_string(),
                }
            })?;
        let mut setup = Setup {
            case,
            h,
            thickness: case.thickness_cells() * h,
            dt,
            reference,
            motion,
            paths: Vec::with_capacity(config.paths),
            left_out: 0,
        };
        let seed = config.seed ^ (case.id() << 56) ^ step.to_bits().rotate_left(17);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut attempts = 0usize;
        while setup.paths.len() < config.paths {
            attempts += 1;
            if attempts > 1000 * config.paths {
                return Err(HarnessError::Invalid {
                    context: format!("moving accuracy: {}", case.name()),
                    message: "too few random paths meet the body".into(),
                });
            }
            let at_rest = match case.start() {
                Start::Moving => false,
                Start::AtRest => true,
                Start::Mixed => setup.paths.len().is_multiple_of(2),
            };
            let drawn = if case.is_flat() {
                setup.draw_flat(&mut rng, config, at_rest)
            } else {
                setup.draw_sphere(&mut rng, config, step)
            };
            match drawn {
                Draw::Path(p) => setup.paths.push(p),
                Draw::LeftOut => setup.left_out += 1,
                Draw::Again => {}
            }
        }
        Ok(setup)
    }

    /// The face of the flat body on side `side` (+1 or -1 along x), offset by the
    /// thickness: the plane the paths reflect off (body frame).
    fn face(&self, side: Real) -> PlaneSurface {
        PlaneSurface {
            point: Point::new(X0 * self.h + side * self.thickness, 0.0, 0.0),
            normal: Vector::x() * side,
        }
    }

    fn draw_flat(&self, rng: &mut ChaCha8Rng, config: &MovingAccuracyConfig, at_rest: bool) -> Draw {
        let (h, m) = (self.h, &self.reference);
        let side = if self.case.is_shell() && rng.random_bool(0.5) {
            -1.0
        } else {
            1.0
        };
        let face = self.face(side);
        let contact = if self.case.is_rotating() {
            let r = rng.random_range(0.5..1.5) * TURN_RADIUS * h;
            let y = if rng.random_bool(0.5) { r } else { -r };
            face.point + Vector::new(0.0, y, rng.random_range(-6.0..6.0) * h)
        } else {
            let r = 6.0 * h * rng.random_range(0.0..1.0f64).sqrt();
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            face.point + Vector::new(0.0, r * a.cos(), r * a.sin())
        };
        let tc = rng.random_range(0.05..0.95) * self.dt;
        let world_contact = m.to_world(&contact, tc);
        let normal = m.rotation_at(tc) * face.normal;
        let velocity = if at_rest {
            Vector::zeros()
        } else {
            random_unit_vector(rng) * config.speed
        };
        // Approaching the surface there, not grazing it.
        let relative = velocity - m.point_velocity(&world_contact, tc);
        if relative.dot(&normal) > -MIN_INCIDENCE_COSINE * relative.norm() {
            return Draw::Again;
        }
        let start = world_contact - velocity * tc;
        if (m.to_body(&start, 0.0) - face.point).dot(&face.normal) <= 1e-6 * h {
            return Draw::Again;
        }
        let answer = if self.case.is_rotating() {
            reflect_off_moving_plane(&face, m, start, velocity, self.dt, config.max_bounces)
        } else {
            reflect_translating(&face, m, start, velocity, self.dt, config.max_bounces)
        };
        Draw::found(start, velocity, answer)
    }

    fn draw_sphere(&self, rng: &mut ChaCha8Rng, config: &MovingAccuracyConfig, step: Real) -> Draw {
        let h = self.h;
        let offset = self.sphere(self.thickness);
        // Starts within 24.5 h + 7.05 h of the centre, as the static study draws them.
        let lo = offset.radius + 0.05 * h;
        let hi = lo + (step * h).min(7.0 * h);
        let r3: Real = rng.random_range(lo.powi(3)..hi.powi(3));
        let q = offset.center + random_unit_vector(rng) * r3.cbrt();
        let start = self.reference.to_world(&q, 0.0);
        let velocity = random_unit_vector(rng) * config.speed;
        let answer = reflect_translating(
            &offset,
            &self.reference,
            start,
            velocity,
            self.dt,
            config.max_bounces,
        );
        Draw::found(start, velocity, answer)
    }

    fn sphere(&self, offset: Real) -> SphereSurface {
        SphereSurface {
            center: Point::from(Vector::from(SPHERE_CENTER) * self.h),
            radius: SPHERE_RADIUS * self.h + offset,
            inside: false,
        }
    }

    /// The body-frame points every path passes through or ends at, either way it moves:
    /// its start, its free end, its contacts and its analytic end. A translating body
    /// sees straight segments between them; a turning body sees curves that stay within
    /// the largest of their distances from the axis (a straight world segment's distance
    /// from a fixed axis is convex).
    fn key_points(&self) -> impl Iterator<Item = Point> + '_ {
        let (m, dt) = (&self.reference, self.dt);
        self.paths.iter().flat_map(move |p| {
            [
                m.to_body(&p.start, 0.0),
                m.to_body(&(p.start + p.velocity * dt), dt),
                m.to_body(&p.answer.end, dt),
            ]
            .into_iter()
            .chain(p.answer.contacts.iter().map(move |c| m.to_body(&c.point, c.time)))
        })
    }

    /// The body's grid, holding every path's points in the body's frame.
    fn grid(&self) -> Result<SdfGrid> {
        let h = self.h;
        let x0 = X0 * h;
        let mut lo = Point::from(Vector::repeat(Real::INFINITY));
        let mut hi = Point::from(Vector::repeat(Real::NEG_INFINITY));
        let mut reach: Real = 0.0;
        for q in self.key_points() {
            lo = lo.inf(&q);
            hi = hi.sup(&q);
            reach = reach.max((q.x - x0).hypot(q.y));
        }
        let (x_range, plate_edge) = if self.case.is_rotating() {
            ((x0 - reach, x0 + reach), reach + 2.0 * h)
        } else {
            ((lo.x, hi.x), lo.y.abs().max(hi.y.abs()) + 2.0 * h)
        };
        let grid = match self.case {
            MovingCase::TranslatingPlane | MovingCase::RotatingPlane | MovingCase::RotatingPlaneAtRest => {
                let spec = spec_over([Some(x_range), None, None], h)?;
                grid_from_fn(spec, FieldKind::Signed, |p| p.x - x0)?
            }
            MovingCase::TranslatingPlate | MovingCase::RotatingPlate => {
                let y = plate_edge + 3.0 * h;
                let spec = spec_over([Some(x_range), Some((-y, y)), None], h)?;
                grid_from_fn(spec, FieldKind::Unsigned, |p| {
                    (p.x - x0).hypot((p.y.abs() - plate_edge).max(0.0))
                })?
            }
            MovingCase::TranslatingSphere => {
                let spec = spec_over([Some((lo.x, hi.x)), Some((lo.y, hi.y)), Some((lo.z, hi.z))], h)?;
                let ball = self.sphere(0.0);
                sample_shape(
                    &Shape::Sphere {
                        center: ball.center,
                        radius: ball.radius,
                    },
                    spec,
                )?
            }
        };
        Ok(grid)
    }

    /// Whether the end position `end` (world) lies on the wrong side of the body, judged
    /// in its frame at the step's end; `start` is where the path began.
    fn wrong_side(&self, end: &Point, start: &Point) -> bool {
        let m = &self.reference;
        let q = m.to_body(end, self.dt);
        let x0 = X0 * self.h;
        match self.case {
            MovingCase::TranslatingSphere => {
                let ball = self.sphere(0.0);
                (q - ball.center).norm() - ball.radius < -LEAK_TOLERANCE
            }
            _ if self.case.is_shell() => (q.x > x0) != (m.to_body(start, 0.0).x > x0),
            _ => q.x - x0 < -LEAK_TOLERANCE,
        }
    }
}

/// What one draw gave.
enum Draw {
    Path(Path),
    /// A path with no analytic answer within the bounds (counted).
    LeftOut,
    /// A path that does not meet the body (drawn again).
    Again,
}

impl Draw {
    fn found(start: Point, velocity: Vector, answer: Option<MovingPath>) -> Draw {
        match answer {
            None => Draw::LeftOut,
            Some(a) if a.contacts.is_empty() => Draw::Again,
            Some(answer) => Draw::Path(Path {
                start,
                velocity,
                answer,
            }),
        }
    }
}

/// A grid of nodes at whole multiples of `h`: along an axis with a range, from two cells
/// below it to two cells above; along one without (a field that does not depend on it), 3
/// nodes at `-h`, 0 and `h`.
fn spec_over(ranges: [Option<(Real, Real)>; 3], h: Real) -> Result<GridSpec> {
    let mut origin = [0.0; 3];
    let mut dims = [3usize; 3];
    for (axis, range) in ranges.iter().enumerate() {
        let (first, last) = match range {
            Some((lo, hi)) => ((lo / h).floor() - 2.0, (hi / h).ceil() + 2.0),
            None => (-1.0, 1.0),
        };
        origin[axis] = first * h;
        dims[axis] = (last - first) as usize + 1;
    }
    Ok(GridSpec::new(Point::from(origin), h, dims)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::turning_plane_contact_at_rest;

    #[test]
    fn quick_study_meets_the_targets() {
        let r = run(&MovingAccuracyConfig::quick()).unwrap();
        let c = &r.config;
        assert_eq!(r.rows.len(), c.cases.len() * c.steps_cells.len() * c.modes.len());
        for row in r.rows.iter().filter(|r| r.mode == Mode::Predictive) {
            assert_eq!(row.leaked, 0, "exact variant leaked: {row:?}");
            if !row.case.is_flat() {
                assert!(row.median_error_h <= 0.03, "median above 0.03 h: {row:?}");
                assert!(row.p99_error_h <= 0.25, "p99 above 0.25 h: {row:?}");
            } else if row.case.is_rotating() {
                // Contacts are refined onto the curved path.
                assert!(row.max_error_h <= c.curve_tolerance, "{row:?}");
                assert_eq!(row.stopped, 0, "{row:?}");
            } else {
                assert!(row.max_error_m <= 1e-9, "off by more than 1e-9 m: {row:?}");
                assert_eq!(row.mode_contacts, row.analytic_contacts, "{row:?}");
            }
        }
    }

    #[test]
    fn deterministic_and_round_trips_through_json() {
        let config = MovingAccuracyConfig {
            paths: 200,
            steps_cells: vec![10.0],
            ..MovingAccuracyConfig::default()
        };
        let a = run(&config).unwrap();
        assert_eq!(a, run(&config).unwrap());
        let json = serde_json::to_string(&a).unwrap();
        let back: MovingAccuracy = serde_json::from_str(&json).unwrap();
        assert_eq!(back, a);
        let md = a.to_markdown();
        assert!(md.contains("### rotating plate"), "{md}");
        assert!(md.contains("| 10 | 0.139 | predictive |"), "{md}");
    }

    #[test]
    fn refuses_a_bad_config() {
        for bad in [
            MovingAccuracyConfig {
                paths: 0,
                ..MovingAccuracyConfig::quick()
            },
            MovingAccuracyConfig {
                body_speed: Real::NAN,
                ..MovingAccuracyConfig::quick()
            },
        ] {
            assert!(matches!(run(&bad), Err(HarnessError::Invalid { .. })));
        }
    }

    fn turning(w: Real) -> ScrewMotion {
        ScrewMotion {
            rotation: rotation_vector(&Vector::new(0.3, -0.2, 0.5)),
            translation: Vector::new(0.05, -0.03, 0.02),
            pivot: Point::new(0.01, 0.0, 0.0),
            linear: Vector::zeros(),
            angular: rotation_vector(&Vector::new(0.3, -0.2, 0.5)) * Vector::z() * w,
        }
    }

    #[test]
    fn the_reference_motion_is_the_collision_crates_motion() {
        let m = turning(3.0);
        let step =
            StepMotion::new(Pose::new(m.rotation, m.translation), m.pivot, m.linear, m.angular).unwrap();
        let q = Point::new(0.3, -0.1, 0.2);
        for s in [0.0, 0.05, 0.4] {
            let x = m.to_world(&q, s);
            assert!((step.pose_at(s).to_world(&q) - x).norm() < 1e-15);
            assert!((m.to_body(&x, s) - q).norm() < 1e-15);
            assert!((m.point_velocity(&x, s) - step.point_velocity(&x, s)).norm() < 1e-14);
        }
    }

    #[test]
    fn the_trigonometric_contact_is_where_conservative_advancement_finds_it() {
        // A particle at rest in front of a turning plane: the closed form and the
        // advancement (forced by a hair of velocity) agree, and the particle then lies on
        // the plane.
        let m = turning(2.0);
        let face = PlaneSurface {
            point: Point::new(0.016, 0.0, 0.0),
            normal: Vector::x(),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut met = 0;
        for _ in 0..500 {
            let q = Point::new(
                rng.random_range(0.02..0.3),
                -rng.random_range(0.1..0.6),
                rng.random_range(-0.1..0.1),
            );
            let x = m.to_world(&q, 0.0);
            let Some(Some(tc)) = turning_plane_contact_at_rest(&face, &m, &x, 0.5) else {
                continue;
            };
            met += 1;
            let on_plane = (m.to_body(&x, tc) - face.point).dot(&face.normal);
            assert!(on_plane.abs() < 1e-14, "{on_plane}");
            let nudged = reflect_off_moving_plane(&face, &m, x, Vector::x() * 1e-300, 0.5, 8).unwrap();
            assert!(
                (nudged.contacts[0].time - tc).abs() < 1e-12,
                "{:?} vs {tc}",
                nudged.contacts
            );
            let exact = reflect_off_moving_plane(&face, &m, x, Vector::zeros(), 0.5, 8).unwrap();
            assert!((exact.end - nudged.end).norm() < 1e-11);
            // Swept ahead along the normal at twice the surface's normal speed.
            let n = m.rotation_at(tc) * face.normal;
            let us = m.point_velocity(&x, tc).dot(&n);
            assert!((exact.velocity.dot(&n) - 2.0 * us).abs() < 1e-12 || exact.contacts.len() > 1);
        }
        assert!(met > 100, "{met}");
    }

    #[test]
    fn advancement_matches_the_straight_reflection_of_a_translating_plane() {
        let m = ScrewMotion {
            linear: Vector::new(0.3, 1.0, -0.2),
            angular: Vector::zeros(),
            ..turning(0.0)
        };
        let face = PlaneSurface {
            point: Point::new(0.016, 0.0, 0.0),
            normal: Vector::x(),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..500 {
            let x = m.to_world(&Point::new(rng.random_range(0.02..0.1), 0.0, 0.0), 0.0);
            let v = random_unit_vector(&mut rng) * 2.0;
            let a = reflect_off_moving_plane(&face, &m, x, v, 0.05, 8).unwrap();
            let b = reflect_translating(&face, &m, x, v, 0.05, 8).unwrap();
            assert_eq!(a.contacts.len(), b.contacts.len());
            assert!((a.end - b.end).norm() < 1e-14, "{} vs {}", a.end, b.end);
            assert!((a.velocity - b.velocity).norm() < 1e-13);
        }
    }
}
