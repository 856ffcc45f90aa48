//! Scalar and vector aliases, so precision is chosen in one place.

pub use nalgebra as na;

/// The scalar type of every distance, coordinate and time (f64).
pub type Real = f64;
/// A point in world coordinates, metres.
pub type Point = na::Point3<Real>;
/// A vector in world coordinates (displacement in metres, or a unit normal).
pub type Vector = na::Vector3<Real>;
/// A 3×3 matrix in world coordinates, such as an inertia tensor.
pub type Matrix3 = na::Matrix3<Real>;

/// An axis-aligned box in world coordinates, metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aabb {
    /// Lowest corner.
    pub min: Point,
    /// Highest corner.
    pub max: Point,
}

impl Aabb {
    /// A box from two corners; the corners are sorted per axis.
    pub fn new(a: Point, b: Point) -> Self {
        Self {
            min: a.inf(&b),
            max: a.sup(&b),
        }
    }

    /// The smallest box holding every point, or `None` for no points.
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a Point>) -> Option<Self> {
        let mut it = points.into_iter();
        let first = *it.next()?;
        Some(it.fold(
            Self {
                min: first,
                max: first,
            },
            |b, p| Self {
                min: b.min.inf(p),
                max: b.max.sup(p),
            },
        ))
    }

    /// The box grown by `margin` metres on every side.
    pub fn expanded(&self, margin: Real) -> Self {
        let m = Vector::repeat(margin);
        Self {
            min: self.min - m,
            max: self.max + m,
        }
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Self) -> Self {
        Self {
            min: self.min.inf(&other.min),
            max: self.max.sup(&other.max),
        }
    }

    /// Edge lengths, metres.
    pub fn extents(&self) -> Vector {
        self.max - self.min
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.min.iter().chain(self.max.iter()).all(|c| c.is_finite())
    }
}
