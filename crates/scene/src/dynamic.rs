//! A body's `dynamic` key: a body that the fluid pushes, with its mass given by a density
//! or a total, and the rigid body built from its true geometry.
//!
//! The mass properties come from the geometry the grid was generated from: a closed mesh
//! by the divergence theorem, an analytic shape in closed form, a shell (an open mesh, a
//! cup's wall) from its area. A shell has no volume, so it takes `mass` or
//! `areal_density`, never `density`.

use collide_core::Pose;
use rigid::RigidBody;
use sdf_grid::math::Real;
use sdf_grid::{Geometry, RigidMass, Side, Surface, mass};

use sdf_grid::math::{Aabb, Point};
use sph_core::Bounds;

use crate::body::{BodyDesc, LoadedBody, Positive, Vec3};
use crate::error::{Result, SceneError};
use crate::locate::located;
use crate::spec::LoadedScene;

/// The `dynamic` key of a body: one of `density`, `mass` or (for a shell)
/// `areal_density`, and the velocities at the start.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicDesc {
    /// Density of a solid, kg/m³.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<Positive>,
    /// Total mass, kg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<Positive>,
    /// Mass per area of a shell, kg/m².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub areal_density: Option<Positive>,
    /// Velocity of the centre of mass at the start, m/s (world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_velocity: Option<Vec3>,
    /// Angular velocity at the start, axis times rad/s (world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angular_velocity: Option<Vec3>,
    /// Runs a body lighter than [`MIN_DENSITY_RATIO`] of the fluid it displaces instead of
    /// refusing it, for studying the instability such a body meets.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_light: bool,
}

/// A fault of a `dynamic` key: the field below `dynamic` and what is wrong.
pub(crate) type DynamicFault = (String, String);

fn fault(field: &str, message: impl Into<String>) -> DynamicFault {
    let field = if field.is_empty() {
        "dynamic".to_string()
    } else {
        format!("dynamic.{field}")
    };
    (field, message.into())
}

/// The thickness a shell's mass is spread over when the body gives none, as a fraction
/// of its cell size: it sets only the plate's own moment through its thickness, which is
/// negligible at any thickness a grid can hold.
const NOMINAL_SHELL_THICKNESS: Real = 1e-3;

impl DynamicDesc {
    /// The body's mass properties (body frame: the frame its geometry was generated in).
    ///
    /// # Errors
    /// The field and the fault: none or several of `density`, `mass` and
    /// `areal_density`; `density` for a shell or `areal_density` for a solid; a
    /// container or an unbounded shape, which have no finite mass; a geometry whose mass
    /// cannot be computed (an open mesh not marked as a shell).
    pub(crate) fn rigid_mass(&self, body: &BodyDesc, geometry: &Geometry) -> Result<RigidMass, DynamicFault> {
        let given = [
            self.density.is_some(),
            self.mass.is_some(),
            self.areal_density.is_some(),
        ]
        .iter()
        .filter(|g| **g)
        .count();
        if given != 1 {
            return Err(fault(
                "",
                format!(
                    "give exactly one of \"density\" (kg/m³), \"mass\" (kg) or, for a shell, \
                     \"areal_density\" (kg/m²); {given} given"
                ),
            ));
        }
        let properties = match (geometry.side(), geometry.surface()) {
            (Side::Inverted, _) => {
                return Err(fault(
                    "",
                    "a container (\"invert\": true) is solid out to infinity and has no finite mass",
                ));
            }
            (Side::Shell, Surface::Mesh(mesh)) => {
                if self.density.is_some() {
                    return Err(fault(
                        "density",
                        "a shell has no volume to fill: give its \"mass\" (kg) or \"areal_density\" (kg/m²)",
                    ));
                }
                // The contact distance on both sides is the wall's thickness.
                let t = if body.thickness.0 > 0.0 {
                    2.0 * body.thickness.0
                } else {
                    NOMINAL_SHELL_THICKNESS * body.cell_size.0
                };
                let unit = mass::shell_from_mesh(mesh, t).map_err(|e| fault("", e.to_string()))?;
                return match (self.mass, self.areal_density) {
                    (Some(m), _) => unit.with_mass(m.0),
                    (None, Some(a)) => unit.with_density(a.0 / t),
                    (None, None) => unreachable!("one of the three is given"),
                }
                .map_err(|e| fault("", e.to_string()));
            }
            (Side::Shell, Surface::Shape(_)) => {
                return Err(fault(
                    "",
                    "a dynamic shell must be a mesh (its mass is spread over its triangles)",
                ));
            }
            (Side::Solid, Surface::Mesh(mesh)) => {
                mass::solid_from_mesh(mesh).map_err(|e| fault("", format!("{e}; an open mesh is a shell")))?
            }
            (Side::Solid, Surface::Shape(shape)) => {
                mass::solid_from_shape(shape).map_err(|e| fault("", e.to_string()))?
            }
        };
        if self.areal_density.is_some() {
            return Err(fault(
                "areal_density",
                "a solid's mass is a \"density\" (kg/m³) or a \"mass\" (kg); areal density is for shells",
            ));
        }
        match (self.density, self.mass) {
            (Some(d), _) => properties.with_density(d.0),
            (None, Some(m)) => properties.with_mass(m.0),
            (None, None) => unreachable!("one of the three is given"),
        }
        .map_err(|e| fault("", e.to_string()))
    }

    /// The rigid body at its generated pose (the world frame at time 0) with the start
    /// velocities.
    ///
    /// # Errors
    /// As [`DynamicDesc::rigid_mass`], and an inertia the rigid body refuses.
    pub(crate) fn rigid_body(&self, body: &BodyDesc, geometry: &Geometry) -> Result<RigidBody, DynamicFault> {
        let mass = self.rigid_mass(body, geometry)?;
        let zero = Vec3([0.0; 3]);
        RigidBody::new(mass, Pose::identity())
            .and_then(|b| {
                b.with_velocity(
                    self.linear_velocity.unwrap_or(zero).vector(),
                    self.angular_velocity.unwrap_or(zero).vector(),
                )
            })
            .map_err(|e| fault("", e.to_string()))
    }
}

impl LoadedScene {
    /// The particles of a fluid block over `bounds` that lie outside every dynamic body
    /// (at least a particle radius from its surface), and how many were left out: a
    /// dynamic body placed in the fluid displaces it, rather than starting with the fluid
    /// inside it to be pushed out in a pile.
    pub(crate) fn block_outside_dynamic(&self, bounds: &Bounds) -> sph_core::Result<(Vec<Point>, usize)> {
        let spacing = self.scene.spacing.0;
        let limit = self.scene.max_particles.unwrap_or(u64::MAX);
        let mut points = sph_core::block(bounds, spacing, limit)?;
        let before = points.len();
        for b in self.bodies.iter().filter(|b| b.is_dynamic()) {
            let gb = b.grid.spec().bounds();
            let clear = b.desc.thickness.0 + 0.5 * spacing;
            points.retain(|p| !aabb_contains(&gb, p) || b.grid.distance(p) >= clear);
        }
        let removed = before - points.len();
        Ok((points, removed))
    }

    /// How many particles of the fluid blocks the dynamic bodies displace at the start
    /// (see [`LoadedScene::build`]); 0 without dynamic bodies.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the block, as [`LoadedScene::build`].
    pub fn removed_in_bodies(&self) -> Result<u64> {
        if !self.bodies.iter().any(LoadedBody::is_dynamic) {
            return Ok(0);
        }
        let mut removed = 0;
        for (k, b) in self.scene.fluid.iter().enumerate() {
            let (_, r) = self
                .block_outside_dynamic(&Bounds::new(b.min.point(), b.max.point()))
                .map_err(|e| located(&self.text, &self.source, &format!("fluid[{k}]"), e.to_string()))?;
            removed += r as u64;
        }
        Ok(removed)
    }
}

/// The lightest dynamic body a scene takes, as its mass over that of the fluid it
/// displaces. The coupling is explicit (a body steps under the fluid's load of the step
/// just taken), and a body much lighter than the fluid it moves meets the added-mass
/// instability: measured at 0.02 m spacing and 4 ms steps, boxes of 1e-3 and 3e-4 of the
/// water's density float, one of 5e-4 blows up and one of 1e-4 is thrown out of the
/// water (`tests/coupling.rs`, with `allow_light`); the limit keeps ten times the first
/// failure.
pub const MIN_DENSITY_RATIO: Real = 1e-2;

impl DynamicDesc {
    /// The body's mass over the mass of fluid of `rest_density` (kg/m³) in its volume, or,
    /// for a shell, in a layer one `spacing` (m) thick over its area: the fluid stands off
    /// a thin shell by about half a spacing on each side.
    fn density_ratio(
        &self,
        geometry: &Geometry,
        rest_density: Real,
        spacing: Real,
    ) -> Result<Real, DynamicFault> {
        let volume = match (geometry.side(), geometry.surface()) {
            (Side::Shell, Surface::Mesh(mesh)) => {
                // At unit thickness the shell's volume is its area.
                mass::shell_from_mesh(mesh, 1.0)
                    .map_err(|e| fault("", e.to_string()))?
                    .volume
                    * spacing
            }
            (_, Surface::Mesh(mesh)) => {
                mass::solid_from_mesh(mesh)
                    .map_err(|e| fault("", e.to_string()))?
                    .volume
            }
            (_, Surface::Shape(shape)) => {
                mass::solid_from_shape(shape)
                    .map_err(|e| fault("", e.to_string()))?
                    .volume
            }
        };
        // The mass as given; the body's other checks passed when it was loaded.
        let m = match (self.density, self.mass, self.areal_density) {
            (Some(d), _, _) => d.0 * volume,
            (None, Some(m), _) => m.0,
            (None, None, Some(a)) => a.0 * volume / spacing,
            (None, None, None) => unreachable!("a loaded dynamic body gives one of the three"),
        };
        Ok(m / (rest_density * volume))
    }
}

fn aabb_contains(b: &Aabb, p: &Point) -> bool {
    (0..3).all(|a| p[a] >= b.min[a] && p[a] <= b.max[a])
}

/// Refuses what dynamic bodies cannot do yet: meet another dynamic body or a body on a
/// prescribed motion (their contact is not resolved, so they would pass through each
/// other), or start overlapping another body (they would be flung apart).
pub(crate) fn check_dynamic(
    bodies: &[LoadedBody],
    names: &[String],
    fluid: (Real, Real),
    fault: &impl Fn(&str, String) -> SceneError,
) -> Result<()> {
    let dynamic: Vec<usize> = (0..bodies.len()).filter(|&k| bodies[k].is_dynamic()).collect();
    let Some(&first) = dynamic.first() else {
        return Ok(());
    };
    let (rest_density, spacing) = fluid;
    for &k in &dynamic {
        let b = &bodies[k];
        let desc = b.desc.dynamic.as_ref().expect("a dynamic body's description");
        if desc.allow_light {
            continue;
        }
        let ratio = desc
            .density_ratio(&b.geometry, rest_density, spacing)
            .map_err(|(field, message)| fault(&format!("bodies[{k}].{field}"), message))?;
        if ratio < MIN_DENSITY_RATIO {
            let what = if b.geometry.side() == Side::Shell {
                "its areal density over the fluid's rest density times the spacing"
            } else {
                "its mean density over the fluid's rest density"
            };
            return Err(fault(
                &format!("bodies[{k}].dynamic"),
                format!(
                    "dynamic body `{}` is too light: {what} is {ratio:.3e}, below the {MIN_DENSITY_RATIO:e} \
                     that the explicit coupling keeps stable (lighter bodies meet the added-mass instability; \
                     \"allow_light\": true runs it anyway)",
                    names[k]
                ),
            ));
        }
    }
    if let Some(&second) = dynamic.get(1) {
        return Err(fault(
            &format!("bodies[{second}].dynamic"),
            format!(
                "a scene holds at most one dynamic body: contact between dynamic bodies `{}` and `{}` \
                 is not resolved, and they would pass through each other",
                names[first], names[second]
            ),
        ));
    }
    if let Some(moving) = (0..bodies.len()).find(|&k| bodies[k].desc.motion.is_some()) {
        return Err(fault(
            &format!("bodies[{first}].dynamic"),
            format!(
                "dynamic body `{}` meets still bodies only, and `{}` moves by its \"motion\": \
                 their contact is not resolved",
                names[first], names[moving]
            ),
        ));
    }
    // Where the dynamic body is (its grid's nodes inside it), no other body may be.
    let d = &bodies[first];
    let spec = d.grid.spec();
    let [nx, ny, nz] = spec.dims();
    for (k, other) in bodies.iter().enumerate().filter(|(k, _)| *k != first) {
        let gb = other.grid.spec().bounds();
        for (i, j, l) in (0..nz).flat_map(|l| (0..ny).flat_map(move |j| (0..nx).map(move |i| (i, j, l)))) {
            if d.grid.node_value(i, j, l) >= d.desc.thickness.0 {
                continue;
            }
            let x = spec.node_position(i, j, l);
            if aabb_contains(&gb, &x) && other.grid.distance(&x) < other.desc.thickness.0 {
                return Err(fault(
                    &format!("bodies[{first}].shape"),
                    format!(
                        "dynamic body `{}` starts overlapping body `{}` (at [{:.4}, {:.4}, {:.4}] m); \
                         place it clear of every other body",
                        names[first], names[k], x.x, x.y, x.z
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The motion over the last step of each dynamic wall of `sim` (`None` for other walls),
/// for [`crate::leaks::LeakCounter::record_stepped`]: a dynamic body moves by no
/// trajectory, so each step is judged where the body went over it.
pub fn stepped_motions(sim: &sph_core::Simulation) -> Vec<Option<collide_core::StepMotion>> {
    sim.boundary()
        .as_any()
        .downcast_ref::<fluid_walls::SdfWalls>()
        .map(|w| w.last_step_motions().to_vec())
        .unwrap_or_default()
}
