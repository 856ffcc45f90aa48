//! Rigid-body dynamics of one dynamic body: its state, the loads applied to it, and a
//! step that advances it and returns its motion over the step.
//!
//! A [`RigidBody`] holds its mass properties in the body frame (the frame its geometry
//! was generated in, as [`sdf_grid::mass`] gives them) and its state in the world frame:
//! the centre of mass's position (m), the orientation (a unit quaternion), the linear
//! momentum (kg m/s) and the angular momentum about the centre of mass (kg m²/s).
//! Velocities are derived from the momenta. Loads are gathered between steps
//! ([`RigidBody::apply_impulse_at`], [`RigidBody::apply_force_at`]) and consumed by
//! [`RigidBody::step`], a semi-implicit (symplectic) Euler step: momenta first, then the
//! pose with the new velocities, the orientation turned by the exact rotation of the
//! step's angular velocity.
//!
//! # Design
//!
//! The step returns a [`collide_core::StepMotion`], the screw motion about the centre of
//! mass that carries the body from its pose before the step to its pose after it. That
//! is the form in which the collision modes already resolve particles against a moving
//! body exactly, so a dynamic body reaches them as a kinematic one does, and this crate
//! knows nothing of particles, fluids or grids.
//!
//! Over a step the angular velocity is constant, which for a body with an anisotropic
//! inertia cannot hold the angular momentum constant as well. The angular momentum is
//! the stored state, so it changes only by applied loads; the step's angular velocity is
//! that of the new angular momentum at the step's midpoint orientation, which makes the
//! step symmetric in time, so that the energy of a torque-free tumble stays within a band
//! (a relative 1.2e-5 for a 0.1 × 0.2 × 0.3 m box at 3.7 rad/s and `dt` = 10 ms, 1.2e-7 at
//! 1 ms, over 10⁴ steps) where the angular velocity of the start orientation would pump
//! energy into it (a gain of 62% over the same 10⁴ steps of 10 ms). The numbers come from
//! `cargo test -p rigid torque_free -- --nocapture`.
//!
//! ```
//! use collide_core::Pose;
//! use rigid::RigidBody;
//! use sdf_grid::{Shape, mass, math::{Point, Vector}};
//!
//! // A 0.2 m cube of 500 kg/m³ (4 kg), its centre 1 m above the origin, pushed sideways
//! // at the middle of its top face.
//! let cube = Shape::Cuboid { min: Point::new(-0.1, 0.9, -0.1), max: Point::new(0.1, 1.1, 0.1) };
//! let mass = mass::solid_from_shape(&cube)?.with_density(500.0)?;
//! let mut body = RigidBody::new(mass, Pose::identity())?;
//! body.apply_impulse_at(Vector::new(0.4, 0.0, 0.0), Point::new(0.0, 1.1, 0.0))?;
//!
//! let (dt, gravity) = (1e-3, Vector::new(0.0, -9.81, 0.0));
//! for _ in 0..100 {
//!     let motion = body.step(dt, gravity)?;
//!     // The motion ends where the body now is.
//!     assert!((motion.pose_at(dt).translation - body.pose().translation).norm() < 1e-12);
//! }
//! // After 0.1 s: falling at g t, drifting at 0.1 m/s, and turning about -z.
//! assert!((body.linear_velocity() - Vector::new(0.1, -0.981, 0.0)).norm() < 1e-12);
//! assert!(body.angular_velocity().z < 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod body;
mod error;
mod step;
#[cfg(test)]
mod test_support;

pub use body::{Loads, RigidBody, STATE_LEN};
pub use error::{Result, RigidError};
