//! The collision accuracy study: position error after one step against the analytic
//! answer, per shape, per collision mode and per step length, and how many particles end
//! on the wrong side of the body.
//!
//! Every path is a straight line from a seeded random start along a seeded random
//! direction, reflected elastically (restitution 1, friction 0) off the true analytic
//! surface offset by the body's thickness, as many times as it meets it within the step
//! (containers bounce repeatedly); [`crate::reference::reflect_path`] computes it in
//! closed form. Each mode then moves the same particles over the same step on the sampled
//! field, and its end positions are compared with the analytic ones.
//!
//! Paths are drawn so that the analytic answer is the right one for the sampled field:
//!
//! * flat surfaces (floor, tilted plane, box faces, membrane): a contact point is drawn on
//!   the offset face, within a disc where the field is exactly linear, and the path is
//!   placed so that it meets that point at a uniform fraction of the step, from a
//!   direction spread uniformly in the tangent angle and in the sine of the incidence
//!   angle; every path has exactly one contact;
//! * spheres: starts spread uniformly in volume within reach of the surface and
//!   directions uniform on the sphere; paths that miss the surface are drawn again, and
//!   paths that would need more than [`CollideAccuracyConfig::max_bounces`] reflections
//!   are left out and counted.
//!
//! Each (shape, step) gets a grid just large enough to hold every start point, every free
//! end point `p + v dt` and every analytic end point, plus two cells (fields that do not
//! depend on an axis are 3 nodes thin along it, where the clamped extension is exact), so
//! the baseline's and the paper's end-point samples see the true field and not its
//! extension beyond the grid. At 100 cells the sphere, container and box grids have
//! 15-20 million nodes each.
//!
//! `cargo xtask collide-accuracy` writes the default-size table to
//! `results/collide_accuracy.{json,md}` and `docs/results.md`.

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles};
use collide_predictive::{Predictive, PredictiveOptions, Variant};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use scene::Mode;
use sdf_grid::generate::sample_shape;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape};

use crate::error::{HarnessError, Result};
use crate::reference::{
    AnalyticSurface, PlaneSurface, SphereSurface, cuboid_signed_distance, grid_from_fn, random_tangent,
    random_unit_vector, reflect_path, sorted_quantile,
};
use crate::table::Table;

/// A body of the study. Sizes are in cell sizes `h`, so the study scales with
/// [`CollideAccuracyConfig::cell_size`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StudyShape {
    /// A floor: the solid half-space below y = 0.685 h, thickness 0 (the paper's case).
    Plane,
    /// A solid half-space whose normal is tilted 25° from +y toward +x, thickness 0.3 h.
    TiltedPlane,
    /// A solid ball of radius 24 h, approached from outside, thickness 0.5 h.
    Sphere,
    /// The inside of a sphere of radius 24 h (`Shape::Sphere { .. }.inverted()`), thickness
    /// 0.5 h.
    SphereContainer,
    /// A solid cube of half edge 20 h, faces only: contacts within 8 h of the centre of one
    /// of its six faces, incoming paths within 10 h sideways of the contact, thickness
    /// 0.25 h. Edges and corners are not sampled.
    BoxFaces,
    /// An open flat membrane: the unsigned field `|y - 0.685 h|`, thickness 1.2 h (above
    /// the `h sqrt(3)/2` that [`collide_core::Body::validate`] requires), hit from both sides.
    Membrane,
}

impl StudyShape {
    /// Every shape, in table order.
    pub const ALL: [StudyShape; 6] = [
        StudyShape::Plane,
        StudyShape::TiltedPlane,
        StudyShape::Sphere,
        StudyShape::SphereContainer,
        StudyShape::BoxFaces,
        StudyShape::Membrane,
    ];

    /// The name used in tables.
    pub fn name(self) -> &'static str {
        match self {
            StudyShape::Plane => "plane",
            StudyShape::TiltedPlane => "tilted plane",
            StudyShape::Sphere => "sphere",
            StudyShape::SphereContainer => "sphere container",
            StudyShape::BoxFaces => "box (faces)",
            StudyShape::Membrane => "membrane",
        }
    }

    /// Collision thickness, in cell sizes.
    pub fn thickness_cells(self) -> Real {
        match self {
            StudyShape::Plane => 0.0,
            StudyShape::TiltedPlane => 0.3,
            StudyShape::Sphere | StudyShape::SphereContainer => 0.5,
            StudyShape::BoxFaces => 0.25,
            StudyShape::Membrane => 1.2,
        }
    }

    /// Whether the body is flat where it is hit: the analytic answer is then reproduced
    /// by a linear field, up to rounding.
    pub fn is_flat(self) -> bool {
        !matches!(self, StudyShape::Sphere | StudyShape::SphereContainer)
    }

    fn id(self) -> u64 {
        match self {
            StudyShape::Plane => 1,
            StudyShape::TiltedPlane => 2,
            StudyShape::Sphere => 3,
            StudyShape::SphereContainer => 4,
            StudyShape::BoxFaces => 5,
            StudyShape::Membrane => 6,
        }
    }
}

/// The modes in the study's table order: the baseline first.
pub const MODES: [Mode; 3] = [Mode::Penetration, Mode::PredictivePaper, Mode::Predictive];

/// The mode as the study runs it: the exact variant with at most `max_bounces` contacts
/// per step ([`CollideAccuracyConfig::max_bounces`]), the others with their defaults.
fn study_mode(mode: Mode, max_bounces: u32) -> Box<dyn CollisionMode> {
    match mode {
        Mode::Predictive => Box::new(Predictive::new(
            PredictiveOptions::default()
                .with_variant(Variant::Exact)
                .with_max_bounces(max_bounces),
        )),
        other => other.build(),
    }
}

/// What to measure.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollideAccuracyConfig {
    /// Grid cell size `h`, metres.
    pub cell_size: Real,
    /// Particle speed `|v|`, m/s; the step of a row is `dt = step * h / |v|` seconds.
    pub speed: Real,
    /// Step lengths `|v| dt / h`, in cell sizes, one row each.
    pub steps_cells: Vec<Real>,
    /// The bodies.
    pub shapes: Vec<StudyShape>,
    /// The collision modes.
    pub modes: Vec<Mode>,
    /// Paths per (shape, step); every mode moves the same ones.
    pub paths: usize,
    /// Most reflections per analytic path, and the exact variant's bound on contacts per
    /// step; paths that need more are left out.
    pub max_bounces: u32,
    /// Seed of the random starts and directions; each (shape, step) draws from its own
    /// stream derived from it.
    pub seed: u64,
}

impl Default for CollideAccuracyConfig {
    fn default() -> Self {
        Self {
            cell_size: 0.02,
            speed: 2.0,
            steps_cells: vec![0.5, 2.0, 10.0, 30.0, 100.0],
            shapes: StudyShape::ALL.to_vec(),
            modes: MODES.to_vec(),
            paths: 20_000,
            max_bounces: 64,
            seed: 2011,
        }
    }
}

impl CollideAccuracyConfig {
    /// A size that runs in seconds, for tests: the same rows with fewer paths.
    pub fn quick() -> Self {
        Self {
            paths: 1500,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |field: &str, message: String| {
            Err(HarnessError::Invalid {
                context: format!("collide accuracy config: {field}"),
                message,
            })
        };
        if !(self.cell_size.is_finite() && self.cell_size > 0.0) {
            return bad("cell_size", format!("must be positive, got {}", self.cell_size));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return bad("speed", format!("must be positive, got {}", self.speed));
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
        Ok(())
    }
}

/// The result of one (shape, mode, step).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollideAccuracyRow {
    /// The body.
    pub shape: StudyShape,
    /// The collision mode.
    pub mode: Mode,
    /// Step length `|v| dt / h`, cell sizes.
    pub step_cells: Real,
    /// Time step, seconds.
    pub dt: Real,
    /// Collision thickness, cell sizes.
    pub thickness_cells: Real,
    /// Paths compared (each meets the surface at least once).
    pub paths: usize,
    /// Paths drawn but left out because they need more than `max_bounces` reflections.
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
    /// Paths that end on the wrong side: more than 1e-9 m inside the true solid, or on
    /// the other side of the membrane than they started.
    pub leaked: usize,
    /// `leaked / paths` (dimensionless, in [0, 1]).
    pub leaked_fraction: Real,
    /// Paths the mode reported no contact for (every path has an analytic one): those
    /// that passed through the body or missed it, wherever they ended.
    pub missed: usize,
    /// Nodes of the row's grid.
    pub grid_nodes: usize,
}

/// All results of the study.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollideAccuracy {
    /// What was measured.
    pub config: CollideAccuracyConfig,
    /// One row per (shape, step, mode), in the order of the config's lists.
    pub rows: Vec<CollideAccuracyRow>,
}

impl CollideAccuracy {
    /// The row of (`shape`, `mode`, `step_cells`), if it was measured.
    pub fn row(&self, shape: StudyShape, mode: Mode, step_cells: Real) -> Option<&CollideAccuracyRow> {
        self.rows
            .iter()
            .find(|r| r.shape == shape && r.mode == mode && r.step_cells == step_cells)
    }

    /// The study as Markdown: one table per shape, rows by step and mode.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let mut s = format!(
            "Position error after one step against the analytic reflection (restitution 1, \
             friction 0), in cell sizes h = {} m, speed {} m/s; up to {} paths per row, seed {}; \
             leaked: paths ending inside the true solid (by more than 1e-9 m) or across the \
             membrane; missed: paths the mode saw no contact for; left out: paths that need more \
             than {} reflections.\n",
            c.cell_size, c.speed, c.paths, c.seed, c.max_bounces
        );
        for &shape in &c.shapes {
            let rows: Vec<&CollideAccuracyRow> = self.rows.iter().filter(|r| r.shape == shape).collect();
            let Some(first) = rows.first() else { continue };
            s += &format!(
                "\n### {} (thickness {} h, {} paths)\n\n",
                shape.name(),
                first.thickness_cells,
                first.paths
            );
            let mut t = Table::new([
                "step (cells)",
                "mode",
                "median (h)",
                "p99 (h)",
                "max (h)",
                "max (m)",
                "leaked",
                "missed",
                "left out",
            ]);
            for r in rows {
                t.row([
                    format!("{}", r.step_cells),
                    r.mode.name().to_string(),
                    fmt_h(r.median_error_h),
                    fmt_h(r.p99_error_h),
                    fmt_h(r.max_error_h),
                    format!("{:.1e}", r.max_error_m),
                    fmt_fraction(r.leaked_fraction),
                    fmt_fraction(r.missed as Real / r.paths as Real),
                    r.left_out.to_string(),
                ]);
            }
            s += &t.to_markdown();
        }
        s
    }
}

impl CollideAccuracy {
    /// The file name of `shape`'s plot: `collide_accuracy_<shape>.svg`, the shape by its
    /// JSON name (`tilted-plane`).
    pub fn plot_name(shape: StudyShape) -> String {
        let slug = serde_json::to_value(shape)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_else(|| format!("{shape:?}"));
        format!("collide_accuracy_{slug}.svg")
    }

    /// Draws one plot per shape into `dir`: the median and the largest position error
    /// (cell sizes) against the time step (seconds), log-log, two lines per mode; returns
    /// the files. An error of exactly zero cannot be drawn on a log axis and is left out.
    ///
    /// # Errors
    /// A file that cannot be written.
    pub fn write_plots(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
        let mut files = Vec::new();
        for &shape in &self.config.shapes {
            let mut series = Vec::new();
            for &mode in &self.config.modes {
                let rows: Vec<&CollideAccuracyRow> = self
                    .rows
                    .iter()
                    .filter(|r| r.shape == shape && r.mode == mode)
                    .collect();
                for (what, pick) in [
                    (
                        "median",
                        (|r: &CollideAccuracyRow| r.median_error_h) as fn(&CollideAccuracyRow) -> Real,
                    ),
                    ("max", |r: &CollideAccuracyRow| r.max_error_h),
                ] {
                    series.push(crate::plot::Series {
                        label: format!("{} {what}", mode.name()),
                        points: rows.iter().map(|r| (r.dt, pick(r))).collect(),
                    });
                }
            }
            let spec = crate::plot::PlotSpec {
                title: format!("One step against the analytic answer: {}", shape.name()),
                x_label: "time step dt (s)".into(),
                y_label: format!("position error (cell sizes, h = {} m)", self.config.cell_size),
                log_x: true,
                log_y: true,
            };
            let path = dir.join(Self::plot_name(shape));
            crate::plot::line_plot_svg(&path, &spec, &series)?;
            files.push(path);
        }
        Ok(files)
    }
}

pub(crate) fn fmt_h(x: Real) -> String {
    if x == 0.0 {
        "0".into()
    } else if x < 1e-3 {
        format!("{x:.1e}")
    } else {
        format!("{x:.4}")
    }
}

pub(crate) fn fmt_fraction(x: Real) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{:.2}%", 100.0 * x)
    }
}

/// Runs the study: the (shape, step) pairs run in parallel, each on its own grid and from
/// its own seeded stream, so the result does not depend on the number of threads.
pub fn run(config: &CollideAccuracyConfig) -> Result<CollideAccuracy> {
    config.validate()?;
    let jobs: Vec<(StudyShape, Real)> = config
        .shapes
        .iter()
        .flat_map(|&shape| config.steps_cells.iter().map(move |&s| (shape, s)))
        .collect();
    let rows = jobs
        .par_iter()
        .map(|&(shape, step)| Case::new(shape, config.cell_size, step)?.rows(config, step))
        .collect::<Result<Vec<_>>>()?;
    Ok(CollideAccuracy {
        config: config.clone(),
        rows: rows.into_iter().flatten().collect(),
    })
}

/// A contact disc on a flat face, with the face's offset plane.
struct Face {
    /// The face offset by the thickness: the analytic surface the paths reflect off.
    plane: PlaneSurface,
    /// Contacts are drawn within this radius of `plane.point`, metres.
    radius: Real,
    /// How far sideways of the contact the incoming path may start while the field stays
    /// linear, metres (`None`: anywhere).
    lateral: Option<Real>,
}

/// How paths are drawn.
enum Sampler {
    /// One contact on one of these faces, chosen in turn.
    Faces(Vec<Face>),
    /// Uniform starts within reach of this (offset) sphere, uniform directions.
    Sphere(SphereSurface),
}

/// What counts as the wrong side.
enum Side {
    /// More than the tolerance on the solid side of a true surface.
    Solid(Box<dyn Fn(&Point) -> Real + Send + Sync>),
    /// The other side of the membrane's mid-plane than the start.
    Membrane(PlaneSurface),
}

/// One body: its field, thickness and path distribution.
struct Case {
    shape: StudyShape,
    grid: SdfGrid,
    thickness: Real,
    sampler: Sampler,
    side: Side,
}

/// Tolerance of the wrong-side test for solids, metres.
const LEAK_TOLERANCE: Real = 1e-9;

impl Case {
    /// The body of `shape` at cell size `h` (metres), its grid large enough for a step of
    /// `step` cells.
    fn new(shape: StudyShape, h: Real, step: Real) -> Result<Case> {
        let t = shape.thickness_cells() * h;
        let y0 = 0.685 * h;
        // Half extents, in cells, of grids centred near the origin that hold every start,
        // free end and analytic end point: the farthest start or contact from the origin,
        // plus the step, plus two cells.
        let half = |farthest: Real| (farthest + step + 2.0).ceil();
        let cube = |half: Real| {
            GridSpec::new(
                Point::new(-half * h, -half * h, -half * h),
                h,
                [2 * half as usize + 1; 3],
            )
        };
        let reach = half(8.0);
        let n = 2 * reach as usize + 1;
        let lo = -reach * h;
        let plane = |point: Point, normal: Vector| PlaneSurface { point, normal };
        let face = |point: Point, normal: Vector, radius: Real, lateral: Option<Real>| Face {
            plane: plane(point, normal),
            radius: radius * h,
            lateral: lateral.map(|l| l * h),
        };
        let (grid, sampler, side) = match shape {
            StudyShape::Plane => {
                // The field depends on y alone: 3 nodes in x and z.
                let spec = GridSpec::new(Point::new(-h, lo, -h), h, [3, n, 3])?;
                let grid = grid_from_fn(spec, FieldKind::Signed, |p| p.y - y0)?;
                let surface = plane(Point::new(0.0, y0, 0.0), Vector::y());
                let faces = vec![face(Point::new(0.0, y0 + t, 0.0), Vector::y(), 6.0, None)];
                (grid, Sampler::Faces(faces), solid_side(surface))
            }
            StudyShape::TiltedPlane => {
                let a = 25f64.to_radians();
                let nrm = Vector::new(a.sin(), a.cos(), 0.0);
                let q = Point::new(0.55 * h, -0.35 * h, 0.0);
                // The field does not depend on z: 3 nodes in z.
                let spec = GridSpec::new(Point::new(lo, lo, -h), h, [n, n, 3])?;
                let grid = grid_from_fn(spec, FieldKind::Signed, |p| (p - q).dot(&nrm))?;
                let faces = vec![face(q + nrm * t, nrm, 4.0, None)];
                (grid, Sampler::Faces(faces), solid_side(plane(q, nrm)))
            }
            StudyShape::Sphere | StudyShape::SphereContainer => {
                let center = Point::new(0.15 * h, -0.1 * h, 0.05 * h);
                let radius = 24.0 * h;
                let ball = Shape::Sphere { center, radius };
                let inside = shape == StudyShape::SphereContainer;
                let solid = if inside { ball.inverted() } else { ball };
                // Starts lie within 31.55 h of the centre outside, 23.45 h inside.
                let spec = cube(half(if inside { 24.0 } else { 32.0 }))?;
                let grid = sample_shape(&solid, spec)?;
                let offset = SphereSurface {
                    center,
                    radius: if inside { radius - t } else { radius + t },
                    inside,
                };
                let surface = SphereSurface {
                    center,
                    radius,
                    inside,
                };
                (grid, Sampler::Sphere(offset), solid_side(surface))
            }
            StudyShape::BoxFaces => {
                let a = 20.0 * h;
                let (min, max) = (Point::new(-a, -a, -a), Point::new(a, a, a));
                // Contacts lie within hypot(20.25, 8) < 22 h of the centre.
                let spec = cube(half(22.0))?;
                let grid = sample_shape(&Shape::Cuboid { min, max }, spec)?;
                // Above the face within 19 h of its centre the field is the distance to
                // the face's plane, so every cell the incoming path crosses is linear.
                let faces = [
                    Vector::x(),
                    -Vector::x(),
                    Vector::y(),
                    -Vector::y(),
                    Vector::z(),
                    -Vector::z(),
                ]
                .into_iter()
                .map(|nrm| face(Point::origin() + nrm * (a + t), nrm, 8.0, Some(10.0)))
                .collect();
                let side = Side::Solid(Box::new(move |p| cuboid_signed_distance(p, &min, &max)));
                (grid, Sampler::Faces(faces), side)
            }
            StudyShape::Membrane => {
                let spec = GridSpec::new(Point::new(-h, lo, -h), h, [3, n, 3])?;
                let grid = grid_from_fn(spec, FieldKind::Unsigned, |p| (p.y - y0).abs())?;
                // Both offset level sets lie in cells the membrane does not cross, where
                // the unsigned field is linear.
                let faces = vec![
                    face(Point::new(0.0, y0 + t, 0.0), Vector::y(), 6.0, None),
                    face(Point::new(0.0, y0 - t, 0.0), -Vector::y(), 6.0, None),
                ];
                let mid = plane(Point::new(0.0, y0, 0.0), Vector::y());
                (grid, Sampler::Faces(faces), Side::Membrane(mid))
            }
        };
        Ok(Case {
            shape,
            grid,
            thickness: t,
            sampler,
            side,
        })
    }

    /// The rows of every mode at one step length.
    fn rows(&self, config: &CollideAccuracyConfig, step: Real) -> Result<Vec<CollideAccuracyRow>> {
        let h = config.cell_size;
        let len = step * h;
        let dt = len / config.speed;
        let seed = config.seed ^ (self.shape.id() << 56) ^ step.to_bits().rotate_left(17);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let paths = self.draw(&mut rng, config, len)?;
        let body = Body::new(&self.grid).with_thickness(self.thickness);
        let analytic_contacts = paths.paths.iter().map(|p| p.bounces as usize).sum();
        config
            .modes
            .iter()
            .map(|&mode| {
                let mut pos: Vec<Point> = paths.paths.iter().map(|p| p.start).collect();
                let mut vel: Vec<Vector> = paths.paths.iter().map(|p| p.direction * config.speed).collect();
                let mut hits = vec![0u32; pos.len()];
                let particles = Particles::new(&mut pos, &mut vel).with_hits(&mut hits);
                let report = study_mode(mode, config.max_bounces)
                    .resolve(&body, particles, dt)
                    .map_err(|e| HarnessError::Invalid {
                        context: format!("collide accuracy: {} with {}", self.shape.name(), mode.name()),
                        message: e.to_string(),
                    })?;
                let mut err: Vec<Real> = pos
                    .iter()
                    .zip(&paths.paths)
                    .map(|(p, path)| (p - path.end).norm())
                    .collect();
                err.sort_by(Real::total_cmp);
                let leaked = pos
                    .iter()
                    .zip(&paths.paths)
                    .filter(|(p, path)| self.wrong_side(p, &path.start))
                    .count();
                let missed = hits.iter().filter(|&&c| c == 0).count();
                let n = err.len();
                Ok(CollideAccuracyRow {
                    shape: self.shape,
                    mode,
                    step_cells: step,
                    dt,
                    thickness_cells: self.shape.thickness_cells(),
                    paths: n,
                    left_out: paths.left_out,
                    analytic_contacts,
                    mode_contacts: report.bounces,
                    median_error_h: sorted_quantile(&err, 0.5) / h,
                    p99_error_h: sorted_quantile(&err, 0.99) / h,
                    max_error_h: sorted_quantile(&err, 1.0) / h,
                    max_error_m: sorted_quantile(&err, 1.0),
                    leaked,
                    leaked_fraction: leaked as Real / n as Real,
                    missed,
                    grid_nodes: self.grid.spec().node_count(),
                })
            })
            .collect()
    }

    fn wrong_side(&self, end: &Point, start: &Point) -> bool {
        match &self.side {
            Side::Solid(distance) => distance(end) < -LEAK_TOLERANCE,
            Side::Membrane(mid) => (mid.signed_distance(end) > 0.0) != (mid.signed_distance(start) > 0.0),
        }
    }

    /// `config.paths` paths of length `len` metres, each with at least one contact.
    fn draw(&self, rng: &mut ChaCha8Rng, config: &CollideAccuracyConfig, len: Real) -> Result<PathSet> {
        let n = config.paths;
        let mut set = PathSet {
            paths: Vec::with_capacity(n),
            left_out: 0,
        };
        match &self.sampler {
            Sampler::Faces(faces) => {
                for i in 0..n {
                    let f = &faces[i % faces.len()];
                    let nrm = f.plane.normal;
                    let r = f.radius * rng.random_range(0.0..1.0f64).sqrt();
                    let contact = f.plane.point + random_tangent(&nrm, rng) * r;
                    // The contact comes at fraction u of the step; the sine of the angle of
                    // incidence is uniform, capped so the incoming path stays within the
                    // linear part of the field and never exactly grazes.
                    let u: Real = rng.random_range(0.05..0.95);
                    let max_sin = f.lateral.map_or(1.0, |b| (b / (u * len)).min(1.0));
                    let s: Real = rng.random_range(0.0..max_sin).min(0.9998);
                    let d = -nrm * (1.0 - s * s).sqrt() + random_tangent(&nrm, rng) * s;
                    let start = contact - d * (u * len);
                    let path = reflect_path(&f.plane, start, d, len, 1).filter(|p| p.bounces == 1);
                    let Some(path) = path else {
                        return Err(self.sampling_error("a face path did not meet its face once"));
                    };
                    set.paths.push(Path {
                        start,
                        direction: d,
                        end: path.end,
                        bounces: path.bounces,
                    });
                }
            }
            Sampler::Sphere(surface) => {
                let h = config.cell_size;
                let clear = 0.05 * h;
                let (lo, hi) = if surface.inside {
                    ((surface.radius - clear - len).max(0.0), surface.radius - clear)
                } else {
                    // Starts lie within 24.5 h + 7.05 h of the centre.
                    let band = len.min(7.0 * h);
                    (surface.radius + clear, surface.radius + clear + band)
                };
                let mut attempts = 0usize;
                while set.paths.len() < n {
                    attempts += 1;
                    if attempts > 1000 * n {
                        return Err(self.sampling_error("too few random paths meet the sphere"));
                    }
                    let r3: Real = rng.random_range(lo.powi(3)..hi.powi(3));
                    let start = surface.center + random_unit_vector(rng) * r3.cbrt();
                    let d = random_unit_vector(rng);
                    match reflect_path(surface, start, d, len, config.max_bounces) {
                        Some(p) if p.bounces == 0 => {}
                        Some(p) => set.paths.push(Path {
                            start,
                            direction: d,
                            end: p.end,
                            bounces: p.bounces,
                        }),
                        None => set.left_out += 1,
                    }
                }
            }
        }
        Ok(set)
    }

    fn sampling_error(&self, message: &str) -> HarnessError {
        HarnessError::Invalid {
            context: format!("collide accuracy: {}", self.shape.name()),
            message: message.into(),
        }
    }
}

fn solid_side(surface: impl AnalyticSurface + Send + Sync + 'static) -> Side {
    Side::Solid(Box::new(move |p| surface.signed_distance(p)))
}

/// One analytic path.
struct Path {
    start: Point,
    /// Unit direction at the start.
    direction: Vector,
    /// Analytic end position, metres.
    end: Point,
    bounces: u32,
}

struct PathSet {
    paths: Vec<Path>,
    left_out: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quick() -> CollideAccuracy {
        run(&CollideAccuracyConfig::quick()).unwrap()
    }

    #[test]
    fn quick_study_meets_the_targets() {
        let r = quick();
        let c = &r.config;
        assert_eq!(r.rows.len(), c.shapes.len() * c.steps_cells.len() * c.modes.len());
        for row in r.rows.iter().filter(|r| r.mode == Mode::Predictive) {
            assert_eq!(row.leaked, 0, "exact variant leaked: {row:?}");
            if row.shape.is_flat() {
                assert!(
                    row.max_error_m <= 1e-9,
                    "flat surface off by more than 1e-9 m: {row:?}"
                );
                assert_eq!(row.mode_contacts, row.analytic_contacts, "{row:?}");
            } else {
                assert!(row.median_error_h <= 0.03, "median above 0.03 h: {row:?}");
                assert!(row.p99_error_h <= 0.25, "p99 above 0.25 h: {row:?}");
            }
        }
    }

    #[test]
    fn baseline_leaks_through_the_membrane_at_long_steps() {
        let r = run(&CollideAccuracyConfig {
            shapes: vec![StudyShape::Membrane],
            modes: vec![Mode::Penetration],
            steps_cells: vec![30.0, 100.0],
            ..CollideAccuracyConfig::quick()
        })
        .unwrap();
        for row in &r.rows {
            // A path crossing the membrane lands beyond the 2.4 h layer unless it meets
            // the membrane in its last few hundredths of the step.
            assert!(row.leaked_fraction >= 0.5, "{row:?}");
        }
    }

    #[test]
    fn deterministic_and_round_trips_through_json() {
        let config = CollideAccuracyConfig {
            paths: 200,
            steps_cells: vec![10.0],
            ..CollideAccuracyConfig::default()
        };
        let a = run(&config).unwrap();
        let b = run(&config).unwrap();
        assert_eq!(a, b);
        let json = serde_json::to_string(&a).unwrap();
        let back: CollideAccuracy = serde_json::from_str(&json).unwrap();
        assert_eq!(back, a);
        let md = a.to_markdown();
        assert!(md.contains("### sphere container"), "{md}");
        assert!(md.contains("| 10 | predictive |"), "{md}");
    }

    #[test]
    fn refuses_a_bad_config() {
        let bad = CollideAccuracyConfig {
            paths: 0,
            ..CollideAccuracyConfig::quick()
        };
        assert!(matches!(run(&bad), Err(HarnessError::Invalid { .. })));
    }

    #[test]
    fn reflections_off_the_reference_surfaces() {
        let floor = PlaneSurface {
            point: Point::new(0.0, 4.0, 0.0),
            normal: Vector::y(),
        };
        // Table 1's first row: (-4, 4.1) at (5, -5) for 0.4 s ends at (-2, 5.9).
        let d = Vector::new(1.0, -1.0, 0.0).normalize();
        let len = 0.4 * 50f64.sqrt();
        let p = reflect_path(&floor, Point::new(-4.0, 4.1, 0.0), d, len, 4).unwrap();
        assert_eq!(p.bounces, 1);
        assert!((p.end - Point::new(-2.0, 5.9, 0.0)).norm() < 1e-12, "{p:?}");
        // Along a diameter of a container of radius 1 from the centre: walls at 1, 3 and 5 m.
        let ball = SphereSurface {
            center: Point::origin(),
            radius: 1.0,
            inside: true,
        };
        let p = reflect_path(&ball, Point::origin(), Vector::x(), 5.5, 8).unwrap();
        assert_eq!(p.bounces, 3);
        assert!((p.end - Point::new(0.5, 0.0, 0.0)).norm() < 1e-12, "{p:?}");
        assert!(reflect_path(&ball, Point::origin(), Vector::x(), 5.5, 2).is_none());
        let outside = SphereSurface {
            inside: false,
            ..ball
        };
        let p = reflect_path(&outside, Point::new(-3.0, 0.0, 0.0), Vector::x(), 4.0, 2).unwrap();
        assert_eq!(p.bounces, 1);
        assert!((p.end - Point::new(-3.0, 0.0, 0.0)).norm() < 1e-12, "{p:?}");
        let (lo, hi) = (Point::new(-1.0, -1.0, -1.0), Point::new(1.0, 1.0, 1.0));
        assert_eq!(cuboid_signed_distance(&Point::new(0.0, 0.5, 0.0), &lo, &hi), -0.5);
        assert_eq!(cuboid_signed_distance(&Point::new(0.0, 0.0, 3.0), &lo, &hi), 2.0);
    }
}
