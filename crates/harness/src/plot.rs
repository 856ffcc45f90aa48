//! SVG line plots for the studies: error against time step on log-log axes, wall time
//! against error.
//!
//! [`line_plot_svg`] draws each [`Series`] as a line with a marker at every point, with a
//! legend, axis descriptions and a title. The SVG backend writes text as `<text>` elements,
//! so no font is needed to make the file; the viewer picks a sans-serif face. The drawing is
//! 800 × 600 px.

use std::ops::Range;
use std::path::Path;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{HarnessError, Result};
use scene::io::write_string;

/// Width and height of the drawing (px).
const SIZE: (u32, u32) = (800, 600);

/// One line of a plot: its points in the units of the plot's axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// `(x, y)` points, drawn in this order.
    pub points: Vec<(f64, f64)>,
}

/// What a plot says around its lines.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    /// The caption above the plot.
    pub title: String,
    /// The description of the x axis, with its unit (`"time step dt (s)"`).
    pub x_label: String,
    /// The description of the y axis, with its unit (`"position error (m)"`).
    pub y_label: String,
    /// Whether the x axis is logarithmic (base 10).
    pub log_x: bool,
    /// Whether the y axis is logarithmic (base 10).
    pub log_y: bool,
}

/// Draws the series as lines with markers into an SVG file at `path` (written atomically).
///
/// Points with a non-finite coordinate, or a non-positive one on a logarithmic axis, are
/// left out of the drawing; a series left with no point is listed in the legend as
/// `"<label> (no data)"`. With no point at all the file is still a valid SVG: axes over a
/// default range and a "no data" note.
pub fn line_plot_svg(path: &Path, spec: &PlotSpec, series: &[Series]) -> Result<()> {
    let kept: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| {
            let keep = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
            s.points
                .iter()
                .copied()
                .filter(|&(x, y)| keep(x, spec.log_x) && keep(y, spec.log_y))
                .collect()
        })
        .collect();
    let x = axis_range(kept.iter().flatten().map(|p| p.0), spec.log_x);
    let y = axis_range(kept.iter().flatten().map(|p| p.1), spec.log_y);
    let mut svg = String::new();
    let drawn = {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        match (spec.log_x, spec.log_y) {
            (false, false) => draw(&root, spec, series, &kept, x, y),
            (true, false) => draw(&root, spec, series, &kept, x.log_scale(), y),
            (false, true) => draw(&root, spec, series, &kept, x, y.log_scale()),
            (true, true) => draw(&root, spec, series, &kept, x.log_scale(), y.log_scale()),
        }
        .and_then(|()| root.present())
    };
    drawn.map_err(|e| HarnessError::Invalid {
        context: path.display().to_string(),
        message: format!("cannot draw the plot: {e}"),
    })?;
    Ok(write_string(path, &svg)?)
}

type DrawResult = std::result::Result<(), DrawingAreaErrorKind<std::io::Error>>;

fn draw<X, Y>(
    root: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    spec: &PlotSpec,
    series: &[Series],
    kept: &[Vec<(f64, f64)>],
    x: X,
    y: Y,
) -> DrawResult
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(&spec.title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(&spec.x_label)
        .y_desc(&spec.y_label)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()?;
    for (i, (s, points)) in series.iter().zip(kept).enumerate() {
        let style = Palette99::pick(i).stroke_width(2);
        let label = if points.is_empty() {
            format!("{} (no data)", s.label)
        } else {
            s.label.clone()
        };
        chart
            .draw_series(LineSeries::new(points.iter().copied(), style).point_size(3))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    if !series.is_empty() {
        let corner = match legend_corner(kept, &chart.x_range(), &chart.y_range(), spec) {
            (true, true) => SeriesLabelPosition::UpperRight,
            (false, true) => SeriesLabelPosition::UpperLeft,
            (true, false) => SeriesLabelPosition::LowerRight,
            (false, false) => SeriesLabelPosition::LowerLeft,
        };
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
    }
    if kept.iter().all(Vec::is_empty) {
        let (px, py) = chart.plotting_area().get_pixel_range();
        let centre = ((px.start + px.end) / 2, (py.start + py.end) / 2);
        let style = TextStyle::from(("sans-serif", 20).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
        root.draw(&Text::new("no data", centre, style))?;
    }
    Ok(())
}

/// The corner for the legend, as `(right, upper)`: the one with the fewest points in the
/// box the legend takes (about 30 % of the width, 20 % of the height), preferring upper
/// right, then upper left, lower right, lower left.
fn legend_corner(kept: &[Vec<(f64, f64)>], x: &Range<f64>, y: &Range<f64>, spec: &PlotSpec) -> (bool, bool) {
    let fraction = |v: f64, r: &Range<f64>, log: bool| {
        if log {
            (v / r.start).ln() / (r.end / r.start).ln()
        } else {
            (v - r.start) / (r.end - r.start)
        }
    };
    let corners = [(true, true), (false, true), (true, false), (false, false)];
    let near = |(right, upper): (bool, bool)| {
        let points = kept.iter().flatten();
        points
            .filter(|&&(px, py)| {
                let (fx, fy) = (fraction(px, x, spec.log_x), fraction(py, y, spec.log_y));
                (if right { fx > 0.7 } else { fx < 0.3 }) && (if upper { fy > 0.8 } else { fy < 0.2 })
            })
            .count()
    };
    corners
        .into_iter()
        .min_by_key(|&c| near(c))
        .unwrap_or((true, true))
}

/// The range of an axis over `values`, padded so that no marker sits on the frame; a
/// default range when there is no value.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        return if log { 1.0..10.0 } else { 0.0..1.0 };
    }
    if log {
        // A twentieth of the decades spanned on each side, or half a decade for one value.
        let pad = if lo < hi {
            (hi / lo).powf(0.05)
        } else {
            10f64.sqrt()
        };
        (lo / pad)..(hi * pad)
    } else {
        let span = hi - lo;
        let pad = if span > 0.0 && span.is_finite() {
            0.05 * span
        } else {
            (0.1 * lo.abs()).max(0.5)
        };
        (lo - pad)..(hi + pad)
    }
}

/// A tick label: plain decimals between 1e-3 and 1e5, otherwise scientific (`2.5e-7`),
/// with at most four significant digits and no trailing zeros.
fn tick_label(v: &f64) -> String {
    // Rounded to four significant digits first, so that 0.000999… is labelled as 0.001.
    let v = format!("{v:.3e}").parse::<f64>().unwrap_or(*v);
    let a = v.abs();
    if a == 0.0 {
        return "0".to_string();
    }
    if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.3e}");
        match s.split_once('e') {
            Some((mantissa, exponent)) if mantissa.contains('.') => {
                format!(
                    "{}e{exponent}",
                    mantissa.trim_end_matches('0').trim_end_matches('.')
                )
            }
            _ => s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("harness-plot-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn spec(log: bool) -> PlotSpec {
        PlotSpec {
            title: "Error against time step".into(),
            x_label: "time step dt (s)".into(),
            y_label: "position error (m)".into(),
            log_x: log,
            log_y: log,
        }
    }

    fn series(label: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
        }
    }

    /// The file parses as XML far enough to trust a viewer with it: one `<svg>` root, closed.
    fn assert_svg(text: &str) {
        assert!(
            text.trim_start().starts_with("<svg"),
            "{}",
            &text[..text.len().min(200)]
        );
        assert!(text.trim_end().ends_with("</svg>"));
        assert_eq!(text.matches("<svg").count(), 1);
    }

    #[test]
    fn a_log_log_plot_names_its_series_and_axes() {
        let d = scratch("loglog");
        let p = d.join("error.svg");
        let dts = [1e-4, 1e-3, 1e-2];
        let s = [
            series("penetration", dts.iter().map(|&dt| (dt, 3.0 * dt)).collect()),
            series(
                "predictive & exact",
                dts.iter().map(|&dt| (dt, 1e-9 * dt)).collect(),
            ),
        ];
        line_plot_svg(&p, &spec(true), &s).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_svg(&text);
        for label in [
            "Error against time step",
            "time step dt (s)",
            "position error (m)",
            "penetration",
            "predictive &amp; exact",
        ] {
            assert!(text.contains(label), "{label} missing");
        }
        assert!(text.contains("<polyline"), "lines are drawn");
        assert!(text.contains("<circle"), "markers are drawn");
        assert!(!text.contains("no data"));
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            1,
            "no temporary file is left"
        );
    }

    #[test]
    fn points_a_log_axis_cannot_show_are_left_out() {
        let d = scratch("nonpositive");
        let p = d.join("wall.svg");
        let s = [
            series(
                "mixed",
                vec![
                    (0.0, 1.0),
                    (-1.0, 2.0),
                    (1e-3, 0.0),
                    (1e-2, 1e-5),
                    (1e-1, f64::NAN),
                ],
            ),
            series("none left", vec![(0.0, 0.0), (f64::INFINITY, 1.0)]),
        ];
        line_plot_svg(&p, &spec(true), &s).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_svg(&text);
        assert!(text.contains("none left (no data)"));
        assert!(!text.contains("mixed (no data)"));
        assert!(
            !text.contains("NaN") && !text.contains("inf"),
            "no non-finite coordinate is written"
        );

        // The same points on linear axes keep the zeros and negatives.
        line_plot_svg(&p, &spec(false), &s).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_svg(&text);
        assert!(!text.contains("(no data)"), "(0, 0) is a point on linear axes");
    }

    #[test]
    fn empty_input_is_still_an_svg() {
        let d = scratch("empty");
        for (name, s) in [
            ("none.svg", vec![]),
            ("empty.svg", vec![series("nothing", vec![])]),
        ] {
            let p = d.join(name);
            line_plot_svg(&p, &spec(true), &s).unwrap();
            let text = std::fs::read_to_string(&p).unwrap();
            assert_svg(&text);
            assert!(text.contains("no data"), "{name}");
            assert!(text.contains("time step dt (s)"), "{name}");
        }
        let text = std::fs::read_to_string(d.join("empty.svg")).unwrap();
        assert!(text.contains("nothing (no data)"));
    }

    #[test]
    fn an_unwritable_path_is_named() {
        let d = scratch("unwritable");
        let file = d.join("not-a-folder");
        std::fs::write(&file, "x").unwrap();
        let e = line_plot_svg(&file.join("plot.svg"), &spec(false), &[]).unwrap_err();
        assert!(
            matches!(e, HarnessError::Scene(scene::SceneError::Io { .. })),
            "{e:?}"
        );
        assert!(e.to_string().contains("not-a-folder"), "{e}");
    }

    #[test]
    fn the_legend_avoids_the_points() {
        let rising = [vec![(1e-4, 1e-6), (1e-3, 1e-4), (1e-2, 1e-2)]];
        let (x, y) = (5e-5..2e-2, 5e-7..2e-2);
        assert_eq!(
            legend_corner(&rising, &x, &y, &spec(true)),
            (false, true),
            "upper left"
        );
        let falling = [vec![(1e-4, 1e-2), (1e-3, 1e-4), (1e-2, 1e-6)]];
        assert_eq!(
            legend_corner(&falling, &x, &y, &spec(true)),
            (true, true),
            "upper right"
        );
    }

    #[test]
    fn ranges_and_ticks() {
        assert_eq!(axis_range(std::iter::empty(), true), 1.0..10.0);
        assert_eq!(axis_range(std::iter::empty(), false), 0.0..1.0);
        let r = axis_range([2.0].into_iter(), false);
        assert!(r.start < 2.0 && r.end > 2.0);
        let r = axis_range([1e-3, 1e-1].into_iter(), true);
        assert!(r.start > 0.0 && r.start < 1e-3 && r.end > 1e-1);
        let labels: Vec<String> = [
            0.0,
            0.30000000000000004,
            1e-4,
            2.5e-7,
            12.0,
            1e6,
            -0.125,
            0.000999999999,
        ]
        .iter()
        .map(tick_label)
        .collect();
        assert_eq!(
            labels,
            ["0", "0.3", "1e-4", "2.5e-7", "12", "1e6", "-0.125", "0.001"]
        );
    }
}
