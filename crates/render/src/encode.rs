//! Images to files: a frame as a PNG (`png`), the preview as an animated GIF (`gif`).
//!
//! The GIF has one palette for all its frames, 255 colours that `color_quant`'s NeuQuant
//! learns from a few of the preview's own frames, and index 255 for "unchanged": each
//! frame after the first keeps only the box around the pixels whose colour index changed
//! since the frame before (the rest transparent, over a frame that is kept), so a still
//! background and still bodies cost nothing after the first frame. One palette also keeps
//! a colour from flickering between frames.

use std::borrow::Cow;
use std::path::Path;

use color_quant::NeuQuant;
use tiny_skia::Pixmap;

use crate::error::{RenderError, Result};

/// Colours in the preview's palette; the last index of the 256 is transparent.
const COLOURS: usize = 255;
/// The transparent index.
const UNCHANGED: u8 = 255;
/// NeuQuant's sampling factor: 1 looks at every pixel, 30 at one in 30 (its fastest);
/// 10 is its authors' default.
const SAMPLING: i32 = 10;

fn encode_error(path: &Path, e: impl std::fmt::Display) -> RenderError {
    RenderError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// `pixmap` as 8-bit RGB, dropping alpha: a frame is painted over an opaque background.
fn rgb(pixmap: &Pixmap) -> Vec<u8> {
    pixmap
        .pixels()
        .iter()
        .flat_map(|p| [p.red(), p.green(), p.blue()])
        .collect()
}

/// Encodes `pixmap` as an 8-bit RGB PNG; `path` names it in errors.
pub(crate) fn png(pixmap: &Pixmap, path: &Path) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, pixmap.width(), pixmap.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| encode_error(path, e))?;
    writer
        .write_image_data(&rgb(pixmap))
        .map_err(|e| encode_error(path, e))?;
    writer.finish().map_err(|e| encode_error(path, e))?;
    Ok(bytes)
}

/// Writes `bytes` to `path` atomically (a temporary file renamed into place).
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    scene::io::write_atomic(path, |w| {
        w.write_all(bytes).map_err(|error| scene::SceneError::Io {
            path: path.to_path_buf(),
            error,
        })
    })
    .map_err(|e| match e {
        scene::SceneError::Io { path, error } => RenderError::Io { path, error },
        other => RenderError::Scene(other),
    })
}

/// An animated GIF being built, frame by frame, in memory.
pub(crate) struct Animation {
    quant: NeuQuant,
    encoder: gif::Encoder<Vec<u8>>,
    /// The colour indices on show after the last frame.
    shown: Option<Vec<u8>>,
    width: u16,
    height: u16,
    /// Centiseconds each frame stays.
    delay: u16,
}

impl Animation {
    /// Starts an animation of `width` x `height` pixels whose palette is learnt from
    /// `samples` (frames of that size), each frame shown `delay` centiseconds; `path`
    /// names it in errors.
    pub(crate) fn new(samples: &[Pixmap], width: u32, height: u32, delay: u16, path: &Path) -> Result<Self> {
        let too_large = || {
            encode_error(
                path,
                format!("{width} x {height} pixels is more than a GIF holds"),
            )
        };
        let w = u16::try_from(width).map_err(|_| too_large())?;
        let h = u16::try_from(height).map_err(|_| too_large())?;
        let pixels: Vec<u8> = samples.iter().flat_map(|p| p.data().iter().copied()).collect();
        let quant = NeuQuant::new(SAMPLING, COLOURS, &pixels);
        let mut palette = quant.color_map_rgb();
        palette.resize(3 * 256, 0);
        let mut encoder = gif::Encoder::new(Vec::new(), w, h, &palette).map_err(|e| encode_error(path, e))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| encode_error(path, e))?;
        Ok(Self {
            quant,
            encoder,
            shown: None,
            width: w,
            height: h,
            delay,
        })
    }

    /// The palette index of every pixel of `pixmap`.
    fn indices(&self, pixmap: &Pixmap) -> Vec<u8> {
        let mut last: Option<([u8; 4], u8)> = None;
        pixmap
            .data()
            .chunks_exact(4)
            .map(|c| {
                let px = [c[0], c[1], c[2], c[3]];
                match last {
                    Some((seen, index)) if seen == px => index,
                    _ => {
                        let index = self.quant.index_of(&px) as u8;
                        last = Some((px, index));
                        index
                    }
                }
            })
            .collect()
    }

    /// Adds `pixmap` (of the animation's size) as the next frame.
    pub(crate) fn push(&mut self, pixmap: &Pixmap, path: &Path) -> Result<()> {
        let (w, h) = (self.width as usize, self.height as usize);
        if pixmap.width() as usize != w || pixmap.height() as usize != h {
            return Err(encode_error(path, "a frame of another size"));
        }
        let now = self.indices(pixmap);
        let mut frame = gif::Frame {
            delay: self.delay,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        match &self.shown {
            None => {
                frame.width = self.width;
                frame.height = self.height;
                frame.buffer = Cow::Borrowed(&now);
                self.encoder
                    .write_frame(&frame)
                    .map_err(|e| encode_error(path, e))?;
            }
            Some(before) => {
                // The box around the changed pixels; one transparent pixel if none changed.
                let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
                for y in 0..h {
                    for x in 0..w {
                        if now[y * w + x] != before[y * w + x] {
                            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                        }
                    }
                }
                if x1 == 0 {
                    (x0, y0, x1, y1) = (0, 0, 1, 1);
                }
                let mut buffer = Vec::with_capacity((x1 - x0) * (y1 - y0));
                for y in y0..y1 {
                    for x in x0..x1 {
                        let i = y * w + x;
                        buffer.push(if now[i] == before[i] { UNCHANGED } else { now[i] });
                    }
                }
                // The box lies inside the image, whose sides fit in u16.
                frame.left = x0 as u16;
                frame.top = y0 as u16;
                frame.width = (x1 - x0) as u16;
                frame.height = (y1 - y0) as u16;
                frame.transparent = Some(UNCHANGED);
                frame.buffer = Cow::Owned(buffer);
                self.encoder
                    .write_frame(&frame)
                    .map_err(|e| encode_error(path, e))?;
            }
        }
        self.shown = Some(now);
        Ok(())
    }

    /// The finished file's bytes.
    pub(crate) fn finish(self, path: &Path) -> Result<Vec<u8>> {
        self.encoder.into_inner().map_err(|e| encode_error(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiny_skia::{Color, Paint, Rect, Transform};

    fn square(x: f32) -> Pixmap {
        let mut p = Pixmap::new(32, 16).unwrap();
        p.fill(Color::from_rgba8(240, 240, 240, 255));
        let mut paint = Paint::default();
        paint.set_color_rgba8(200, 30, 30, 255);
        p.fill_rect(
            Rect::from_xywh(x, 4.0, 4.0, 4.0).unwrap(),
            &paint,
            Transform::identity(),
            None,
        );
        p
    }

    #[test]
    fn a_later_frame_holds_only_what_changed() {
        let path = Path::new("test.gif");
        let frames = [square(2.0), square(6.0), square(6.0)];
        let mut gif = Animation::new(&frames, 32, 16, 4, path).unwrap();
        for f in &frames {
            gif.push(f, path).unwrap();
        }
        let bytes = gif.finish(path).unwrap();
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(bytes.as_slice()).unwrap();
        let mut boxes = Vec::new();
        while let Some(f) = decoder.read_next_frame().unwrap() {
            boxes.push((f.left, f.top, f.width, f.height, f.delay, f.transparent));
        }
        assert_eq!(
            boxes,
            [
                (0, 0, 32, 16, 4, None),
                // The square moved from x 2..6 to 6..10: the box covers both.
                (2, 4, 8, 4, 4, Some(UNCHANGED)),
                // Nothing changed: one transparent pixel keeps the frame's time.
                (0, 0, 1, 1, 4, Some(UNCHANGED)),
            ]
        );
    }

    #[test]
    fn a_png_is_rgb_of_the_pixmap_size() {
        let bytes = png(&square(0.0), Path::new("x.png")).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let reader = decoder.read_info().unwrap();
        let info = reader.info();
        assert_eq!(
            (info.width, info.height, info.color_type),
            (32, 16, png::ColorType::Rgb)
        );
    }
}
