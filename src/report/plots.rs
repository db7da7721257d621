//! SVG plots, drawn with plotters into strings. Every plot carries its provenance in a
//! `<desc>` element, so an SVG found on its own still says how to remake it.

use super::Provenance;
use crate::linkage::Cycle;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// The series colours, distinguishable in print and for the common colour blindnesses.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
    RGBColor(153, 153, 153),
];

pub(crate) fn escape_xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Puts the provenance into an SVG document right after its opening tag.
fn with_provenance(svg: String, provenance: &Provenance) -> String {
    let desc = format!("<desc>{}</desc>\n", escape_xml(&provenance.line()));
    match svg
        .find("<svg")
        .and_then(|i| svg[i..].find('>').map(|j| i + j + 1))
    {
        Some(at) => {
            let mut out = String::with_capacity(svg.len() + desc.len() + 1);
            out.push_str(&svg[..at]);
            out.push('\n');
            out.push_str(&desc);
            out.push_str(svg[at..].trim_start_matches('\n'));
            out
        }
        None => svg,
    }
}

/// (min, max) of some values, widened by `pad` of the span on each side (and to a unit span
/// when all are equal), so lines never sit on the frame.
fn padded(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = if hi > lo { hi - lo } else { 1.0 };
    (lo - pad * span, hi + pad * span)
}

/// What the plotting library said when a figure could not be drawn.
///
/// ```
/// let e = exosynth::report::plots::PlotError("no room".into());
/// assert_eq!(e.to_string(), "no room");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct PlotError(pub String);

fn plot_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError(format!("{e:?}"))
}

/// A point of a chart, (x, y).
pub type Xy = (f64, f64);
/// A line between two chart points.
pub type Segment = (Xy, Xy);
/// A band as (x, low, high) triples.
pub type Band = Vec<(f64, f64, f64)>;

const LABEL_W: f64 = 80.0;
const LABEL_H: f64 = 56.0;

/// Axis ranges and a canvas size that give both axes the same scale (mm per pixel), for
/// drawings of mechanisms and paths.
fn equal_scale(
    points: impl Iterator<Item = nalgebra::Point2<f64>> + Clone,
    plot_w: f64,
) -> ((f64, f64), (f64, f64), (u32, u32)) {
    let xs = padded(points.clone().map(|p| p.x), 0.06);
    let mut ys = padded(points.map(|p| p.y), 0.06);
    let top = 60.0;
    let min_h = 260.0;
    let mut plot_h = plot_w * (ys.1 - ys.0) / (xs.1 - xs.0);
    if plot_h < min_h {
        // A flat drawing: keep it readable by showing more of y, at the same scale.
        let grow = 0.5 * ((xs.1 - xs.0) * min_h / plot_w - (ys.1 - ys.0));
        ys = (ys.0 - grow, ys.1 + grow);
        plot_h = min_h;
    }
    // A tall drawing: narrow the plot rather than squash it.
    let (plot_w, plot_h) = if plot_h > 1100.0 {
        (plot_w * 1100.0 / plot_h, 1100.0)
    } else {
        (plot_w, plot_h)
    };
    let width = (plot_w + LABEL_W + 40.0) as u32;
    let height = (plot_h + LABEL_H + top) as u32;
    (xs, ys, (width, height))
}

/// Captioned axes of equal scale (ranges from [`equal_scale`]) for drawings in the plane:
/// mechanisms, paths, walking frames.
fn plane_axes<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    xs: (f64, f64),
    ys: (f64, f64),
    descs: (&str, &str),
) -> Result<Chart<'a, 'b>, PlotError> {
    let style = AxesStyle {
        caption_font: 18,
        label_area: (LABEL_H as u32, LABEL_W as u32),
    };
    styled_axes(root, caption, style, xs, ys, descs)
}

/// The caption's font size and the label areas (below, left) of a chart's axes.
#[derive(Clone, Copy)]
struct AxesStyle {
    caption_font: u32,
    label_area: (u32, u32),
}

/// Captioned axes with their mesh and descriptions: the one way every chart draws them.
fn styled_axes<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    style: AxesStyle,
    xs: (f64, f64),
    ys: (f64, f64),
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", style.caption_font))
        .margin(16)
        .x_label_area_size(style.label_area.0)
        .y_label_area_size(style.label_area.1)
        .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// A chart of f64 against f64 drawn into an SVG string.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Labelled lines in the palette's colours, each with its legend entry.
fn draw_lines<L: AsRef<str>>(
    chart: &mut Chart<'_, '_>,
    lines: &[(L, Vec<Xy>)],
) -> Result<(), PlotError> {
    for (k, (label, pts)) in lines.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(plot_err)?
            .label(label.as_ref())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
            });
    }
    Ok(())
}

/// The legend box, in one style for every plot.
fn draw_legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    font: u32,
    position: SeriesLabelPosition,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", font))
        .position(position)
        .draw()
        .map_err(plot_err)
}

/// Captioned axes with their mesh and descriptions, in one style for the single charts.
fn axes<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    xs: (f64, f64),
    ys: (f64, f64),
) -> Result<Chart<'a, 'b>, PlotError> {
    let style = AxesStyle {
        caption_font: 20,
        label_area: (48, 72),
    };
    styled_axes(root, caption, style, xs, ys, (x_desc, y_desc))
}

/// A line chart of several labelled series against a common x.
///
/// ```
/// use exosynth::report::{plots::line_chart, Provenance};
/// let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, (i * i) as f64)).collect();
/// let svg = line_chart("squares", "x (1)", "y (1)", &[("x^2", pts)], &Provenance::new("cmd", b"")).unwrap();
/// assert!(svg.starts_with("<svg") && svg.contains("<desc>exosynth"));
/// ```
pub fn line_chart(
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[(&str, Vec<(f64, f64)>)],
    provenance: &Provenance,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let xs = padded(lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)), 0.0);
        let ys = padded(lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)), 0.08);
        let mut chart = axes(&root, caption, x_desc, y_desc, xs, ys)?;
        draw_lines(&mut chart, lines)?;
        draw_legend(&mut chart, 14, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}

/// A scatter chart: labelled point series, with labelled reference lines over them.
///
/// ```
/// use exosynth::report::{plots::points_chart, Provenance};
/// let pts = vec![(1500.0, 0.0), (1500.0, 3.0), (1550.0, 0.2)];
/// let svg = points_chart("runs", "height (mm)", "above best (%)", &[("run", pts)],
///     &[("1 %", vec![(1500.0, 1.0), (1550.0, 1.0)])], &Provenance::new("cmd", b"")).unwrap();
/// assert!(svg.contains("<circle") && svg.contains("1 %"));
/// ```
pub fn points_chart(
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    points: &[(&str, Vec<(f64, f64)>)],
    lines: &[(&str, Vec<(f64, f64)>)],
    provenance: &Provenance,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let all = || {
            points
                .iter()
                .chain(lines.iter())
                .flat_map(|(_, p)| p.iter().copied())
        };
        let xs = padded(all().map(|q| q.0), 0.05);
        let ys = padded(all().map(|q| q.1), 0.08);
        let mut chart = axes(&root, caption, x_desc, y_desc, xs, ys)?;
        let shift = points.len();
        for (k, (label, pts)) in points.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(
                    pts.iter()
                        .map(|p| Circle::new(*p, 4, color.mix(0.6).filled())),
                )
                .map_err(plot_err)?
                .label(*label)
                .legend(move |(x, y)| Circle::new((x + 12, y), 4, color.filled()));
        }
        for (k, (label, pts)) in lines.iter().enumerate() {
            let color = PALETTE[(shift + k) % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                });
        }
        draw_legend(&mut chart, 14, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}

/// The path of one joint over a cycle, with the linkage drawn at `poses` evenly spaced crank
/// angles (pose 1 bold and labelled), on axes of equal scale.
///
/// `links` lists each link as a chain of joints to draw.
///
/// ```
/// use exosynth::linkage::{CrankGrid};
/// use exosynth::report::{plots::linkage_poses, Provenance};
/// let cycle = exosynth::problem::paper_leg().linkage().unwrap().simulate(&CrankGrid::uniform(72));
/// let links: [&[usize]; 1] = [&[0, 5, 7]]; // A, F, M
/// let names = ["A", "D", "E", "B", "C", "F", "G", "M"];
/// let svg = linkage_poses("leg", &cycle, &links, &names, 7, 8,
///     &Provenance::new("cmd", b"")).unwrap();
/// assert!(svg.contains("<desc>"));
/// ```
pub fn linkage_poses(
    caption: &str,
    cycle: &Cycle,
    links: &[&[usize]],
    names: &[&str],
    traced: usize,
    poses: usize,
    provenance: &Provenance,
) -> Result<String, PlotError> {
    let n = cycle.len();
    let all = || (0..n).flat_map(|i| cycle.pose(i).iter().copied());
    let (xs, ys, (width, height)) = equal_scale(all(), 720.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = plane_axes(
            &root,
            caption,
            xs,
            ys,
            ("x, problem frame (mm)", "y, up (mm)"),
        )?;
        let path: Vec<(f64, f64)> = (0..=n)
            .map(|i| cycle.joint(i % n, traced))
            .map(|p| (p.x, p.y))
            .collect();
        chart
            .draw_series(LineSeries::new(path, PALETTE[1].stroke_width(3)))
            .map_err(plot_err)?
            .label(format!(
                "path of {}",
                names.get(traced).copied().unwrap_or("?")
            ))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], PALETTE[1].stroke_width(3))
            });
        for k in 0..poses.min(n) {
            let i = k * n / poses.min(n).max(1);
            let pose = cycle.pose(i);
            let style = if k == 0 {
                PALETTE[0].stroke_width(3)
            } else {
                PALETTE[0].mix(0.35).stroke_width(1)
            };
            for link in links {
                let pts: Vec<(f64, f64)> = link.iter().map(|&j| (pose[j].x, pose[j].y)).collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(pts, style)))
                    .map_err(plot_err)?;
            }
            let dots = pose
                .iter()
                .map(|p| Circle::new((p.x, p.y), if k == 0 { 4 } else { 2 }, style.filled()));
            chart.draw_series(dots).map_err(plot_err)?;
            if k == 0 {
                let labels = pose.iter().zip(names).map(|(p, name)| {
                    Text::new(
                        name.to_string(),
                        (p.x, p.y),
                        ("sans-serif", 16).into_font().color(&BLACK),
                    )
                });
                chart.draw_series(labels).map_err(plot_err)?;
            }
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(xs.0, ys.0), (xs.0, ys.0)],
                PALETTE[0].stroke_width(3),
            )))
            .map_err(plot_err)?
            .label(format!(
                "the linkage at {} poses (first in bold)",
                poses.min(n)
            ))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], PALETTE[0].stroke_width(3))
            });
        draw_legend(&mut chart, 14, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}

/// One closed or open curve to draw in a [`path_overlay`].
#[derive(Debug, Clone)]
pub struct PathSeries {
    /// Legend label.
    pub label: String,
    /// The points, mm.
    pub points: Vec<(f64, f64)>,
    /// Join the last point to the first.
    pub closed: bool,
    /// Mark each point with a dot.
    pub dots: bool,
}

/// Curves in the plane on axes of equal scale, with optional thin lines joining pairs of
/// points (the error of each sample, say).
///
/// ```
/// use exosynth::report::{plots::{path_overlay, PathSeries}, Provenance};
/// let sq = PathSeries { label: "square".into(), points: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], closed: true, dots: true };
/// let svg = path_overlay("t", "x (mm)", "y (mm)", &[sq], &[((0.0, 0.0), (1.0, 1.0))], &Provenance::new("c", b"")).unwrap();
/// assert!(svg.contains("square"));
/// ```
pub fn path_overlay(
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[PathSeries],
    links: &[Segment],
    provenance: &Provenance,
) -> Result<String, PlotError> {
    let all = series
        .iter()
        .flat_map(|s| s.points.iter().map(|&(x, y)| nalgebra::Point2::new(x, y)));
    let (xs, ys, size) = equal_scale(all, 900.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = plane_axes(&root, caption, xs, ys, (x_desc, y_desc))?;
        let grey = RGBColor(150, 150, 150);
        if !links.is_empty() {
            chart
                .draw_series(
                    links
                        .iter()
                        .map(|&(a, b)| PathElement::new(vec![a, b], grey.stroke_width(1))),
                )
                .map_err(plot_err)?
                .label("error of each sample")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(1))
                });
        }
        for (k, s) in series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let mut pts = s.points.clone();
            if s.closed && !pts.is_empty() {
                pts.push(pts[0]);
            }
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(plot_err)?
                .label(s.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                });
            if s.dots {
                chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, color.filled())))
                    .map_err(plot_err)?;
            }
        }
        draw_legend(&mut chart, 14, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}

/// One panel of a [`panels_chart`]: a band, many thin lines and a few labelled lines.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// The panel's title.
    pub title: String,
    /// The y axis label, with unit.
    pub y_desc: String,
    /// A shaded band, as (x, low, high), with its legend label.
    pub band: Option<(String, Band)>,
    /// Thin grey lines (one per stride, say), with one legend label for them all.
    pub thin: Option<(String, Vec<Vec<Xy>>)>,
    /// Labelled lines, drawn on top.
    pub lines: Vec<(String, Vec<(f64, f64)>)>,
}

/// Panels stacked vertically, sharing the x axis description.
///
/// ```
/// use exosynth::report::{plots::{panels_chart, Panel}, Provenance};
/// let p = Panel { title: "hip".into(), y_desc: "deg".into(),
///     lines: vec![("mean".into(), vec![(0.0, 1.0), (1.0, 2.0)])], ..Default::default() };
/// let svg = panels_chart("t", "phase (%)", &[p], &Provenance::new("c", b"")).unwrap();
/// assert!(svg.contains("mean"));
/// ```
pub fn panels_chart(
    caption: &str,
    x_desc: &str,
    panels: &[Panel],
    provenance: &Provenance,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let height = 60 + 380 * panels.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (960, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root.titled(caption, ("sans-serif", 20)).map_err(plot_err)?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let xs = padded(
                panel
                    .lines
                    .iter()
                    .flat_map(|(_, l)| l.iter().map(|p| p.0))
                    .chain(panel.band.iter().flat_map(|(_, b)| b.iter().map(|p| p.0))),
                0.0,
            );
            let ys = padded(
                panel
                    .lines
                    .iter()
                    .flat_map(|(_, l)| l.iter().map(|p| p.1))
                    .chain(
                        panel
                            .band
                            .iter()
                            .flat_map(|(_, b)| b.iter().flat_map(|p| [p.1, p.2])),
                    )
                    .chain(
                        panel
                            .thin
                            .iter()
                            .flat_map(|(_, t)| t.iter().flatten().map(|p| p.1)),
                    ),
                0.08,
            );
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(68)
                .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(panel.y_desc.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
            if let Some((label, band)) = &panel.band {
                let shade = PALETTE[0].mix(0.2);
                let mut poly: Vec<(f64, f64)> = band.iter().map(|p| (p.0, p.2)).collect();
                poly.extend(band.iter().rev().map(|p| (p.0, p.1)));
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, shade.filled())))
                    .map_err(plot_err)?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 24, y + 5)], shade.filled())
                    });
            }
            if let Some((label, thin)) = &panel.thin {
                let grey = RGBColor(120, 120, 120).mix(0.5);
                for (i, line) in thin.iter().enumerate() {
                    let s = chart
                        .draw_series(LineSeries::new(line.iter().copied(), grey.stroke_width(1)))
                        .map_err(plot_err)?;
                    if i == 0 {
                        s.label(label.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(1))
                        });
                    }
                }
            }
            draw_lines(&mut chart, &panel.lines)?;
            draw_legend(&mut chart, 13, SeriesLabelPosition::UpperLeft)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}

/// One frame of a walking sequence: each leg's bars as segments, in the floor's frame (mm).
pub type WalkFrame = [Vec<(Xy, Xy)>; 2];

/// Two legs walking along the floor (y = 0): the ankles' paths over the ground and the legs
/// drawn at several frames, on axes of equal scale -- the half of the paper's Fig. 8 that
/// walks.
///
/// ```
/// use exosynth::report::{plots::walking_sequence, Provenance};
/// let frame = [vec![((0.0, 800.0), (0.0, 0.0))], vec![((0.0, 800.0), (100.0, 0.0))]];
/// let paths = [vec![(0.0, 0.0), (100.0, 0.0)], vec![(100.0, 0.0), (200.0, 0.0)]];
/// let svg = walking_sequence("walk", &[frame], &paths, &Provenance::new("c", b"")).unwrap();
/// assert!(svg.contains("floor"));
/// ```
pub fn walking_sequence(
    caption: &str,
    frames: &[WalkFrame],
    ankle_paths: &[Vec<Xy>; 2],
    provenance: &Provenance,
) -> Result<String, PlotError> {
    let all = frames
        .iter()
        .flat_map(|f| f.iter().flatten().flat_map(|(a, b)| [*a, *b]))
        .chain(ankle_paths.iter().flatten().copied())
        .chain(std::iter::once((0.0, 0.0)))
        .map(|(x, y)| nalgebra::Point2::new(x, y))
        .collect::<Vec<_>>();
    let (xs, ys, (width, height)) = equal_scale(all.iter().copied(), 1200.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let axes = ("along the walk (mm)", "height over the floor (mm)");
        let mut chart = plane_axes(&root, caption, xs, ys, axes)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(xs.0, 0.0), (xs.1, 0.0)],
                BLACK.stroke_width(2),
            )))
            .map_err(plot_err)?
            .label("floor")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
        for (k, (label, path)) in ["first leg's ankle", "second leg's ankle"]
            .iter()
            .zip(ankle_paths)
            .enumerate()
        {
            let color = PALETTE[k];
            chart
                .draw_series(LineSeries::new(
                    path.iter().copied(),
                    color.mix(0.5).stroke_width(1),
                ))
                .map_err(plot_err)?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                });
        }
        for frame in frames {
            for (k, bars) in frame.iter().enumerate() {
                let style = PALETTE[k].stroke_width(2);
                chart
                    .draw_series(
                        bars.iter()
                            .map(|(a, b)| PathElement::new(vec![*a, *b], style)),
                    )
                    .map_err(plot_err)?;
            }
        }
        draw_legend(&mut chart, 14, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}

/// The linkage in one pose, on axes of equal scale, with text labels at given points (each
/// setting a fitter makes, beside its part) and straight segments drawn thick (the slots).
///
/// ```
/// use exosynth::report::{plots::labelled_pose, Provenance};
/// let pose = [(0.0, 0.0), (0.0, -400.0), (50.0, -800.0)];
/// let links: [&[usize]; 1] = [&[0, 1, 2]];
/// let svg = labelled_pose("set", &pose, &links, &["A", "F", "M"],
///     &[("AF 400 mm".into(), (0.0, -200.0))], &[((10.0, -10.0), (10.0, 10.0))],
///     &Provenance::new("cmd", b"")).unwrap();
/// assert!(svg.contains("AF 400 mm"));
/// ```
pub fn labelled_pose(
    caption: &str,
    pose: &[(f64, f64)],
    links: &[&[usize]],
    names: &[&str],
    labels: &[(String, (f64, f64))],
    slots: &[Segment],
    provenance: &Provenance,
) -> Result<String, PlotError> {
    // room for each label's text to the right of its point (about 6 mm a character at the
    // scale a leg is drawn)
    let ends: Vec<(f64, f64)> = labels
        .iter()
        .map(|(t, (x, y))| (x + 6.0 * t.len() as f64, *y))
        .collect();
    let points = pose
        .iter()
        .chain(slots.iter().flat_map(|(a, b)| [a, b]))
        .chain(&ends)
        .map(|&(x, y)| nalgebra::Point2::new(x, y));
    let (xs, ys, (width, height)) = equal_scale(points, 720.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = plane_axes(
            &root,
            caption,
            xs,
            ys,
            ("x, problem frame (mm)", "y, up (mm)"),
        )?;
        for (a, b) in slots {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![*a, *b],
                    PALETTE[2].mix(0.6).stroke_width(9),
                )))
                .map_err(plot_err)?;
        }
        let style = PALETTE[0].stroke_width(3);
        for link in links {
            let pts: Vec<(f64, f64)> = link.iter().filter_map(|&j| pose.get(j).copied()).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(pts, style)))
                .map_err(plot_err)?;
        }
        chart
            .draw_series(pose.iter().map(|&p| Circle::new(p, 4, style.filled())))
            .map_err(plot_err)?;
        let font = || ("sans-serif", 15).into_font().color(&BLACK);
        chart
            .draw_series(
                pose.iter()
                    .zip(names)
                    .map(|(&p, n)| Text::new(n.to_string(), p, font())),
            )
            .map_err(plot_err)?;
        let red = ("sans-serif", 15).into_font().color(&PALETTE[1]);
        chart
            .draw_series(
                labels
                    .iter()
                    .map(|(text, p)| Text::new(text.clone(), *p, red.clone())),
            )
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}
