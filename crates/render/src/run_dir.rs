//! A run directory as the renderer sees it: the scene it ran (`scene.json`), its bodies'
//! surfaces, its frame files and, for moving bodies, their pose at every frame.
//!
//! Every body is drawn from its description in the copied scene, turned into triangles by
//! the same code that writes a moving body's `body_NAME.obj` ([`scene::surface`]). A mesh
//! body's file is found from the directory the scene's mesh paths are relative to: the
//! one given, else the one the run recorded in its checkpoint, else the run directory.
//! The grid that building a body makes is not drawn, so a mesh body's is built
//! band-limited, one cell deep.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use scene::run::{BodyPose, CHECKPOINT_FILE, SCENE_FILE};
use scene::surface::Triangles;
use scene::{Scene, SceneError};
use sdf_grid::Side;
use sdf_grid::math::{Aabb, Point, Real, na};

use crate::error::{RenderError, Result};

/// A body as drawn: its name, triangles in its own frame and which side is solid.
#[derive(Clone, Debug)]
pub(crate) struct BodyView {
    pub(crate) name: String,
    pub(crate) triangles: Triangles,
    pub(crate) side: Side,
    pub(crate) moving: bool,
}

/// What the renderer reads of a run directory before drawing any frame.
#[derive(Clone, Debug)]
pub(crate) struct RunView {
    pub(crate) scene: Scene,
    pub(crate) bodies: Vec<BodyView>,
    pub(crate) frames: Vec<PathBuf>,
    /// `(frame, body) -> X = R x + T`, for the moving bodies.
    poses: HashMap<(usize, String), na::Isometry3<Real>>,
    poses_file: PathBuf,
}

/// The part of a checkpoint's run state that says where the scene's mesh paths start.
#[derive(serde::Deserialize)]
struct RecordedBase {
    base: PathBuf,
}

impl RunView {
    /// Reads `dir`: its scene, its bodies (mesh paths relative to `scene_dir` if given),
    /// its frame files and its poses.
    pub(crate) fn open(dir: &Path, scene_dir: Option<&Path>) -> Result<Self> {
        if !dir.is_dir() {
            let why = if dir.exists() {
                "not a directory"
            } else {
                "no such directory"
            };
            return Err(RenderError::invalid(
                dir.display(),
                format!("{why}; expected a run directory as `thinwall run` writes it"),
            ));
        }
        let scene_path = dir.join(SCENE_FILE);
        let text = std::fs::read_to_string(&scene_path).map_err(|error| SceneError::Io {
            path: scene_path.clone(),
            error,
        })?;
        let scene: Scene = scene::body::parse_json(&text, &scene_path)?;
        let base = match scene_dir {
            Some(d) => d.to_path_buf(),
            None => recorded_base(dir).unwrap_or_else(|| dir.to_path_buf()),
        };
        let mut bodies = Vec::with_capacity(scene.bodies.len());
        for (k, desc) in scene.bodies.iter().enumerate() {
            let name = desc.name.clone().unwrap_or_else(|| format!("body {k}"));
            let mut drawn = desc.clone();
            // Only the surface is drawn: a mesh's grid need not reach past its surface.
            drawn.max_distance = Some(drawn.cell_size);
            let source = PathBuf::from(format!("{} (bodies[{k}], `{name}`)", scene_path.display()));
            let body = scene::body::build_body(drawn, &base, &source)?;
            let triangles = scene::surface::triangulate(body.geometry.surface(), &body.grid.spec().bounds());
            bodies.push(BodyView {
                name,
                triangles,
                side: body.geometry.side(),
                moving: desc.motion.is_some(),
            });
        }
        let frames = scene::readback::frame_files(dir)?;
        if frames.is_empty() {
            return Err(RenderError::invalid(
                dir.display(),
                "holds no frame files (frame_NNNNN.vtk or .ply); a scene whose output.formats is \
                 empty writes none",
            ));
        }
        let poses_file = scene::readback::poses_file(dir);
        let mut poses = HashMap::new();
        if bodies.iter().any(|b| b.moving) {
            for p in scene::readback::read_poses(&poses_file)? {
                poses.insert((p.frame, p.body.clone()), isometry(&p));
            }
        }
        Ok(Self {
            scene,
            bodies,
            frames,
            poses,
            poses_file,
        })
    }

    /// The scene's domain, metres (world): what the camera frames.
    pub(crate) fn bounds(&self) -> Aabb {
        Aabb::new(self.scene.domain.min.point(), self.scene.domain.max.point())
    }

    /// Body `k`'s map from its own frame to the world at `frame`: the identity for a
    /// still body.
    pub(crate) fn pose(&self, k: usize, frame: usize) -> Result<na::Isometry3<Real>> {
        let body = &self.bodies[k];
        if !body.moving {
            return Ok(na::Isometry3::identity());
        }
        self.poses
            .get(&(frame, body.name.clone()))
            .copied()
            .ok_or_else(|| {
                RenderError::invalid(
                    self.poses_file.display(),
                    format!("no pose of moving body `{}` at frame {frame}", body.name),
                )
            })
    }

    /// The particle spacing, metres: twice a particle's radius.
    pub(crate) fn spacing(&self) -> Real {
        self.scene.spacing.0
    }
}

/// The directory a run's checkpoint records its scene's mesh paths as relative to; `None`
/// when there is no readable checkpoint.
fn recorded_base(dir: &Path) -> Option<PathBuf> {
    let path = dir.join(CHECKPOINT_FILE);
    if !path.is_file() {
        return None;
    }
    scene::checkpoint::read::<RecordedBase>(&path)
        .ok()
        .map(|(_, r)| r.base)
}

fn isometry(p: &BodyPose) -> na::Isometry3<Real> {
    let [w, x, y, z] = p.rotation;
    let rotation = na::UnitQuaternion::from_quaternion(na::Quaternion::new(w, x, y, z));
    na::Isometry3::from_parts(na::Translation3::from(na::Vector3::from(p.translation)), rotation)
}

/// `x` in the world by `pose`.
pub(crate) fn to_world(pose: &na::Isometry3<Real>, x: &Point) -> Point {
    pose * x
}
