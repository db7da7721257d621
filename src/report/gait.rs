//! The report of `exosynth gait average`: the mean-cycle table and a plot of every stride.

use super::Provenance;
use super::plots::{Panel, panels_chart};
use crate::Error;
use crate::gait::recording::AveragedGait;

/// The mean cycle as a gait table (CSV, `#` lines first: provenance and stride statistics)
/// and an SVG of every stride with the mean and its SD band.
///
/// ```
/// use exosynth::gait::recording::{average, Recording};
/// use exosynth::report::{gait_average_files, Provenance};
/// let mut text = String::from("time_s,hip_deg,knee_deg\n");
/// for i in 0..500 {
///     let t = i as f64 * 0.01;
///     let w = std::f64::consts::TAU * t;
///     text += &format!("{t},{},{}\n", 20.0 * w.sin(), 30.0 + 30.0 * w.cos());
/// }
/// let avg = average(&Recording::parse("r.csv", &text).unwrap(), 50).unwrap();
/// let (csv, svg) = gait_average_files(&avg, &Provenance::new("cmd", text.as_bytes())).unwrap();
/// assert!(csv.starts_with("# exosynth"));
/// assert!(svg.contains("<svg"));
/// ```
pub fn gait_average_files(
    avg: &AveragedGait,
    provenance: &Provenance,
) -> Result<(String, String), Error> {
    let d: Vec<f64> = avg.strides.iter().map(|s| s.duration_s).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (d.len() as f64 - 1.0).max(1.0))
        .sqrt();
    let stats = format!(
        "{} strides averaged ({} dropped); stride time {:.3} s mean, {:.3} s SD; {}",
        avg.strides.len(),
        avg.dropped.len(),
        mean,
        sd,
        avg.origin.describe()
    );
    let csv = avg.table.to_csv(&[&provenance.line(), &stats]);
    let pct: Vec<f64> = avg.table.phase.iter().map(|p| 100.0 * p).collect();
    let line =
        |v: &[f64]| -> Vec<(f64, f64)> { pct.iter().copied().zip(v.iter().copied()).collect() };
    let band = |m: &[f64], s: &Option<Vec<f64>>| {
        s.as_ref().map(|s| {
            (
                "mean +- 1 SD".to_string(),
                pct.iter()
                    .zip(m)
                    .zip(s)
                    .map(|((&x, &m), &s)| (x, m - s, m + s))
                    .collect(),
            )
        })
    };
    let panel = |title: &str,
                 mean: &[f64],
                 spread: &Option<Vec<f64>>,
                 pick: fn(&crate::gait::recording::Stride) -> &Vec<f64>| Panel {
        title: title.to_string(),
        y_desc: format!("{title} (deg)"),
        band: band(mean, spread),
        thin: Some((
            format!("each of the {} strides", avg.strides.len()),
            avg.strides.iter().map(|s| line(pick(s))).collect(),
        )),
        lines: vec![("mean cycle".into(), line(mean))],
    };
    let panels = [
        panel(
            "hip flexion",
            &avg.table.hip_deg,
            &avg.table.hip_spread_deg,
            |s| &s.hip_deg,
        ),
        panel(
            "knee flexion",
            &avg.table.knee_deg,
            &avg.table.knee_spread_deg,
            |s| &s.knee_deg,
        ),
    ];
    let svg = panels_chart(
        &format!(
            "{}: {} strides and their mean",
            avg.table.source.display(),
            avg.strides.len()
        ),
        "gait phase (% of cycle)",
        &panels,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "gait average".into(),
        reason,
    })?;
    Ok((csv, svg))
}
