//! A step judged in the frame of a moving body: the particle's path relative to the body,
//! one segment for a body that only translates, chords of the curve for one that rotates,
//! each judged by the static tests.

use collide_core::{RelativePath, StepMotion};
use sdf_grid::math::{Point, Real};

use super::{Check, Kernel};

/// How far the chords that stand for a particle's curved path in a rotating body's frame
/// may stray from it, in cell sizes of the body's grid (dimensionless): 1e-3, far below
/// the solid tolerance (0.25 by default) and a shell's contact thickness.
pub(super) const CHORD_TOLERANCE_CELLS: Real = 1e-3;

impl Check {
    /// Whether a particle that moved in a straight line from `p0` to `p1` (metres, world)
    /// over the `dt` seconds of `motion` leaks through this body, which moves by `motion`
    /// and whose geometry is in its own frame.
    pub(super) fn leaks_moving(&self, motion: &StepMotion, p0: &Point, p1: &Point, dt: Real) -> bool {
        if !(p0.iter().chain(p1.iter()).all(|c| c.is_finite())) {
            return false;
        }
        let path = RelativePath::new(motion, p0, &((p1 - p0) / dt), 0.0, dt);
        let start = path.at(0.0);
        if !motion.is_rotating() {
            return self.leaks(&start, &path.at(dt));
        }
        if self.out_of_reach(&start, path.length_bound()) {
            return false;
        }
        let n = path.pieces(CHORD_TOLERANCE_CELLS * self.h);
        let mut a = start;
        (1..=n).any(|k| {
            let s = if k == n { dt } else { dt * (k as Real / n as Real) };
            let b = path.at(s);
            let leaks = self.leaks(&a, &b);
            a = b;
            leaks
        })
    }

    /// Whether no path from `q` (metres, body frame) no longer than `reach` metres can
    /// leak: every chord between two points of such a path lies within `reach` of `q`, so
    /// a `q` farther than that from the bounds, or (an analytic body) whose 1-Lipschitz
    /// distance says the surface or the solid is farther, rules the path out.
    fn out_of_reach(&self, q: &Point, reach: Real) -> bool {
        if let Some(b) = &self.bounds
            && (0..3).any(|a| q[a] < b.min[a] - reach || q[a] > b.max[a] + reach)
        {
            return true;
        }
        // The signed distance of the solid (positive outside it), or the distance to the
        // shell up to its sign.
        let phi = match &self.kernel {
            Kernel::Plane { point, normal } => (q - point).dot(normal),
            Kernel::Sphere { center, radius } => (q - center).norm() - radius,
            Kernel::Field { shape, sign, .. } => sign * shape.distance(q),
            Kernel::Faces { cuboid, .. } => cuboid.distance(q),
            // The bounds are the box itself; a mesh's distance is not exact away from it.
            Kernel::Cuboid { .. } | Kernel::Mesh(_) => return false,
        };
        if self.shell {
            phi.abs() > reach
        } else {
            phi > reach
        }
    }
}
