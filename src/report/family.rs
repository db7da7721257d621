//! The report of `exosynth family`: the device, the settings table, per-patient metrics, one
//! design file per patient and a coverage plot.

use super::plots;
use super::synthesis::design_toml;
use super::{Provenance, ResultFile};
use crate::Error;
use crate::optimise::RankedDesign;
use crate::problem::GaitSource;
use crate::sweep::family::{Family, FamilyOutcome};
use std::fmt::Write as _;

/// Every result file of a family run except the manifest.
pub fn family_files(
    family: &Family,
    outcome: &FamilyOutcome,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let p = &family.problem;
    let mut files = Vec::new();
    let gait_file = match &p.patient.gait {
        GaitSource::Normative => None,
        GaitSource::File(g) => {
            let table = std::fs::read(g).map_err(|source| Error::Write {
                path: g.clone(),
                source,
            })?;
            files.push(ResultFile::new("gait.csv", table));
            Some("gait.csv")
        }
    };
    // The device: the shared dimensions, and each module's adjustment range as used.
    let mut device = String::new();
    let _ = writeln!(device, "# {}", provenance.line());
    let _ = writeln!(
        device,
        "# One frame for {} patients; set AF and FM per patient (settings.csv).",
        outcome.settings.len()
    );
    if let Some(first) = outcome.settings.first() {
        for (k, v) in first.design.named_parameters() {
            if k != "AF" && k != "FM" {
                let _ = writeln!(
                    device,
                    "{} = {v:?}",
                    if k.contains('.') {
                        format!("\"{k}\"")
                    } else {
                        k.to_string()
                    }
                );
            }
        }
        let _ = writeln!(
            device,
            "mode_B = {}\nmode_G = {}",
            first.design.mode_b.as_int(),
            first.design.mode_g.as_int()
        );
        let range = |f: fn(&crate::linkage::leg::LegDesign) -> f64| {
            let v: Vec<f64> = outcome.settings.iter().map(|s| f(&s.design)).collect();
            crate::linkage::leg::extent(&v)
        };
        let (a, b) = (range(|d| d.af), range(|d| d.fm));
        let _ = writeln!(
            device,
            "\n[adjustment]\nAF_mm = [{:?}, {:?}]   # module range {:?}\nFM_mm = [{:?}, {:?}]   # module range {:?}",
            a.0, a.1, p.femur_range_mm, b.0, b.1, p.tibia_range_mm
        );
    }
    files.push(ResultFile::new("device.toml", device));
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(
        csv,
        "patient,height_mm,AF,FM,phase_offset_deg,direction,path_rms_mm,shape_mm,hip_rom_error_deg,knee_rom_error_deg,min_transmission_deg,assembly_margin_mm,violation,feasible,served"
    );
    for s in &outcome.settings {
        let m = &s.metrics;
        let served = s.violation <= 0.0 && family.threshold_mm.is_none_or(|t| m.path_rms_mm <= t);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.patient.id,
            s.patient
                .height_mm
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            s.design.af,
            s.design.fm,
            m.phase_offset_deg,
            m.direction,
            m.path_rms_mm,
            m.shape_mm,
            m.hip_rom_error_deg,
            m.knee_rom_error_deg,
            m.min_transmission_deg,
            m.assembly_margin_mm,
            s.violation,
            s.violation <= 0.0,
            served
        );
        let ranked = RankedDesign {
            design: s.design,
            metrics: s.metrics,
            violation: s.violation,
        };
        files.push(ResultFile::new(
            format!("design-{}.toml", s.patient.id),
            design_toml(
                p,
                &ranked,
                &format!("{}-{}", family.name, s.patient.id),
                s.patient.height_mm,
                gait_file,
                provenance,
            ),
        ));
    }
    files.push(ResultFile::new("settings.csv", csv));
    // Coverage: path RMS and range errors against height, with the thresholds.
    let heights: Vec<f64> = outcome
        .settings
        .iter()
        .map(|s| s.patient.height_mm.unwrap_or(0.0))
        .collect();
    let line = |f: &dyn Fn(&crate::fit::Metrics) -> f64| -> Vec<(f64, f64)> {
        heights
            .iter()
            .copied()
            .zip(outcome.settings.iter().map(|s| f(&s.metrics)))
            .collect()
    };
    let (lo, hi) = crate::linkage::leg::extent(&heights);
    let flat = |v: f64| vec![(lo, v), (hi, v)];
    let mut rms_lines = vec![(
        "path RMS of the shared device".to_string(),
        line(&|m| m.path_rms_mm),
    )];
    if let Some(t) = family.threshold_mm {
        rms_lines.push((format!("threshold {t} mm"), flat(t)));
    }
    let tol = p.constraints.rom_tolerance_deg;
    let panels = [
        plots::Panel {
            title: format!(
                "path RMS ({} of {} patients served)",
                outcome.served(family.threshold_mm),
                outcome.settings.len()
            ),
            y_desc: "path RMS (mm)".into(),
            band: None,
            thin: None,
            lines: rms_lines,
        },
        plots::Panel {
            title: "range of motion errors".into(),
            y_desc: "range minus the target's (deg)".into(),
            band: Some((
                format!("allowed +-{tol} deg"),
                heights.iter().map(|&h| (h, -tol, tol)).collect(),
            )),
            thin: None,
            lines: vec![
                ("hip".into(), line(&|m| m.hip_rom_error_deg)),
                ("knee".into(), line(&|m| m.knee_rom_error_deg)),
            ],
        },
    ];
    let svg = plots::panels_chart(
        &format!("{}: one frame across patient heights", family.name),
        "patient height (mm)",
        &panels,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "coverage.svg".into(),
        reason,
    })?;
    files.push(ResultFile::new("coverage.svg", svg));
    Ok(files)
}
