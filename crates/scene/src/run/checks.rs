//! What [`resume`](super::resume) checks before it steps: that the frames its checkpoint
//! names are on disk.

use std::path::Path;

use super::RunState;
use crate::error::{Result, SceneError};
use crate::spec::LoadedScene;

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
