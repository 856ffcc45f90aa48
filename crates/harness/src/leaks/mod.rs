//! A geometric leak counter: which particles got through a body's wall, judged from the
//! body's true geometry (the analytic shape, or the mesh's triangles), independently of
//! the collision mode and of the grid's interpolation.
//!
//! # What counts as a leak
//!
//! A particle is judged on the straight segment from its position after the previous step
//! to its position after this one (metres, world frame): the chord of the step, whatever
//! path the collision mode took in between.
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
//! - **Capsule, cylinder, torus (and box and sphere containers):** `sdf_grid::Shape::distance`
//!   is the exact Euclidean signed distance for each of them (distance to the axis segment
//!   minus the radius; the 2D rectangle distance in (radial, axial) coordinates; the
//!   distance to the ring minus the tube radius), hence 1-Lipschitz. Levels are found by
//!   sphere tracing along the segment: each step is the current distance to the level
//!   (`0` for a closed shell, `-tol` for a depth), which no point within it can cross, and
//!   the level counts as reached within `1e-6 h`. A shell whose ends have different signs
//!   is met without a march; a container of a convex shape (every kind but the torus) has
//!   its deepest point at an end. Passages are marched by steps of `max(|φ|, 0.01 h)`, the
//!   crossings located by bisection to `1e-6 h` and their normals taken by central
//!   differences: a part of a solid thinner than `0.01 h` may be passed unseen (no
//!   analytic body the grid can represent is that thin).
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
//! that already leaked through a body are skipped for it. Particles are checked in
//! parallel, and the result is independent of the thread count: each particle's verdict
//! depends on its segment alone.

use std::num::NonZeroUsize;

use rayon::prelude::*;
use sdf_grid::math::{Aabb, Point, Real, Vector};
use sdf_grid::mesh::{TriangleBins, closest_point_on_triangle, segment_triangle_hit};
use sdf_grid::{FieldKind, Geometry, SdfGrid, Shape, Side, Surface as GeometrySurface, TriMesh};

use crate::error::{HarnessError, Result};

/// Resolution of the marched tests, in cell sizes: a level within this distance along the
/// segment counts as reached.
const MARCH_EPS_CELLS: Real = 1e-6;
/// Most steps one marched test takes; one that needs more (a segment grazing a level at
/// under the resolution for a long way) reports the level as reached.
const MAX_MARCH_STEPS: usize = 1_000_000;
/// Step of the central differences that give an analytic surface's normal, in cell sizes.
const GRADIENT_STEP_CELLS: Real = 1e-6;
/// Least step of the march that looks for passages, in cell sizes: a part of a solid
/// thinner than this may be passed unseen (its depth test is exact regardless).
const PASSAGE_STEP_CELLS: Real = 0.01;
/// Most triangle bins per axis.
const MAX_BINS_PER_AXIS: NonZeroUsize = NonZeroUsize::new(128).unwrap();
/// Spacing of the grid samples of a mesh solid's depth along a segment, in cell sizes.
const DEPTH_SAMPLE_CELLS: Real = 0.5;
/// Distance beyond `tol` within which a mesh solid looks at triangles, in cell sizes.
const MESH_SOLID_PAD_CELLS: Real = 2.0;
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
/// (and for a mesh solid's depth, see the module doc).
#[derive(Clone, Copy, Debug)]
pub struct LeakBody<'a> {
    /// A label for [`LeakCounter::leaked`].
    pub name: &'a str,
    /// The body's true geometry (world frame, metres).
    pub geometry: &'a Geometry,
    /// The body's distance field, generated from `geometry`; signed unless the geometry
    /// is a shell.
    pub grid: &'a SdfGrid,
}

/// Counts the particles that leak through each body over a run (see the module doc for
/// what counts). Build it once with [`LeakCounter::new`] and call [`LeakCounter::record`]
/// after every step.
#[derive(Clone, Debug)]
pub struct LeakCounter {
    bodies: Vec<BodyLeaks>,
}

/// One body: its geometry and the ids that leaked through it.
#[derive(Clone, Debug)]
struct BodyLeaks {
    name: String,
    check: Check,
    leaked: IdSet,
}

/// A body's geometry and the constants of its tests.
#[derive(Clone, Debug)]
struct Check {
    surface: Surface,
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

/// The true geometry of a body.
#[derive(Clone, Debug)]
enum Surface {
    /// A plane; for a solid, `normal` (unit) points out of the solid.
    Plane { point: Point, normal: Vector },
    /// A sphere shell or ball (a container is a [`Surface::Field`]).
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

/// An axis-aligned rectangle at `axis = at`, spanning `lo..hi` on the axes `axis + 1` and
/// `axis + 2` (mod 3), metres.
#[derive(Clone, Copy, Debug)]
struct Face {
    axis: usize,
    at: Real,
    lo: [Real; 2],
    hi: [Real; 2],
}

/// A mesh's triangles, binned.
#[derive(Clone, Debug)]
struct MeshSurface {
    triangles: Vec<[Point; 3]>,
    /// Unit face normals, out of the solid (as wound, for a shell).
    normals: Vec<Vector>,
    bins: TriangleBins,
    /// For a solid: the body's signed grid (negative inside the solid).
    grid: Option<SdfGrid>,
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
    /// [`HarnessError::Invalid`] for a tolerance that is negative or not finite, or a
    /// solid whose grid is unsigned.
    pub fn new(bodies: &[LeakBody<'_>], options: LeakOptions) -> Result<Self> {
        let t = options.solid_tolerance_cells;
        if !(t.is_finite() && t >= 0.0) {
            return Err(HarnessError::Invalid {
                context: "leak counter: solid_tolerance_cells".into(),
                message: format!("expected a finite number >= 0, got {t}"),
            });
        }
        let bodies = bodies
            .iter()
            .map(|body| {
                Ok(BodyLeaks {
                    name: body.name.to_string(),
                    check: Check::new(body, &options)?,
                    leaked: IdSet::default(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { bodies })
    }

    /// Checks one step: particle `ids[i]` moved from `previous[i]` to `current[i]`
    /// (metres, world frame). Pass only the particles that existed in both steps (one just
    /// emitted has no previous position). Returns how many particles newly leaked this step,
    /// summed over bodies; a particle that already leaked through a body is not counted for
    /// it again. Particles with a non-finite coordinate are skipped (the solver's blow-up
    /// check reports them).
    ///
    /// The id sets grow to the largest id seen: ids are meant to be dense.
    ///
    /// # Errors
    /// [`HarnessError::Invalid`] when the three slices differ in length (nothing is
    /// recorded then).
    pub fn record(&mut self, ids: &[u32], previous: &[Point], current: &[Point]) -> Result<usize> {
        if previous.len() != ids.len() || current.len() != ids.len() {
            return Err(HarnessError::Invalid {
                context: "leak counter: record".into(),
                message: format!(
                    "{} ids, {} previous and {} current positions",
                    ids.len(),
                    previous.len(),
                    current.len()
                ),
            });
        }
        let mut new = 0;
        for body in &mut self.bodies {
            let (check, leaked) = (&body.check, &body.leaked);
            let found: Vec<u32> = (0..ids.len())
                .into_par_iter()
                .with_min_len(PARTICLES_PER_TASK)
                .filter_map(|i| {
                    let id = ids[i];
                    (!leaked.contains(id) && check.leaks(&previous[i], &current[i])).then_some(id)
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
    /// [`HarnessError::Invalid`] when the number of lists is not the number of bodies
    /// (nothing is changed then).
    pub fn restore(&mut self, per_body: Vec<Vec<u32>>) -> Result<()> {
        if per_body.len() != self.bodies.len() {
            return Err(HarnessError::Invalid {
                context: "leak counter: restore".into(),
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
            return Err(HarnessError::Invalid {
                context: format!("leak counter: body `{}`", body.name),
                message: "a solid needs a signed grid".into(),
            });
        }
        let h = body.grid.cell_size();
        let (shell, invert) = (side == Side::Shell, side == Side::Inverted);
        let sign = if invert { -1.0 } else { 1.0 };
        let shape = match body.geometry.surface() {
            GeometrySurface::Shape(shape) => shape,
            GeometrySurface::Mesh(mesh) => {
                let surface = Surface::Mesh(Box::new(MeshSurface::new(mesh, side, body.grid, h)?));
                return Ok(Self::with_surface(surface, shell, invert, h, options));
            }
        };
        // `Geometry` checked the shape: planes have a normal of finite, non-zero length,
        // a shell box is flat on one axis at most, and a solid box on none.
        let field = |convex: bool| Surface::Field {
            shape: shape.clone(),
            sign,
            convex,
        };
        let surface = match shape {
            Shape::Plane { point, normal } => Surface::Plane {
                point: *point,
                normal: normal * (sign / normal.norm()),
            },
            Shape::Sphere { center, radius } if !invert => Surface::Sphere {
                center: *center,
                radius: *radius,
            },
            Shape::Cuboid { min, max } if shell => Surface::Faces {
                faces: box_faces(min, max),
                cuboid: shape.clone(),
            },
            Shape::Cuboid { min, max } if !invert => Surface::Cuboid { min: *min, max: *max },
            Shape::Sphere { .. }
            | Shape::Cuboid { .. }
            | Shape::OrientedBox { .. }
            | Shape::Capsule { .. }
            | Shape::Cylinder { .. } => field(true),
            Shape::Torus { .. } | Shape::Union(_) | Shape::Invert(_) => field(false),
        };
        Ok(Self::with_surface(surface, shell, invert, h, options))
    }

    /// The constants of the tests, and the cull box.
    fn with_surface(surface: Surface, shell: bool, invert: bool, h: Real, options: &LeakOptions) -> Self {
        let eps = MARCH_EPS_CELLS * h;
        // Everything a segment can meet lies in the shape's bounds, unless it is inverted.
        let bounds = match &surface {
            _ if invert => None,
            Surface::Plane { .. } => None,
            Surface::Sphere { center, radius } => Some(Aabb::new(*center, *center).expanded(*radius)),
            Surface::Field { shape, .. } | Surface::Faces { cuboid: shape, .. } => shape.bounds(),
            Surface::Cuboid { min, max } => Some(Aabb::new(*min, *max)),
            Surface::Mesh(mesh) => Some(*mesh.bins.bounds()),
        }
        .map(|b| b.expanded(eps));
        Self {
            surface,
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
        match &self.surface {
            Surface::Plane { point, normal } => {
                let (f0, f1) = ((p0 - point).dot(normal), (p1 - point).dot(normal));
                if self.shell {
                    !same_strict_side(f0, f1)
                } else {
                    f0.min(f1) < -self.tol
                }
            }
            Surface::Sphere { center, radius } => {
                let (r0, r1) = ((p0 - center).norm(), (p1 - center).norm());
                let r_min = (closest_on_segment(center, p0, p1) - center).norm();
                if self.shell {
                    return r_min <= *radius && *radius <= r0.max(r1);
                }
                // A ball (containers are marched as fields): deepest at the centre's
                // projection; passage between the roots of the quadratic.
                if r_min < radius - self.tol {
                    return true;
                }
                let (d, rel) = (p1 - p0, p0 - center);
                let (a, b, c) = (
                    d.norm_squared(),
                    2.0 * d.dot(&rel),
                    rel.norm_squared() - radius * radius,
                );
                let disc = b * b - 4.0 * a * c;
                if a == 0.0 || disc <= 0.0 {
                    return false;
                }
                let root = disc.sqrt();
                let (t_in, t_out) = (
                    ((-b - root) / (2.0 * a)).max(0.0),
                    ((-b + root) / (2.0 * a)).min(1.0),
                );
                t_in < t_out && (p0 + d * t_in - center).dot(&(p0 + d * t_out - center)) < 0.0
            }
            Surface::Field { shape, sign, convex } => {
                let phi = |p: &Point| sign * shape.distance(p);
                if self.shell {
                    self.closed_shell_leaks(&phi, p0, p1, len)
                } else {
                    self.solid_leaks(&phi, p0, p1, len, *convex && *sign < 0.0)
                }
            }
            Surface::Faces { faces, cuboid } => {
                let (f0, f1) = (cuboid.distance(p0).abs(), cuboid.distance(p1).abs());
                if f0 > len || f1 > len {
                    return false;
                }
                faces.iter().any(|f| f.meets(p0, p1))
            }
            Surface::Cuboid { min, max } => self.cuboid_leaks(min, max, p0, p1),
            Surface::Mesh(mesh) => mesh.leaks(p0, p1, len, self),
        }
    }

    /// A solid box `min..max`: deeper than `tol` when the segment meets the box shrunk by
    /// `tol - eps` (open), which is where `φ < -tol + eps`; a passage when it enters and leaves
    /// through faces of the same axis on opposite sides, from the slab clip of the
    /// segment (an end inside stands in with its nearest face, as in the march).
    fn cuboid_leaks(&self, min: &Point, max: &Point, p0: &Point, p1: &Point) -> bool {
        let d = p1 - p0;
        // Within `eps` of the level counts as reached, as in the march.
        if clip_to_box(p0, &d, min, max, self.eps - self.tol, true).is_some() {
            return true;
        }
        // Open: a segment that only lies in a face or along an edge never enters.
        let Some(clip) = clip_to_box(p0, &d, min, max, 0.0, true) else {
            return false;
        };
        // (axis, side): the outward normal is `side` along `axis`.
        let entry = if clip.t_in > 0.0 {
            Some((clip.in_axis, -d[clip.in_axis].signum()))
        } else {
            nearest_face(p0, min, max)
        };
        let exit = if clip.t_out < 1.0 {
            Some((clip.out_axis, d[clip.out_axis].signum()))
        } else {
            nearest_face(p1, min, max)
        };
        matches!((entry, exit), (Some((a, s)), Some((b, t))) if a == b && s * t < 0.0)
    }

    /// A closed shell with exact (1-Lipschitz) signed distance `phi`: met when the ends
    /// lie on different sides, or when the march from one end reaches the surface.
    fn closed_shell_leaks(&self, phi: &impl Fn(&Point) -> Real, p0: &Point, p1: &Point, len: Real) -> bool {
        let (f0, f1) = (phi(p0), phi(p1));
        if !same_strict_side(f0, f1) {
            return true;
        }
        if f0.abs() > len || f1.abs() > len {
            return false;
        }
        if f0 > 0.0 {
            reaches(phi, p0, p1, 0.0, self.eps)
        } else {
            reaches(&|p: &Point| -phi(p), p0, p1, 0.0, self.eps)
        }
    }

    /// A solid with exact (1-Lipschitz) signed distance `phi` (negative inside); when
    /// `ends_only`, `phi` is concave along segments (a container of a convex shape), so
    /// its minimum lies at an end.
    fn solid_leaks(
        &self,
        phi: &impl Fn(&Point) -> Real,
        p0: &Point,
        p1: &Point,
        len: Real,
        ends_only: bool,
    ) -> bool {
        let (f0, f1) = (phi(p0), phi(p1));
        if f0 < -self.tol || f1 < -self.tol {
            return true;
        }
        // One end farther outside than the segment is long: it never reaches the solid.
        if f0 > len || f1 > len {
            return false;
        }
        if ends_only {
            // Concave along the segment: inside nowhere if not at an end.
            if f0.min(f1) >= 0.0 {
                return false;
            }
        } else if reaches(phi, p0, p1, -self.tol, self.eps) {
            return true;
        }
        self.passes_through(phi, p0, p1, len, f0)
    }

    /// Whether the segment enters the solid of `phi` and leaves it through surfaces whose
    /// outward normals oppose; an end inside stands in with the gradient there. Marched by
    /// steps of `max(|phi|, PASSAGE_STEP_CELLS h)`, crossings located by bisection.
    fn passes_through(
        &self,
        phi: &impl Fn(&Point) -> Real,
        p0: &Point,
        p1: &Point,
        len: Real,
        f0: Real,
    ) -> bool {
        let d = p1 - p0;
        let at = |s: Real| if len > 0.0 { p0 + d * (s / len) } else { *p0 };
        let step = GRADIENT_STEP_CELLS * self.h;
        let normal = |p: &Point| gradient(phi, p, step);
        let least = PASSAGE_STEP_CELLS * self.h;
        let mut entry = (f0 < 0.0).then(|| normal(p0));
        let (mut s, mut f) = (0.0, f0);
        while s < len {
            let next = (s + f.abs().max(least)).min(len);
            if next <= s {
                break;
            }
            let g = phi(&at(next));
            if (g < 0.0) != (f < 0.0) {
                let (mut lo, mut hi) = (s, next);
                while hi - lo > self.eps {
                    let mid = 0.5 * (lo + hi);
                    if (phi(&at(mid)) < 0.0) == (f < 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let n = normal(&at(0.5 * (lo + hi)));
                if g < 0.0 {
                    entry = Some(n);
                } else if entry.take().is_some_and(|e| e.dot(&n) < 0.0) {
                    return true;
                }
            }
            (s, f) = (next, g);
        }
        entry.is_some_and(|e| e.dot(&normal(p1)) < 0.0)
    }
}

/// The part of a segment `p0 + t d`, `t` in `0..=1`, inside the box `min..max` grown by
/// `grow` metres (shrunk where negative), and the axes whose faces bound it.
#[derive(Clone, Copy, Debug)]
struct Clip {
    t_in: Real,
    t_out: Real,
    in_axis: usize,
    out_axis: usize,
}

/// The slab clip of a segment against a box grown by `grow`; `None` when they do not
/// meet. With `open`, only a part of positive length strictly inside counts.
fn clip_to_box(p0: &Point, d: &Vector, min: &Point, max: &Point, grow: Real, open: bool) -> Option<Clip> {
    let mut c = Clip {
        t_in: Real::NEG_INFINITY,
        t_out: Real::INFINITY,
        in_axis: 0,
        out_axis: 0,
    };
    for a in 0..3 {
        let (lo, hi) = (min[a] - grow, max[a] + grow);
        if lo > hi || (open && lo == hi) {
            return None;
        }
        if d[a] == 0.0 {
            let outside = if open {
                p0[a] <= lo || p0[a] >= hi
            } else {
                p0[a] < lo || p0[a] > hi
            };
            if outside {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((lo - p0[a]) / d[a], (hi - p0[a]) / d[a]);
        let (enter, leave) = (t0.min(t1), t0.max(t1));
        if enter > c.t_in {
            (c.t_in, c.in_axis) = (enter, a);
        }
        if leave < c.t_out {
            (c.t_out, c.out_axis) = (leave, a);
        }
    }
    let (a, b) = (c.t_in.max(0.0), c.t_out.min(1.0));
    let meets = if open { a < b } else { a <= b };
    meets.then_some(c)
}

/// The face of the box `min..max` nearest to `p` (inside or on it): (axis, side), the
/// outward normal being `side` (±1) along `axis`; `None` on the mid-plane between the two
/// faces of that axis, where the distance's gradient has no component along it.
fn nearest_face(p: &Point, min: &Point, max: &Point) -> Option<(usize, Real)> {
    let mut best = (Real::INFINITY, 0, 1.0);
    for a in 0..3 {
        for (gap, side) in [(p[a] - min[a], -1.0), (max[a] - p[a], 1.0)] {
            if gap < best.0 {
                best = (gap, a, side);
            }
        }
    }
    let (gap, a, _) = best;
    let tied = (p[a] - min[a]) == gap && (max[a] - p[a]) == gap;
    (!tied).then_some((best.1, best.2))
}

/// Whether `f0` and `f1` are both strictly positive or both strictly negative.
#[inline]
fn same_strict_side(f0: Real, f1: Real) -> bool {
    (f0 > 0.0 && f1 > 0.0) || (f0 < 0.0 && f1 < 0.0)
}

/// The point of the segment `p0`-`p1` closest to `c`.
#[inline]
fn closest_on_segment(c: &Point, p0: &Point, p1: &Point) -> Point {
    let d = p1 - p0;
    let len2 = d.norm_squared();
    let t = if len2 > 0.0 {
        ((c - p0).dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p0 + d * t
}

/// Whether a 1-Lipschitz `f` comes within `eps` of `level` (or below it) anywhere on the
/// segment `p0`-`p1`, by sphere tracing from `p0`: each step is the current distance
/// `f - level` to the level set, which no point within it can cross.
fn reaches(f: &impl Fn(&Point) -> Real, p0: &Point, p1: &Point, level: Real, eps: Real) -> bool {
    let d = p1 - p0;
    let len = d.norm();
    let mut s: Real = 0.0;
    for _ in 0..MAX_MARCH_STEPS {
        let p = if len > 0.0 { p0 + d * (s / len) } else { *p0 };
        let v = f(&p) - level;
        if v <= eps {
            return true;
        }
        s += v;
        if s >= len {
            return false;
        }
    }
    true
}

/// Central-difference gradient of `f` at `p` with step `step` metres (not normalised).
fn gradient(f: &impl Fn(&Point) -> Real, p: &Point, step: Real) -> Vector {
    let mut g = Vector::zeros();
    for a in 0..3 {
        let mut e = Vector::zeros();
        e[a] = step;
        g[a] = f(&(p + e)) - f(&(p - e));
    }
    g
}

/// The face rectangles of positive area of the box `min..max` (one per axis where the box
/// is flat on it, two otherwise).
fn box_faces(min: &Point, max: &Point) -> Vec<Face> {
    let mut faces = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        if max[u] <= min[u] || max[v] <= min[v] {
            continue;
        }
        let face = |at| Face {
            axis,
            at,
            lo: [min[u], min[v]],
            hi: [max[u], max[v]],
        };
        faces.push(face(min[axis]));
        if max[axis] > min[axis] {
            faces.push(face(max[axis]));
        }
    }
    faces
}

impl Face {
    /// Whether the segment `p0`-`p1` meets the rectangle (closed).
    fn meets(&self, p0: &Point, p1: &Point) -> bool {
        let (a, u, v) = (self.axis, (self.axis + 1) % 3, (self.axis + 2) % 3);
        let (d0, d1) = (p0[a] - self.at, p1[a] - self.at);
        if same_strict_side(d0, d1) {
            return false;
        }
        let inside = |x: Real, y: Real| {
            (self.lo[0]..=self.hi[0]).contains(&x) && (self.lo[1]..=self.hi[1]).contains(&y)
        };
        if d0 == d1 {
            // In the face's plane: clip the segment to the rectangle (Liang–Barsky).
            let (mut t0, mut t1) = (0.0, 1.0);
            for (k, axis) in [u, v].into_iter().enumerate() {
                let (start, delta) = (p0[axis], p1[axis] - p0[axis]);
                if delta == 0.0 {
                    if start < self.lo[k] || start > self.hi[k] {
                        return false;
                    }
                    continue;
                }
                let (mut ta, mut tb) = ((self.lo[k] - start) / delta, (self.hi[k] - start) / delta);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = ta.max(t0);
                t1 = tb.min(t1);
                if t0 > t1 {
                    return false;
                }
            }
            return true;
        }
        let t = d0 / (d0 - d1);
        inside(p0[u] + t * (p1[u] - p0[u]), p0[v] + t * (p1[v] - p0[v]))
    }
}

impl MeshSurface {
    /// The triangles of `mesh` with their normals out of the solid of `side`, binned by
    /// the cell size `h`; a solid keeps a copy of `grid`.
    fn new(mesh: &TriMesh, side: Side, grid: &SdfGrid, h: Real) -> Result<Self> {
        let solid = side.is_solid();
        // Out of the solid: as wound for a closed mesh of positive volume, flipped for one
        // wound inside out, and flipped again for a container.
        let mut flip = solid && mesh.signed_volume() < 0.0;
        if side == Side::Inverted {
            flip = !flip;
        }
        let triangles: Vec<[Point; 3]> = (0..mesh.triangles().len()).map(|t| mesh.triangle(t)).collect();
        let normals = triangles
            .iter()
            .map(|[a, b, c]| {
                let n = (b - a).cross(&(c - a)).normalize();
                if flip { -n } else { n }
            })
            .collect();
        Ok(Self {
            bins: TriangleBins::new(&triangles, &mesh.bounds().expanded(0.5 * h), h, MAX_BINS_PER_AXIS)?,
            triangles,
            normals,
            grid: solid.then(|| grid.clone()),
        })
    }

    fn leaks(&self, p0: &Point, p1: &Point, len: Real, check: &Check) -> bool {
        let d = p1 - p0;
        let Some(grid) = &self.grid else {
            let near = Aabb::new(*p0, *p1).expanded(check.eps);
            return self.bins.visit(&near, |t| {
                segment_triangle_hit(p0, &d, &self.triangles[t as usize]).is_some()
            });
        };
        let h = check.h;
        let near = Aabb::new(*p0, *p1).expanded(check.tol + MESH_SOLID_PAD_CELLS * h);
        let mut candidates = Vec::new();
        self.bins.visit(&near, |t| {
            candidates.push(t);
            false
        });
        if candidates.is_empty() {
            // No surface within the pad: one side all along, and inside means deep.
            return grid.distance(p0) < 0.0;
        }
        // Depth from the grid, sampled along the segment.
        let n = ((len / (DEPTH_SAMPLE_CELLS * h)).ceil() as usize).max(1);
        if (0..=n).any(|i| grid.distance(&(p0 + d * (i as Real / n as Real))) < -check.tol) {
            return true;
        }
        // Passage: an entering hit followed by a leaving one whose normals oppose.
        candidates.sort_unstable();
        candidates.dedup();
        let mut hits: Vec<(Real, u32)> = candidates
            .iter()
            .filter_map(|&t| segment_triangle_hit(p0, &d, &self.triangles[t as usize]).map(|s| (s, t)))
            .collect();
        if hits.is_empty() {
            return false;
        }
        hits.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // (normal, entering) in order along the segment; an end inside the solid stands in
        // with the normal of its nearest triangle.
        let entering = |t: u32| d.dot(&self.normals[t as usize]) < 0.0;
        let mut seq: Vec<(Vector, bool)> = Vec::with_capacity(hits.len() + 2);
        if !entering(hits[0].1) {
            seq.push((self.normals[self.nearest(p0, &candidates) as usize], true));
        }
        seq.extend(hits.iter().map(|&(_, t)| (self.normals[t as usize], entering(t))));
        if entering(hits[hits.len() - 1].1) {
            seq.push((self.normals[self.nearest(p1, &candidates) as usize], false));
        }
        // Runs of hits in one direction (a hit on a shared edge shows up in both
        // triangles); each entering run against the leaving run after it.
        let mut i = 0;
        while i < seq.len() {
            let run_end = |from: usize| {
                let dir = seq[from].1;
                (from..seq.len()).find(|&k| seq[k].1 != dir).unwrap_or(seq.len())
            };
            let j = run_end(i);
            if seq[i].1 && j < seq.len() {
                let k = run_end(j);
                let opposed = seq[i..j]
                    .iter()
                    .any(|(ni, _)| seq[j..k].iter().any(|(nk, _)| ni.dot(nk) < 0.0));
                if opposed {
                    return true;
                }
            }
            i = j;
        }
        false
    }

    /// The candidate triangle nearest to `p` (ties to the lower index).
    fn nearest(&self, p: &Point, candidates: &[u32]) -> u32 {
        let mut best = (Real::INFINITY, candidates[0]);
        for &t in candidates {
            let [a, b, c] = &self.triangles[t as usize];
            let d2 = closest_point_on_triangle(p, a, b, c).distance_squared;
            if d2 < best.0 {
                best = (d2, t);
            }
        }
        best.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::{BodyDesc, LoadedBody, build_body, parse_body};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rstest::rstest;
    use sdf_grid::GridSpec;
    use std::path::Path;

    fn p(x: Real, y: Real, z: Real) -> Point {
        Point::new(x, y, z)
    }

    fn body_in(json: &str, base: &Path) -> LoadedBody {
        let src = base.join("body.json");
        build_body(parse_body(json, &src).unwrap(), base, &src).unwrap()
    }

    fn body(json: &str) -> LoadedBody {
        body_in(json, Path::new("."))
    }

    fn counter(bodies: &[LoadedBody]) -> LeakCounter {
        let names: Vec<String> = (0..bodies.len()).map(|k| format!("body{k}")).collect();
        let bodies: Vec<LeakBody> = bodies.iter().zip(&names).map(|(b, n)| b.leak_body(n)).collect();
        LeakCounter::new(&bodies, LeakOptions::default()).unwrap()
    }

    /// Records one step of particles 0, 1, ... moving along `segments`.
    fn step(c: &mut LeakCounter, segments: &[(Point, Point)]) -> usize {
        let ids: Vec<u32> = (0..segments.len() as u32).collect();
        let previous: Vec<Point> = segments.iter().map(|s| s.0).collect();
        let current: Vec<Point> = segments.iter().map(|s| s.1).collect();
        c.record(&ids, &previous, &current).unwrap()
    }

    /// A fresh directory under the system's temporary directory.
    fn temp_dir(tag: &str) -> std::path::PathBuf {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("thinwall-leaks-{tag}-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn write_obj(dir: &Path, name: &str, vertices: &[[Real; 3]], faces: &[[u32; 3]]) {
        let mut text = String::new();
        for v in vertices {
            text += &format!("v {} {} {}\n", v[0], v[1], v[2]);
        }
        for f in faces {
            text += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
        }
        std::fs::write(dir.join(name), text).unwrap();
    }

    /// The corners of the box `min..max`, index `x + 2 y + 4 z` (each bit: low or high).
    fn corners(min: [Real; 3], max: [Real; 3]) -> Vec<[Real; 3]> {
        (0..8)
            .map(|i| {
                let pick = |a: usize| if i >> a & 1 == 0 { min[a] } else { max[a] };
                [pick(0), pick(1), pick(2)]
            })
            .collect()
    }

    /// The six faces of a box over [`corners`], two outward triangles each, lid (+y) last.
    const BOX_FACES: [[u32; 3]; 12] = [
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
        [0, 1, 5],
        [0, 5, 4],
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
        [2, 6, 7],
        [2, 7, 3],
    ];

    const MEMBRANE: &str = r#"{"shape": {"kind": "box", "min": [-0.5, 0, -0.5], "max": [0.5, 0, 0.5]},
        "shell": true, "thickness": 0.01, "cell_size": 0.02}"#;

    /// The membrane y = 0, |x|, |z| <= 0.5 m, on its own grid (the body's default domain
    /// would be the rectangle plus a margin; this one is fixed so the tests do not depend on it).
    fn membrane() -> LoadedBody {
        let desc = parse_body(MEMBRANE, Path::new("membrane.json")).unwrap();
        let rect = Shape::Cuboid {
            min: p(-0.5, 0.0, -0.5),
            max: p(0.5, 0.0, 0.5),
        };
        let spec = GridSpec::covering(&Aabb::new(p(-0.7, -0.2, -0.7), p(0.7, 0.2, 0.7)), 0.02).unwrap();
        let [nx, ny, nz] = spec.dims();
        let mut values = Vec::with_capacity(nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    values.push(rect.distance(&spec.node_position(i, j, k)).abs());
                }
            }
        }
        LoadedBody {
            desc,
            geometry: Geometry::new(GeometrySurface::Shape(rect), Side::Shell).unwrap(),
            grid: SdfGrid::from_values(spec, FieldKind::Unsigned, values).unwrap(),
        }
    }

    #[test]
    fn point_types_agree() {
        // The runner passes `sph_core::Point`s: the same nalgebra type.
        let q: sph_core::Point = sph_core::Point::new(1.0, 2.0, 3.0);
        let r: Point = q;
        assert_eq!(r.y, 2.0);
    }

    #[test]
    fn a_flat_box_builds_as_a_shell_only() {
        let desc = parse_body(MEMBRANE, Path::new("membrane.json")).unwrap();
        let built = build_body(desc.clone(), Path::new("."), Path::new("membrane.json")).unwrap();
        assert_eq!(built.grid.kind(), FieldKind::Unsigned);
        let mut counter = LeakCounter::new(&[built.leak_body("m")], LeakOptions::default()).unwrap();
        let n = counter
            .record(&[0], &[p(0.0, 0.05, 0.0)], &[p(0.0, -0.05, 0.0)])
            .unwrap();
        assert_eq!(n, 1);
        let solid = BodyDesc { shell: false, ..desc };
        let e = build_body(solid, Path::new("."), Path::new("membrane.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("shell"), "{e}");
    }

    #[rstest]
    #[case::through_the_middle(p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0), 1)]
    #[case::through_near_the_edge(p(0.499, 0.05, 0.2), p(0.499, -0.05, 0.2), 1)]
    #[case::upwards(p(0.1, -0.01, 0.1), p(0.1, 0.01, 0.1), 1)]
    #[case::long_and_oblique(p(-0.9, 0.3, 0.0), p(0.9, -0.3, 0.1), 1)]
    #[case::ends_on_it(p(0.0, 0.05, 0.0), p(0.0, 0.0, 0.0), 1)]
    #[case::slides_onto_it_in_its_plane(p(0.6, 0.0, 0.0), p(0.4, 0.0, 0.0), 1)]
    #[case::beside_the_edge(p(0.501, 0.05, 0.0), p(0.501, -0.05, 0.0), 0)]
    #[case::around_the_edge(p(0.45, 0.05, 0.0), p(0.65, -0.05, 0.0), 0)]
    #[case::around_a_corner(p(0.45, 0.05, 0.45), p(0.6, -0.05, 0.6), 0)]
    #[case::resting_at_thickness_above(p(0.1, 0.01, 0.0), p(0.102, 0.01, 0.001), 0)]
    #[case::resting_at_thickness_below(p(0.1, -0.01, 0.0), p(0.1, -0.0099, 0.0), 0)]
    #[case::still(p(0.1, 0.01, 0.0), p(0.1, 0.01, 0.0), 0)]
    #[case::slides_beside_it_in_its_plane(p(0.6, 0.0, 0.0), p(0.7, 0.0, 0.0), 0)]
    fn membrane_segments(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
        let mut c = counter(&[membrane()]);
        assert_eq!(step(&mut c, &[(a, b)]), leaks);
        // The same particle crossing again is not counted again.
        assert_eq!(step(&mut c, &[(b, a)]), 0);
        assert_eq!(step(&mut c, &[(a, b)]), 0);
        assert_eq!(c.leaked(), vec![("body0".to_string(), leaks)]);
        assert_eq!(c.leaked_ids(), vec![if leaks == 1 { vec![0] } else { vec![] }]);
    }

    #[test]
    fn going_around_the_membrane_in_steps_is_no_leak() {
        let mut c = counter(&[membrane()]);
        let path = [
            p(0.3, 0.01, 0.0),
            p(0.45, 0.03, 0.0),
            p(0.55, 0.01, 0.0),
            p(0.56, -0.02, 0.0),
            p(0.45, -0.03, 0.0),
            p(0.3, -0.01, 0.0),
        ];
        for w in path.windows(2) {
            assert_eq!(step(&mut c, &[(w[0], w[1])]), 0);
        }
        assert_eq!(step(&mut c, &[(path[5], path[0])]), 1);
    }

    const PLATE: &str = r#"{"shape": {"kind": "box", "min": [-0.5, -0.005, -0.5], "max": [0.5, 0.005, 0.5]},
        "cell_size": 0.02}"#;

    /// A solid plate 0.01 m thick on a 2 cm grid (tolerance 5 mm, the plate's half
    /// thickness: no depth inside it exceeds the tolerance, so only passages count).
    #[rstest]
    #[case::tunnels(p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0), 1)]
    #[case::tunnels_upwards(p(0.2, -0.03, 0.1), p(0.21, 0.03, 0.1), 1)]
    #[case::tunnels_obliquely(p(-0.1, 0.03, 0.0), p(0.1, -0.03, 0.05), 1)]
    #[case::ends_past_the_middle(p(0.0, 0.02, 0.0), p(0.0, -0.001, 0.0), 1)]
    #[case::stops_short_of_the_middle(p(0.0, 0.02, 0.0), p(0.0, 0.001, 0.0), 0)]
    #[case::dips_in(p(0.0, 0.01, 0.0), p(0.01, 0.001, 0.0), 0)]
    #[case::rests_on_top(p(0.0, 0.005, 0.0), p(0.003, 0.005, 0.001), 0)]
    #[case::slides_just_inside(p(0.0, 0.0049, 0.0), p(0.003, 0.0049, 0.0), 0)]
    #[case::beside_the_edge(p(0.51, 0.05, 0.0), p(0.51, -0.05, 0.0), 0)]
    #[case::clips_the_corner(p(0.49, 0.006, 0.0), p(0.52, -0.004, 0.0), 0)]
    #[case::down_the_side_face(p(-0.5, 0.1, 0.0), p(-0.5, -0.1, 0.0), 0)]
    #[case::along_the_top_edge(p(-0.6, 0.005, 0.5), p(0.6, 0.005, 0.5), 0)]
    #[case::across_the_top_face(p(-0.6, 0.005, 0.0), p(0.6, 0.005, 0.0), 0)]
    fn thin_plate(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
        let mut c = counter(&[body(PLATE)]);
        assert_eq!(step(&mut c, &[(a, b)]), leaks);
    }

    #[rstest]
    #[case::within_tolerance(0.0, p(0.0, 0.02, 0.0), p(0.0, -0.004, 0.0), 0)]
    #[case::deeper_than_tolerance(0.0, p(0.0, 0.02, 0.0), p(0.0, -0.006, 0.0), 1)]
    #[case::resting_within_tolerance(0.0, p(0.0, 0.0, -0.004), p(0.001, 0.0, -0.004), 0)]
    #[case::ends_deep_inside(0.0, p(0.0, 0.02, 0.0), p(0.0, -0.3, 0.0), 1)]
    #[case::container_resting(1.0, p(0.499, 0.0, 0.0), p(0.5001, 0.001, 0.0), 0)]
    #[case::container_escape(1.0, p(0.49, 0.0, 0.0), p(0.51, 0.0, 0.0), 1)]
    #[case::container_inside(1.0, p(0.0, 0.0, 0.0), p(0.3, 0.3, 0.0), 0)]
    fn spheres_solid_and_container(
        #[case] invert: Real,
        #[case] a: Point,
        #[case] b: Point,
        #[case] leaks: usize,
    ) {
        // A ball of radius 0.5 m (or a container: solid outside it), h = 2 cm, tol = 5 mm;
        // for the ball the cases sit at its top (y = 0.5) shifted down by 0.5.
        let json = format!(
            r#"{{"shape": {{"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}}, "invert": {}}}"#,
            invert == 1.0
        );
        let up = Vector::new(0.0, if invert == 1.0 { 0.0 } else { 0.5 }, 0.0);
        let mut c = counter(&[body(&json)]);
        assert_eq!(step(&mut c, &[(a + up, b + up)]), leaks);
    }

    #[test]
    fn resting_on_the_grid_surface_of_a_sphere_is_no_leak() {
        let ball = body(r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}}"#);
        // Points on the grid's interpolated surface (grid value 0), by bisection outwards.
        let on_surface = |dir: Vector| {
            let (mut lo, mut hi) = (0.3, 0.7);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if ball.grid.distance(&(Point::origin() + dir * mid)) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            Point::origin() + dir * lo
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut segments = Vec::new();
        let mut worst: Real = 0.0;
        for _ in 0..2000 {
            let dir = Vector::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            let tangent = dir.cross(&Vector::new(0.3, 0.5, 0.7)).normalize();
            // Sliding up to 1 cm (half a cell) along the surface.
            let moved = (dir + tangent * rng.random_range(0.0..0.02)).normalize();
            let (a, b) = (on_surface(dir), on_surface(moved));
            worst = worst.max(0.5 - a.coords.norm());
            segments.push((a, b));
        }
        assert!(worst > 0.0, "some grid surface points lie inside the true sphere");
        let mut c = counter(&[ball]);
        assert_eq!(step(&mut c, &segments), 0);
        // The same particles pushed 6 mm in (beyond the 5 mm tolerance) all count.
        let pushed: Vec<_> = segments
            .iter()
            .map(|(a, b)| (*a, b + (Point::origin() - b) * 0.012))
            .collect();
        assert_eq!(step(&mut c, &pushed), segments.len());
    }

    #[rstest]
    #[case::inside_to_outside(p(0.0, 0.0, 0.0), p(0.6, 0.0, 0.0), 1)]
    #[case::outside_to_inside(p(0.0, 0.7, 0.0), p(0.0, 0.45, 0.0), 1)]
    #[case::chord_through_both_sides(p(-0.7, 0.1, 0.0), p(0.7, 0.1, 0.0), 1)]
    #[case::chord_through_a_cap(p(-0.2, 0.49, 0.0), p(0.2, 0.49, 0.0), 1)]
    #[case::inside(p(0.0, 0.0, 0.0), p(0.3, 0.3, 0.0), 0)]
    #[case::outside_missing(p(-0.7, 0.51, 0.0), p(0.7, 0.51, 0.0), 0)]
    #[case::long_chord_inside(p(0.49, 0.0, 0.0), p(0.0, 0.49, 0.0), 0)]
    #[case::resting_at_thickness_outside(p(0.51, 0.0, 0.0), p(0.5099, 0.01, 0.0), 0)]
    #[case::resting_inside(p(0.49, 0.0, 0.0), p(0.489, 0.01, 0.0), 0)]
    fn sphere_shell(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
        let shell = body(
            r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, "shell": true, "thickness": 0.01}"#,
        );
        let mut c = counter(&[shell]);
        assert_eq!(step(&mut c, &[(a, b)]), leaks);
    }

    /// An open box without lid, x and z in [-0.5, 0.5], y in [0, 1] (metres).
    fn cup_dir() -> std::path::PathBuf {
        let dir = temp_dir("cup");
        write_obj(
            &dir,
            "cup.obj",
            &corners([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5]),
            &BOX_FACES[..10],
        );
        dir
    }

    #[rstest]
    #[case::through_a_side(p(0.45, 0.5, 0.0), p(0.55, 0.5, 0.0), 1)]
    #[case::in_through_a_side(p(0.1, 0.3, 0.55), p(0.1, 0.3, 0.45), 1)]
    #[case::through_the_bottom(p(0.1, 0.02, 0.1), p(0.1, -0.02, 0.1), 1)]
    #[case::through_a_vertical_edge(p(0.45, 0.5, 0.45), p(0.55, 0.5, 0.55), 1)]
    #[case::over_the_rim(p(0.45, 1.0, 0.0), p(0.55, 1.1, 0.0), 0)]
    #[case::in_over_the_rim(p(0.55, 1.02, 0.2), p(0.45, 1.01, 0.2), 0)]
    #[case::inside(p(0.0, 0.5, 0.0), p(0.2, 0.9, 0.1), 0)]
    #[case::resting_on_the_bottom(p(0.0, 0.01, 0.0), p(0.002, 0.01, 0.0), 0)]
    fn open_mesh_cup(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
        let dir = cup_dir();
        let cup = body_in(
            r#"{"shape": {"kind": "mesh", "path": "cup.obj"}, "shell": true, "thickness": 0.01, "cell_size": 0.05}"#,
            &dir,
        );
        let mut c = counter(&[cup]);
        assert_eq!(step(&mut c, &[(a, b)]), leaks);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A closed mesh plate 0.01 m thick (the same as [`PLATE`]), as a solid.
    #[rstest]
    #[case::tunnels(p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0), 1)]
    #[case::tunnels_obliquely(p(-0.1, 0.03, 0.0), p(0.1, -0.03, 0.05), 1)]
    #[case::ends_past_the_middle(p(0.0, 0.02, 0.0), p(0.0, -0.001, 0.0), 1)]
    #[case::stops_short_of_the_middle(p(0.0, 0.02, 0.0), p(0.0, 0.003, 0.0), 0)]
    #[case::rests_on_top(p(0.0, 0.005, 0.0), p(0.003, 0.005, 0.001), 0)]
    #[case::beside_the_edge(p(0.51, 0.05, 0.0), p(0.51, -0.05, 0.0), 0)]
    #[case::far(p(2.0, 2.0, 2.0), p(2.1, 2.0, 2.0), 0)]
    fn closed_mesh_plate(#[case] a: Point, #[case] b: Point, #[case] leaks: usize) {
        let dir = temp_dir("plate");
        write_obj(
            &dir,
            "plate.obj",
            &corners([-0.5, -0.005, -0.5], [0.5, 0.005, 0.5]),
            &BOX_FACES,
        );
        let plate = body_in(
            r#"{"shape": {"kind": "mesh", "path": "plate.obj"}, "cell_size": 0.02}"#,
            &dir,
        );
        let mut c = counter(&[plate]);
        assert_eq!(step(&mut c, &[(a, b)]), leaks);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn closed_mesh_ball_depth_comes_from_the_grid() {
        let dir = temp_dir("ball");
        let mesh = TriMesh::icosphere(Point::origin(), 0.5, 3).unwrap();
        mesh.write_obj(std::fs::File::create(dir.join("ball.obj")).unwrap())
            .unwrap();
        let ball = body_in(
            r#"{"shape": {"kind": "mesh", "path": "ball.obj"}, "cell_size": 0.02}"#,
            &dir,
        );
        let mut c = counter(&[ball]);
        let segments = [
            // Resting on top, in deep, deep inside all along, far away.
            (p(0.0, 0.5, 0.0), p(0.005, 0.5, 0.0)),
            (p(0.0, 0.52, 0.0), p(0.0, 0.49, 0.0)),
            (p(0.0, 0.0, 0.0), p(0.01, 0.0, 0.0)),
            (p(3.0, 0.0, 0.0), p(3.01, 0.0, 0.0)),
        ];
        assert_eq!(step(&mut c, &segments), 2);
        assert_eq!(c.leaked_ids(), vec![vec![1, 2]]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Brute force: whether the closed surface of `phi` is met, from the signs of dense
    /// samples; `None` when the samples cannot tell (the segment comes within a sample
    /// spacing of the surface without a sign change).
    fn dense_meets(phi: &impl Fn(&Point) -> Real, a: &Point, b: &Point) -> Option<bool> {
        const N: usize = 5_000;
        let spacing = (b - a).norm() / N as Real;
        let mut sides = (false, false);
        let mut closest = Real::INFINITY;
        for i in 0..=N {
            let f = phi(&(a + (b - a) * (i as Real / N as Real)));
            closest = closest.min(f.abs());
            if f <= 0.0 {
                sides.0 = true;
            }
            if f >= 0.0 {
                sides.1 = true;
            }
        }
        if sides.0 && sides.1 {
            Some(true)
        } else if closest <= spacing {
            None
        } else {
            Some(false)
        }
    }

    #[rstest]
    #[case::box_(r#"{"kind": "box", "min": [-0.5, -0.3, -0.4], "max": [0.5, 0.3, 0.4]}"#)]
    #[case::sphere(r#"{"kind": "sphere", "center": [0.1, 0, 0], "radius": 0.45}"#)]
    #[case::capsule(r#"{"kind": "capsule", "a": [-0.4, 0, 0], "b": [0.3, 0.2, 0.1], "radius": 0.2}"#)]
    #[case::cylinder(r#"{"kind": "cylinder", "a": [0, -0.4, 0], "b": [0.1, 0.4, 0.2], "radius": 0.3}"#)]
    #[case::torus(r#"{"kind": "torus", "center": [0, 0, 0], "axis": [0, 1, 0.3], "major_radius": 0.5, "minor_radius": 0.1}"#)]
    fn random_segments_against_shells_match_dense_sampling(#[case] shape: &str) {
        let json = format!(r#"{{"shape": {shape}, "shell": true, "thickness": 0.01, "cell_size": 0.05}}"#);
        let shell = body(&json);
        let exact = match Check::new(&shell.leak_body("s"), &LeakOptions::default())
            .unwrap()
            .surface
        {
            Surface::Faces { cuboid, .. } => cuboid,
            Surface::Field { shape, .. } => shape,
            Surface::Sphere { center, radius } => Shape::Sphere { center, radius },
            other => panic!("unexpected {other:?}"),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let segments: Vec<(Point, Point)> = (0..2000)
            .map(|_| {
                let a = p(
                    rng.random_range(-0.8..0.8),
                    rng.random_range(-0.8..0.8),
                    rng.random_range(-0.8..0.8),
                );
                let d = Vector::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                (a, a + d * rng.random_range(0.0..0.3))
            })
            .collect();
        let mut c = counter(&[shell]);
        let total = step(&mut c, &segments);
        let leaked = &c.leaked_ids()[0];
        let (mut met, mut unclear) = (0, 0);
        for (i, (a, b)) in segments.iter().enumerate() {
            let counted = leaked.binary_search(&(i as u32)).is_ok();
            match dense_meets(&|q: &Point| exact.distance(q), a, b) {
                Some(m) => assert_eq!(counted, m, "segment {i}: {a:?} -> {b:?}"),
                None => unclear += 1,
            }
            met += usize::from(counted);
        }
        assert_eq!(met, total);
        assert!(met > 40 && unclear < 10, "met {met}, unclear {unclear}");
    }

    #[test]
    fn marched_distances_are_one_lipschitz() {
        let shapes = [
            Shape::Capsule {
                a: p(-0.4, 0.0, 0.0),
                b: p(0.3, 0.2, 0.1),
                radius: 0.2,
            },
            Shape::Cylinder {
                a: p(0.0, -0.4, 0.0),
                b: p(0.1, 0.4, 0.2),
                radius: 0.3,
            },
            Shape::Torus {
                center: Point::origin(),
                axis: Vector::new(0.0, 1.0, 0.3),
                major_radius: 0.5,
                minor_radius: 0.1,
            },
            Shape::Cuboid {
                min: p(-0.5, -0.3, -0.4),
                max: p(0.5, 0.3, 0.4),
            },
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for s in &shapes {
            for _ in 0..20_000 {
                let a = p(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let b = a + Vector::new(
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                );
                assert!((s.distance(&a) - s.distance(&b)).abs() <= (a - b).norm() * (1.0 + 1e-12) + 1e-15);
            }
        }
    }

    /// A segment that ends exactly on the mid-plane of a plate thinner than twice the
    /// tolerance has not passed, from either side.
    #[test]
    fn ending_on_the_mid_plane_is_no_passage() {
        let thin = r#"{"shape": {"kind": "box", "min": [-0.5, -0.003, -0.5], "max": [0.5, 0.003, 0.5]},
            "cell_size": 0.02}"#;
        let mut c = counter(&[body(thin)]);
        assert_eq!(step(&mut c, &[(p(0.0, 0.1, 0.0), p(0.0, 0.0, 0.0))]), 0);
        assert_eq!(step(&mut c, &[(p(0.0, -0.1, 0.0), p(0.0, 0.0, 0.0))]), 0);
        assert_eq!(step(&mut c, &[(p(0.0, 0.1, 0.0), p(0.0, -0.001, 0.0))]), 1);
    }

    /// The closed form for a solid box agrees with the march that every other solid takes
    /// (depth by sphere tracing, passages by stepping and bisection), on random segments
    /// around a plate thinner than twice the tolerance and a thick block.
    #[rstest]
    #[case::thin_plate(PLATE, 0.02)]
    #[case::block(
        r#"{"shape": {"kind": "box", "min": [-0.3, -0.2, -0.1], "max": [0.3, 0.2, 0.1]}, "cell_size": 0.02}"#,
        0.3
    )]
    fn solid_boxes_in_closed_form_match_the_march(#[case] json: &str, #[case] reach: Real) {
        let solid = body(json);
        let check = Check::new(&solid.leak_body("box"), &LeakOptions::default()).unwrap();
        let Surface::Cuboid { min, max } = check.surface else {
            panic!("a solid box is tested in closed form");
        };
        let shape = Shape::Cuboid { min, max };
        let phi = |p: &Point| shape.distance(p);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut leaks, mut agree) = (0, 0);
        let n = 20_000;
        for k in 0..n {
            let a = p(
                rng.random_range(min.x - reach..max.x + reach),
                rng.random_range(min.y - reach..max.y + reach),
                rng.random_range(min.z - reach..max.z + reach),
            );
            // Every fourth segment slides along the top face, where resting particles are.
            let b = if k % 4 == 0 {
                let a = p(a.x, max.y, a.z);
                let b = a + Vector::new(rng.random_range(-0.05..0.05), 0.0, rng.random_range(-0.05..0.05));
                assert!(!check.leaks(&a, &b), "{a:?} {b:?}");
                continue;
            } else {
                a + Vector::new(
                    rng.random_range(-reach..reach),
                    rng.random_range(-reach..reach),
                    rng.random_range(-reach..reach),
                )
            };
            let closed = check.leaks(&a, &b);
            let marched = check.solid_leaks(&phi, &a, &b, (b - a).norm(), false);
            leaks += usize::from(closed);
            agree += usize::from(closed == marched);
        }
        let tested = n - n / 4;
        assert!(
            leaks > tested / 20,
            "{leaks} of {tested} leak: too few to compare"
        );
        assert_eq!(agree, tested, "{} of {tested} disagree", tested - agree);
    }

    #[test]
    fn capsule_cylinder_torus_solids() {
        let mut c = counter(&[
            body(
                r#"{"shape": {"kind": "capsule", "a": [0, 0, 0], "b": [1, 0, 0], "radius": 0.004}, "cell_size": 0.02}"#,
            ),
            body(
                r#"{"shape": {"kind": "cylinder", "a": [0, 2, 0], "b": [0, 2.006, 0], "radius": 0.3}, "cell_size": 0.02}"#,
            ),
            body(
                r#"{"shape": {"kind": "torus", "center": [0, 4, 0], "axis": [0, 1, 0], "major_radius": 0.5, "minor_radius": 0.1}, "cell_size": 0.02}"#,
            ),
        ]);
        let segments = [
            // Through the thin capsule (radius below the tolerance), beside it, resting on it.
            (p(0.5, 0.02, 0.0), p(0.5, -0.02, 0.0)),
            (p(1.01, 0.02, 0.0), p(1.01, -0.02, 0.0)),
            (p(0.5, 0.004, 0.0), p(0.51, 0.004, 0.0)),
            // Through the coin-like cylinder 6 mm thick, and onto its face.
            (p(0.1, 2.02, 0.0), p(0.1, 1.98, 0.0)),
            (p(0.1, 2.02, 0.0), p(0.1, 2.005, 0.0)),
            // Into the torus tube 8 mm deep, resting on it, through its hole.
            (p(0.5, 4.12, 0.0), p(0.5, 4.092, 0.0)),
            (p(0.5, 4.1, 0.0), p(0.5, 4.1, 0.01)),
            (p(0.0, 4.5, 0.0), p(0.0, 3.5, 0.0)),
        ];
        assert_eq!(step(&mut c, &segments), 3);
        assert_eq!(c.leaked_ids(), vec![vec![0], vec![3], vec![5]]);
    }

    #[test]
    fn restore_continues_counting() {
        let mut c = counter(&[membrane(), body(PLATE)]);
        let through = (p(0.0, 0.05, 0.0), p(0.0, -0.05, 0.0));
        let ids = [3, 9];
        assert_eq!(c.record(&ids, &[through.0; 2], &[through.1; 2]).unwrap(), 4);
        let saved = c.leaked_ids();
        assert_eq!(saved, vec![vec![3, 9], vec![3, 9]]);
        let mut resumed = counter(&[membrane(), body(PLATE)]);
        resumed.restore(saved).unwrap();
        assert_eq!(
            resumed
                .record(&[3, 9, 4], &[through.0; 3], &[through.1; 3])
                .unwrap(),
            2
        );
        assert_eq!(
            resumed.leaked(),
            vec![("body0".to_string(), 3), ("body1".to_string(), 3)]
        );
        assert!(resumed.restore(vec![vec![]]).is_err());
    }

    #[test]
    fn bad_input_is_refused_without_panics() {
        let (plate, sheet) = (body(PLATE), membrane());
        let mut c = LeakCounter::new(&[plate.leak_body("plate")], LeakOptions::default()).unwrap();
        let a = p(0.0, 0.05, 0.0);
        assert!(c.record(&[0, 1], &[a], &[a]).is_err());
        let nan = p(Real::NAN, 0.0, 0.0);
        assert_eq!(c.record(&[0, 1], &[nan, a], &[a, nan]).unwrap(), 0);
        let bad = LeakOptions {
            solid_tolerance_cells: -1.0,
        };
        assert!(LeakCounter::new(&[plate.leak_body("plate")], bad).is_err());
        // A solid's depth needs a sign: an unsigned grid is refused.
        let unsigned = LeakBody {
            grid: &sheet.grid,
            ..plate.leak_body("plate")
        };
        let e = LeakCounter::new(&[unsigned], LeakOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("signed grid") && e.contains("plate"), "{e}");
    }

    #[test]
    fn counts_do_not_depend_on_the_thread_count() {
        let dir = cup_dir();
        let bodies = [
            membrane(),
            body(PLATE),
            body(r#"{"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.6}, "invert": true}"#),
            body(
                r#"{"shape": {"kind": "torus", "center": [0, 0, 0], "axis": [0, 1, 0], "major_radius": 0.4, "minor_radius": 0.05}, "shell": true, "thickness": 0.01}"#,
            ),
            body_in(
                r#"{"shape": {"kind": "mesh", "path": "cup.obj"}, "shell": true, "thickness": 0.01, "cell_size": 0.05}"#,
                &dir,
            ),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 20_000;
        let ids: Vec<u32> = (0..n as u32).rev().collect();
        let previous: Vec<Point> = (0..n)
            .map(|_| {
                p(
                    rng.random_range(-0.7..0.7),
                    rng.random_range(-0.7..0.7),
                    rng.random_range(-0.7..0.7),
                )
            })
            .collect();
        let current: Vec<Point> = previous
            .iter()
            .map(|a| {
                a + Vector::new(
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                )
            })
            .collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut c = counter(&bodies);
                let new = c.record(&ids, &previous, &current).unwrap();
                (new, c.leaked_ids())
            })
        };
        let one = run(1);
        assert!(
            one.0 > 0 && one.1.iter().all(|ids| !ids.is_empty()),
            "{:?}",
            one.0
        );
        assert_eq!(one, run(2));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
