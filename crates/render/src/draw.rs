//! Drawing one frame: the bodies' surfaces and the particles, sorted by depth and painted
//! far to near with `tiny-skia`, then the time label and the speed legend.
//!
//! * A particle is a disc of the particle's radius (half the spacing) at its depth,
//!   coloured by its speed through [`crate::colormap::viridis`] and shaded as a sphere lit
//!   from the upper left (a radial gradient from a highlight to a darker rim).
//! * A body's triangles are shaded by the angle between their normal and the light
//!   (two-sided). A solid shows the faces turned to the camera; a container shows the
//!   faces turned away, so its near walls are left out and what it holds shows; a shell
//!   shows both, each a third opaque, so fluid behind or below it still shows. Only the
//!   pieces inside the scene's domain are drawn.
//! * Painting far to near is exact for discs; a large triangle is split until its edges
//!   are at most [`SPLIT`] of the bounds' diagonal, so that its pieces sort among the
//!   particles around them. A piece sorts at the depth of its farthest corner: a
//!   particle resting on a surface lies in front of the surface where the two overlap in
//!   the image, and would be painted over by the near half of a piece sorted by its
//!   centre.

use scene::readback::Frame;
use sdf_grid::Side;
use sdf_grid::math::{Aabb, Point, Real, Vector};
use tiny_skia::{
    Color, FillRule, GradientStop, Paint, PathBuilder, Pixmap, RadialGradient, Shader, SpreadMode, Transform,
};

use crate::camera::Camera;
use crate::colormap::viridis;
use crate::error::{RenderError, Result};
use crate::run_dir::{RunView, to_world};
use crate::text;

/// The background, sRGB.
pub const BACKGROUND: [u8; 3] = [0xf4, 0xf4, 0xf2];
/// A body's colour before shading, sRGB: a grey, so particles stand apart by hue.
pub const BODY: [u8; 3] = [0x8c, 0x96, 0xa0];
/// A shell's colour before shading, sRGB: a darker grey than [`BODY`], so that a thin
/// wall stands apart from the solid behind it.
pub const SHELL: [u8; 3] = [0x4c, 0x56, 0x66];
/// The longest edge of a drawn triangle piece, as a fraction of the bounds' diagonal.
pub const SPLIT: Real = 1.0 / 40.0;
/// How many times a triangle is split in four at most.
const MAX_SPLITS: u32 = 6;

/// One thing to paint, at its depth.
enum Shape {
    Triangle([(f32, f32); 3], [u8; 4]),
    Disc { x: f32, y: f32, r: f32, rgb: [u8; 3] },
}

/// Everything a frame is drawn with besides the run: the camera and the speed scale.
pub(crate) struct Look<'a> {
    pub(crate) camera: &'a Camera,
    /// The speed drawn in the colour map's last colour, m/s.
    pub(crate) max_speed: Real,
}

/// Draws `frame` (index `index` of `view`) as `look` sees it.
pub(crate) fn draw(view: &RunView, index: usize, frame: &Frame, look: &Look) -> Result<Pixmap> {
    let cam = look.camera;
    let mut pixmap = Pixmap::new(cam.width, cam.height).ok_or_else(|| {
        RenderError::invalid(
            "size",
            format!("{} x {} pixels is too large", cam.width, cam.height),
        )
    })?;
    let [r, g, b] = BACKGROUND;
    pixmap.fill(Color::from_rgba8(r, g, b, 255));

    let mut shapes: Vec<(Real, Shape)> = Vec::with_capacity(frame.len());
    let domain = view.bounds();
    let diagonal = domain.extents().norm();
    let light = light(cam);
    for (k, body) in view.bodies.iter().enumerate() {
        let pose = view.pose(k, index)?;
        let alpha = match body.side {
            // Both faces of a shell are drawn, one over the other where it is flat.
            Side::Shell => 100,
            Side::Solid => 235,
            Side::Inverted => 200,
        };
        let vertices: Vec<Point> = body
            .triangles
            .vertices
            .iter()
            .map(|v| to_world(&pose, v))
            .collect();
        for t in &body.triangles.triangles {
            let corners = t.map(|i| vertices[i as usize]);
            let normal = (corners[1] - corners[0]).cross(&(corners[2] - corners[0]));
            if normal.norm() == 0.0 {
                continue;
            }
            let normal = normal.normalize();
            let centroid = Point::from((corners[0].coords + corners[1].coords + corners[2].coords) / 3.0);
            let facing = normal.dot(&(centroid - cam.eye)) < 0.0;
            let shown = match body.side {
                Side::Shell => true,
                Side::Solid => facing,
                Side::Inverted => !facing,
            };
            if !shown {
                continue;
            }
            let shade = 0.45 + 0.55 * normal.dot(&light).abs();
            let base = if body.side == Side::Shell { SHELL } else { BODY };
            let rgba = {
                let [r, g, b] = base.map(|c| (c as Real * shade).round() as u8);
                [r, g, b, alpha]
            };
            // What lies outside the domain is cut away: a basin's walls that rise past
            // the domain's top end there, open, as the fluid sees them.
            let kept = clip_to_box(&corners, &domain);
            for k in 2..kept.len() {
                let piece = [kept[0], kept[k - 1], kept[k]];
                split(&piece, SPLIT * diagonal, MAX_SPLITS, &mut |piece| {
                    push_triangle(cam, piece, rgba, &mut shapes);
                });
            }
        }
    }
    let radius = 0.5 * view.spacing();
    for (p, v) in frame.positions.iter().zip(&frame.velocities) {
        let Some(q) = cam.project(p) else {
            continue;
        };
        let r = radius * cam.scale_at(q.depth);
        let outside =
            q.x + r < 0.0 || q.y + r < 0.0 || q.x - r > cam.width as Real || q.y - r > cam.height as Real;
        if outside {
            continue;
        }
        let rgb = viridis(v.norm() / look.max_speed);
        shapes.push((
            q.depth,
            Shape::Disc {
                x: q.x as f32,
                y: q.y as f32,
                r: r.max(0.5) as f32,
                rgb,
            },
        ));
    }
    // Far to near; a stable sort keeps equal depths in the order above.
    shapes.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, shape) in &shapes {
        paint(&mut pixmap, shape);
    }
    text::overlay(&mut pixmap, frame.time, look.max_speed);
    Ok(pixmap)
}

/// The part of triangle `corners` inside `bounds`, a convex polygon (empty when none is),
/// cut plane by plane (Sutherland and Hodgman).
fn clip_to_box(corners: &[Point; 3], bounds: &Aabb) -> Vec<Point> {
    let mut polygon = corners.to_vec();
    for axis in 0..3 {
        for (limit, below) in [(bounds.min[axis], false), (bounds.max[axis], true)] {
            if polygon.is_empty() {
                return polygon;
            }
            // How far inside the plane a point is: positive inside.
            let inside = |p: &Point| if below { limit - p[axis] } else { p[axis] - limit };
            let mut cut = Vec::with_capacity(polygon.len() + 1);
            for (i, a) in polygon.iter().enumerate() {
                let b = &polygon[(i + 1) % polygon.len()];
                let (da, db) = (inside(a), inside(b));
                if da >= 0.0 {
                    cut.push(*a);
                }
                if (da >= 0.0) != (db >= 0.0) {
                    cut.push(a + (b - a) * (da / (da - db)));
                }
            }
            polygon = cut;
        }
    }
    polygon
}

/// Calls `emit` with `corners` split in four (at the edges' midpoints) until every edge
/// is at most `longest`, or `splits` times.
fn split(corners: &[Point; 3], longest: Real, splits: u32, emit: &mut impl FnMut(&[Point; 3])) {
    let [a, b, c] = corners;
    let edge = (b - a).norm().max((c - b).norm()).max((a - c).norm());
    if splits == 0 || edge <= longest {
        emit(corners);
        return;
    }
    let mid = |p: &Point, q: &Point| Point::from((p.coords + q.coords) * 0.5);
    let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
    for piece in [[*a, ab, ca], [ab, *b, bc], [ca, bc, *c], [ab, bc, ca]] {
        split(&piece, longest, splits - 1, emit);
    }
}

fn push_triangle(cam: &Camera, corners: &[Point; 3], rgba: [u8; 4], shapes: &mut Vec<(Real, Shape)>) {
    let mut points = [(0.0f32, 0.0f32); 3];
    let mut depth = 0.0;
    for (slot, c) in points.iter_mut().zip(corners) {
        // A triangle reaching behind the eye is left out rather than clipped.
        let Some(q) = cam.project(c) else {
            return;
        };
        *slot = (q.x as f32, q.y as f32);
        depth = q.depth.max(depth);
    }
    let (w, h) = (cam.width as f32, cam.height as f32);
    let outside = points.iter().all(|p| p.0 < 0.0)
        || points.iter().all(|p| p.1 < 0.0)
        || points.iter().all(|p| p.0 > w)
        || points.iter().all(|p| p.1 > h);
    if !outside {
        shapes.push((depth, Shape::Triangle(points, rgba)));
    }
}

/// The colour `rgb` scaled by `f` (towards black below 1) or mixed towards white by
/// `f - 1` above 1.
fn tone(rgb: [u8; 3], f: f32) -> Color {
    let c = rgb.map(|c| {
        let c = c as f32 / 255.0;
        if f <= 1.0 {
            c * f
        } else {
            c + (1.0 - c) * (f - 1.0)
        }
    });
    Color::from_rgba(c[0], c[1], c[2], 1.0).unwrap_or(Color::BLACK)
}

fn paint(pixmap: &mut Pixmap, shape: &Shape) {
    match *shape {
        Shape::Triangle(p, [r, g, b, a]) => {
            let mut pb = PathBuilder::new();
            pb.move_to(p[0].0, p[0].1);
            pb.line_to(p[1].0, p[1].1);
            pb.line_to(p[2].0, p[2].1);
            pb.close();
            let Some(path) = pb.finish() else {
                return;
            };
            let mut paint = Paint::default();
            paint.set_color_rgba8(r, g, b, a);
            // Without anti-aliasing the pieces of a surface tile it with no seams.
            paint.anti_alias = false;
            pixmap.fill_path(&path, &paint, FillRule::Winding, Transform::identity(), None);
        }
        Shape::Disc { x, y, r, rgb } => {
            let Some(path) = PathBuilder::from_circle(x, y, r) else {
                return;
            };
            let shader = if r < 1.5 {
                Shader::SolidColor(tone(rgb, 1.0))
            } else {
                // A two-point gradient from a highlight up and to the left of the centre
                // to the rim: a sphere lit from the upper left.
                let focus = tiny_skia::Point::from_xy(x - 0.35 * r, y - 0.35 * r);
                let stops = vec![
                    GradientStop::new(0.0, tone(rgb, 1.45)),
                    GradientStop::new(0.45, tone(rgb, 1.0)),
                    GradientStop::new(1.0, tone(rgb, 0.6)),
                ];
                RadialGradient::new(
                    focus,
                    0.0,
                    tiny_skia::Point::from_xy(x, y),
                    r,
                    stops,
                    SpreadMode::Pad,
                    Transform::identity(),
                )
                .unwrap_or(Shader::SolidColor(tone(rgb, 1.0)))
            };
            let paint = Paint {
                shader,
                ..Paint::default()
            };
            pixmap.fill_path(&path, &paint, FillRule::Winding, Transform::identity(), None);
        }
    }
}

/// The world direction towards the light for `cam`, a unit vector: from the upper left,
/// behind the eye.
fn light(cam: &Camera) -> Vector {
    (-0.4 * cam.right() + 0.6 * cam.up - 0.7 * cam.forward()).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitting_bounds_every_edge_and_keeps_the_area() {
        let corners = [
            Point::origin(),
            Point::new(1.0, 0.0, 0.0),
            Point::new(0.0, 1.0, 0.0),
        ];
        let mut area = 0.0;
        let mut pieces = 0;
        split(&corners, 0.3, MAX_SPLITS, &mut |p| {
            let edge = (p[1] - p[0])
                .norm()
                .max((p[2] - p[1]).norm())
                .max((p[0] - p[2]).norm());
            assert!(edge <= 0.3 + 1e-12, "{edge}");
            area += 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            pieces += 1;
        });
        assert_eq!(pieces, 64);
        assert!((area - 0.5).abs() < 1e-12, "{area}");
        // The depth limit stops a tiny bound from splitting forever.
        let mut pieces = 0;
        split(&corners, 1e-9, 2, &mut |_| pieces += 1);
        assert_eq!(pieces, 16);
    }

    #[test]
    fn clipping_keeps_what_lies_inside_the_box() {
        let unit = Aabb::new(Point::origin(), Point::new(1.0, 1.0, 1.0));
        let area = |p: &[Point]| {
            (2..p.len())
                .map(|k| 0.5 * (p[k - 1] - p[0]).cross(&(p[k] - p[0])).norm())
                .sum::<Real>()
        };
        // Inside: kept whole.
        let inside = [
            Point::new(0.1, 0.1, 0.5),
            Point::new(0.9, 0.1, 0.5),
            Point::new(0.1, 0.9, 0.5),
        ];
        assert_eq!(clip_to_box(&inside, &unit), inside.to_vec());
        // Half past the top (y = 1): a quadrilateral of the lower part.
        let tall = [
            Point::new(0.0, 0.0, 0.5),
            Point::new(1.0, 0.0, 0.5),
            Point::new(0.0, 2.0, 0.5),
        ];
        let cut = clip_to_box(&tall, &unit);
        assert_eq!(cut.len(), 4);
        assert!(cut.iter().all(|p| p.y <= 1.0 + 1e-12));
        assert!((area(&cut) - 0.75).abs() < 1e-12, "{}", area(&cut));
        // Outside: nothing.
        let away = tall.map(|p| p + Vector::new(0.0, 0.0, 3.0));
        assert!(clip_to_box(&away, &unit).is_empty());
    }

    #[test]
    fn tones_darken_and_lighten() {
        let c = tone([200, 100, 0], 0.5);
        assert!((c.red() - 100.0 / 255.0).abs() < 1e-6 && c.blue() == 0.0);
        let c = tone([200, 100, 0], 2.0);
        assert!((c.red() - 1.0).abs() < 1e-6 && (c.blue() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_light_comes_from_the_upper_left_in_front() {
        let spec = crate::camera::CameraSpec::default();
        let bounds = Aabb::new(Point::origin(), Point::new(1.0, 1.0, 1.0));
        let cam = Camera::framed(&spec, &bounds, 100, 100).unwrap();
        let l = light(&cam);
        assert!(l.dot(&cam.up) > 0.0 && l.dot(&cam.right()) < 0.0 && l.dot(&cam.forward()) < 0.0);
    }
}
