//! The marched tests of shapes with an exact (1-Lipschitz) distance: levels by sphere
//! tracing, passages by stepping and bisection, normals by central differences.

use sdf_grid::math::{Point, Real, Vector};

use super::Check;
use super::closed::same_strict_side;

/// Resolution of the marched tests, in cell sizes: a level within this distance along the
/// segment counts as reached.
pub(super) const MARCH_EPS_CELLS: Real = 1e-6;
/// Most steps one marched test takes; one that needs more (a segment grazing a level at
/// under the resolution for a long way) reports the level as reached.
const MAX_MARCH_STEPS: usize = 1_000_000;
/// Step of the central differences that give an analytic surface's normal, in cell sizes.
const GRADIENT_STEP_CELLS: Real = 1e-6;
/// Least step of the march that looks for passages, in cell sizes: a part of a solid
/// thinner than this may be passed unseen (its depth test is exact regardless).
const PASSAGE_STEP_CELLS: Real = 0.01;

impl Check {
    /// A closed shell with exact (1-Lipschitz) signed distance `phi`: met when the ends
    /// lie on different sides, or when the march from one end reaches the surface.
    pub(super) fn closed_shell_leaks(
        &self,
        phi: &impl Fn(&Point) -> Real,
        p0: &Point,
        p1: &Point,
        len: Real,
    ) -> bool {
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
    pub(super) fn solid_leaks(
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
