//! A versioned binary cache for grids, so a scene need not regenerate what it has.
//!
//! Layout (little-endian):
//! `b"TWSDFGRD"`, format version (u32), header length (u32), header (JSON: the
//! [`GridSpec`], [`FieldKind`], value count and caller metadata), the node values (f64 each,
//! x-fastest), and a CRC-32 of everything before it (u32). A reader checks all of it and
//! refuses a stream that is truncated, altered or too large before it allocates.

use std::io::{Read, Write};

use crate::error::{Result, SdfError};
use crate::grid::{DEFAULT_MEMORY_LIMIT, FieldKind, GridSpec, SdfGrid, try_filled};

/// First bytes of every cache stream.
pub const MAGIC: &[u8; 8] = b"TWSDFGRD";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Largest header accepted, bytes.
const MAX_HEADER: u32 = 1 << 20;

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    spec: GridSpec,
    kind: FieldKind,
    value_count: u64,
    #[serde(default)]
    metadata: serde_json::Value,
}

/// Writes `grid` with free-form `metadata` (e.g. how it was generated, so a reader can tell
/// whether the cache is stale).
pub fn write_grid(grid: &SdfGrid, metadata: &serde_json::Value, w: impl Write) -> Result<()> {
    let mut w = Crc32Writer {
        inner: w,
        crc: crc32fast::Hasher::new(),
    };
    let header = serde_json::to_vec(&Header {
        spec: *grid.spec(),
        kind: grid.kind(),
        value_count: grid.values().len() as u64,
        metadata: metadata.clone(),
    })
    .map_err(|e| SdfError::CorruptCache(format!("cannot encode header: {e}")))?;
    let header_len = u32::try_from(header.len())
        .ok()
        .filter(|&l| l <= MAX_HEADER)
        .ok_or_else(|| SdfError::CorruptCache(format!("metadata too large: {} bytes", header.len())))?;
    w.write_all(MAGIC)?;
    w.write_all(&FORMAT_VERSION.to_le_bytes())?;
    w.write_all(&header_len.to_le_bytes())?;
    w.write_all(&header)?;
    // Values in blocks, so a large grid is not copied whole.
    let mut buf = Vec::with_capacity(8 * 4096);
    for chunk in grid.values().chunks(4096) {
        buf.clear();
        for v in chunk {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&buf)?;
    }
    let crc = w.crc.clone().finalize();
    w.inner.write_all(&crc.to_le_bytes())?;
    w.inner.flush()?;
    Ok(())
}

/// Reads a grid and its metadata, refusing anything that is not a complete, intact cache
/// of a grid within `memory_limit` bytes.
pub fn read_grid_with_limit(r: impl Read, memory_limit: u64) -> Result<(SdfGrid, serde_json::Value)> {
    let mut r = Crc32Reader {
        inner: r,
        crc: crc32fast::Hasher::new(),
    };
    let mut magic = [0u8; 8];
    read_exact(&mut r, &mut magic, "magic")?;
    if &magic != MAGIC {
        return Err(SdfError::CorruptCache(
            "not a grid cache (bad magic bytes)".into(),
        ));
    }
    let version = read_u32(&mut r, "version")?;
    if version != FORMAT_VERSION {
        return Err(SdfError::CacheVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let header_len = read_u32(&mut r, "header length")?;
    if header_len > MAX_HEADER {
        return Err(SdfError::CorruptCache(format!(
            "header length {header_len} is implausible"
        )));
    }
    let mut header = vec![0u8; header_len as usize];
    read_exact(&mut r, &mut header, "header")?;
    let header: Header =
        serde_json::from_slice(&header).map_err(|e| SdfError::CorruptCache(format!("bad header: {e}")))?;
    // Re-validate the spec: the header is untrusted input.
    let spec = GridSpec::new(header.spec.origin(), header.spec.cell_size(), header.spec.dims())?;
    let n = spec.checked_node_count().unwrap_or(usize::MAX);
    if header.value_count != n as u64 {
        return Err(SdfError::CorruptCache(format!(
            "header says {} values for {:?} nodes",
            header.value_count,
            spec.dims()
        )));
    }
    spec.check_memory(8, memory_limit)?;
    let mut values = try_filled(n, 0.0f64, spec.dims())?;
    let mut buf = vec![0u8; 8 * 4096];
    for chunk in values.chunks_mut(4096) {
        let bytes = &mut buf[..8 * chunk.len()];
        read_exact(&mut r, bytes, "node values")?;
        for (v, b) in chunk.iter_mut().zip(bytes.chunks_exact(8)) {
            *v = f64::from_le_bytes(b.try_into().expect("8-byte chunk"));
        }
    }
    let expected = r.crc.clone().finalize();
    let mut crc = [0u8; 4];
    read_exact(&mut r.inner, &mut crc, "checksum")?;
    if u32::from_le_bytes(crc) != expected {
        return Err(SdfError::CorruptCache(
            "checksum mismatch: the file was altered or damaged".into(),
        ));
    }
    let grid = SdfGrid::from_values(spec, header.kind, values)
        .map_err(|e| SdfError::CorruptCache(format!("bad node values: {e}")))?;
    Ok((grid, header.metadata))
}

/// [`read_grid_with_limit`] with [`DEFAULT_MEMORY_LIMIT`].
pub fn read_grid(r: impl Read) -> Result<(SdfGrid, serde_json::Value)> {
    read_grid_with_limit(r, DEFAULT_MEMORY_LIMIT)
}

fn read_exact(r: &mut impl Read, buf: &mut [u8], what: &str) -> Result<()> {
    r.read_exact(buf).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => SdfError::CorruptCache(format!("truncated in the {what}")),
        _ => SdfError::Io(e),
    })
}

fn read_u32(r: &mut impl Read, what: &str) -> Result<u32> {
    let mut b = [0u8; 4];
    read_exact(r, &mut b, what)?;
    Ok(u32::from_le_bytes(b))
}

struct Crc32Writer<W> {
    inner: W,
    crc: crc32fast::Hasher,
}

impl<W: Write> Write for Crc32Writer<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

struct Crc32Reader<R> {
    inner: R,
    crc: crc32fast::Hasher,
}

impl<R: Read> Read for Crc32Reader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::sample_shape;
    use crate::math::Point;
    use crate::shape::Shape;

    fn grid() -> SdfGrid {
        let s = Shape::Sphere {
            center: Point::new(0.1, 0.0, 0.0),
            radius: 0.5,
        };
        sample_shape(
            &s,
            GridSpec::new(Point::new(-1.0, -1.0, -1.0), 0.1, [21, 21, 21]).unwrap(),
        )
        .unwrap()
    }

    fn bytes() -> Vec<u8> {
        let mut b = Vec::new();
        write_grid(&grid(), &serde_json::json!({"source": "sphere"}), &mut b).unwrap();
        b
    }

    #[test]
    fn round_trip_is_bitwise() {
        let (g, meta) = read_grid(&bytes()[..]).unwrap();
        assert_eq!(g, grid());
        assert_eq!(meta["source"], "sphere");
    }

    #[test]
    fn every_flipped_byte_is_caught() {
        let good = bytes();
        // Every header byte and a spread of value bytes.
        for i in (0..good.len()).filter(|i| *i < 200 || i % 997 == 0) {
            let mut bad = good.clone();
            bad[i] ^= 0x10;
            assert!(read_grid(&bad[..]).is_err(), "flip at byte {i} went unnoticed");
        }
    }

    #[test]
    fn truncation_and_version_are_named() {
        let good = bytes();
        for cut in [0, 5, 12, 40, good.len() - 1] {
            let e = read_grid(&good[..cut]).unwrap_err();
            assert!(
                e.to_string().contains("truncated") || e.to_string().contains("magic"),
                "{e}"
            );
        }
        let mut v2 = good.clone();
        v2[8] = 2;
        assert!(matches!(
            read_grid(&v2[..]),
            Err(SdfError::CacheVersion { found: 2, .. })
        ));
    }

    #[test]
    fn absurd_sizes_are_refused_before_allocating() {
        let g = grid();
        let mut b = Vec::new();
        write_grid(&g, &serde_json::Value::Null, &mut b).unwrap();
        let e = read_grid_with_limit(&b[..], 1000).unwrap_err();
        assert!(matches!(e, SdfError::TooLarge { .. }), "{e}");
    }
}
