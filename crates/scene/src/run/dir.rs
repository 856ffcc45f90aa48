//! A run's directory: which files are a run's, refusing or clearing an earlier run, and
//! clearing the temporaries that writes killed mid-way left.

use std::path::{Path, PathBuf};

use super::{BODIES_FILE, CHECKPOINT_FILE, PVD_FILE, SCENE_FILE, SUMMARY_FILE};
use crate::error::{Result, SceneError};

/// Whether `name` is a file that a run writes.
fn is_run_file(name: &str) -> bool {
    [SCENE_FILE, CHECKPOINT_FILE, SUMMARY_FILE, PVD_FILE, BODIES_FILE].contains(&name)
        || (name.starts_with("frame_") && (name.ends_with(".vtk") || name.ends_with(".ply")))
        || (name.starts_with("body_") && (name.ends_with(".obj") || name.ends_with(".vtk")))
}

/// Whether `name` is the temporary that a write of a run file leaves when its process is
/// killed mid-write: `NAME.tmpPID` ([`crate::io::write_atomic`]).
fn is_leftover_temporary(name: &str) -> bool {
    name.rsplit_once(".tmp").is_some_and(|(file, pid)| {
        !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && is_run_file(file)
    })
}

/// Removes the temporaries that writes killed mid-way left in `out`: the files they were
/// writing are whole (renamed into place only when complete), and a resumed run writes
/// them again.
pub(super) fn remove_leftover_temporaries(out: &Path) -> Result<()> {
    let entries = std::fs::read_dir(out).map_err(|error| SceneError::Io {
        path: out.to_path_buf(),
        error,
    })?;
    for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if is_leftover_temporary(name) {
            std::fs::remove_file(&path).map_err(|error| SceneError::Io { path, error })?;
        }
    }
    Ok(())
}

/// Refuses (or clears, with `overwrite`) a directory that holds an earlier run; an
/// overwrite also clears the temporaries of its killed writes.
pub(super) fn prepare_dir(out: &Path, overwrite: bool) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|error| SceneError::Io {
        path: out.to_path_buf(),
        error,
    })?;
    let entries = std::fs::read_dir(out).map_err(|error| SceneError::Io {
        path: out.to_path_buf(),
        error,
    })?;
    let names: Vec<(PathBuf, bool, bool)> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .map(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            let (run, leftover) = (is_run_file(name), is_leftover_temporary(name));
            (p, run, leftover)
        })
        .collect();
    if !names.iter().any(|(_, run, _)| *run) {
        return Ok(());
    }
    let ours = names
        .into_iter()
        .filter(|(_, run, leftover)| *run || *leftover)
        .map(|(p, ..)| p);
    if !overwrite {
        return Err(SceneError::Invalid {
            input: out.display().to_string(),
            line: None,
            field: None,
            message:
                "holds an earlier run; resume it with --resume, choose another --out, or pass --overwrite"
                    .into(),
        });
    }
    for p in ours {
        std::fs::remove_file(&p).map_err(|error| SceneError::Io { path: p, error })?;
    }
    Ok(())
}
