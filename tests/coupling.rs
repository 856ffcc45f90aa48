//! Two-way coupling through the scene API: bodies the fluid pushes, and the momentum
//! that fluid and bodies exchange.

use std::path::Path;

use fluid_walls::SdfWalls;
use rstest::rstest;
use scene::LoadedScene;
use sdf_grid::math::{Real, Vector};
use sph_core::Simulation;

/// A scene in the open (no gravity, no static walls): a blob of water at 1 m/s strikes
/// a free body of the given shape, off its centre so that both spin.
fn blob_on_free_body(solver: &str, body: &str, dt: Real) -> String {
    format!(
        r#"{{
  "solver": {solver},
  "spacing": 0.02,
  "gravity": [0, 0, 0],
  "time_step": {{"fixed": {dt}}},
  "duration": 1.0,
  "collision": "predictive",
  "domain": {{"min": [-2.5, -2.5, -2.5], "max": [2.5, 2.5, 2.5]}},
  "fluid": [{{"min": [-0.42, -0.02, -0.1], "max": [-0.22, 0.18, 0.1], "velocity": [1.0, 0, 0]}}],
  "bodies": [{body}]
}}"#
    )
}

const SPHERE: &str = r#"{"name": "ball", "shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.1},
  "cell_size": 0.01, "restitution": 0.5, "friction": 0.3, "dynamic": {"density": 700}}"#;

const BOX: &str = r#"{"name": "crate", "shape": {"kind": "box", "min": [-0.08, -0.12, -0.1], "max": [0.08, 0.06, 0.1]},
  "cell_size": 0.01, "restitution": 0.0, "friction": 0.5, "dynamic": {"mass": 2.5, "angular_velocity": [0, 0, 1]}}"#;

/// The fluid's and the bodies' total linear momentum (kg m/s) and angular momentum about
/// the origin (kg m²/s), loads gathered for the next step included.
fn momentum(sim: &Simulation) -> (Vector, Vector) {
    let m = sim.config().fluid.mass();
    let fluid = sim.fluid();
    let mut p = Vector::zeros();
    let mut l = Vector::zeros();
    for (x, v) in fluid.positions.iter().zip(&fluid.velocities) {
        p += v * m;
        l += x.coords.cross(&(v * m));
    }
    let walls = sim
        .boundary()
        .as_any()
        .downcast_ref::<SdfWalls>()
        .expect("a scene's walls");
    for b in walls.bodies().flatten() {
        let c = b.position().coords;
        let pending = b.loads();
        p += b.linear_momentum() + pending.impulse;
        l += c.cross(&(b.linear_momentum() + pending.impulse))
            + b.angular_momentum()
            + pending.angular_impulse;
    }
    (p, l)
}

// The solvers without their velocity smoothing: XSPH's weights `1/ρ_j` and the Laplacian
// viscosity's pull along `v_j - v_i` are not pairwise central, so they alone move the
// fluid's own momentum and angular momentum where its velocities differ.
const DFSPH: &str = r#"{"name": "dfsph", "xsph": 0}"#;
const WCSPH: &str = r#"{"name": "wcsph", "viscosity": 0}"#;
const MULLER: &str = r#"{"name": "muller2003", "viscosity": 0}"#;

/// Momentum and angular momentum of fluid and body stay what they were to rounding while
/// the blob splashes on the body, whatever the solver: the wall pressure's reaction and
/// the collision impulses go back to the body whole.
#[rstest]
#[case::dfsph_sphere(DFSPH, SPHERE, 0.004)]
#[case::dfsph_box(DFSPH, BOX, 0.004)]
#[case::wcsph_box(WCSPH, BOX, 0.001)]
#[case::muller_sphere(MULLER, SPHERE, 0.001)]
fn a_blob_striking_a_free_body_keeps_the_momentum(
    #[case] solver: &str,
    #[case] body: &str,
    #[case] dt: Real,
) {
    let text = blob_on_free_body(solver, body, dt);
    let scene = LoadedScene::from_text(text, Path::new("blob.json"), Path::new(".")).unwrap();
    let mut sim = scene.build().unwrap();
    sim.prepare().unwrap();
    let (p0, l0) = momentum(&sim);
    let particles = sim.fluid().len();
    let scale_p = p0.norm();
    // The angular scale: the blob's momentum at the reach of the scene.
    let scale_l = scale_p * 0.5;
    let mut worst: (Real, Real) = (0.0, 0.0);
    let mut body_moved = 0.0;
    while sim.time() < 1.0 - 1e-9 {
        sim.step().unwrap();
        let (p, l) = momentum(&sim);
        worst.0 = worst.0.max((p - p0).norm() / scale_p);
        worst.1 = worst.1.max((l - l0).norm() / scale_l);
        let walls = sim.boundary().as_any().downcast_ref::<SdfWalls>().unwrap();
        let b = walls.bodies().flatten().next().unwrap();
        body_moved = b.linear_momentum().norm() / scale_p;
    }
    // Particles that leave the domain take their momentum with them.
    assert_eq!(sim.fluid().len(), particles, "particles left the domain");
    assert!(
        worst.0 < 1e-9,
        "linear momentum drifted by {:e} of the blob's",
        worst.0
    );
    assert!(
        worst.1 < 1e-9,
        "angular momentum drifted by {:e} of its scale",
        worst.1
    );
    // The test means something only if the blob gave the body a real push.
    assert!(
        body_moved > 0.05,
        "the body took only {body_moved} of the blob's momentum"
    );
}

/// A scene in a tank with the given bodies after the tank, for the faults below.
fn tank_with(bodies: &str) -> String {
    format!(
        r#"{{
  "solver": {{"name": "dfsph"}},
  "spacing": 0.02,
  "time_step": {{"fixed": 0.005}},
  "duration": 0.1,
  "domain": {{"min": [-0.05, -0.05, -0.05], "max": [0.65, 0.65, 0.65]}},
  "fluid": [{{"min": [0.02, 0.02, 0.02], "max": [0.58, 0.3, 0.58]}}],
  "bodies": [
    {{"name": "tank", "shape": {{"kind": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.6]}}, "invert": true,
     "cell_size": 0.02}},
{bodies}
  ]
}}"#
    )
}

fn scene_error(text: String) -> String {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    match LoadedScene::from_text(text, Path::new("scene.json"), &base) {
        Ok(_) => panic!("the scene was accepted"),
        Err(e) => e.to_string(),
    }
}

const CRATE: &str = r#"    {"name": "crate", "shape": {"kind": "box", "min": [0.2, 0.25, 0.2], "max": [0.4, 0.35, 0.4]},
     "cell_size": 0.01,"#;

/// Each fault of a dynamic body is refused at its line, naming its field and what is
/// wrong.
#[rstest]
#[case::neither(format!("{CRATE}\n     \"dynamic\": {{}}}}"), 13, "bodies[1].dynamic", "exactly one")]
#[case::both(format!("{CRATE}\n     \"dynamic\": {{\"density\": 500, \"mass\": 2}}}}"), 13, "bodies[1].dynamic", "2 given")]
#[case::zero_mass(format!("{CRATE}\n     \"dynamic\": {{\"mass\": 0}}}}"), 13, "bodies[1].dynamic.mass", "")]
#[case::negative_density(format!("{CRATE}\n     \"dynamic\": {{\"density\": -5}}}}"), 13, "bodies[1].dynamic.density", "")]
#[case::nan_velocity(format!("{CRATE}\n     \"dynamic\": {{\"mass\": 1, \"linear_velocity\": [0, NaN, 0]}}}}"), 13, "bodies[1].dynamic.linear_velocity[1]", "")]
#[case::areal_solid(format!("{CRATE}\n     \"dynamic\": {{\"areal_density\": 5}}}}"), 13, "bodies[1].dynamic.areal_density", "for shells")]
#[case::shell_density(
    r#"    {"name": "cup", "shape": {"kind": "mesh", "path": "cup.obj"}, "shell": true, "thickness": 0.004,
     "cell_size": 0.004, "dynamic": {"density": 800}}"#.to_string(),
    12, "bodies[1].dynamic.density", "no volume")]
#[case::open_mesh_solid(
    r#"    {"name": "cup", "shape": {"kind": "mesh", "path": "cup.obj"},
     "cell_size": 0.004, "dynamic": {"density": 800}}"#.to_string(),
    11, "bodies[1].shell", "the mesh is open")]
#[case::with_motion(format!("{CRATE}\n     \"dynamic\": {{\"mass\": 1}}, \"motion\": {{\"constant\": {{}}}}}}"), 13, "bodies[1].dynamic", "not both")]
#[case::too_light(format!("{CRATE}\n     \"dynamic\": {{\"density\": 5}}}}"), 13, "bodies[1].dynamic", "too light: its mean density over the fluid's rest density is 5.000e-3, below the 1e-2")]
#[case::two_dynamic(
    format!("{CRATE}\n     \"dynamic\": {{\"mass\": 1}}}},\n    {{\"name\": \"ball\", \"shape\": {{\"kind\": \"sphere\", \"center\": [0.3, 0.5, 0.3], \"radius\": 0.05}},\n     \"cell_size\": 0.01, \"dynamic\": {{\"mass\": 1}}}}"),
    15, "bodies[2].dynamic", "at most one dynamic body")]
#[case::overlapping(
    format!("{CRATE}\n     \"dynamic\": {{\"mass\": 1}}}},\n    {{\"name\": \"post\", \"shape\": {{\"kind\": \"sphere\", \"center\": [0.3, 0.35, 0.3], \"radius\": 0.05}},\n     \"cell_size\": 0.01}}"),
    11, "bodies[1].shape", "starts overlapping body `post`")]
fn a_bad_dynamic_body_is_refused_at_its_line(
    #[case] bodies: String,
    #[case] line: usize,
    #[case] field: &str,
    #[case] words: &str,
) {
    let m = scene_error(tank_with(&bodies));
    assert!(m.starts_with(&format!("scene.json:{line}:")), "{m}");
    assert!(m.contains(field) && m.contains(words), "{m}");
}

/// A dynamic body placed in the fluid displaces it: the particles where it stands are
/// left out and counted, none is pushed out into a pile.
#[test]
fn a_body_placed_in_the_fluid_displaces_it() {
    let text = tank_with(&format!("{CRATE}\n     \"dynamic\": {{\"density\": 500}}}}"));
    let scene = LoadedScene::from_text(text, Path::new("scene.json"), Path::new(".")).unwrap();
    let removed = scene.removed_in_bodies().unwrap();
    let mut sim = scene.build().unwrap();
    // The crate's 0.2 × 0.05 × 0.2 m below the surface at 0.3 m, and a particle radius
    // about it: 0.22 × 0.07 × 0.22 m at 0.02 m spacing, about 11 × 3.5 × 11 particles.
    assert!((350..=600).contains(&removed), "{removed} removed");
    let tank_only = LoadedScene::from_text(
        tank_with("").replace("},\n\n  ]", "}\n  ]"),
        Path::new("s.json"),
        Path::new("."),
    )
    .unwrap()
    .build()
    .unwrap();
    assert_eq!(sim.fluid().len() as u64 + removed, tank_only.fluid().len() as u64);
    assert_eq!(sim.prepare().unwrap(), 0, "no particle needed projecting out");
}

/// A block of water let go in the corner of a tank beside a free crate, with a nozzle
/// pouring in from above: the run's momentum budget in `summary.json`.
fn dam_break_on_a_crate(solver: &str) -> String {
    format!(
        r#"{{
  "solver": {solver},
  "spacing": 0.025,
  "time_step": {{"fixed": 0.004}},
  "duration": 0.3,
  "collision": "predictive",
  "domain": {{"min": [-0.05, -0.05, -0.05], "max": [0.65, 0.65, 0.45]}},
  "fluid": [{{"min": [0.0, 0.0, 0.0], "max": [0.2, 0.3, 0.4]}}],
  "emitters": [{{"center": [0.3, 0.5, 0.2], "direction": [0.3, -1, 0], "radius": 0.04, "speed": 1.5, "stop": 0.1}}],
  "bodies": [
    {{"name": "tank", "shape": {{"kind": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.4]}}, "invert": true,
     "cell_size": 0.02, "restitution": 0.0}},
    {{"name": "crate", "shape": {{"kind": "box", "min": [0.35, 0.0, 0.12], "max": [0.47, 0.08, 0.28]}},
     "cell_size": 0.01, "restitution": 0.0, "friction": 0.3, "dynamic": {{"density": 600}}}}
  ],
  "output": {{"frame_rate": 10, "formats": [], "checkpoint": false}}
}}"#
    )
}

/// The run of [`dam_break_on_a_crate`] with `solver`, in a scratch directory: its summary
/// and how far the crate's centre of mass moved along x (m).
fn run_dam_break_on_a_crate(solver: &str, name: &str) -> (scene::run::Summary, Real) {
    let dir = std::env::temp_dir().join(format!("thinwall-coupling-{}-{name}", std::process::id()));
    let scene = LoadedScene::from_text(
        dam_break_on_a_crate(solver),
        Path::new("dam.json"),
        Path::new("."),
    )
    .unwrap();
    let options = scene::run::RunOptions { overwrite: true };
    let summary = scene::run::run(&scene, &dir, options, &mut |_| scene::run::Flow::Continue).unwrap();
    let poses = scene::readback::read_poses(&scene::readback::poses_file(&dir)).unwrap();
    let x = |p: &scene::run::BodyPose| p.center_of_mass.expect("a dynamic body's centre of mass")[0];
    let moved = x(poses.last().unwrap()) - x(&poses[0]);
    std::fs::remove_dir_all(&dir).unwrap();
    (summary, moved)
}

/// With the solver's forces between particles pairwise equal and opposite, everything
/// that changes the total momentum is in the budget: gravity, the tank's walls and the
/// nozzle; it closes to rounding. XSPH's smoothing is not pairwise equal and opposite,
/// and the budget shows it.
#[rstest]
#[case::without_smoothing(DFSPH, 0.0, 1e-12)]
#[case::with_xsph(r#"{"name": "dfsph", "xsph": 0.05}"#, 1e-4, 1.0)]
fn a_dam_break_carrying_a_crate_closes_its_momentum_budget(
    #[case] solver: &str,
    #[case] at_least: Real,
    #[case] below: Real,
) {
    let (summary, moved) = run_dam_break_on_a_crate(solver, &format!("budget-{at_least}"));
    assert_eq!(summary.status, "completed");
    assert_eq!(summary.leaked_total, 0);
    let b = summary.momentum.expect("a run with a dynamic body has a budget");
    let v = Vector::from;
    assert!(summary.emitted > 0 && v(b.emitted).norm() > 0.0, "{b:?}");
    // The tank holds the weight up and stops the surge: its impulse is large.
    assert!(b.walls[1] > 0.5 * -b.gravity[1] && b.walls[0] > 1.0, "{b:?}");
    assert!(
        (at_least..below).contains(&b.relative_residual),
        "relative residual {} not in [{at_least}, {below}): {b:?}",
        b.relative_residual
    );
    assert!(moved > 0.005, "the crate moved {moved} m");
}

/// A light box let go on the water of a small tank: the coupling is explicit (the body
/// steps under the load of the fluid's last step), so a body far lighter than the water
/// it meets is where an added-mass instability would show. `allow_light` lets the boxes
/// below [`scene::dynamic::MIN_DENSITY_RATIO`] run, to show where the limit comes from.
fn light_box(density: Real) -> String {
    format!(
        r#"{{
  "solver": {{"name": "dfsph"}},
  "spacing": 0.02,
  "time_step": {{"fixed": 0.004}},
  "duration": 1.5,
  "collision": "predictive",
  "domain": {{"min": [-0.05, -0.05, -0.05], "max": [0.45, 0.4, 0.45]}},
  "fluid": [{{"min": [0, 0, 0], "max": [0.4, 0.12, 0.4]}}],
  "bodies": [
    {{"name": "tank", "shape": {{"kind": "box", "min": [0, 0, 0], "max": [0.4, 0.35, 0.4]}}, "invert": true,
     "cell_size": 0.02, "restitution": 0.0}},
    {{"name": "box", "shape": {{"kind": "box", "min": [0.14, 0.13, 0.14], "max": [0.26, 0.19, 0.26]}},
     "cell_size": 0.01, "restitution": 0.0, "dynamic": {{"density": {density}, "allow_light": true}}}}
  ]
}}"#
    )
}

/// Down to a few ten-thousandths of the water's density the box floats on the surface and
/// nothing blows up at the scene's step: so light a body rides the fluid's surface, no
/// faster than the fluid about it, and its height settles. Between those, and below, an
/// added-mass instability throws it off (see the next test).
#[rstest]
#[case::one_tenth(100.0)]
#[case::one_fiftieth(20.0)]
#[case::one_thousandth(1.0)]
#[case::three_ten_thousandths(0.3)]
fn a_body_far_lighter_than_the_water_floats_stably(#[case] density: Real) {
    let scene = LoadedScene::from_text(light_box(density), Path::new("light.json"), Path::new(".")).unwrap();
    let mut sim = scene.build().unwrap();
    sim.prepare().unwrap();
    // Per step: the body's height, the fastest speed of a point of it (its corners are
    // 0.085 m from its centre) and the fluid's fastest particle.
    let mut track: Vec<(Real, Real, Real)> = Vec::new();
    while sim.time() < 1.5 - 1e-9 {
        sim.step().unwrap();
        let walls = sim.boundary().as_any().downcast_ref::<SdfWalls>().unwrap();
        let b = walls.bodies().flatten().next().unwrap();
        let body = b.linear_velocity().norm() + b.angular_velocity().norm() * 0.085;
        let fluid = sim
            .fluid()
            .velocities
            .iter()
            .map(|v| v.norm())
            .fold(0.0, Real::max);
        track.push((b.position().y, body, fluid));
    }
    // The last half second: on the surface (0.12 m; the centre half the box's 0.06 m and
    // a standoff of at most a spacing above it), its height nearly still.
    let rest = &track[track.len() - 125..];
    let (lo, hi) = rest
        .iter()
        .fold((Real::MAX, Real::MIN), |(lo, hi), t| (lo.min(t.0), hi.max(t.0)));
    assert!(
        lo > 0.12 && hi < 0.12 + 0.03 + 0.02,
        "the box's centre wanders from {lo} to {hi} m"
    );
    assert!(hi - lo < 0.005, "it still bobs by {} m", hi - lo);
    let (body, fluid) = rest
        .iter()
        .fold((0.0, 0.0), |(b, f): (Real, Real), t| (b.max(t.1), f.max(t.2)));
    assert!(
        body < fluid,
        "a point of the body moves at {body} m/s, faster than any particle ({fluid} m/s)"
    );
}

/// Half a thousandth and a ten-thousandth of the water's density: the explicit coupling
/// fails, the first by blowing up, the second by throwing the box out of the water. These
/// are why a scene refuses bodies below [`scene::dynamic::MIN_DENSITY_RATIO`] (ten times
/// the first failure) unless asked to run them.
#[rstest]
#[case::half_a_thousandth(0.5)]
#[case::one_ten_thousandth(0.1)]
fn a_body_lighter_still_meets_the_added_mass_instability(#[case] density: Real) {
    let scene = LoadedScene::from_text(light_box(density), Path::new("light.json"), Path::new(".")).unwrap();
    let mut sim = scene.build().unwrap();
    sim.prepare().unwrap();
    let mut highest: Real = 0.0;
    while sim.time() < 1.5 - 1e-9 {
        if sim.step().is_err() {
            return;
        }
        let walls = sim.boundary().as_any().downcast_ref::<SdfWalls>().unwrap();
        highest = highest.max(walls.bodies().flatten().next().unwrap().position().y);
    }
    // Floating, its centre stays below 0.17 m (see the test above).
    assert!(
        highest > 0.25,
        "the box stayed on the water (centre at most {highest} m)"
    );
}
