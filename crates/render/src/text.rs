//! The writing on a frame: the time label at the top left and the speed legend (the
//! colour map as a bar, with the speeds at its ends) at the bottom left.
//!
//! Text is set in the public-domain 8x8 bitmap font of the `font8x8` crate (its ASCII
//! table only), each lit cell filled as a square of `scale` pixels, `scale` growing with
//! the image's height. A vector font would need a font file shipped with the crate and a
//! glyph rasteriser beside `tiny-skia`; the label is a handful of digits, which an 8x8
//! font draws legibly at every size a preview has.

use tiny_skia::{
    Color, FillRule, GradientStop, LinearGradient, Paint, PathBuilder, Pixmap, Rect, SpreadMode, Transform,
};

use crate::colormap;

/// The text's colour, sRGB.
const INK: [u8; 3] = [0x20, 0x20, 0x20];

/// The size of a font cell, pixels, for an image `height` pixels high: 1 up to 449
/// pixels, 2 up to 749, and so on.
pub(crate) fn scale_for(height: u32) -> u32 {
    (height + 150) / 300
}

/// Draws the time label and the legend on `pixmap`.
pub(crate) fn overlay(pixmap: &mut Pixmap, time: f64, max_speed: f64) {
    let s = scale_for(pixmap.height()).max(1) as f32;
    let label = format!("t = {time:.3} s");
    let pad = 4.0 * s;
    backdrop(
        pixmap,
        pad,
        pad,
        text_width(&label, s) + 2.0 * pad,
        8.0 * s + 2.0 * pad,
    );
    write(pixmap, 2.0 * pad, 2.0 * pad, s, &label);

    let legend = format!("0 - {} m/s", speed_text(max_speed));
    let bar = (48.0 * s, 8.0 * s);
    let height = bar.1 + 2.0 * pad;
    let top = pixmap.height() as f32 - pad - height;
    backdrop(
        pixmap,
        pad,
        top,
        bar.0 + text_width(&legend, s) + 4.0 * pad,
        height,
    );
    let stops = colormap::stops()
        .map(|(t, [r, g, b])| GradientStop::new(t, Color::from_rgba8(r, g, b, 255)))
        .collect();
    let (x0, y0) = (2.0 * pad, top + pad);
    if let (Some(shader), Some(rect)) = (
        LinearGradient::new(
            tiny_skia::Point::from_xy(x0, 0.0),
            tiny_skia::Point::from_xy(x0 + bar.0, 0.0),
            stops,
            SpreadMode::Pad,
            Transform::identity(),
        ),
        Rect::from_xywh(x0, y0, bar.0, bar.1),
    ) {
        let paint = Paint {
            shader,
            ..Paint::default()
        };
        pixmap.fill_rect(rect, &paint, Transform::identity(), None);
    }
    write(pixmap, x0 + bar.0 + pad, y0, s, &legend);
}

/// A speed for the legend: three significant digits, at most.
fn speed_text(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn text_width(text: &str, s: f32) -> f32 {
    8.0 * s * text.chars().count() as f32
}

/// A light panel under text, so that it reads over particles and bodies.
fn backdrop(pixmap: &mut Pixmap, x: f32, y: f32, w: f32, h: f32) {
    if let Some(rect) = Rect::from_xywh(x, y, w, h) {
        let mut paint = Paint::default();
        paint.set_color_rgba8(0xff, 0xff, 0xff, 200);
        pixmap.fill_rect(rect, &paint, Transform::identity(), None);
    }
}

/// Writes `text` with its top-left corner at `(x, y)`, in cells of `s` pixels; a
/// character outside ASCII is drawn as `?`.
pub(crate) fn write(pixmap: &mut Pixmap, x: f32, y: f32, s: f32, text: &str) {
    let mut pb = PathBuilder::new();
    for (k, c) in text.chars().enumerate() {
        let code = if c.is_ascii() { c as usize } else { '?' as usize };
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                // Bit 0 is the leftmost cell.
                if bits >> col & 1 == 1
                    && let Some(rect) =
                        Rect::from_xywh(x + (8 * k + col) as f32 * s, y + row as f32 * s, s, s)
                {
                    pb.push_rect(rect);
                }
            }
        }
    }
    if let Some(path) = pb.finish() {
        let mut paint = Paint::default();
        let [r, g, b] = INK;
        paint.set_color_rgba8(r, g, b, 255);
        paint.anti_alias = false;
        pixmap.fill_path(&path, &paint, FillRule::Winding, Transform::identity(), None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inked(p: &Pixmap) -> usize {
        p.pixels()
            .iter()
            .filter(|c| c.red() == INK[0] && c.green() == INK[1])
            .count()
    }

    #[test]
    fn a_glyph_lights_its_cells_and_a_space_none() {
        let mut p = Pixmap::new(40, 20).unwrap();
        write(&mut p, 0.0, 0.0, 1.0, " ");
        assert_eq!(inked(&p), 0);
        write(&mut p, 0.0, 0.0, 1.0, "1");
        let ones: u32 = font8x8::legacy::BASIC_LEGACY['1' as usize]
            .iter()
            .map(|r| r.count_ones())
            .sum();
        assert_eq!(inked(&p), ones as usize);
        let mut q = Pixmap::new(40, 20).unwrap();
        write(&mut q, 0.0, 0.0, 2.0, "1");
        assert_eq!(inked(&q), 4 * ones as usize);
    }

    #[test]
    fn cells_grow_with_the_image_and_speeds_keep_three_digits() {
        assert_eq!(
            (scale_for(200), scale_for(300), scale_for(600), scale_for(1080)),
            (1, 1, 2, 4)
        );
        assert_eq!(speed_text(2.3456), "2.35");
        assert_eq!(speed_text(23.456), "23.5");
        assert_eq!(speed_text(234.56), "235");
    }
}
