//! SVG plots, drawn with plotters into strings. Every plot carries its provenance in a
//! `<desc>` element, so an SVG found on its own still says how to remake it.

use super::Provenance;
use crate::linkage::Cycle;
use plotters::prelude::*;

/// The series colours, distinguishable in print and for the common colour blindnesses.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
];

fn escape_xml(s: &str) -> String {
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

fn plot_err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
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
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let xs = padded(lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)), 0.0);
        let ys = padded(lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)), 0.08);
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        for (k, (label, pts)) in lines.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_err)?;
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
/// use exosynth::linkage::{leg::{LegDesign, joints}, CrankGrid};
/// use exosynth::report::{plots::linkage_poses, Provenance};
/// let cycle = LegDesign::paper().linkage().unwrap().simulate(&CrankGrid::uniform(72));
/// let links: [&[usize]; 1] = [&[joints::A, joints::F, joints::M]];
/// let svg = linkage_poses("leg", &cycle, &links, &joints::NAMES, joints::M, 8,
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
) -> Result<String, String> {
    let n = cycle.len();
    let all = || (0..n).flat_map(|i| cycle.pose(i).iter().copied());
    let xs = padded(all().map(|p| p.x), 0.06);
    let ys = padded(all().map(|p| p.y), 0.06);
    // Equal scale on both axes: size the plot area to the data's aspect.
    let (plot_w, label_w, label_h, top) = (720.0, 80.0, 56.0, 60.0);
    let plot_h = (plot_w * (ys.1 - ys.0) / (xs.1 - xs.0)).clamp(200.0, 1400.0);
    let width = (plot_w + label_w + 40.0) as u32;
    let height = (plot_h + label_h + top) as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 18))
            .margin(16)
            .x_label_area_size(label_h as u32)
            .y_label_area_size(label_w as u32)
            .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("x, problem frame (mm)")
            .y_desc("y, up (mm)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(with_provenance(svg, provenance))
}
