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

use crate::body::{BodyDesc, Positive, Vec3};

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
