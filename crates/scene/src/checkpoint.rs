//! Checkpoints of a scene run: the simulation's [`Snapshot`] and the runner's own state in
//! one binary file, checked by a CRC-32, written atomically so a killed run leaves either
//! the previous checkpoint or the new one, never a torn file.
//!
//! Layout (little endian): the magic `THINWALL-CKPT\n`, a `u32` format version, a `u64`
//! length and that many bytes of JSON (everything but the particle arrays), a `u64`
//! particle count `n`, positions (`3n` f64), velocities (`3n` f64), densities (`n` f64),
//! ids (`n` u32), a `u64` count of solver arrays each as a `u64` length and its f64
//! values, and last the CRC-32 of all bytes before it.

use std::path::Path;

use sph_core::{Point, Real, Snapshot, Vector};

use crate::error::{Result, SceneError};

const MAGIC: &[u8; 14] = b"THINWALL-CKPT\n";
const VERSION: u32 = 1;

/// The scalar part of a snapshot, stored as JSON.
#[derive(serde::Serialize, serde::Deserialize)]
struct Header<S> {
    time: Real,
    steps: u64,
    prepared: bool,
    next_id: u32,
    emitters: Vec<Real>,
    solver: String,
    #[serde(default)]
    pending_steps: Vec<(Real, u32)>,
    #[serde(default)]
    hold: Option<sph_core::Hold>,
    run: S,
}

/// Writes `snapshot` and the runner's `run` state to `path`, atomically.
///
/// # Errors
/// [`SceneError::Io`] naming the file.
pub fn write<S: serde::Serialize>(path: &Path, snapshot: &Snapshot, run: &S) -> Result<()> {
    let header = Header {
        time: snapshot.time,
        steps: snapshot.steps,
        prepared: snapshot.prepared,
        next_id: snapshot.next_id,
        emitters: snapshot.emitters.clone(),
        solver: snapshot.solver.clone(),
        pending_steps: snapshot.pending_steps.clone(),
        hold: snapshot.hold,
        run,
    };
    let json = serde_json::to_vec(&header).map_err(|e| SceneError::Invalid {
        input: path.display().to_string(),
        line: None,
        field: None,
        message: format!("cannot encode the checkpoint header: {e}"),
    })?;
    let n = snapshot.positions.len();
    let state: usize = snapshot.solver_state.iter().map(Vec::len).sum();
    let mut b = Vec::with_capacity(64 + json.len() + n * 60 + state * 8);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&(json.len() as u64).to_le_bytes());
    b.extend_from_slice(&json);
    b.extend_from_slice(&(n as u64).to_le_bytes());
    for p in &snapshot.positions {
        p.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
    }
    for v in &snapshot.velocities {
        v.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
    }
    snapshot
        .densities
        .iter()
        .for_each(|d| b.extend_from_slice(&d.to_le_bytes()));
    snapshot
        .ids
        .iter()
        .for_each(|i| b.extend_from_slice(&i.to_le_bytes()));
    b.extend_from_slice(&(snapshot.solver_state.len() as u64).to_le_bytes());
    for a in &snapshot.solver_state {
        b.extend_from_slice(&(a.len() as u64).to_le_bytes());
        a.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
    }
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    crate::io::write_atomic(path, |w| {
        w.write_all(&b).map_err(|error| SceneError::Io {
            path: path.to_path_buf(),
            error,
        })
    })
}

/// Reads a checkpoint written by [`write()`].
///
/// # Errors
/// [`SceneError::Io`] for an unreadable file; [`SceneError::Invalid`] naming the file
/// for one that is not a checkpoint, is of another version, truncated or corrupt.
pub fn read<S: serde::de::DeserializeOwned>(path: &Path) -> Result<(Snapshot, S)> {
    let bytes = std::fs::read(path).map_err(|error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let bad = |message: String| SceneError::Invalid {
        input: path.display().to_string(),
        line: None,
        field: None,
        message,
    };
    if bytes.len() < MAGIC.len() + 4 + 8 + 4 || &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad("not a Thinwall checkpoint".into()));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes(tail.try_into().expect("four bytes"));
    if crc32fast::hash(body) != stored {
        return Err(bad("checksum mismatch: the file is truncated or corrupt".into()));
    }
    let mut r = Reader {
        bytes: body,
        at: MAGIC.len(),
    };
    let truncated = || bad("truncated".into());
    let version = r.u32().ok_or_else(truncated)?;
    if version != VERSION {
        return Err(bad(format!(
            "format version {version}; this build reads version {VERSION}"
        )));
    }
    let len = r.u64().ok_or_else(truncated)? as usize;
    let json = r.take(len).ok_or_else(truncated)?;
    let header: Header<S> = serde_json::from_slice(json).map_err(|e| bad(format!("bad header: {e}")))?;
    let n = r.u64().ok_or_else(truncated)? as usize;
    // Every particle takes 60 bytes: refuse counts the file cannot hold before allocating.
    if n.checked_mul(60).is_none_or(|b| b > r.remaining()) {
        return Err(truncated());
    }
    let positions: Vec<Point> = (0..n).map(|_| Point::from(r.vec3())).collect();
    let velocities: Vec<Vector> = (0..n).map(|_| Vector::from(r.vec3())).collect();
    let densities: Vec<Real> = (0..n).map(|_| r.f64().unwrap_or(Real::NAN)).collect();
    let ids: Vec<u32> = (0..n).map(|_| r.u32().unwrap_or(u32::MAX)).collect();
    let arrays = r.u64().ok_or_else(truncated)? as usize;
    let mut solver_state = Vec::new();
    for _ in 0..arrays {
        let len = r.u64().ok_or_else(truncated)? as usize;
        if len.checked_mul(8).is_none_or(|b| b > r.remaining()) {
            return Err(truncated());
        }
        solver_state.push((0..len).map(|_| r.f64().unwrap_or(Real::NAN)).collect());
    }
    if r.remaining() != 0 {
        return Err(bad(format!("{} bytes after the data", r.remaining())));
    }
    let snapshot = Snapshot {
        time: header.time,
        steps: header.steps,
        prepared: header.prepared,
        next_id: header.next_id,
        positions,
        velocities,
        densities,
        ids,
        emitters: header.emitters,
        solver: header.solver,
        solver_state,
        pending_steps: header.pending_steps,
        hold: header.hold,
    };
    Ok((snapshot, header.run))
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let end = self.at.checked_add(n)?;
        let s = self.bytes.get(self.at..end)?;
        self.at = end;
        Some(s)
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    /// Three values; the caller checked the length, so a shortfall reads as NaN and is
    /// refused when the snapshot is restored.
    fn vec3(&mut self) -> [Real; 3] {
        [(); 3].map(|()| self.f64().unwrap_or(Real::NAN))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot() -> Snapshot {
        Snapshot {
            time: 0.25,
            steps: 50,
            prepared: true,
            next_id: 7,
            positions: vec![Point::new(1.0, 2.0, 3.0), Point::new(-0.5, 1e-300, 4.0)],
            velocities: vec![Vector::new(0.1, -0.2, 0.3), Vector::zeros()],
            densities: vec![1000.5, 998.0],
            ids: vec![6, 2],
            emitters: vec![0.0125],
            solver: "dfsph".into(),
            solver_state: vec![vec![1.0, 2.0], vec![]],
            pending_steps: vec![(0.0025, 1)],
            hold: Some(sph_core::Hold {
                dt: 0.0025,
                halvings: 1,
                until: 0.26,
                compression: 0.07,
            }),
        }
    }

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("thinwall-checkpoint-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn round_trip_is_exact() {
        let path = dir("round").join("c.bin");
        write(&path, &snapshot(), &vec![3u32, 4]).unwrap();
        let (s, run): (Snapshot, Vec<u32>) = read(&path).unwrap();
        assert_eq!(s, snapshot());
        assert_eq!(run, vec![3, 4]);
    }

    #[test]
    fn damaged_files_are_refused_by_name() {
        let path = dir("damaged").join("c.bin");
        write(&path, &snapshot(), &()).unwrap();
        let good = std::fs::read(&path).unwrap();
        for (what, bytes) in [
            ("truncated", good[..good.len() - 9].to_vec()),
            ("flipped", {
                let mut b = good.clone();
                b[60] ^= 1;
                b
            }),
            ("empty", Vec::new()),
            ("other", b"{\"not\": \"a checkpoint\"}".to_vec()),
        ] {
            std::fs::write(&path, bytes).unwrap();
            let e = read::<()>(&path).unwrap_err().to_string();
            assert!(e.contains("c.bin"), "{what}: {e}");
        }
        let e = read::<()>(&dir("damaged").join("missing.bin")).unwrap_err();
        assert!(matches!(e, SceneError::Io { .. }), "{e}");
    }
}
