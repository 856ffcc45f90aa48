//! Pictures of Thinwall runs: a run directory's frames drawn as PNG images and one
//! animated GIF preview, for a look at a run without a viewer.
//!
//! [`render_run`] reads a directory as `thinwall run` writes it (its copied
//! `scene.json`, its frame files, `bodies.jsonl` for moving bodies) and writes
//! `render/frame_NNNN.png` for every frame and `render/preview.gif`: particles as shaded
//! discs coloured by speed (viridis, [`colormap`]; the legend gives the range), sorted by
//! depth with the bodies' surfaces, moving bodies at their pose of the frame, a time
//! label, seen by a camera framed from the scene's domain or set by a [`CameraSpec`]
//! (the `--camera` syntax of [`camera`]). [`Renderer`] draws single frames into memory,
//! for callers that want pixels rather than files.
//!
//! ```no_run
//! use render::{RenderOptions, render_run};
//!
//! let options = RenderOptions::default().with_camera("azimuth=45:elevation=30".parse()?);
//! let report = render_run(std::path::Path::new("runs/out"), &options)?;
//! println!("{} frames, preview {} bytes", report.frames, report.preview_bytes);
//! # Ok::<(), render::RenderError>(())
//! ```
//!
//! The speed that gets the colour map's last colour is, unless given, the largest over
//! the frames of each frame's 99th-percentile speed: one stray fast particle does not
//! wash out the rest, and every frame shares one scale. Frames are drawn in parallel and
//! the output is the same for any number of threads.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use scene::readback::{Frame, read_frame};
use tiny_skia::Pixmap;

pub mod camera;
pub mod colormap;
mod draw;
mod encode;
pub mod error;
mod run_dir;
mod text;

pub use camera::{Camera, CameraSpec, Projected};
pub use draw::{BACKGROUND, BODY, SHELL};
pub use error::{RenderError, Result};

use run_dir::RunView;

/// The folder of a run directory that [`render_run`] writes into by default.
pub const RENDER_DIR: &str = "render";
/// The preview's file name.
pub const PREVIEW_FILE: &str = "preview.gif";
/// The smallest and largest side of an image, pixels.
pub const SIDE_RANGE: std::ops::RangeInclusive<u32> = 16..=8192;

/// The file name of frame `index`'s image: `frame_0042.png`.
pub fn image_file_name(index: usize) -> String {
    format!("frame_{index:04}.png")
}

/// How a run is drawn. Builder-style: `RenderOptions::default().with_size(640, 480)`.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// The camera; framed from the scene's domain where it says nothing.
    pub camera: CameraSpec,
    /// The frames' images, `(width, height)` pixels.
    pub size: (u32, u32),
    /// The preview's frames, `(width, height)` pixels.
    pub preview_size: (u32, u32),
    /// Whether every frame is written as a PNG image.
    pub frames: bool,
    /// Whether the animated preview is written.
    pub preview: bool,
    /// The most frames the preview shows: a longer run shows every `k`-th frame, each
    /// for `k` frame intervals.
    pub max_preview_frames: usize,
    /// Where the images go; `DIR/render` if `None`.
    pub out: Option<PathBuf>,
    /// The speed drawn in the colour map's last colour, m/s; measured from the frames if
    /// `None`.
    pub max_speed: Option<f64>,
    /// The directory the scene's mesh paths are relative to; the one the run's
    /// checkpoint recorded, else the run directory, if `None`.
    pub scene_dir: Option<PathBuf>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            camera: CameraSpec::default(),
            size: (800, 600),
            preview_size: (400, 300),
            frames: true,
            preview: true,
            max_preview_frames: 120,
            out: None,
            max_speed: None,
            scene_dir: None,
        }
    }
}

impl RenderOptions {
    /// With `camera`.
    pub fn with_camera(mut self, camera: CameraSpec) -> Self {
        self.camera = camera;
        self
    }

    /// With frames of `width` x `height` pixels.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// With a preview of `width` x `height` pixels.
    pub fn with_preview_size(mut self, width: u32, height: u32) -> Self {
        self.preview_size = (width, height);
        self
    }

    /// With or without the frames' PNG images.
    pub fn with_frames(mut self, frames: bool) -> Self {
        self.frames = frames;
        self
    }

    /// With or without the preview.
    pub fn with_preview(mut self, preview: bool) -> Self {
        self.preview = preview;
        self
    }

    /// Writing into `out` rather than `DIR/render`.
    pub fn with_out(mut self, out: impl Into<PathBuf>) -> Self {
        self.out = Some(out.into());
        self
    }

    /// With `max_speed` m/s drawn in the colour map's last colour.
    pub fn with_max_speed(mut self, max_speed: f64) -> Self {
        self.max_speed = Some(max_speed);
        self
    }

    /// With mesh paths relative to `dir`.
    pub fn with_scene_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.scene_dir = Some(dir.into());
        self
    }

    /// The options of the preview that a scene's `output.preview` asks for, `None` when it
    /// asks for none; `source` is the scene file, named in errors.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] naming the file and the field `output.preview.camera` for a
    /// camera that does not parse.
    pub fn for_scene(scene: &scene::Scene, source: &Path) -> Result<Option<Self>> {
        let Some(desc) = &scene.output.preview else {
            return Ok(None);
        };
        let defaults = Self::default();
        let camera = match &desc.camera {
            Some(text) => text.parse().map_err(|e: RenderError| {
                RenderError::invalid(
                    format_args!("{}: field `output.preview.camera`", source.display()),
                    e.to_string(),
                )
            })?,
            None => CameraSpec::default(),
        };
        let (w, h) = desc.size.map_or(defaults.preview_size, |s| (s.width, s.height));
        Ok(Some(
            defaults
                .with_camera(camera)
                .with_preview_size(w, h)
                .with_frames(desc.frames),
        ))
    }

    /// The options of the preview that the scene of the run directory `dir` (its copy,
    /// [`scene::run::SCENE_FILE`]) asks for, as [`RenderOptions::for_scene`].
    ///
    /// # Errors
    /// [`RenderError::Scene`] naming the copy when it cannot be read or parsed; as
    /// [`RenderOptions::for_scene`].
    pub fn for_run(dir: &Path) -> Result<Option<Self>> {
        let path = dir.join(scene::run::SCENE_FILE);
        let text = std::fs::read_to_string(&path).map_err(|error| scene::SceneError::Io {
            path: path.clone(),
            error,
        })?;
        let scene: scene::Scene = scene::body::parse_json(&text, &path)?;
        Self::for_scene(&scene, &path)
    }

    fn check(&self) -> Result<()> {
        for (name, (w, h)) in [("size", self.size), ("preview size", self.preview_size)] {
            if !SIDE_RANGE.contains(&w) || !SIDE_RANGE.contains(&h) {
                return Err(RenderError::invalid(
                    name,
                    format!(
                        "{w} x {h} pixels: each side must be from {} to {}",
                        SIDE_RANGE.start(),
                        SIDE_RANGE.end()
                    ),
                ));
            }
        }
        if let Some(v) = self.max_speed
            && !(v.is_finite() && v > 0.0)
        {
            return Err(RenderError::invalid(
                "max speed",
                format!("{v} m/s; it must be a positive number"),
            ));
        }
        if self.max_preview_frames == 0 {
            return Err(RenderError::invalid("max preview frames", "must be at least 1"));
        }
        Ok(())
    }
}

/// An image in memory: 8-bit RGBA rows, top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `4 * width * height` bytes, red, green, blue and alpha of each pixel.
    pub rgba: Vec<u8>,
}

impl Image {
    /// The pixel at column `x` and row `y` (from the top left), `[r, g, b, a]`.
    ///
    /// # Panics
    /// When `(x, y)` lies outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside the image"
        );
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    fn from_pixmap(p: Pixmap) -> Self {
        Self {
            width: p.width(),
            height: p.height(),
            // Every pixel is opaque (the background is), so premultiplied is plain RGBA.
            rgba: p.take(),
        }
    }
}

/// A run opened for drawing: its scene, bodies and frame files read, the speed scale
/// fixed.
#[derive(Debug)]
pub struct Renderer {
    dir: PathBuf,
    view: RunView,
    camera: Camera,
    preview_camera: Camera,
    max_speed: f64,
}

impl Renderer {
    /// Opens the run directory `dir` for drawing with `options`.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] naming the option at fault, or `dir` when it is missing,
    /// is not a directory or holds no frame; [`RenderError::Scene`] naming the file for a
    /// scene, body mesh, frame or `bodies.jsonl` that cannot be read or makes no sense
    /// (a missing pose of a moving body is found when its frame is drawn).
    pub fn open(dir: &Path, options: &RenderOptions) -> Result<Self> {
        options.check()?;
        let view = RunView::open(dir, options.scene_dir.as_deref())?;
        let bounds = view.bounds();
        let camera = Camera::framed(&options.camera, &bounds, options.size.0, options.size.1)?;
        let preview_camera = Camera::framed(
            &options.camera,
            &bounds,
            options.preview_size.0,
            options.preview_size.1,
        )?;
        let max_speed = match options.max_speed {
            Some(v) => v,
            None => measured_max_speed(&view.frames)?,
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            view,
            camera,
            preview_camera,
            max_speed,
        })
    }

    /// The number of frames.
    pub fn frames(&self) -> usize {
        self.view.frames.len()
    }

    /// The camera of the frames' images.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The speed drawn in the colour map's last colour, m/s.
    pub fn max_speed(&self) -> f64 {
        self.max_speed
    }

    /// Draws frame `index` at the frames' size.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] for an index past the last frame or a moving body
    /// without a pose at it; [`RenderError::Scene`] naming the frame file when it cannot
    /// be read.
    pub fn draw(&self, index: usize) -> Result<Image> {
        let frame = self.read(index)?;
        self.draw_frame(index, &frame, &self.camera)
            .map(Image::from_pixmap)
    }

    fn read(&self, index: usize) -> Result<Frame> {
        let path = self.view.frames.get(index).ok_or_else(|| {
            RenderError::invalid(
                self.dir.display(),
                format!("no frame {index}: the run has {}", self.frames()),
            )
        })?;
        Ok(read_frame(path)?)
    }

    fn draw_frame(&self, index: usize, frame: &Frame, camera: &Camera) -> Result<Pixmap> {
        let look = draw::Look {
            camera,
            max_speed: self.max_speed,
        };
        draw::draw(&self.view, index, frame, &look)
    }
}

/// What [`render_run`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderReport {
    /// Frames of the run drawn.
    pub frames: usize,
    /// The PNG images written, in frame order.
    pub images: Vec<PathBuf>,
    /// The preview, if one was written.
    pub preview: Option<PathBuf>,
    /// The preview's size, bytes.
    pub preview_bytes: u64,
    /// The frames the preview shows.
    pub preview_frames: usize,
    /// The speed drawn in the colour map's last colour, m/s.
    pub max_speed: f64,
    /// The camera of the frames' images.
    pub camera: Camera,
    /// Wall-clock seconds of the whole render, reading included.
    pub seconds: f64,
}

/// Draws the run in `dir` as `options` asks: `frame_NNNN.png` for every frame and
/// `preview.gif`, in `DIR/render` unless `options.out` says otherwise. Images of an
/// earlier render there are replaced, and its frame images past this run's last frame
/// removed. Every file is written atomically.
///
/// # Errors
/// As [`Renderer::open`] and [`Renderer::draw`]; [`RenderError::Io`] naming the file that
/// cannot be written.
pub fn render_run(dir: &Path, options: &RenderOptions) -> Result<RenderReport> {
    let start = Instant::now();
    let renderer = Renderer::open(dir, options)?;
    let out = options.out.clone().unwrap_or_else(|| dir.join(RENDER_DIR));
    std::fs::create_dir_all(&out).map_err(|error| RenderError::Io {
        path: out.clone(),
        error,
    })?;
    let n = renderer.frames();
    if options.frames {
        remove_stale_images(&out, n)?;
    }
    // Every k-th frame in the preview, each shown for k frame intervals.
    let k = n.div_ceil(options.max_preview_frames).max(1);
    let preview_path = out.join(PREVIEW_FILE);
    let mut animation = if options.preview {
        let delay = (100.0 * k as f64 / renderer.view.scene.output.frame_rate.0).round();
        let samples = (0..6)
            .map(|s| (s * n / 6) / k * k)
            .collect::<std::collections::BTreeSet<_>>()
            .into_par_iter()
            .map(|i| renderer.draw_frame(i, &renderer.read(i)?, &renderer.preview_camera))
            .collect::<Result<Vec<_>>>()?;
        let (w, h) = options.preview_size;
        // GIF delays below 2 centiseconds are shown as 10 by most viewers.
        let delay = delay.clamp(2.0, u16::MAX as f64) as u16;
        Some(encode::Animation::new(&samples, w, h, delay, &preview_path)?)
    } else {
        None
    };
    let previewing = animation.is_some();
    let mut images = Vec::new();
    let mut shown = 0;
    let chunk = 4 * rayon::current_num_threads().max(1);
    for first in (0..n).step_by(chunk) {
        let drawn = (first..(first + chunk).min(n))
            .into_par_iter()
            .map(|i| -> Result<(Option<PathBuf>, Option<Pixmap>)> {
                let frame = renderer.read(i)?;
                let image = if options.frames {
                    let pixmap = renderer.draw_frame(i, &frame, &renderer.camera)?;
                    let path = out.join(image_file_name(i));
                    encode::write_file(&path, &encode::png(&pixmap, &path)?)?;
                    Some(path)
                } else {
                    None
                };
                let preview = if previewing && i % k == 0 {
                    Some(renderer.draw_frame(i, &frame, &renderer.preview_camera)?)
                } else {
                    None
                };
                Ok((image, preview))
            })
            .collect::<Result<Vec<_>>>()?;
        for (image, preview) in drawn {
            images.extend(image);
            if let (Some(a), Some(p)) = (animation.as_mut(), preview) {
                a.push(&p, &preview_path)?;
                shown += 1;
            }
        }
    }
    let (preview, preview_bytes) = match animation {
        Some(a) => {
            let bytes = a.finish(&preview_path)?;
            encode::write_file(&preview_path, &bytes)?;
            (Some(preview_path), bytes.len() as u64)
        }
        None => (None, 0),
    };
    Ok(RenderReport {
        frames: n,
        images,
        preview,
        preview_bytes,
        preview_frames: shown,
        max_speed: renderer.max_speed,
        camera: renderer.camera,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The largest over `frames` of each frame's 99th-percentile speed, m/s; 1 m/s when
/// every particle is at rest or there are none.
fn measured_max_speed(frames: &[PathBuf]) -> Result<f64> {
    let per_frame = frames
        .par_iter()
        .map(|path| -> Result<f64> {
            let frame = read_frame(path)?;
            let mut speeds: Vec<f64> = frame.velocities.iter().map(|v| v.norm()).collect();
            if speeds.is_empty() {
                return Ok(0.0);
            }
            let at = (0.99 * (speeds.len() - 1) as f64).round() as usize;
            let (_, v, _) = speeds.select_nth_unstable_by(at, f64::total_cmp);
            Ok(*v)
        })
        .collect::<Result<Vec<f64>>>()?;
    let max = per_frame.into_iter().fold(0.0, f64::max);
    Ok(if max > 0.0 { max } else { 1.0 })
}

/// Removes the frame images in `out` from index `n` on: an earlier render of a longer
/// run left them.
fn remove_stale_images(out: &Path, n: usize) -> Result<()> {
    let io = |error| RenderError::Io {
        path: out.to_path_buf(),
        error,
    };
    for entry in std::fs::read_dir(out).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name();
        let Some(index) = name
            .to_str()
            .and_then(|s| s.strip_prefix("frame_")?.strip_suffix(".png"))
            .filter(|d| d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok())
        else {
            continue;
        };
        if index >= n {
            std::fs::remove_file(entry.path()).map_err(|error| RenderError::Io {
                path: entry.path(),
                error,
            })?;
        }
    }
    Ok(())
}
