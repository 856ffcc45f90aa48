//! A geometric leak counter: which particles got through a body's wall, judged from the
//! body's true geometry (the analytic shape, or the mesh's triangles), independently of
//! the collision mode and of the grid's interpolation.
//!
//! # What counts as a leak
//!
//! A particle is judged on the straight segment from its position after the previous step
//! to its position after this one (metres, world frame): the chord of the step, whatever
//! path the collision mode took in between. A body that does not move has its geometry in
//! the world and judges that segment; a moving body judges the particle's path relative to
//! it (next section), by the same rules:
//!
//! - **Shell** ([`Side::Shell`], a zero-thickness surface with fluid on both sides): the
//!   particle leaks when the segment *meets the surface*: it passes through from one side
//!   to the other, or ends exactly on it (a particle on the surface has no side; the
//!   collision keeps it `thickness` away). Going around the edge of an open surface, such
//!   as a membrane or the rim of a cup, never meets it and is no leak.
//! - **Solid** (including containers, [`Side::Inverted`], whose solid is outside the shape):
//!   with `φ` the true signed distance to the surface (negative inside the solid) and the
//!   tolerance `tol = solid_tolerance_cells · h` (by default `0.25 h`, `h` the body's cell
//!   size), the particle leaks when
//!   1. the segment reaches *deeper than `tol`*: `min φ < -tol` along it. A particle
//!      resting on a curved wall sits on the grid's interpolated surface, which differs
//!      from the true one by O(h²), and a chord between two resting positions dips below
//!      the true surface by its sagitta, so a small depth is no fault; or
//!   2. it *passes through* the solid: it enters the solid where the surface's outward
//!      normal is `n_in` and leaves it where the normal is `n_out`, with
//!      `n_in · n_out < 0`, as a particle tunnelling through a plate thinner than `2 tol`
//!      does. An end of the segment inside the solid stands in with the normal of the
//!      surface nearest to it (`∇φ`), so a segment that ends past the middle of a plate
//!      has passed. Clipping a convex corner (perpendicular normals) is no passage.
//!
//! # In a moving body's frame
//!
//! A moving body ([`LeakBody::trajectory`]) keeps its geometry in its own frame, and over
//! the step from `time` to `time + dt` seconds it moves by the screw motion its trajectory
//! gives ([`Trajectory::step_motion`]; see [`collide_core::motion`]). The particle moves
//! along its segment at the constant velocity `(current - previous) / dt`, and the path it
//! traces in the body's frame over the step ([`RelativePath`]) is judged against the
//! body's geometry there:
//!
//! - a body that only **translates** sees a straight path, from the particle's previous
//!   position in the body's pose at the step's start to its current position in the pose
//!   at the step's end: that one segment is judged as above. A particle at rest that a
//!   plate sweeps past has crossed it; one the plate pushed ahead of it has not.
//! - a **rotating** body sees a curve. It is cut into [`RelativePath::pieces`] equal
//!   chords, proven to stay within `1e-3 h` of the curve (`CHORD_TOLERANCE_CELLS`), and the
//!   particle leaks when one of the chords does as above: a shell met by a chord, a solid
//!   entered deeper than `tol` on a chord, or a solid passed through within a chord. The
//!   chords' error is far below the solid tolerance (`0.25 h` by default) and the contact
//!   thickness at which the collision keeps particles off a shell (`1.2 h` in the shipped
//!   scenes): only a path that comes within `1e-3 h` of a shell's edge, or of the level
//!   `-tol` inside a solid, can be judged otherwise than its curve would be. A passage
//!   through a plate that spans several chords is still seen, since a chord end inside the
//!   solid stands in with the normal of the surface nearest to it: the chord on which the
//!   path crosses the plate's middle has passed.
//!
//! Each particle counts at most once per body over the whole run; the counter remembers
//! the ids, which [`LeakCounter::leaked_ids`] and [`LeakCounter::restore`] carry over a
//! checkpoint.
//!
//! # How, per kind
//!
//! - **Plane:** the signed distance is linear along the segment: a shell is met when it
//!   changes sign (or is zero) at the ends; a solid's deepest point is an end.
//! - **Sphere:** closed form. The distance to the centre is convex along the segment, its
//!   minimum at the centre's projection onto the segment and its maximum at an end, so a
//!   shell is met when the radius lies between them (a root of the quadratic in `[0, 1]`),
//!   and a ball's depth is the radius minus the minimum; a passage enters and leaves at the
//!   roots of the quadratic. A container is marched like the shapes below.
//! - **Box:** a shell is tested face by face: the segment against each face rectangle of
//!   positive area, so a degenerate box with `min == max` on one axis is a membrane, a
//!   single rectangle. A solid box is tested in closed form by slab clipping: it is
//!   deeper than `tol` where the segment meets the box shrunk by `tol` (less the march's
//!   `1e-6 h` below), and passed where the clipped part enters and leaves through faces of
//!   the same axis on opposite sides (an end inside stands in with its nearest face). It
//!   agrees with the march below on random segments (a unit test), and costs a few
//!   divisions instead of a march along particles resting on its face.
//! - **Capsule, cylinder, torus, oriented box, union (and box and sphere containers):**
//!   `sdf_grid::Shape::distance` is the exact Euclidean signed distance for each of them
//!   (distance to the axis segment minus the radius; the 2D rectangle distance in (radial,
//!   axial) coordinates; the distance to the ring minus the tube radius; the box distance
//!   in the box's frame), hence 1-Lipschitz; a union's is the least of its members', also
//!   1-Lipschitz, and inside an overlap it understates the depth. Levels are found by
//!   sphere tracing along the segment: each step is the current distance to the level
//!   (`0` for a closed shell, `-tol` for a depth), which no point within it can cross, and
//!   the level counts as reached within `1e-6 h`. A shell whose ends have different signs
//!   is met without a march; a container of a convex shape (every kind but the torus and
//!   the union) has its deepest point at an end. Passages are marched by steps of
//!   `max(|φ|, 0.01 h)`, the crossings located by bisection to `1e-6 h` and their normals
//!   taken by central differences: a part of a solid thinner than `0.01 h` may be passed
//!   unseen (no analytic body the grid can represent is that thin).
//! - **Mesh:** the mesh's triangles, binned in a uniform grid of cells at least
//!   `h` wide (at most 128 per axis), each triangle in every bin its bounding box touches.
//!   A shell leaks when the segment hits a triangle (Möller–Trumbore, with a `1e-9`
//!   barycentric slack so a segment through a shared edge is never missed by both; a
//!   segment lying in a triangle's plane is not a hit). A closed mesh solid takes its
//!   *depth from the body's grid* (the exact distance to a mesh is too costly to march):
//!   the grid is sampled along the segment at its ends and every `h / 2`. Its passages
//!   come from the segment's triangle hits, in order along the segment, each entering or
//!   leaving by the sign of its outward normal against the direction of motion; each run
//!   of entering hits (a hit on a shared edge shows in both triangles) is compared with
//!   the run of leaving hits after it.
//!
//! # Cost
//!
//! Most particles are far from every body, and culling them must be nearly free. A segment
//! whose bounding box misses the shape's bounds (every body but a plane or a container)
//! is rejected by six comparisons; otherwise an analytic body evaluates its exact distance
//! at the two ends (a few dozen flops): a segment whose end lies farther outside than the
//! segment's length cannot reach the surface. (The grid's value is not used for this: it
//! is a bound on the true distance only within the grid's box, and beyond a mesh's exact
//! band it comes from the sweep.) A mesh body intersects the segment's bounding box with
//! the bins (no triangle near: no crossing; a solid then leaks only if the grid puts the
//! particle inside, and there it is farther than `tol + 2 h` from the surface). Particles
//! that already leaked through a body are skipped for it. A moving body first maps the
//! segment into its frame (one rotation of each end); a rotating one then culls the curve
//! before cutting it into chords: it lies within [`RelativePath::length_bound`] of its
//! start, so a start that far outside the bounds, or (an analytic body) whose exact,
//! 1-Lipschitz distance exceeds that length, cannot leak. Particles are checked in
//! parallel, and the result is independent of the thread count: each particle's verdict
//! depends on its segment and the step's motion alone.
//!
//! [`RelativePath`]: collide_core::RelativePath
//! [`RelativePath::pieces`]: collide_core::RelativePath::pieces
//! [`RelativePath::length_bound`]: collide_core::RelativePath::length_bound

// One file per kind of test, as the list above: `closed` (plane, sphere, box faces, solid
// box), `march` (shapes with an exact distance), `mesh` (triangles); `moving` judges a
// step in a moving body's frame with them.
mod closed;
mod march;
mod mesh;
mod moving;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use collide_core::{StepMotion, Trajectory};
use rayon::prelude::*;
use sdf_grid::math::{Aabb, Point, Real, Vector};
use sdf_grid::{FieldKind, Geometry, SdfGrid, Shape, Side, Surface};

use crate::error::{Result, SceneError};
use closed::{Face, box_faces, box_shell_leaks};
use march::MARCH_EPS_CELLS;
use mesh::MeshSurface;

/// Particles per parallel task.
const PARTICLES_PER_TASK: usize = 1024;

/// Options of a [`LeakCounter`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeakOptions {
    /// How deep a particle may reach into a solid without leaking, in cell sizes of that
    /// body's grid (dimensionless, finite, at least 0; default 0.25). It absorbs the
    /// O(h²) offset of the grid's interpolated surface from the true one and the sagitta of
    /// a step's chord along a curved wall.
    pub solid_tolerance_cells: Real,
}

impl Default for LeakOptions {
    fn default() -> Self {
        Self {
            solid_tolerance_cells: 0.25,
        }
    }
}

/// One body as the leak counter takes it: its geometry, and its grid for the cell size `h`
/// (and for a mesh solid's depth, see the module doc), both in the body's own frame, and
/// where that frame is over time.
#[derive(Clone, Debug)]
pub struct LeakBody<'a> {
    /// A label for [`LeakCounter::leaked`].
    pub name: &'a str,
    /// The body's true geometry (metres, body frame: the world's for a body without a
    /// trajectory).
    pub geometry: &'a Geometry,
    /// The body's distance field, generated from `geometry` (same frame); signed unless
    /// the geometry is a shell.
    pub grid: &'a SdfGrid,
    /// The map from the body's frame to the world over time (seconds of scene time);
    /// `None` for a body that does not move, whose frame is the world's.
    pub trajectory: Option<Arc<dyn Trajectory>>,
}

impl<'a> LeakBody<'a> {
    /// A body that does not move: `geometry` and `grid` are in the world frame.
    pub fn new(name: &'a str, geometry: &'a Geometry, grid: &'a SdfGrid) -> Self {
        Self {
            name,
            geometry,
            grid,
            trajectory: None,
        }
    }

    /// The body moving along `trajectory`, which maps its frame (that of the geometry and
    /// the grid) to the world.
    pub fn with_trajectory(mut self, trajectory: Arc<dyn Trajectory>) -> Self {
        self.trajectory = Some(trajectory);
        self
    }
}

/// Counts the particles that leak through each body over a run (see the module doc for
/// what counts). Build it once with [`LeakCounter::new`] and call [`LeakCounter::record`]
/// after every step.
#[derive(Clone, Debug)]
pub struct LeakCounter {
    bodies: Vec<BodyLeaks>,
}

/// One body: its geometry, its motion and the ids that leaked through it.
#[derive(Clone, Debug)]
struct BodyLeaks {
    name: String,
    check: Check,
    trajectory: Option<Arc<dyn Trajectory>>,
    leaked: IdSet,
}

/// A body's geometry and the constants of its tests.
#[derive(Clone, Debug)]
struct Check {
    kernel: Kernel,
    /// A box that holds all of the surface and the solid (`None` for a plane or a
    /// container), metres.
    bounds: Option<Aabb>,
    shell: bool,
    /// Allowed depth into a solid, metres.
    tol: Real,
    /// Resolution of marched tests, metres.
    eps: Real,
    /// The body's cell size, metres.
    h: Real,
}

/// The true geometry of a body, in the form its test takes.
#[derive(Clone, Debug)]
enum Kernel {
    /// A plane; for a solid, `normal` (unit) points out of the solid.
    Plane { point: Point, normal: Vector },
    /// A sphere shell or ball (a container is a [`Kernel::Field`]).
    Sphere { center: Point, radius: Real },
    /// An analytic shape with an exact distance, marched; the solid's signed distance is
    /// `sign * shape.distance`; `convex` when the shape (before inversion) is convex.
    Field { shape: Shape, sign: Real, convex: bool },
    /// A shell box: its face rectangles of positive area, and the box for the cull.
    Faces { faces: Vec<Face>, cuboid: Shape },
    /// A solid box (not a container), in closed form.
    Cuboid { min: Point, max: Point },
    /// Triangles.
    Mesh(Box<MeshSurface>),
}

/// A set of dense particle ids.
#[derive(Clone, Debug, Default)]
struct IdSet {
    words: Vec<u64>,
    count: usize,
}

impl IdSet {
    #[inline]
    fn contains(&self, id: u32) -> bool {
        self.words
            .get((id / 64) as usize)
            .is_some_and(|w| w & (1u64 << (id % 64)) != 0)
    }

    /// Adds `id`; whether it was new.
    fn insert(&mut self, id: u32) -> bool {
        let w = (id / 64) as usize;
        if w >= self.words.len() {
            self.words.resize(w + 1, 0);
        }
        let bit = 1u64 << (id % 64);
        let new = self.words[w] & bit == 0;
        self.words[w] |= bit;
        self.count += usize::from(new);
        new
    }

    /// The ids, ascending.
    fn ids(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.count);
        for (w, &word) in self.words.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let b = bits.trailing_zeros();
                out.push(w as u32 * 64 + b);
                bits &= bits - 1;
            }
        }
        out
    }
}

impl LeakCounter {
    /// Builds the counter's tests for each body from its geometry; a mesh's triangles are
    /// copied and binned, and a mesh solid keeps a copy of its grid for its depth test.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] for a tolerance that is negative or not finite, or a
    /// solid whose grid is unsigned.
    pub fn new(bodies: &[LeakBody<'_>], options: LeakOptions) -> Result<Self> {
        let t = options.solid_tolerance_cells;
        if !(t.is_finite() && t >= 0.0) {
            return Err(SceneError::Invalid {
                input: "leak counter".into(),
                line: None,
                field: Some("solid_tolerance_cells".into()),
                message: format!("expected a finite number >= 0, got {t}"),
            });
        }
        let bodies = bodies
            .iter()
            .map(|body| {
                Ok(BodyLeaks {
                    name: body.name.to_string(),
                    check: Check::new(body, &options)?,
                    trajectory: body.trajectory.clone(),
                    leaked: IdSet::default(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { bodies })
    }

    /// Checks one step, from `time` to `time + dt` seconds of scene time: particle `ids[i]`
    /// moved from `previous[i]` to `current[i]` (metres, world frame), in a straight line
    /// at a constant velocity. A body with a trajectory judges the step in its own frame
    /// (see the module doc); for a body without one, `time` and `dt` change nothing. Pass
    /// only the particles that existed in both steps (one just emitted has no previous
    /// position). Returns how many particles newly leaked this step, summed over bodies; a
    /// particle that already leaked through a body is not counted for it again. Particles
    /// with a non-finite coordinate are skipped (the solver's blow-up check reports them).
    ///
    /// The id sets grow to the largest id seen: ids are meant to be dense.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] when the three slices differ in length, `time` is not finite,
    /// `dt` is not positive and finite, or a body's trajectory gives no motion for the step
    /// (the error names the body); nothing is recorded then.
    pub fn record(
        &mut self,
        ids: &[u32],
        previous: &[Point],
        current: &[Point],
        time: Real,
        dt: Real,
    ) -> Result<usize> {
        self.record_stepped(ids, previous, current, time, dt, &[])
    }

    /// [`LeakCounter::record`] with the motions over the step of bodies that move by no
    /// trajectory (dynamic bodies, stepped by the loads on them): `motions[k]`, where it is
    /// `Some`, is body `k`'s motion over the step; bodies beyond the slice, or with `None`,
    /// move by their trajectory or stand still.
    ///
    /// # Errors
    /// As [`LeakCounter::record`].
    pub fn record_stepped(
        &mut self,
        ids: &[u32],
        previous: &[Point],
        current: &[Point],
        time: Real,
        dt: Real,
        motions: &[Option<StepMotion>],
    ) -> Result<usize> {
        const INPUT: &str = "leak counter: record";
        if previous.len() != ids.len() || current.len() != ids.len() {
            return Err(SceneError::invalid(
                INPUT,
                format!(
                    "{} ids, {} previous and {} current positions",
                    ids.len(),
                    previous.len(),
                    current.len()
                ),
            ));
        }
        if !time.is_finite() {
            return Err(SceneError::invalid_field(
                INPUT,
                "time",
                format!("expected a finite time in s, got {time}"),
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SceneError::invalid_field(
                INPUT,
                "dt",
                format!("expected a finite step > 0 s, got {dt}"),
            ));
        }
        // Every motion before any body records, so that an error records nothing.
        let motions = self
            .bodies
            .iter()
            .enumerate()
            .map(|(k, b)| {
                if let Some(Some(m)) = motions.get(k) {
                    return Ok(Some(*m));
                }
                b.trajectory
                    .as_ref()
                    .map(|t| t.step_motion(time, dt))
                    .transpose()
                    .map_err(|e| {
                        SceneError::invalid(format!("leak counter: body `{}`", b.name), e.to_string())
                    })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut new = 0;
        for (body, motion) in self.bodies.iter_mut().zip(&motions) {
            let (check, leaked) = (&body.check, &body.leaked);
            let found: Vec<u32> = (0..ids.len())
                .into_par_iter()
                .with_min_len(PARTICLES_PER_TASK)
                .filter_map(|i| {
                    let id = ids[i];
                    let (p0, p1) = (&previous[i], &current[i]);
                    let leaks = || match motion {
                        None => check.leaks(p0, p1),
                        Some(m) => check.leaks_moving(m, p0, p1, dt),
                    };
                    (!leaked.contains(id) && leaks()).then_some(id)
                })
                .collect();
            for id in found {
                new += usize::from(body.leaked.insert(id));
            }
        }
        Ok(new)
    }

    /// Leaked particles so far per body, in body order, each counted once: (name, count).
    pub fn leaked(&self) -> Vec<(String, usize)> {
        self.bodies
            .iter()
            .map(|b| (b.name.clone(), b.leaked.count))
            .collect()
    }

    /// Leaked particles so far, all bodies together (a particle that leaked through two
    /// bodies counts twice), without building the per-body list.
    pub fn total(&self) -> usize {
        self.bodies.iter().map(|b| b.leaked.count).sum()
    }

    /// The ids that leaked through each body, in body order, each list ascending (for
    /// debugging and checkpoints; [`LeakCounter::restore`] takes them back).
    pub fn leaked_ids(&self) -> Vec<Vec<u32>> {
        self.bodies.iter().map(|b| b.leaked.ids()).collect()
    }

    /// Replaces the leaked ids with `per_body` (one list per body, in body order, as
    /// [`LeakCounter::leaked_ids`] gives them), so that a resumed run goes on counting
    /// where the checkpoint left off. Repeated ids count once.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] when the number of lists is not the number of bodies
    /// (nothing is changed then).
    pub fn restore(&mut self, per_body: Vec<Vec<u32>>) -> Result<()> {
        if per_body.len() != self.bodies.len() {
            return Err(SceneError::Invalid {
                input: "leak counter: restore".into(),
                line: None,
                field: None,
                message: format!("{} id lists for {} bodies", per_body.len(), self.bodies.len()),
            });
        }
        for (body, ids) in self.bodies.iter_mut().zip(per_body) {
            body.leaked = IdSet::default();
            for id in ids {
                body.leaked.insert(id);
            }
        }
        Ok(())
    }
}

impl Check {
    fn new(body: &LeakBody<'_>, options: &LeakOptions) -> Result<Self> {
        let side = body.geometry.side();
        if side.is_solid() && body.grid.kind() != FieldKind::Signed {
            return Err(SceneError::Invalid {
                input: format!("leak counter: body `{}`", body.name),
                line: None,
                field: None,
                message: "a solid needs a signed grid".into(),
            });
        }
        let h = body.grid.cell_size();
        let (shell, invert) = (side == Side::Shell, side == Side::Inverted);
        let sign = if invert { -1.0 } else { 1.0 };
        let shape = match body.geometry.surface() {
            Surface::Shape(shape) => shape,
            Surface::Mesh(mesh) => {
                let kernel = Kernel::Mesh(Box::new(MeshSurface::new(mesh, side, body.grid, h)?));
                return Ok(Self::with_kernel(kernel, shell, invert, h, options));
            }
        };
        // `Geometry` checked the shape: planes have a normal of finite, non-zero length,
        // a shell box is flat on one axis at most, and a solid box on none.
        let field = |convex: bool| Kernel::Field {
            shape: shape.clone(),
            sign,
            convex,
        };
        let kernel = match shape {
            Shape::Plane { point, normal } => Kernel::Plane {
                point: *point,
                normal: normal * (sign / normal.norm()),
            },
            Shape::Sphere { center, radius } if !invert => Kernel::Sphere {
                center: *center,
                radius: *radius,
            },
            Shape::Cuboid { min, max } if shell => Kernel::Faces {
                faces: box_faces(min, max),
                cuboid: shape.clone(),
            },
            Shape::Cuboid { min, max } if !invert => Kernel::Cuboid { min: *min, max: *max },
            Shape::Sphere { .. }
            | Shape::Cuboid { .. }
            | Shape::OrientedBox { .. }
            | Shape::Capsule { .. }
            | Shape::Cylinder { .. } => field(true),
            // Not convex, or not known to be (`Geometry` refuses a complement at the top).
            Shape::Torus { .. } | Shape::Union(_) | Shape::Invert(_) => field(false),
        };
        Ok(Self::with_kernel(kernel, shell, invert, h, options))
    }

    /// The constants of the tests, and the cull box.
    fn with_kernel(kernel: Kernel, shell: bool, invert: bool, h: Real, options: &LeakOptions) -> Self {
        let eps = MARCH_EPS_CELLS * h;
        // Everything a segment can meet lies in the shape's bounds, unless it is inverted.
        let bounds = match &kernel {
            _ if invert => None,
            Kernel::Plane { .. } => None,
            Kernel::Sphere { center, radius } => Some(Aabb::new(*center, *center).expanded(*radius)),
            Kernel::Field { shape, .. } | Kernel::Faces { cuboid: shape, .. } => shape.bounds(),
            Kernel::Cuboid { min, max } => Some(Aabb::new(*min, *max)),
            Kernel::Mesh(mesh) => Some(*mesh.bounds()),
        }
        .map(|b| b.expanded(eps));
        Self {
            kernel,
            bounds,
            shell,
            tol: options.solid_tolerance_cells * h,
            eps,
            h,
        }
    }

    /// Whether the segment `p0`-`p1` leaks through this body.
    fn leaks(&self, p0: &Point, p1: &Point) -> bool {
        if !(p0.iter().chain(p1.iter()).all(|c| c.is_finite())) {
            return false;
        }
        if let Some(b) = &self.bounds
            && (0..3).any(|a| p0[a].max(p1[a]) < b.min[a] || p0[a].min(p1[a]) > b.max[a])
        {
            return false;
        }
        let len = (p1 - p0).norm();
        match &self.kernel {
            Kernel::Plane { point, normal } => self.plane_leaks(point, normal, p0, p1),
            Kernel::Sphere { center, radius } => self.sphere_leaks(center, *radius, p0, p1),
            Kernel::Field { shape, sign, convex } => {
                let phi = |p: &Point| sign * shape.distance(p);
                if self.shell {
                    self.closed_shell_leaks(&phi, p0, p1, len)
                } else {
                    self.solid_leaks(&phi, p0, p1, len, *convex && *sign < 0.0)
                }
            }
            Kernel::Faces { faces, cuboid } => box_shell_leaks(faces, cuboid, p0, p1, len),
            Kernel::Cuboid { min, max } => self.cuboid_leaks(min, max, p0, p1),
            Kernel::Mesh(mesh) => mesh.leaks(p0, p1, len, self),
        }
    }
}
