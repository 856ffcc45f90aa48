//! `thinwall collide`: one straight-line step of particles from a CSV file against a body,
//! still or moving, written to another CSV file, so anyone can check the collision step
//! against their own reference.

use std::path::{Path, PathBuf};

use collide_core::math::{Point, Real, Vector};
use collide_core::{Body, Particles, PassReport};

use crate::body::LoadedBody;
use crate::error::{Result, SceneError};
use crate::mode::Mode;

/// Particles read from `IN.csv`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleTable {
    /// Positions, metres.
    pub positions: Vec<Point>,
    /// Velocities, m/s.
    pub velocities: Vec<Vector>,
    /// The file the rows came from, for errors.
    pub source: PathBuf,
    /// Each row's 1-based line in `source`, for errors.
    pub lines: Vec<usize>,
}

const IN_HEADER: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];

/// Parses `x,y,z,vx,vy,vz` rows; `source` names the file in errors, which give the line
/// and the field.
pub fn parse_particles(text: &str, source: &Path) -> Result<ParticleTable> {
    let fault = |line: usize, field: Option<&str>, message: String| SceneError::Invalid {
        input: source.display().to_string(),
        line: Some(line),
        field: field.map(str::to_string),
        message,
    };
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l).unwrap_or_default();
    let names: Vec<&str> = header.trim().split(',').map(str::trim).collect();
    if names != IN_HEADER {
        return Err(fault(
            1,
            None,
            format!(
                "header must be `{}`, got `{}`",
                IN_HEADER.join(","),
                header.trim()
            ),
        ));
    }
    let mut table = ParticleTable {
        source: source.to_path_buf(),
        ..ParticleTable::default()
    };
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != 6 {
            return Err(fault(n, None, format!("expected 6 fields, got {}", cells.len())));
        }
        let mut v = [0.0; 6];
        for (k, cell) in cells.iter().enumerate() {
            let x: Real = cell
                .parse()
                .map_err(|_| fault(n, Some(IN_HEADER[k]), format!("`{cell}` is not a number")))?;
            if !x.is_finite() {
                return Err(fault(n, Some(IN_HEADER[k]), format!("{x} is not finite")));
            }
            v[k] = x;
        }
        table.positions.push(Point::new(v[0], v[1], v[2]));
        table.velocities.push(Vector::new(v[3], v[4], v[5]));
        table.lines.push(n);
    }
    Ok(table)
}

/// One step of `dt` seconds for every particle against `body`; returns the hit counts.
/// A body with a motion starts the step at its pose at `t = 0` and moves by
/// [`Trajectory::step_motion`](collide_core::Trajectory::step_motion)`(0, dt)`; positions
/// and velocities, in and out, are in the world frame.
///
/// # Errors
/// [`SceneError::Invalid`] naming the row's file and line when a particle's straight-line
/// end point `p + v·dt` is not finite (the pass would leave it where it is, unreported),
/// or when the collision step refuses the pass.
pub fn collide(
    body: &LoadedBody,
    mode: Mode,
    dt: Real,
    particles: &mut ParticleTable,
) -> Result<(Vec<u32>, PassReport)> {
    let unmovable = particles
        .positions
        .iter()
        .zip(&particles.velocities)
        .position(|(p, v)| !(p.coords + v * dt).iter().all(|c| c.is_finite()));
    if let Some(i) = unmovable {
        return Err(SceneError::Invalid {
            input: particles.source.display().to_string(),
            line: particles.lines.get(i).copied(),
            field: None,
            message: format!(
                "particle {} cannot be moved by dt = {dt} s: position + velocity * dt is not finite",
                i + 1
            ),
        });
    }
    let d = &body.desc;
    let mut b = Body::new(&body.grid)
        .with_thickness(d.thickness.0)
        .with_restitution(d.restitution.0)
        .with_friction(d.friction.0);
    // A moving body starts the step at its pose at t = 0 and moves by its motion over dt.
    if let Some(trajectory) = body.trajectory()? {
        let motion = trajectory
            .step_motion(0.0, dt)
            .map_err(|e| SceneError::invalid("body motion", e.to_string()))?;
        b = b.with_motion(motion);
    }
    let mut hits = vec![0u32; particles.positions.len()];
    let report = mode
        .build()
        .resolve(
            &b,
            Particles::new(&mut particles.positions, &mut particles.velocities).with_hits(&mut hits),
            dt,
        )
        .map_err(|e| SceneError::invalid("collision step", e.to_string()))?;
    Ok((hits, report))
}

/// Writes `x,y,z,vx,vy,vz,hit` rows in input order, atomically.
///
/// # Errors
/// [`SceneError::Invalid`] naming the directory when `path`'s directory does not exist
/// (it is not created: a mistyped path is refused, not silently made);
/// [`SceneError::Io`] when the file cannot be written.
pub fn write_particles(path: &Path, particles: &ParticleTable, hits: &[u32]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.exists() {
            return Err(SceneError::invalid(
                dir.display(),
                "the output file's directory does not exist",
            ));
        }
        if !dir.is_dir() {
            return Err(SceneError::invalid(
                dir.display(),
                "the output file's directory is not a directory",
            ));
        }
    }
    crate::io::write_atomic(path, |w| {
        let io = |error| SceneError::Io {
            path: path.to_path_buf(),
            error,
        };
        writeln!(w, "x,y,z,vx,vy,vz,hit").map_err(io)?;
        for ((p, v), h) in particles.positions.iter().zip(&particles.velocities).zip(hits) {
            // `{:?}` prints the shortest text that parses back to the same f64.
            writeln!(
                w,
                "{:?},{:?},{:?},{:?},{:?},{:?},{h}",
                p.x, p.y, p.z, v.x, v.y, v.z
            )
            .map_err(io)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_errors_name_line_and_field() {
        let p = Path::new("IN.csv");
        assert!(parse_particles("x,y,z,vx,vy,vz\n1,2,3,4,5,6\n", p).is_ok());
        let e = parse_particles("x,y,z,vx,vy\n", p).unwrap_err().to_string();
        assert!(e.starts_with("IN.csv:1") && e.contains("header"), "{e}");
        let e = parse_particles("x,y,z,vx,vy,vz\n1,2,3,4,5,6\n1,2,nan,4,5,6\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("IN.csv:3") && e.contains("`z`"), "{e}");
        let e = parse_particles("x,y,z,vx,vy,vz\n1,2,3,4,five,6\n", p)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("IN.csv:2") && e.contains("`vy`") && e.contains("five"),
            "{e}"
        );
        let e = parse_particles("x,y,z,vx,vy,vz\n1,2,3\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("6 fields"), "{e}");
    }
}
