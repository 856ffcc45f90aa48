//! Checkpoints of a scene run: the simulation's [`Snapshot`] and the runner's own state in
//! one binary file, checked by a CRC-32, written atomically so a killed run leaves either
//! the previous checkpoint or the new one, never a torn file.
//!
//! Layout (little endian): the magic `THINWALL-CKPT\n`, a `u32` format version, a `u64`
//! length and that many bytes of JSON (everything but the particle arrays), a `u64`
//! particle count `n`, positions (`3n` f64), velocities (`3n` f64), densities (`n` f64),
//! ids (`n` u32), a `u64` count of solver arrays each as a `u64` length and its f64
//! values, and last the CRC-32 of all bytes before it.
//!
//! A checksum proves only that the file is as written. [`check`] holds its contents to
//! the scene it is resumed with, so that a file damaged before its checksum was taken, or
//! made by hand, is refused by name before it is stepped. With `dt_max` the scene's step
//! (or its CFL `max`) and `dt_min` its step (or its CFL `min`) halved `max_step_halvings`
//! times:
//!
//! - the time lies in `[0, duration + dt_max]` (a fixed step may end past the duration),
//!   and steps from `dt_min` to `dt_max` long reach it in the checkpoint's step count; the
//!   pending halves and the held step are from `dt_min` to `dt_max` long;
//! - every position lies in the domain, as the run leaves them after every step by
//!   removing the particles that leave it; before the first step, within the domain's own
//!   size of it (room for particles projected out of walls);
//! - every speed is at most the run's blow-up bound or the fastest block or nozzle of the
//!   scene, whichever is larger;
//! - every density lies between 0 and [`DENSITY_FACTOR`] rest densities;
//! - each nozzle has travelled between none and one spacing since its last layer.

use std::path::Path;

use sph_core::{Point, Real, Snapshot, Vector};

use crate::error::{Result, SceneError};
use crate::spec::{LoadedScene, TimeStepDesc};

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
    /// The dynamic bodies' state (exact: JSON numbers round-trip bitwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    boundary_state: Vec<Real>,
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
        boundary_state: snapshot.boundary_state.clone(),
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
        boundary_state: header.boundary_state,
    };
    Ok((snapshot, header.run))
}

/// The densest a checkpoint's particle may be, in rest densities: far denser than any
/// particle of a run that has not blown up (a run stops at a mean compression of 10 at
/// most, [`crate::ranges::MAX_RELATIVE_ERROR`]).
pub const DENSITY_FACTOR: Real = 1e3;

/// Relative slack on sums of step lengths, which round once a step.
const TIME_SLACK: Real = 1e-6;

/// Refuses a `snapshot`, read from `path`, that a run of `scene` could not have written
/// (see the module's documentation); `speed_bound` is the run's blow-up speed, m/s
/// ([`sph_core::Simulation::speed_bound`]).
///
/// # Errors
/// [`SceneError::Invalid`] naming `path`, the field at fault and its value against what
/// the scene allows.
pub fn check(snapshot: &Snapshot, scene: &LoadedScene, speed_bound: Real, path: &Path) -> Result<()> {
    let fault = |field: &str, message: String| {
        Err(SceneError::invalid_field(
            path.display(),
            field,
            format!("{message}; the checkpoint is damaged, start a new run instead"),
        ))
    };
    let sc = &scene.scene;
    let duration = sc.duration.0;
    let (dt_max, dt_min) = match sc.time_step {
        TimeStepDesc::Fixed(dt) => (dt.0, dt.0),
        TimeStepDesc::Cfl(c) => (c.max.0, c.min.0),
    };
    let dt_min = dt_min * 0.5f64.powi(sc.limits.max_step_halvings as i32);
    let time = snapshot.time;
    if !(time >= 0.0 && time <= duration + dt_max) {
        return fault(
            "time",
            format!(
                "{time} s is outside the run's [0, {} s] (its duration and one step)",
                duration + dt_max
            ),
        );
    }
    let steps = snapshot.steps as Real;
    if time > steps * dt_max * (1.0 + TIME_SLACK) || steps * dt_min > time * (1.0 + TIME_SLACK) {
        return fault(
            "steps",
            format!(
                "{} steps cannot reach t = {time} s with steps from {dt_min:e} to {dt_max:e} s long",
                snapshot.steps
            ),
        );
    }
    let in_steps = |dt: Real| dt >= dt_min * (1.0 - TIME_SLACK) && dt <= dt_max * (1.0 + TIME_SLACK);
    if let Some((dt, _)) = snapshot.pending_steps.iter().find(|(dt, _)| !in_steps(*dt)) {
        return fault(
            "pending_steps",
            format!("a step of {dt:e} s is outside the scene's {dt_min:e} to {dt_max:e} s"),
        );
    }
    if let Some(h) = snapshot.hold.filter(|h| !in_steps(h.dt)) {
        return fault(
            "hold",
            format!(
                "a held step of {:e} s is outside the scene's {dt_min:e} to {dt_max:e} s",
                h.dt
            ),
        );
    }
    let domain = scene.config().domain;
    let margin = if snapshot.steps == 0 {
        domain.extent()
    } else {
        Vector::zeros()
    };
    let room = sph_core::Bounds::new(domain.min - margin, domain.max + margin);
    let id = |i: usize| snapshot.ids.get(i).copied().unwrap_or(u32::MAX);
    if let Some(i) = snapshot.positions.iter().position(|p| !room.contains(p)) {
        let p = snapshot.positions[i];
        return fault(
            "positions",
            format!(
                "particle {i} (id {}) at ({:e}, {:e}, {:e}) m lies outside the domain{}",
                id(i),
                p.x,
                p.y,
                p.z,
                if snapshot.steps == 0 {
                    " and its own size around it"
                } else {
                    ""
                }
            ),
        );
    }
    let initial = sc
        .fluid
        .iter()
        .map(|b| b.velocity.vector().norm())
        .chain(sc.emitters.iter().map(|e| e.speed.0))
        .fold(0.0, Real::max);
    let fastest = speed_bound.max(initial) * (1.0 + TIME_SLACK);
    if let Some(i) = snapshot
        .velocities
        .iter()
        .position(|v| !(0.0..=fastest).contains(&v.norm()))
    {
        return fault(
            "velocities",
            format!(
                "particle {i} (id {}) moves at {:e} m/s, faster than the run's bound of {} m/s",
                id(i),
                snapshot.velocities[i].norm(),
                speed_bound.max(initial)
            ),
        );
    }
    let densest = DENSITY_FACTOR * sc.rest_density.0;
    if let Some(i) = snapshot
        .densities
        .iter()
        .position(|d| !(0.0..=densest).contains(d))
    {
        return fault(
            "densities",
            format!(
                "particle {i} (id {}) has a density of {:e} kg/m³, outside [0, {densest:e}]",
                id(i),
                snapshot.densities[i]
            ),
        );
    }
    let spacing = sc.spacing.0;
    if let Some((k, t)) = snapshot
        .emitters
        .iter()
        .enumerate()
        .find(|(_, t)| !(0.0..=spacing * (1.0 + TIME_SLACK)).contains(*t))
    {
        return fault(
            "emitters",
            format!("nozzle {k} has travelled {t:e} m since its last layer, outside [0, {spacing}] m"),
        );
    }
    Ok(())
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
            boundary_state: vec![0.5, -1.0 / 3.0],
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
