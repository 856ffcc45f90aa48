//! The one error type of the crate: every refusal names its input and what is wrong.

use std::fmt;

/// Why a grid, a mesh or a cache could not be built or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SdfError {
    /// A cell size that is zero, negative or not finite.
    #[error("cell size must be a positive finite number of metres, got {0}")]
    InvalidCellSize(f64),
    /// A grid origin or a bound with NaN or infinity in it.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The offending value, printed.
        value: String,
    },
    /// A grid with fewer than two nodes along an axis.
    #[error("a grid needs at least 2 nodes per axis, got {0:?}")]
    TooFewNodes([usize; 3]),
    /// A grid whose node values would not fit within the memory limit.
    #[error(
        "a grid of {dims:?} nodes needs {} to generate, over the limit of {}; \
         use a larger cell size, a smaller domain or raise the limit",
        Bytes(*needed_bytes), Bytes(*limit_bytes)
    )]
    TooLarge {
        /// Requested node counts (may have overflowed when multiplied).
        dims: [usize; 3],
        /// Bytes it would need (saturated at `u64::MAX`).
        needed_bytes: u64,
        /// The configured limit.
        limit_bytes: u64,
    },
    /// The node value array does not match the node counts.
    #[error("grid of {dims:?} nodes needs {expected} values, got {actual}")]
    ValueCount {
        /// Node counts.
        dims: [usize; 3],
        /// Product of the node counts.
        expected: usize,
        /// Values supplied.
        actual: usize,
    },
    /// A node value that is NaN (infinity is refused as well).
    #[error("node value {index} is {value}, expected a finite distance")]
    NonFiniteValue {
        /// Linear node index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A shape whose parameters describe nothing (negative radius, zero normal...).
    #[error("invalid shape: {0}")]
    InvalidShape(String),
    /// A mesh with no usable triangle.
    #[error("mesh has no triangles{0}")]
    EmptyMesh(&'static str),
    /// A mesh vertex with NaN or infinity.
    #[error("mesh vertex {index} is not finite: [{x}, {y}, {z}]")]
    NonFiniteVertex {
        /// Vertex index.
        index: usize,
        /// Coordinates.
        x: f64,
        /// Coordinates.
        y: f64,
        /// Coordinates.
        z: f64,
    },
    /// A triangle naming a vertex that does not exist.
    #[error("triangle {triangle} names vertex {vertex}, but the mesh has {vertex_count} vertices")]
    VertexIndex {
        /// Triangle index.
        triangle: usize,
        /// The bad vertex index.
        vertex: u64,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A mesh asked to bound a solid that is not closed and consistently oriented.
    #[error(
        "the mesh is open ({boundary_edges} boundary edges, {non_manifold_edges} non-manifold, \
         {misoriented_edges} misoriented) and bounds no solid; a shell takes its mass from its area"
    )]
    OpenMesh {
        /// Edges used by one triangle only.
        boundary_edges: usize,
        /// Edges used by more than two triangles.
        non_manifold_edges: usize,
        /// Edges whose two triangles traverse it in the same direction.
        misoriented_edges: usize,
    },
    /// A solid whose volume is zero or cannot be told from rounding: it has no mass to
    /// distribute.
    #[error("{what} encloses no volume ({volume} m^3)")]
    NoVolume {
        /// Which input.
        what: &'static str,
        /// The volume found, m³.
        volume: f64,
    },
    /// A quantity that must be a positive finite number, such as a density or a thickness.
    #[error("{what} must be a positive finite number, got {value}")]
    NotPositive {
        /// Which quantity, with its unit.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A question this input cannot answer, such as the mass of an unbounded shape.
    #[error("{what} is unsupported: {why}")]
    Unsupported {
        /// What was asked of which input.
        what: &'static str,
        /// Why it has no answer, and what to do instead.
        why: &'static str,
    },
    /// A mesh file that could not be parsed.
    #[error("malformed {format} mesh: {message}")]
    MalformedMesh {
        /// "OBJ" or "STL".
        format: &'static str,
        /// What the parser said.
        message: String,
    },
    /// A cache stream that is not a grid cache, is truncated or fails its checksum.
    #[error("corrupt grid cache: {0}")]
    CorruptCache(String),
    /// A cache written by a newer or older format version.
    #[error("grid cache format version {found} is not supported (this build reads version {supported})")]
    CacheVersion {
        /// Version in the stream.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// A read or write failed.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
}

/// Crate-wide result alias.
pub type Result<T, E = SdfError> = std::result::Result<T, E>;

/// Byte counts printed with a binary unit.
struct Bytes(u64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
        let mut v = self.0 as f64;
        let mut u = 0;
        while v >= 1024.0 && u + 1 < UNITS.len() {
            v /= 1024.0;
            u += 1;
        }
        if u == 0 {
            write!(f, "{} B", self.0)
        } else {
            write!(f, "{v:.1} {}", UNITS[u])
        }
    }
}
