//! Plots of one design's fit to a patient: the ankle's path over the patient's, and the hip
//! and knee against gait phase over the target's band. Every report of a fit draws them.

use super::plots;
use super::{Provenance, ResultFile};
use crate::Error;

/// Plots of one design's fit: M's path over the ankle path (with the error of each sample),
/// and hip and knee flexion against gait phase over the target (and its band). `who` names
/// the design in legends; `files` are the two file names.
pub(crate) fn fit_plots(
    title: &str,
    who: &str,
    files: [&str; 2],
    target: &crate::gait::Target,
    fit: &crate::fit::Fit,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let p = FitRef { target, fit };
    let xy =
        |v: &[nalgebra::Point2<f64>]| -> Vec<(f64, f64)> { v.iter().map(|q| (q.x, q.y)).collect() };
    let m = &p.fit.metrics;
    let series = [
        plots::PathSeries {
            label: "human ankle path".into(),
            points: xy(&p.target.dense_ankle_path(crate::fit::TURN_SAMPLES)),
            closed: true,
            dots: false,
        },
        plots::PathSeries {
            label: format!("ankle at the {} gait samples", p.target.len()),
            points: xy(&p.target.ankle),
            closed: true,
            dots: true,
        },
        plots::PathSeries {
            label: format!("{who}: M over a crank turn"),
            points: xy(&p.fit.path),
            closed: true,
            dots: false,
        },
        plots::PathSeries {
            label: "M at the samples' crank angles".into(),
            points: xy(&p.fit.ankle),
            closed: true,
            dots: true,
        },
    ];
    let links: Vec<_> = p
        .fit
        .ankle
        .iter()
        .zip(&p.target.ankle)
        .map(|(q, t)| ((q.x, q.y), (t.x, t.y)))
        .collect();
    let caption = format!(
        "{}: ankle M against the patient's ankle, relative to the hip (path RMS {:.1} mm, shape {:.1} mm)",
        title, m.path_rms_mm, m.shape_mm
    );
    let path_svg = plots::path_overlay(
        &caption,
        "forward (mm)",
        "up (mm)",
        &series,
        &links,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: files[0].into(),
        reason,
    })?;
    let pct: Vec<f64> = p.target.phase.iter().map(|x| 100.0 * x).collect();
    let line =
        |v: &[f64]| -> Vec<(f64, f64)> { pct.iter().copied().zip(v.iter().copied()).collect() };
    let band = |mean: &[f64], spread: &Option<Vec<f64>>| {
        spread.as_ref().map(|sd| {
            (
                "target +- the table's spread column".to_string(),
                pct.iter()
                    .zip(mean)
                    .zip(sd)
                    .map(|((&x, &m), &s)| (x, m - s, m + s))
                    .collect::<Vec<_>>(),
            )
        })
    };
    let panels = [
        plots::Panel {
            title: format!("hip flexion (RMS difference {:.1} deg)", m.hip_rms_deg),
            y_desc: "hip flexion (deg)".into(),
            band: band(&p.target.hip_deg, &p.target.hip_spread_deg),
            thin: None,
            lines: vec![
                ("target mean".into(), line(&p.target.hip_deg)),
                (who.into(), line(&p.fit.hip_deg)),
            ],
        },
        plots::Panel {
            title: format!("knee flexion (RMS difference {:.1} deg)", m.knee_rms_deg),
            y_desc: "knee flexion (deg)".into(),
            band: band(&p.target.knee_deg, &p.target.knee_spread_deg),
            thin: None,
            lines: vec![
                ("target mean".into(), line(&p.target.knee_deg)),
                (who.into(), line(&p.fit.knee_deg)),
            ],
        },
    ];
    let angles_svg = plots::panels_chart(
        &format!(
            "{}: joint angles against gait phase, at the best timing",
            title
        ),
        "gait phase (% of cycle)",
        &panels,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: files[1].into(),
        reason,
    })?;
    Ok(vec![
        ResultFile::new(files[0], path_svg),
        ResultFile::new(files[1], angles_svg),
    ])
}

/// The two things a fit plot needs, under the names the code above uses.
struct FitRef<'a> {
    target: &'a crate::gait::Target,
    fit: &'a crate::fit::Fit,
}
