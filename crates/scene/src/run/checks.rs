//! What [`resume`](super::resume) checks before it steps: that the runner's state in the
//! checkpoint is one the run of its scene could have written with its snapshot, and that
//! the frames it names are on disk.

use std::path::Path;

use sph_core::{Real, Snapshot};

use super::RunState;
use crate::error::{Result, SceneError};
use crate::spec::LoadedScene;

/// Refuses a runner's state that the run of `scene` could not have written with
/// `snapshot`: the checkpoint is written with a frame, so its frames' times ascend to the
/// snapshot's own, at most one a frame interval and the last; its leak lists are one a
/// body, of ids the run has given; its totals count no more particles than it made.
pub(super) fn check_run_state(
    state: &RunState,
    snapshot: &Snapshot,
    scene: &LoadedScene,
    checkpoint: &Path,
) -> Result<()> {
    let fault = |field: &str, message: String| {
        Err(SceneError::invalid_field(
            checkpoint.display(),
            field,
            format!("{message}; the checkpoint is damaged, start a new run instead"),
        ))
    };
    let times = &state.frame_times;
    let most = (snapshot.time * scene.scene.output.frame_rate.0 * (1.0 + 1e-9)).floor() + 2.0;
    if times.last() != Some(&snapshot.time)
        || times
            .windows(2)
            .any(|w| w[0].partial_cmp(&w[1]) != Some(std::cmp::Ordering::Less))
        || times.first().is_some_and(|t| !(0.0..).contains(t))
        || times.len() as Real > most
    {
        let last = times
            .last()
            .map_or("none".to_string(), |t| format!("the last at {t} s"));
        return fault(
            "frame_times",
            format!(
                "{} frame times ({last}) do not ascend, at most one a frame interval, to the \
                 checkpoint's time {} s",
                times.len(),
                snapshot.time
            ),
        );
    }
    if state.leaked_ids.len() != scene.bodies.len() {
        return fault(
            "leaked_ids",
            format!(
                "{} lists of leaked particles for {} bodies",
                state.leaked_ids.len(),
                scene.bodies.len()
            ),
        );
    }
    if let Some(id) = state
        .leaked_ids
        .iter()
        .flatten()
        .find(|&&id| id >= snapshot.next_id)
    {
        return fault(
            "leaked_ids",
            format!(
                "particle id {id} leaked, but the run gave ids below {} only",
                snapshot.next_id
            ),
        );
    }
    let made = u64::from(snapshot.next_id);
    let t = &state.totals;
    if t.emitted > made || t.escaped > made {
        return fault(
            "totals",
            format!(
                "{} emitted and {} escaped, of only {made} particles made",
                t.emitted, t.escaped
            ),
        );
    }
    Ok(())
}

/// Refuses to resume when a frame the checkpoint names is gone: the run would go on, count
/// it and list it in `frames.pvd`. The frame is not rewritten, since the checkpoint holds
/// only the particles of the last one; the run is started anew instead.
pub(super) fn check_frames(
    out: &Path,
    scene: &LoadedScene,
    state: &RunState,
    checkpoint: &Path,
) -> Result<()> {
    for index in 0..state.frame_times.len() {
        for &format in &scene.scene.output.formats {
            let path = out.join(crate::frames::frame_file_name(index, format));
            if !path.is_file() {
                return Err(SceneError::Invalid {
                    input: path.display().to_string(),
                    line: None,
                    field: None,
                    message: format!(
                        "frame {index} is missing, though {} names it; start a new run instead",
                        checkpoint.display()
                    ),
                });
            }
        }
    }
    Ok(())
}
