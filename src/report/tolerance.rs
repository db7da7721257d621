//! The files and table of a tolerance study (`analyse --tolerance-mm`): every built sample,
//! and the distribution of their path RMS as a cumulative share.

use super::{Provenance, ResultFile, plots};
use crate::Error;
use crate::fit::ToleranceStudy;
use std::fmt::Write as _;

/// tolerance.csv (one row per sample: path RMS, whether it assembles, whether it meets the
/// constraints) and tolerance.svg (the share of samples at or under each path RMS).
///
/// ```
/// # use exosynth::fit::{Constraints, tolerance_study};
/// # let d = exosynth::problem::parse_design("results/leg-synthesis/design-1.toml",
/// #     &std::fs::read_to_string("results/leg-synthesis/design-1.toml").unwrap()).unwrap();
/// # let a = exosynth::analysis::analyse(d, 360, &Default::default()).unwrap();
/// # let at = a.design.mechanism.topology.aligned().unwrap();
/// let t = tolerance_study(&a.design.mechanism, &a.patient.as_ref().unwrap().target, at,
///     &Constraints::default(), 0.5, 0.2, 20, 1).unwrap();
/// let files = exosynth::report::tolerance_files(&t, &exosynth::report::Provenance::new("cmd", b"")).unwrap();
/// assert_eq!(files.len(), 2);
/// ```
pub fn tolerance_files(
    study: &ToleranceStudy,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(csv, "sample,path_rms_mm,assembles,feasible");
    for (i, s) in study.samples.iter().enumerate() {
        let rms = if s.assembles {
            format!("{:?}", s.path_rms_mm)
        } else {
            String::new() // no path: it does not assemble
        };
        let _ = writeln!(csv, "{i},{rms},{},{}", s.assembles, s.feasible);
    }
    let mut built: Vec<f64> = study
        .samples
        .iter()
        .filter(|s| s.assembles)
        .map(|s| s.path_rms_mm)
        .collect();
    built.sort_by(f64::total_cmp);
    let n = study.samples.len().max(1) as f64;
    let cdf: Vec<(f64, f64)> = built
        .iter()
        .enumerate()
        .map(|(i, r)| (*r, 100.0 * (i + 1) as f64 / n))
        .collect();
    let nominal = study.nominal.path_rms_mm;
    let svg = plots::line_chart(
        &format!(
            "built with +-{} mm, +-{} deg: {} samples",
            study.tolerance_mm,
            study.tolerance_deg,
            study.samples.len()
        ),
        "path RMS (mm)",
        "samples at or under (%)",
        &[
            ("built samples that assemble", cdf),
            ("as drawn", vec![(nominal, 0.0), (nominal, 100.0)]),
        ],
        provenance,
    )
    .map_err(|e| Error::Solver(e.to_string()))?;
    Ok(vec![
        ResultFile::new("tolerance.csv", csv),
        ResultFile::new("tolerance.svg", svg),
    ])
}

/// The printed summary: the bounds, the shares that assemble and meet the constraints, and
/// the median, 90th percentile and worst path RMS against the design as drawn.
pub fn tolerance_table(study: &ToleranceStudy) -> String {
    let mut s = String::new();
    let q = |p: f64| {
        study
            .quantile_mm(p)
            .map_or("-".to_string(), |v| format!("{v:.2}"))
    };
    let _ = writeln!(
        s,
        "built with +-{} mm and +-{} deg ({} samples, seed {}): {:.1} % assemble, {:.1} % meet the constraints",
        study.tolerance_mm,
        study.tolerance_deg,
        study.samples.len(),
        study.seed,
        100.0 * study.assembled_share(),
        100.0 * study.feasible_share()
    );
    let _ = writeln!(
        s,
        "path RMS of those that assemble: median {} mm, 90 % {} mm, worst {} mm (as drawn {:.2} mm)",
        q(0.5),
        q(0.9),
        q(1.0),
        study.nominal.path_rms_mm
    );
    s
}
