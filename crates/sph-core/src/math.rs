//! Scalar, point and vector aliases, and the axis-aligned box of a simulation domain.

pub use nalgebra as na;

/// The scalar type of every coordinate, time and density (f64).
pub type Real = f64;
/// A position in world coordinates, metres.
pub type Point = na::Point3<Real>;
/// A vector in world coordinates (a velocity in m/s, a displacement in metres, a normal).
pub type Vector = na::Vector3<Real>;

/// An axis-aligned box in world coordinates, metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bounds {
    /// Lowest corner.
    pub min: Point,
    /// Highest corner.
    pub max: Point,
}

impl Bounds {
    /// A box from two corners; the corners are sorted per axis.
    pub fn new(a: Point, b: Point) -> Self {
        Self {
            min: a.inf(&b),
            max: a.sup(&b),
        }
    }

    /// Whether `p` lies in the closed box.
    #[inline]
    pub fn contains(&self, p: &Point) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// Edge lengths, metres.
    pub fn extent(&self) -> Vector {
        self.max - self.min
    }

    /// Whether every corner coordinate is finite and the box has positive volume.
    pub fn is_valid(&self) -> bool {
        self.min.iter().chain(self.max.iter()).all(|c| c.is_finite())
            && (0..3).all(|k| self.max[k] > self.min[k])
    }
}
