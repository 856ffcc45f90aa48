//! File access for the layers below: meshes and grid caches by path, and atomic writes.

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use sdf_grid::{SdfGrid, TriMesh, cache};

use crate::error::{Result, SceneError};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SceneError + '_ {
    move |error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn sdf_err(path: &Path) -> impl FnOnce(sdf_grid::SdfError) -> SceneError + '_ {
    move |error| SceneError::Sdf {
        path: path.to_path_buf(),
        error,
    }
}

/// Loads an OBJ or STL mesh (by extension, case-insensitive).
///
/// # Errors
/// [`SceneError::Io`] for a file that cannot be read; [`SceneError::Invalid`] naming the
/// path for a directory, for an OBJ file that is not text (at the first line that is
/// not) and for an STL file that is neither ASCII nor binary STL;
/// [`SceneError::UnknownMeshFormat`] for another extension; [`SceneError::Sdf`] for a
/// mesh the codec refuses.
pub fn load_mesh(path: &Path) -> Result<TriMesh> {
    load_mesh_with_crc(path).map(|(mesh, _)| mesh)
}

/// [`load_mesh`], with the CRC-32 of the bytes it read, so a run can tell later whether
/// the file changed without reading it again.
///
/// # Errors
/// As [`load_mesh`].
pub fn load_mesh_with_crc(path: &Path) -> Result<(TriMesh, u32)> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    // Opening a directory succeeds on some systems; reading it then fails with words
    // ("read error") that do not say why.
    if path.is_dir() {
        return Err(SceneError::invalid(
            path.display(),
            "is a directory, not a mesh file",
        ));
    }
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let crc = crc32fast::hash(&bytes);
    let not_a_mesh = |line: Option<usize>, why: String| SceneError::Invalid {
        input: path.display().to_string(),
        line,
        field: None,
        message: format!("not an OBJ or STL file: {why}"),
    };
    match ext.as_deref() {
        Some("obj") => {
            // The OBJ codec reports bytes that are not text as "read error"; find the line.
            if let Err(e) = std::str::from_utf8(&bytes) {
                let line = bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
                return Err(not_a_mesh(Some(line), "this line is not UTF-8 text".into()));
            }
            TriMesh::read_obj(bytes.as_slice())
                .map(|m| (m, crc))
                .map_err(sdf_err(path))
        }
        Some("stl") => {
            // Not ASCII, so binary: an 80-byte header, a triangle count and 50 bytes a
            // triangle. A shorter file fails in the codec as "failed to fill whole buffer".
            if !bytes.starts_with(b"solid ") {
                let count = bytes
                    .get(80..84)
                    .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as u64);
                let needed = count.map_or(84, |n| 84 + 50 * n);
                if (bytes.len() as u64) < needed {
                    return Err(not_a_mesh(
                        None,
                        format!(
                            "neither ASCII STL (starting `solid `) nor binary STL ({} bytes, {needed} needed)",
                            bytes.len()
                        ),
                    ));
                }
            }
            TriMesh::read_stl(std::io::Cursor::new(bytes))
                .map(|m| (m, crc))
                .map_err(sdf_err(path))
        }
        _ => Err(SceneError::UnknownMeshFormat(path.to_path_buf())),
    }
}

/// Loads a grid cache written by [`save_grid`], with its metadata.
pub fn load_grid(path: &Path) -> Result<(SdfGrid, serde_json::Value)> {
    let file = File::open(path).map_err(io_err(path))?;
    cache::read_grid(BufReader::new(file)).map_err(sdf_err(path))
}

/// Saves a grid cache atomically.
pub fn save_grid(path: &Path, grid: &SdfGrid, metadata: &serde_json::Value) -> Result<()> {
    write_atomic(path, |w| {
        cache::write_grid(grid, metadata, w).map_err(sdf_err(path))
    })
}

/// Writes a file through `write`, into a temporary file beside it that is renamed over
/// `path` only once everything was written and flushed: readers see the old file or the
/// new one, never half of one, and a failed write leaves no file behind. Errors name
/// `path`, the file the caller asked for, not the temporary one.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    let tmp = temp_path(path);
    let result = (|| {
        let file = File::create(&tmp).map_err(io_err(path))?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| SceneError::Io {
            path: path.to_path_buf(),
            error: e.into_error(),
        })?;
        file.sync_all().map_err(io_err(path))?;
        std::fs::rename(&tmp, path).map_err(io_err(path))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes a string atomically.
pub fn write_string(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |w| w.write_all(text.as_bytes()).map_err(io_err(path)))
}

/// Writes a value as pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| SceneError::Invalid {
        input: path.display().to_string(),
        line: None,
        field: None,
        message: format!("cannot encode JSON: {e}"),
    })?;
    write_string(path, &(text + "\n"))
}

/// The temporary file [`write_atomic`] writes `path` through.
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("harness-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn failed_writes_leave_the_old_file() {
        let d = scratch("atomic");
        let p = d.join("out.txt");
        write_string(&p, "old").unwrap();
        let r = write_atomic(&p, |w| {
            w.write_all(b"half").unwrap();
            Err(SceneError::Invalid {
                input: "test".into(),
                line: None,
                field: None,
                message: "stop".into(),
            })
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            1,
            "no temporary file is left"
        );
        // A temporary file that cannot be created (a directory is in its way) is told by
        // the name of the file being written.
        std::fs::create_dir_all(temp_path(&p)).unwrap();
        let e = write_string(&p, "new").unwrap_err().to_string();
        assert!(e.contains("out.txt:") && !e.contains(".tmp"), "{e}");
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
    }

    #[test]
    fn errors_name_the_file() {
        let d = scratch("names");
        let missing = d.join("nope.obj");
        assert!(load_mesh(&missing).unwrap_err().to_string().contains("nope.obj"));
        let bad = d.join("bad.stl");
        std::fs::write(&bad, b"solid x\nfacet nonsense\n").unwrap();
        let e = load_mesh(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.stl") && e.contains("STL"), "{e}");
        let txt = d.join("mesh.ply");
        std::fs::write(&txt, b"ply").unwrap();
        assert!(matches!(load_mesh(&txt), Err(SceneError::UnknownMeshFormat(_))));
        let dir = d.join("dir.obj");
        std::fs::create_dir_all(&dir).unwrap();
        let e = load_mesh(&dir).unwrap_err().to_string();
        assert!(e.contains("dir.obj") && e.contains("is a directory"), "{e}");
        let junk = d.join("junk.obj");
        std::fs::write(&junk, b"v 0 0 0\n\xff\xfe\x00\x01 garbage\n").unwrap();
        let e = load_mesh(&junk).unwrap_err().to_string();
        assert!(
            e.contains("junk.obj:2") && e.contains("not an OBJ or STL file"),
            "{e}"
        );
        let junk = d.join("junk.stl");
        std::fs::write(&junk, b"\xff\xfe garbage").unwrap();
        let e = load_mesh(&junk).unwrap_err().to_string();
        assert!(
            e.contains("junk.stl") && e.contains("not an OBJ or STL file"),
            "{e}"
        );
        let cache = d.join("grid.bin");
        std::fs::write(&cache, b"TWSDFGRD\x01\x00\x00\x00").unwrap();
        let e = load_grid(&cache).unwrap_err().to_string();
        assert!(e.contains("grid.bin") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn grid_cache_round_trips_through_a_file() {
        use sdf_grid::math::Point;
        let d = scratch("cache");
        let s = sdf_grid::Shape::Sphere {
            center: Point::origin(),
            radius: 0.3,
        };
        let spec = sdf_grid::GridSpec::new(Point::new(-0.5, -0.5, -0.5), 0.05, [21; 3]).unwrap();
        let g = sdf_grid::generate::sample_shape(&s, spec).unwrap();
        let p = d.join("sphere.twsdf");
        save_grid(&p, &g, &serde_json::json!({"shape": "sphere"})).unwrap();
        let (back, meta) = load_grid(&p).unwrap();
        assert_eq!(back, g);
        assert_eq!(meta["shape"], "sphere");
    }
}
