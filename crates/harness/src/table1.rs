//! The paper's Table 1: one step of a particle against the surface y = 4, per time step,
//! for the baseline and both predictive variants, beside the errors the paper printed;
//! and the same setup with the surface as a zero-thickness membrane.

use collide_core::math::{Aabb, Point, Real, Vector};
use collide_core::{Body, CollisionMode, Particles};
use collide_penetration::Penetration;
use collide_predictive::{Predictive, Variant};
use sdf_grid::generate::sample_shape;
use sdf_grid::{FieldKind, GridSpec, SdfGrid, Shape};

use crate::error::Result;
use crate::table::Table;

/// The time steps of Table 1, seconds.
pub const TIME_STEPS: [Real; 6] = [0.4, 0.3, 0.1, 0.05, 0.03, 0.01];
/// The paper's printed errors |A - B| (baseline) per time step.
pub const PAPER_ERROR_BASELINE: [Real; 6] = [1.887972, 1.395908, 0.392411, 0.146380, 0.047967, 0.048760];
/// The paper's printed errors |A - C| (its predictive method) per time step.
pub const PAPER_ERROR_PREDICTIVE: [Real; 6] = [0.000695, 0.000695, 0.000695, 0.000695, 0.000695, 0.0];

/// What every row shares: the setup reconstructed from the paper's text (Kim, Shin, Lim
/// and Kim, *Interaction of Fluid and Thin Shell Structure with Signed Distance Fields*).
///
/// The start position, velocity and surface are those the paper's exact column A implies
/// (a particle reflected elastically off the plane y = 4); the grid, the baseline's
/// contact offset and the membrane's thickness are not given in the paper and are chosen
/// here, as each field says.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Setup {
    /// The surface: the plane y = `surface_y`, normal +y, solid below.
    pub surface_y: Real,
    /// Grid cell size, metres.
    pub cell_size: Real,
    /// Grid bounds, metres.
    pub domain: Aabb,
    /// Start position, metres.
    pub position: [Real; 3],
    /// Velocity, m/s.
    pub velocity: [Real; 3],
    /// Contact offset of the baseline, metres: the push-out goes to this distance above the
    /// surface (Fuhrmann et al.'s threshold). The paper's baseline rows end 2-12 mm above
    /// the surface; 2 mm is the value within that range that puts every row dt >= 0.03
    /// within 3% of the printed error.
    pub baseline_threshold: Real,
    /// Contact offset of the predictive modes, metres (the paper's column A reflects off
    /// the surface itself).
    pub predictive_thickness: Real,
    /// Membrane table only: the shell's collision thickness, metres.
    pub membrane_thickness: Real,
    /// Restitution (1: elastic, as in the paper) and friction (0).
    pub restitution: Real,
    /// Coulomb friction coefficient.
    pub friction: Real,
}

impl Default for Setup {
    fn default() -> Self {
        Self {
            surface_y: 4.0,
            cell_size: 0.02,
            domain: Aabb::new(Point::new(-5.0, 1.5, -0.5), Point::new(-1.0, 6.5, 0.5)),
            position: [-4.0, 4.1, 0.0],
            velocity: [5.0, -5.0, 0.0],
            baseline_threshold: 0.002,
            predictive_thickness: 0.0,
            membrane_thickness: 0.02,
            restitution: 1.0,
            friction: 0.0,
        }
    }
}

/// One time step's row of the solid-surface table.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Row {
    /// Time step, seconds.
    pub dt: Real,
    /// The analytic answer (column A).
    pub exact: [Real; 3],
    /// The baseline's end position (column B).
    pub penetration: [Real; 3],
    /// The paper's predictive method as printed (column C).
    pub predictive_paper: [Real; 3],
    /// The exact time-of-impact variant.
    pub predictive: [Real; 3],
    /// |A - B|, metres.
    pub error_penetration: Real,
    /// |A - C|, metres.
    pub error_predictive_paper: Real,
    /// |A - exact variant|, metres.
    pub error_predictive: Real,
    /// The paper's printed |A - B|.
    pub paper_error_baseline: Real,
    /// The paper's printed |A - C|.
    pub paper_error_predictive: Real,
    /// Our baseline error relative to the paper's, in percent.
    pub baseline_deviation_percent: Real,
}

/// One time step's row of the membrane table.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MembraneRow {
    /// Time step, seconds.
    pub dt: Real,
    /// The analytic answer: reflection at `thickness` above the membrane.
    pub exact: [Real; 3],
    /// The baseline's end position.
    pub penetration: [Real; 3],
    /// The paper's predictive method.
    pub predictive_paper: [Real; 3],
    /// The exact time-of-impact variant.
    pub predictive: [Real; 3],
    /// |A - B|, metres.
    pub error_penetration: Real,
    /// |A - C|, metres.
    pub error_predictive_paper: Real,
    /// |A - exact variant|, metres.
    pub error_predictive: Real,
    /// Whether the baseline's particle ended on the far side of the membrane.
    pub penetration_tunnelled: bool,
    /// Whether the paper variant's particle did.
    pub predictive_paper_tunnelled: bool,
    /// Whether the exact variant's particle did.
    pub predictive_tunnelled: bool,
}

/// Both tables.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table1 {
    /// The shared setup.
    pub setup: Setup,
    /// The solid surface, as in the paper.
    pub rows: Vec<Row>,
    /// The surface as a zero-thickness membrane (unsigned field).
    pub membrane: Vec<MembraneRow>,
}

/// Where a particle is after one elastic step against the plane y = `y`, approached
/// from above: the analytic answer.
fn reflect_once(p: Point, v: Vector, dt: Real, y: Real) -> Point {
    if v.y < 0.0 {
        let tc = (p.y - y) / -v.y;
        if tc < dt {
            let hit = p + v * tc;
            let vr = Vector::new(v.x, -v.y, v.z);
            return hit + vr * (dt - tc);
        }
    }
    p + v * dt
}

fn step(mode: &dyn CollisionMode, body: &Body, p: Point, v: Vector, dt: Real) -> Result<Point> {
    let mut ps = [p];
    let mut vs = [v];
    mode.resolve(body, Particles::new(&mut ps, &mut vs), dt)
        .map_err(|e| crate::error::HarnessError::Invalid {
            context: format!("table 1, {} at dt {dt}", mode.name()),
            message: e.to_string(),
        })?;
    Ok(ps[0])
}

/// Runs both tables for `setup`.
pub fn run(setup: &Setup) -> Result<Table1> {
    let spec = GridSpec::covering(&setup.domain, setup.cell_size)?;
    let floor = Shape::Plane {
        point: Point::new(0.0, setup.surface_y, 0.0),
        normal: Vector::y(),
    };
    let solid = sample_shape(&floor, spec)?;
    let membrane = {
        let values = solid.values().iter().map(|v| v.abs()).collect();
        SdfGrid::from_values(spec, FieldKind::Unsigned, values)?
    };
    let p0 = Point::from(setup.position);
    let v0 = Vector::from(setup.velocity);
    let body = |grid, thickness| {
        Body::new(grid)
            .with_thickness(thickness)
            .with_restitution(setup.restitution)
            .with_friction(setup.friction)
    };
    let baseline_body = body(&solid, setup.baseline_threshold);
    let predictive_body = body(&solid, setup.predictive_thickness);
    let shell_body = body(&membrane, setup.membrane_thickness);
    let penetration = Penetration::default();
    let paper = Predictive::variant(Variant::Paper);
    let exact_mode = Predictive::variant(Variant::Exact);
    let arr = |p: Point| [p.x, p.y, p.z];

    let mut rows = Vec::new();
    let mut membrane_rows = Vec::new();
    for (i, &dt) in TIME_STEPS.iter().enumerate() {
        let exact = reflect_once(p0, v0, dt, setup.surface_y + setup.predictive_thickness);
        let b = step(&penetration, &baseline_body, p0, v0, dt)?;
        let c = step(&paper, &predictive_body, p0, v0, dt)?;
        let e = step(&exact_mode, &predictive_body, p0, v0, dt)?;
        let error_penetration = (exact - b).norm();
        rows.push(Row {
            dt,
            exact: arr(exact),
            penetration: arr(b),
            predictive_paper: arr(c),
            predictive: arr(e),
            error_penetration,
            error_predictive_paper: (exact - c).norm(),
            error_predictive: (exact - e).norm(),
            paper_error_baseline: PAPER_ERROR_BASELINE[i],
            paper_error_predictive: PAPER_ERROR_PREDICTIVE[i],
            baseline_deviation_percent: 100.0 * (error_penetration - PAPER_ERROR_BASELINE[i]).abs()
                / PAPER_ERROR_BASELINE[i],
        });

        let y = setup.surface_y;
        let exact = reflect_once(p0, v0, dt, y + setup.membrane_thickness);
        let b = step(&penetration, &shell_body, p0, v0, dt)?;
        let c = step(&paper, &shell_body, p0, v0, dt)?;
        let e = step(&exact_mode, &shell_body, p0, v0, dt)?;
        membrane_rows.push(MembraneRow {
            dt,
            exact: arr(exact),
            penetration: arr(b),
            predictive_paper: arr(c),
            predictive: arr(e),
            error_penetration: (exact - b).norm(),
            error_predictive_paper: (exact - c).norm(),
            error_predictive: (exact - e).norm(),
            penetration_tunnelled: b.y < y,
            predictive_paper_tunnelled: c.y < y,
            predictive_tunnelled: e.y < y,
        });
    }
    Ok(Table1 {
        setup: setup.clone(),
        rows,
        membrane: membrane_rows,
    })
}

fn pos(p: &[Real; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
}

impl Table1 {
    /// The solid-surface table.
    pub fn solid_table(&self) -> Table {
        let mut t = Table::new([
            "dt (s)",
            "exact A",
            "baseline B",
            "error A-B",
            "paper A-B",
            "deviation",
            "paper's method C",
            "error A-C",
            "paper A-C",
            "exact TOI",
            "error",
        ]);
        for r in &self.rows {
            t.row([
                format!("{}", r.dt),
                pos(&r.exact),
                pos(&r.penetration),
                format!("{:.6}", r.error_penetration),
                format!("{:.6}", r.paper_error_baseline),
                format!("{:.1}%", r.baseline_deviation_percent),
                pos(&r.predictive_paper),
                format!("{:.1e}", r.error_predictive_paper),
                format!("{:.6}", r.paper_error_predictive),
                pos(&r.predictive),
                format!("{:.1e}", r.error_predictive),
            ]);
        }
        t
    }

    /// The membrane table.
    pub fn membrane_table(&self) -> Table {
        let mut t = Table::new([
            "dt (s)",
            "exact",
            "baseline",
            "error",
            "paper's method",
            "error",
            "exact TOI",
            "error",
        ]);
        let through = |b: bool| if b { " **through**" } else { "" };
        for r in &self.membrane {
            t.row([
                format!("{}", r.dt),
                pos(&r.exact),
                format!("{}{}", pos(&r.penetration), through(r.penetration_tunnelled)),
                format!("{:.6}", r.error_penetration),
                format!(
                    "{}{}",
                    pos(&r.predictive_paper),
                    through(r.predictive_paper_tunnelled)
                ),
                format!("{:.1e}", r.error_predictive_paper),
                format!("{}{}", pos(&r.predictive), through(r.predictive_tunnelled)),
                format!("{:.1e}", r.error_predictive),
            ]);
        }
        t
    }

    /// CSV of the solid table, one row per time step, full precision.
    pub fn to_csv(&self) -> String {
        let mut t = Table::new([
            "dt",
            "exact_x",
            "exact_y",
            "exact_z",
            "penetration_x",
            "penetration_y",
            "penetration_z",
            "predictive_paper_x",
            "predictive_paper_y",
            "predictive_paper_z",
            "predictive_x",
            "predictive_y",
            "predictive_z",
            "error_penetration",
            "error_predictive_paper",
            "error_predictive",
            "paper_error_baseline",
            "paper_error_predictive",
        ]);
        for r in &self.rows {
            let mut cells = vec![format!("{:?}", r.dt)];
            for p in [&r.exact, &r.penetration, &r.predictive_paper, &r.predictive] {
                cells.extend(p.iter().map(|c| format!("{c:?}")));
            }
            for e in [
                r.error_penetration,
                r.error_predictive_paper,
                r.error_predictive,
                r.paper_error_baseline,
                r.paper_error_predictive,
            ] {
                cells.push(format!("{e:?}"));
            }
            t.row(cells);
        }
        t.to_csv()
    }

    /// Both tables as Markdown with the setup stated.
    pub fn to_markdown(&self) -> String {
        let s = &self.setup;
        let d = &s.domain;
        let mut out = format!(
            "Setup: the plane y = {} (normal +y, solid below) sampled on a grid of cell size {} m over \
             [{}, {}] x [{}, {}] x [{}, {}]; a particle at ({}, {}, {}) with velocity ({}, {}, {}) m/s, \
             one step of dt, restitution {}, friction {}. Baseline contact offset {} m; predictive \
             thickness {} m.\n\n",
            s.surface_y,
            s.cell_size,
            d.min.x,
            d.max.x,
            d.min.y,
            d.max.y,
            d.min.z,
            d.max.z,
            s.position[0],
            s.position[1],
            s.position[2],
            s.velocity[0],
            s.velocity[1],
            s.velocity[2],
            s.restitution,
            s.friction,
            s.baseline_threshold,
            s.predictive_thickness,
        );
        out += "### Table 1: solid surface\n\n";
        out += &self.solid_table().to_markdown();
        out += &format!(
            "\n### The same surface as a zero-thickness membrane (unsigned field, thickness {} m)\n\n",
            s.membrane_thickness
        );
        out += &self.membrane_table().to_markdown();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_answer_matches_the_papers_column_a() {
        let p = Point::new(-4.0, 4.1, 0.0);
        let v = Vector::new(5.0, -5.0, 0.0);
        let a = [
            (-2.0, 5.9),
            (-2.5, 5.4),
            (-3.5, 4.4),
            (-3.75, 4.15),
            (-3.85, 4.05),
            (-3.95, 4.05),
        ];
        for (dt, (x, y)) in TIME_STEPS.iter().zip(a) {
            let e = reflect_once(p, v, *dt, 4.0);
            assert!(
                (e.x - x).abs() < 1e-12 && (e.y - y).abs() < 1e-12,
                "dt {dt}: {e:?}"
            );
        }
    }

    #[test]
    fn targets_hold() {
        let t = run(&Setup::default()).unwrap();
        for r in &t.rows {
            assert!(r.error_predictive <= 1e-9, "{r:?}");
            if r.dt >= 0.03 {
                assert!(r.baseline_deviation_percent <= 3.0, "{r:?}");
            }
        }
        for m in &t.membrane {
            assert!(!m.predictive_tunnelled && !m.predictive_paper_tunnelled, "{m:?}");
            assert!(m.error_predictive <= 1e-9, "{m:?}");
        }
        assert!(
            t.membrane.iter().filter(|m| m.penetration_tunnelled).count() >= 4,
            "the baseline leaks"
        );
        assert!(t.to_markdown().contains("**through**"));
        assert_eq!(t.to_csv().lines().count(), 7);
    }
}
