//! The exact variant: first time of impact against the interpolated field, contact normal,
//! restitution and friction, repeated bounces within the step.

use collide_core::math::{Point, Real, Vector};
use collide_core::{
    BodyKind, ParticleOutcome, RelativePath, StepContext, StepMotion, Turn, contact_response, unit_or_none,
};
use sdf_grid::SdfGrid;

use crate::PredictiveOptions;
use crate::curved::{CorrectedCell, cell_local, corrected_contact, trilinear};
use crate::normal::{tricubic, tricubic_jet};
use crate::toi::{HitCell, first_hit, time_of_impact_within};

/// How far the trilinear root is narrowed before the polish (see
/// [`time_of_impact_within`]): far below the polish's own first step, which it therefore
/// leaves as it is.
const COARSE_ROOT: Real = 1e-4;

/// How far the trilinear root is narrowed before [`corrected_contact`] moves it, which
/// it does by Newton steps that converge quadratically from there.
const CELL_ROOT: Real = 1e-2;

/// Longest path left after a contact, in cell sizes, for which a solid's contact is taken
/// from the contact cell's corrected field ([`corrected_contact`]) rather than polished
/// with the tricubic stencil: its second-order normal turns into an end error of about
/// twice its angle error times this path, under 1e-3 h on a surface of radius 24 h.
const CELL_CONTACT_REACH: Real = 4.0;

/// One particle. `phi0 = phi(p_n)`.
pub(crate) fn resolve(
    opts: &PredictiveOptions,
    ctx: &StepContext<'_>,
    phi0: Real,
    position: &mut Point,
    velocity: &mut Vector,
) -> ParticleOutcome {
    let grid = ctx.grid;
    let level = ctx.thickness;
    let margin = opts.contact_margin * ctx.cell_size;
    let smooth = ctx.body.kind() == BodyKind::Solid;
    let h = ctx.cell_size;
    let inv_h = 1.0 / h;
    let mut out = ParticleOutcome::default();
    let mut p = *position;
    let mut v = *velocity;
    // The field at `p` where it is known, which lets the walk pass over the cells the
    // path cannot reach the level in.
    let mut phi = phi0;
    if phi0 < level {
        p = project_out(grid, p, &v, level, margin, opts.projection_iterations);
        out.projected = true;
        phi = Real::NEG_INFINITY;
    }
    let mut remaining = ctx.dt;
    // The field at the end of the free path, where it was sampled: after a contact the
    // end is sampled before the walk, which both shortens the walk and gives the residual.
    let mut phi_end = None;
    let mut speed = v.norm();
    loop {
        // On a solid the contact is moved onto a smoother field, a few thousandths of a cell
        // from the trilinear one, so the trilinear root need not be narrowed to rounding
        // first (a contact taken from its cell's corrected field needs only a start for its
        // Newton steps); it is narrowed to rounding where that move fails.
        let coarse = match (smooth, remaining * speed <= CELL_CONTACT_REACH * h) {
            (false, _) => 0.0,
            (true, true) => CELL_ROOT,
            (true, false) => COARSE_ROOT,
        };
        let end = if out.contacts > 0 || out.projected {
            let e = grid.distance(&(p + v * remaining));
            phi_end = Some(e);
            e
        } else {
            Real::NEG_INFINITY
        };
        let Some(hit) = first_hit(grid, &p, &v, speed, remaining, level, coarse, [phi, end]) else {
            p += v * remaining;
            break;
        };
        let tc = hit.time;
        phi_end = None;
        if out.contacts >= opts.max_bounces {
            // Stay at the last contact point rather than resolve further.
            out.bounce_limit_reached = true;
            break;
        }
        // On a solid, move the contact onto the tricubic level set: the trilinear one lies
        // inside a convex surface (outside a concave one) by up to h^2/(4 r).
        let polished = if smooth {
            let near = if (remaining - tc) * speed <= CELL_CONTACT_REACH * h {
                hit.cell.and_then(|c| {
                    let (s, g) = corrected_contact(grid, &c, 0.5 * h, speed * (c.t1 - c.t0), inv_h)?;
                    let t = c.t0 + s * (c.t1 - c.t0);
                    (0.0..=remaining).contains(&t).then_some((t, g))
                })
            } else {
                None
            };
            near.or_else(|| polish(grid, &p, &v, tc, remaining, level, h))
        } else {
            None
        };
        let tc = match polished {
            Some((s, _)) => s,
            None if coarse > 0.0 => {
                time_of_impact_within(grid, &p, &v, speed, remaining, level, 0.0, [phi, end]).unwrap_or(tc)
            }
            None => tc,
        };
        let contact = p + v * tc;
        let n = contact_normal(grid, smooth, &contact, &v, polished.map(|(_, g)| g));
        v = contact_response(&v, &n, ctx.restitution, ctx.friction);
        // Restitution at most 1 and friction never add speed (up to rounding): the bound
        // serves the walk's clearance without a square root on the path to it.
        speed *= 1.0 + 1e-12;
        remaining = (remaining - tc).max(0.0);
        let cell = hit.cell.as_ref();
        (p, remaining, phi) = place_outside(grid, cell, inv_h, contact, &n, &v, remaining, level, margin);
        out.contacts += 1;
    }
    *position = p;
    *velocity = v;
    if out.contacts > 0 || out.projected {
        // The same point as `p + v * remaining` above, so the same value as sampling it.
        out.residual_penetration = match phi_end {
            Some(e) => (ctx.thickness - e).max(0.0),
            None => ctx.penetration_at(&p),
        };
    }
    out
}

/// The surface normal at a contact, pointing to the free side.
///
/// On a solid the tricubic gradient is the accurate one; on a shell, whose unsigned field
/// has a kink within the stencil, and at the grid border, the central-difference gradient.
/// Where the chosen one does not oppose the motion (a grazing contact on a coarse field)
/// the interpolant's own gradient, whose dot product with the velocity is the rate at
/// which the path enters, is used instead. `polished` is the tricubic gradient at `c` from
/// the contact polish (moved there with the Hessian), saving a second stencil.
#[inline]
pub(crate) fn contact_normal(
    grid: &SdfGrid,
    smooth: bool,
    c: &Point,
    v: &Vector,
    polished: Option<Vector>,
) -> Vector {
    let cubic = if smooth {
        polished.or_else(|| tricubic(grid, c).map(|(_, g)| g))
    } else {
        None
    };
    let first = unit(&cubic.unwrap_or_else(|| grid.gradient_central(c)));
    if let Some(n) = first
        && n.dot(v) < 0.0
    {
        return n;
    }
    let own = unit_or_none(&grid.gradient(c));
    if let Some(n) = own
        && n.dot(v) < 0.0
    {
        return n;
    }
    first
        .or(own)
        .unwrap_or_else(|| unit_or_none(&-v).unwrap_or_else(Vector::z))
}

/// `g / |g|` with one division, `None` where that is not a direction (as
/// [`unit_or_none`]).
#[inline]
fn unit(g: &Vector) -> Option<Vector> {
    let n = g.norm();
    (n > 1e-12 && n.is_finite()).then(|| g * (1.0 / n))
}

/// Where the particle goes after a contact: the contact point moved `margin` metres along
/// the normal, if that is at `phi >= level`. Otherwise (a polished contact on a concave
/// surface lies just below the trilinear level set) the particle first runs on along its
/// new velocity until it is above the level, if that takes less than half a cell and
/// the time left, which keeps it on its reflected path; failing that it is pushed along
/// the normal. Returns the position, the time left and the field there (minus infinity
/// where it was not sampled).
fn place_outside(
    grid: &SdfGrid,
    cell: Option<&HitCell>,
    inv_h: Real,
    contact: Point,
    n: &Vector,
    v: &Vector,
    remaining: Real,
    level: Real,
    margin: Real,
) -> (Point, Real, Real) {
    let q = contact + n * margin;
    let phi = cell
        .and_then(|c| distance_in_cell(grid, c, inv_h, &q))
        .unwrap_or_else(|| grid.distance(&q));
    if phi >= level {
        return (q, remaining, phi);
    }
    let rate = v.dot(n);
    if rate > 0.0 {
        let tau = (level - phi + margin) / rate;
        let r = q + v * tau;
        if tau <= remaining && (v * tau).norm() <= 0.5 * grid.cell_size() {
            let phi = grid.distance(&r);
            if phi >= level {
                return (r, remaining - tau, phi);
            }
        }
    }
    let mut q = q;
    for _ in 0..4 {
        let phi = grid.distance(&q);
        if phi >= level {
            break;
        }
        q += n * (level - phi + margin);
    }
    (q, remaining, Real::NEG_INFINITY)
}

/// `grid.distance(q)` read from the corners of `cell` where `q` lies in it (bitwise the same
/// value: the same local coordinates, cell and blends), saving the lookup; `None` where it
/// does not. `inv_h` is `1 / h`, computed as the grid computes it.
#[inline]
fn distance_in_cell(grid: &SdfGrid, cell: &HitCell, inv_h: Real, q: &Point) -> Option<Real> {
    let t = cell_local(&grid.spec().origin(), inv_h, &cell.node, q)?;
    Some(trilinear(&cell.corners, t))
}

/// Moves a particle that starts below `level` out along the gradient, iterating because
/// a curved field's gradient changes along the way. Where the field has no gradient (the
/// middle of an unsigned shell) the particle goes back against its velocity.
fn project_out(
    grid: &SdfGrid,
    mut q: Point,
    v: &Vector,
    level: Real,
    margin: Real,
    iterations: u32,
) -> Point {
    for _ in 0..iterations {
        let phi = grid.distance(&q);
        if phi >= level {
            break;
        }
        let n = unit_or_none(&grid.gradient_central(&q))
            .or_else(|| unit_or_none(&grid.gradient(&q)))
            .or_else(|| unit_or_none(&-v))
            .unwrap_or_else(Vector::z);
        q += n * (level - phi + margin);
    }
    q
}

/// Second-order steps along the path from the trilinear contact time `tc` to the tricubic
/// level set `phi = level`; returns the time and the tricubic gradient there. `None` (keep
/// `tc`) where the stencil leaves the grid, the path does not enter the tricubic field
/// there, the steps do not settle, or they go more than half a cell along the path or out
/// of `[0, max_time]`: the correction is for smooth surfaces only.
///
/// Each step solves the quadratic model of the field along the path (value, slope and
/// curvature from one stencil pass) and moves the gradient with the Hessian to the new
/// point, so the errors left after a step of length `l` are of order `|H|^2 l^3` in the
/// contact and `|H|^2 l^2` in the normal (`H` the Hessian, of order `1/r` on a surface of
/// radius `r`). One step from the trilinear contact, a few thousandths of a cell away on
/// a smooth surface, is then enough where Newton's method needed two or three stencils.
fn polish(
    grid: &SdfGrid,
    p: &Point,
    v: &Vector,
    tc: Real,
    max_time: Real,
    level: Real,
    h: Real,
) -> Option<(Real, Vector)> {
    let speed = v.norm();
    let mut s = tc;
    for _ in 0..4 {
        let jet = tricubic_jet(grid, &(p + v * s))?;
        let g = jet.gradient;
        let rate = g.dot(v);
        // A NaN rate fails this test too.
        if rate.is_nan() || rate >= 0.0 {
            return None;
        }
        let hv = jet.hessian_times(v);
        let f = jet.value - level;
        // The root of f + rate ds + curv ds^2 / 2 nearest 0, cancellation-free (rate < 0);
        // Newton's step where the model has no root.
        let disc = rate * rate - 2.0 * v.dot(&hv) * f;
        let ds = if disc >= 0.0 {
            -2.0 * f / (rate - disc.sqrt())
        } else {
            -f / rate
        };
        s += ds;
        if !((s - tc).abs() * speed <= 0.5 * h && (0.0..=max_time).contains(&s)) {
            return None;
        }
        let step = (ds * speed).abs();
        let curvature2 = jet.hessian.iter().map(|r| r.norm_squared()).sum::<Real>();
        // Settled: a step too short to matter (flat fields), or one whose model errors are
        // below 1e-7 in the normal, short enough that the model holds.
        if step <= 1e-6 * h || (step <= 0.02 * h && curvature2 * step * step <= 2e-7) {
            return Some((s, g + hv * ds));
        }
    }
    None
}

/// One particle against a turning body, exact variant: the path relative to the body is
/// a curve, walked as chords that [`RelativePath::pieces`] proves within
/// `opts.curve_tolerance` cell sizes of it, each chord by the exact time of impact. A
/// piece of the curve whose end clearances exceed what the curve can travel over it is
/// clear without a walk. A contact found on a chord is moved onto the curve itself by
/// Newton's method: on a solid with a short path left, against the contact cell's
/// corrected field as on a still body ([`refine_on_cell`]), otherwise against the
/// trilinear field ([`refine_on_curve`]). At a contact the velocity relative to the
/// body's surface there is reflected with the body's restitution and friction, the
/// surface velocity added back, and the rest of the step walked again from the contact
/// (so the chords follow the new path). Chord ends lie on the true path, so the end point
/// is exact; between them the path is within the tolerance of the chords the walk
/// checked.
///
/// `position` and `velocity` are the world start state; `phi0 = phi(path.at(0))`.
pub(crate) fn resolve_curved(
    opts: &PredictiveOptions,
    ctx: &StepContext<'_>,
    motion: &StepMotion,
    phi0: Real,
    position: &mut Point,
    velocity: &mut Vector,
) -> ParticleOutcome {
    let grid = ctx.grid;
    let level = ctx.thickness;
    let h = ctx.cell_size;
    let margin = opts.contact_margin * h;
    let tolerance = opts.curve_tolerance * h;
    let inv_h = 1.0 / h;
    let lipschitz = ctx.lipschitz * (1.0 + 1e-9);
    // Rounding in the distances read, as the pass's cull allows for.
    let slack = 1e-12 * h;
    let smooth = ctx.body.kind() == BodyKind::Solid;
    let dt = ctx.dt;
    let mut out = ParticleOutcome::default();
    let mut x = *position;
    let mut v = *velocity;
    // Seconds into the step of `x`, and the particle in the body's frame then.
    let mut s = 0.0;
    let mut q = RelativePath::new(motion, &x, &v, 0.0, dt).at(0.0);
    // The turn of the path's start (see `RelativePath::turn_at`).
    let mut turn = Turn::IDENTITY;
    let mut phi = phi0;
    // The field at the step's end in the body's frame, where the walk knows it.
    let mut end_phi = None;
    if phi0 < level {
        let u = motion
            .start()
            .rotation
            .inverse_transform_vector(&(v - motion.point_velocity(&x, 0.0)));
        q = project_out(grid, q, &u, level, margin, opts.projection_iterations);
        x = motion.start().to_world(&q);
        out.projected = true;
        phi = Real::NEG_INFINITY;
    }
    loop {
        let remaining = dt - s;
        let path = RelativePath::new(motion, &x, &v, s, remaining);
        let (speed_bound, bend) = path.bounds();
        let n = path.pieces_under(bend, tolerance);
        // The chord ends' turns, stepped by angle addition: a rounding error each step
        // where a sine and cosine would cost more than the rest of the point.
        let step = path.turn_over(remaining / n as Real);
        // How fast the clearance can fall along the curve, metres per second.
        let closing = lipschitz * speed_bound;
        // Until when the curve is proven above the level by the last distance read on it.
        let clear_after = |time: Real, phi: Real| {
            let gap = phi - level - slack;
            if gap > 0.0 && closing > 0.0 {
                time + gap / closing
            } else if gap > 0.0 {
                Real::INFINITY
            } else {
                time
            }
        };
        // The last distance read on the curve (time, metres), and until when it proves the
        // curve clear.
        let mut known = (0.0, phi);
        let mut clear_until = clear_after(0.0, phi);
        // The chord's start, where it has been computed, and a lower bound on the
        // distance there.
        let mut a = Some(q);
        let mut a_time = 0.0;
        let mut a_turn = turn;
        let mut phi_a = phi;
        let mut hit = None;
        for k in 1..=n {
            let b_time = remaining * (k as Real / n as Real);
            let b_turn = a_turn.then(step);
            if b_time <= clear_until {
                // Proven clear from the last distance read: no point of it is needed.
                phi_a = known.1 - closing * (b_time - known.0);
                (a, a_time, a_turn) = (None, b_time, b_turn);
                continue;
            }
            let b = path.at_turned(b_time, b_turn);
            let phi_b = grid.distance(&b);
            let span = b_time - a_time;
            // Every point of the curve between the chord's ends is within arc length `l`
            // of one and `closing span / lipschitz - l` of the other, and within the
            // tolerance of a chord point within `l'` of one and `|b - a| - l'` of the
            // other: the piece is clear when the two clearances together exceed either
            // fall.
            let sum = (phi_a - level) + (phi_b - level) - 2.0 * slack;
            // The chord's start is only needed when the arc-length test does not settle it.
            let mut start = a;
            let clear = sum > closing * span || {
                let from = *start.get_or_insert_with(|| path.at_turned(a_time, a_turn));
                sum > lipschitz * ((b - from).norm() + 2.0 * tolerance)
            };
            if !clear {
                let start = start.unwrap_or_else(|| path.at_turned(a_time, a_turn));
                let u = (b - start) / span;
                let speed = u.norm();
                // On a solid the chord's root is only the start of the Newton steps on the
                // curve, and is narrowed to rounding only where they fail.
                let coarse = if smooth { CELL_ROOT } else { 0.0 };
                if let Some(found) = first_hit(grid, &start, &u, speed, span, level, coarse, [phi_a, phi_b]) {
                    let guess = a_time + found.time;
                    // Forward, the curve may run on for at most half the level's depth
                    // before its own contact, so nothing it meets there can be crossed;
                    // backward, the chord was clear and the curve within the tolerance of it.
                    let ahead = span.min(0.5 * level / closing);
                    let window = (a_time, (guess + ahead).min(remaining));
                    let newton = CurveNewton {
                        path: &path,
                        level,
                        window,
                        anchor: (a_time, a_turn),
                        bend,
                        h,
                    };
                    // A short path left after the contact takes the contact cell's corrected
                    // field, as on a still body.
                    let near = smooth && (remaining - guess) * speed <= CELL_CONTACT_REACH * h;
                    let on_cell = found
                        .cell
                        .as_ref()
                        .filter(|_| near)
                        .and_then(|c| refine_on_cell(grid, c, &newton, guess));
                    let (contact, u, t, gradient) = on_cell
                        .map(|(c, u, t, g)| (c, u, t, Some(g)))
                        .or_else(|| refine_on_curve(grid, &newton, guess).map(|(c, u, t)| (c, u, t, None)))
                        .unwrap_or_else(|| {
                            let t = if coarse > 0.0 {
                                time_of_impact_within(
                                    grid,
                                    &start,
                                    &u,
                                    speed,
                                    span,
                                    level,
                                    0.0,
                                    [phi_a, phi_b],
                                )
                                .unwrap_or(found.time)
                            } else {
                                found.time
                            };
                            (start + u * t, u, a_time + t, None)
                        });
                    let turn = a_turn.then(path.turn_over(t - a_time));
                    hit = Some((contact, u, t, gradient, turn, found.cell));
                    break;
                }
            }
            (a, a_time, a_turn, phi_a, known) = (Some(b), b_time, b_turn, phi_b, (b_time, phi_b));
            clear_until = clear_after(b_time, phi_b);
        }
        let Some((contact, u, t_hit, gradient, contact_turn, cell)) = hit else {
            // The free path's end, in the world: the expression a path without contact
            // ends at.
            x += v * remaining;
            // Its field, read as the last chord's end, or proven above the level.
            end_phi = if known.0 < remaining {
                Some(Real::INFINITY)
            } else {
                Some(known.1).filter(|phi| *phi > Real::NEG_INFINITY)
            };
            break;
        };
        let at = s + t_hit;
        if out.contacts >= opts.max_bounces {
            // Stay at the last contact point, carried with the body to the step's end.
            out.bounce_limit_reached = true;
            let end = motion.pose_at(dt);
            x = end.to_world(&contact);
            v = motion.point_velocity(&x, dt);
            break;
        }
        let normal = contact_normal(grid, smooth, &contact, &u, gradient);
        // The particle leaves the contact along the normal, by `lift` metres.
        let mut lift = margin;
        q = contact + normal * lift;
        phi = Real::NEG_INFINITY;
        for k in 0..4 {
            // The first read most often lies in the contact cell, whose corners are known.
            let d = cell
                .as_ref()
                .filter(|_| k == 0)
                .and_then(|c| distance_in_cell(grid, c, inv_h, &q))
                .unwrap_or_else(|| grid.distance(&q));
            if d >= level {
                phi = d;
                break;
            }
            let push = level - d + margin;
            q += normal * push;
            lift += push;
        }
        let (world_q, world_normal) = path.to_world_turned(t_hit, contact_turn, &q, &normal);
        let world_contact = world_q - world_normal * lift;
        let surface = motion.point_velocity(&world_contact, at);
        v = contact_response(&(v - surface), &world_normal, ctx.restitution, ctx.friction) + surface;
        x = world_q;
        s = at;
        turn = contact_turn;
        out.contacts += 1;
    }
    *position = x;
    *velocity = v;
    if out.contacts > 0 || out.projected {
        out.residual_penetration = match end_phi {
            Some(phi) => (level - phi).max(0.0),
            None => ctx.penetration_at(&motion.body_point_at(&x, dt)),
        };
    }
    out
}

/// Newton's method for the contact of a curved path with the level set near a contact
/// found on one of its chords: steps on `phi(path(s)) - level` from a guess (seconds
/// along the path), kept in `window`.
///
/// A chord within the tolerance `e` of the curve meets the level set at most `e` from it,
/// but at a flat incidence of cosine `c` up to about `e / c` from the curve's own contact
/// along the path; on a turning body the response taken there turns with it.
struct CurveNewton<'p, 'm> {
    path: &'p RelativePath<'m>,
    /// The level, metres.
    level: Real,
    /// Seconds along the path the steps must stay in.
    window: (Real, Real),
    /// A time on the path (seconds) and its turn, from which the steps' turns are taken.
    anchor: (Real, Turn),
    /// The path's curvature bound, m/s^2.
    bend: Real,
    /// Cell size, metres.
    h: Real,
}

impl CurveNewton<'_, '_> {
    /// The steps from `guess` on the field `field` (value in metres and gradient, body
    /// frame, at a body point; `None` where it has none there). Returns the contact (body
    /// frame), the path's velocity there, its time, and the field's gradient at the last
    /// point read; `None` where the path does not approach the level set there (it passes
    /// the chord's contact without touching, or grazes it too flatly to settle), or the
    /// field ends, and the caller falls back.
    ///
    /// The steps end once one moves under 1e-9 h, or once the quadratic convergence from
    /// the step before puts the next below that. Either way that step is taken along the
    /// tangent, which the curve leaves by at most `bend ds^2 / 2`, required below 1e-9 h as
    /// well; the gradient returned moved by the Hessian times that step.
    fn solve(
        &self,
        guess: Real,
        mut field: impl FnMut(&Point) -> Option<(Real, Vector)>,
    ) -> Option<(Point, Vector, Real, Vector)> {
        let path = self.path;
        let tol = 1e-9 * self.h;
        // No step yet to measure the convergence by.
        let mut last = 0.0;
        let mut s = guess;
        for _ in 0..8 {
            let turn = self.anchor.1.then(path.turn_over(s - self.anchor.0));
            let (q, u) = path.at_with_velocity_turned(s, turn);
            let (value, g) = field(&q)?;
            let slope = g.dot(&u);
            // A NaN slope fails this test too.
            if slope.is_nan() || slope >= 0.0 {
                return None;
            }
            let ds = -(value - self.level) / slope;
            s += ds;
            if !(s >= self.window.0 && s <= self.window.1) {
                return None;
            }
            let step = (ds * u.norm()).abs();
            if step <= tol || (step * step * step <= tol * last * last && self.bend * ds * ds <= 2.0 * tol) {
                return Some((q + u * ds, u, s, g));
            }
            last = step;
        }
        None
    }
}

/// The contact on the trilinear field's level set ([`CurveNewton`]).
fn refine_on_curve(
    grid: &SdfGrid,
    newton: &CurveNewton<'_, '_>,
    guess: Real,
) -> Option<(Point, Vector, Real)> {
    newton
        .solve(guess, |q| {
            let jet = grid.distance_and_gradient(q);
            Some((jet.distance, jet.gradient))
        })
        .map(|(c, u, t, _)| (c, u, t))
}

/// The contact on a solid, against the corrected field of the chord's contact cell
/// ([`CorrectedCell`]): the level set a still body's short-path contacts take, and the
/// corrected field's gradient there (body frame) for the normal, from the cell's own
/// nodes. `None` also where the cell lacks the nodes of its second differences or the
/// curve leaves the cell.
fn refine_on_cell(
    grid: &SdfGrid,
    cell: &HitCell,
    newton: &CurveNewton<'_, '_>,
    guess: Real,
) -> Option<(Point, Vector, Real, Vector)> {
    let field = CorrectedCell::new(grid, cell.base, cell.node, cell.corners)?;
    let origin = grid.spec().origin();
    let inv_h = 1.0 / newton.h;
    newton.solve(guess, |q| {
        let t = field.local(&origin, inv_h, q)?;
        Some((field.value(t), field.gradient(t, inv_h)))
    })
}
