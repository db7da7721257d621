//! The report of `exosynth family`: the device, the settings table, per-patient metrics, one
//! design file per patient and a coverage plot.

use super::plots;
use super::records::{
    DeviceAdjustments, DeviceRecord, FamilyManifest, FramesManifest, InputFile, LengthSlot,
    ModuleRange, PivotSlot, Tool, to_json,
};
use super::synthesis::design_toml;
use super::{Provenance, ResultFile};
use crate::Error;
use crate::optimise::RankedDesign;
use crate::optimise::frames::{Frame, Try};
use crate::optimise::{FamilyOutcome, Setting};
use crate::problem::Adjustment;
use crate::problem::Family;
use std::fmt::Write as _;

/// Every result file of a family run except the manifest.
///
/// ```no_run
/// use exosynth::report::{Provenance, family_files};
/// use exosynth::{optimise::optimise_family, problem::parse_family};
/// let file = std::path::Path::new("problems/family-1500-1900.toml");
/// let text = std::fs::read_to_string(file).unwrap();
/// let family = parse_family(file, &text).unwrap();
/// let outcome = optimise_family(&family, &Default::default()).unwrap();
/// let files = family_files(&family, &outcome, &Provenance::new("exosynth family", text.as_bytes())).unwrap();
/// assert!(files.iter().any(|f| f.name == "settings.csv"));
/// ```
pub fn family_files(
    family: &Family,
    outcome: &FamilyOutcome,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let p = &family.problem;
    let mut files = Vec::new();
    let gait_file = super::copy_gait(&p.patient.gait, &mut files)?;
    if let Some(record) = device_record(family, outcome) {
        let set: Vec<&str> = ["AF", "FM"]
            .into_iter()
            .chain(family.adjustments.iter().map(|a| a.name()))
            .collect();
        let about = format!(
            "One frame for {} patients; set {} per patient (settings.csv). [dimensions] holds\n\
             what they share, each adjustable pivot at its slot's centre; [adjustment] what each sets.",
            outcome.settings.len(),
            set.join(", ")
        );
        files.push(device_toml(&record, &about, provenance)?);
    }
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(csv, "{}", settings_header(&family.adjustments));
    for s in &outcome.settings {
        let _ = writeln!(
            csv,
            "{}",
            settings_row(&family.adjustments, s, family.threshold_mm)
        );
        // a patient with a gait of its own was fitted to it: its design file names its copy
        let own = match &s.patient.gait {
            Some(g) => {
                let name = format!("gait-{}.csv", s.patient.id);
                super::copy_gait_as(g, &name, &mut files)?.then_some(name)
            }
            None => gait_file.map(str::to_string),
        };
        files.push(settled_design_file(
            p,
            &family.name,
            s,
            own.as_deref(),
            provenance,
        ));
    }
    files.push(ResultFile::new("settings.csv", csv));
    // Coverage: path RMS and range errors against height, with the thresholds.
    let heights: Vec<f64> = outcome
        .settings
        .iter()
        .map(|s| s.patient.height_mm.unwrap_or(0.0))
        .collect();
    let metrics: Vec<&crate::fit::Metrics> = outcome.settings.iter().map(|s| &s.metrics).collect();
    let served = format!(
        "{} of {} patients served, {:.0} % of the weighted range",
        outcome.served(family.threshold_mm),
        outcome.settings.len(),
        100.0 * outcome.served_share(family.threshold_mm)
    );
    let mut panels = coverage_panels(
        &heights,
        &metrics,
        &served,
        family.threshold_mm,
        p.constraints.rom_tolerance_deg,
    );
    // The settings a fitter makes, when there are adjustments: each offset within its travel.
    if !family.adjustments.is_empty() {
        let half = family
            .adjustments
            .iter()
            .map(|a| 0.5 * a.travel_mm())
            .fold(0.0, f64::max);
        panels.push(plots::Panel {
            title: "adjustments set per patient (offset from each slot's centre)".into(),
            y_desc: "offset (mm)".into(),
            band: Some((
                format!("largest travel +-{half} mm"),
                heights.iter().map(|&h| (h, -half, half)).collect(),
            )),
            thin: None,
            lines: family
                .adjustments
                .iter()
                .enumerate()
                .map(|(j, a)| {
                    (
                        a.name().to_string(),
                        heights
                            .iter()
                            .copied()
                            .zip(outcome.settings.iter().map(|s| s.offsets_mm[j]))
                            .collect(),
                    )
                })
                .collect(),
        });
    }
    let title = format!("{}: one frame", family.name);
    files.push(coverage_svg(&title, &panels, provenance)?);
    Ok(files)
}

/// coverage.svg: a family's panels against patient height, titled `<title> across patient
/// heights`.
pub(crate) fn coverage_svg(
    title: &str,
    panels: &[plots::Panel],
    provenance: &Provenance,
) -> Result<ResultFile, Error> {
    let svg = plots::panels_chart(
        &format!("{title} across patient heights"),
        "patient height (mm)",
        panels,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "coverage.svg".into(),
        reason,
    })?;
    Ok(ResultFile::new("coverage.svg", svg))
}

/// coverage.svg's panels of a family: each patient's path RMS (with the threshold) and its
/// hip and knee range errors (with the allowed band) against height. `family` on the paper's
/// leg and on a topology file draw them by this one rule.
pub(crate) fn coverage_panels(
    heights: &[f64],
    metrics: &[&crate::fit::Metrics],
    served: &str,
    threshold_mm: Option<f64>,
    tol: f64,
) -> Vec<plots::Panel> {
    let line = |f: &dyn Fn(&crate::fit::Metrics) -> f64| -> Vec<(f64, f64)> {
        heights
            .iter()
            .copied()
            .zip(metrics.iter().map(|m| f(m)))
            .collect()
    };
    let (lo, hi) = crate::linkage::human::extent(heights);
    let flat = |v: f64| vec![(lo, v), (hi, v)];
    let mut rms_lines = vec![(
        "path RMS of the shared device".to_string(),
        line(&|m| m.path_rms_mm),
    )];
    if let Some(t) = threshold_mm {
        rms_lines.push((format!("threshold {t} mm"), flat(t)));
    }
    vec![
        plots::Panel {
            title: format!("path RMS ({served})"),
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
    ]
}

/// device.toml: the provenance line, `about` as comment lines, then the record (the paper
/// leg's or a topology family's).
pub(super) fn device_toml(
    record: &impl serde::Serialize,
    about: &str,
    provenance: &Provenance,
) -> Result<ResultFile, Error> {
    let mut device = String::new();
    let _ = writeln!(device, "# {}", provenance.line());
    for line in about.lines() {
        let _ = writeln!(device, "# {line}");
    }
    let body = toml::to_string(record).map_err(|e| Error::Write {
        path: "device.toml".into(),
        source: std::io::Error::other(e),
    })?;
    device.push_str(&body);
    Ok(ResultFile::new("device.toml", device))
}

/// A patient's settled design as `design-<id>.toml`, named `<device>-<id>`: a file `analyse`
/// accepts. `family` and `fit` write it by this one rule.
pub(crate) fn settled_design_file(
    problem: &crate::problem::SynthesisProblem,
    device: &str,
    s: &Setting,
    gait_file: Option<&str>,
    provenance: &Provenance,
) -> ResultFile {
    let ranked = RankedDesign {
        design: s.design,
        metrics: s.metrics,
        violation: s.violation,
    };
    ResultFile::new(
        format!("design-{}.toml", s.patient.id),
        design_toml(
            problem,
            &ranked,
            &format!("{device}-{}", s.patient.id),
            s.patient.height_mm,
            gait_file,
            provenance,
        ),
    )
}

/// settings.csv's header: the patient, its weight, the modules and each adjustment's setting
/// (a sliding pivot's length; the crank pivot's offset on its slot and where that puts D),
/// then the metrics. `family` and `fit` write the same table, which `verify` re-checks.
pub(crate) fn settings_header(adjustments: &[Adjustment]) -> String {
    format!(
        "patient,height_mm,weight,AF,FM,{}phase_offset_deg,direction,path_rms_mm,shape_mm,hip_rom_error_deg,knee_rom_error_deg,min_transmission_deg,assembly_margin_mm,violation,feasible,served",
        adjustments
            .iter()
            .map(|a| match a {
                Adjustment::Length { parameter, .. } => format!("{parameter},"),
                Adjustment::Slot { .. } => "D_slot_offset_mm,D.x,D.y,".to_string(),
            })
            .collect::<String>()
    )
}

/// One patient's row of settings.csv (see [`settings_header`]).
pub(crate) fn settings_row(
    adjustments: &[Adjustment],
    s: &Setting,
    threshold_mm: Option<f64>,
) -> String {
    let m = &s.metrics;
    let adjusted: String = adjustments
        .iter()
        .zip(&s.offsets_mm)
        .map(|(a, off)| match a {
            Adjustment::Length { parameter, .. } if *parameter == "AB" => {
                format!("{},", s.design.ab)
            }
            Adjustment::Length { .. } => format!("{},", s.design.fg),
            Adjustment::Slot { .. } => format!("{off},{},{},", s.design.d.x, s.design.d.y),
        })
        .collect();
    format!(
        "{},{},{},{},{},{adjusted}{},{},{},{},{},{},{},{},{},{},{}",
        s.patient.id,
        s.patient
            .height_mm
            .map(|h| format!("{h}"))
            .unwrap_or_default(),
        s.weight,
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
        s.served(threshold_mm)
    )
}

/// Every result file of a frame-size search except the manifest: frames.csv (one row per
/// frame), tries.csv (every search the greedy split ran), frames.svg (path RMS against height,
/// one line per frame, with the threshold) and each frame's family results in a folder named
/// by its label.
///
/// ```no_run
/// use exosynth::report::{Provenance, frames_files};
/// use exosynth::{optimise::frames::fewest_frames, problem::parse_family};
/// let file = std::path::Path::new("problems/family-1500-1900.toml");
/// let text = std::fs::read_to_string(file).unwrap();
/// let family = parse_family(file, &text).unwrap();
/// let (frames, tries) = fewest_frames(&family, &Default::default(), |_| {}).unwrap();
/// let files = frames_files(&family, &frames, &tries, &Provenance::new("exosynth family --frames", text.as_bytes())).unwrap();
/// assert!(files.iter().any(|f| f.name == "S/settings.csv"));
/// ```
pub fn frames_files(
    family: &Family,
    frames: &[Frame],
    tries: &[Try],
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let mut files = Vec::new();
    let height = |k: usize| {
        family.patients[k]
            .height_mm
            .map(|h| format!("{h}"))
            .unwrap_or_default()
    };
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(
        csv,
        "frame,first_patient,last_patient,from_height_mm,to_height_mm,patients,worst_path_rms_mm,served,served_share"
    );
    for f in frames {
        let s = &f.outcome.settings;
        let (first, last) = (f.family.patients.first(), f.family.patients.last());
        let worst = f.outcome.worst_mm();
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{worst},{},{}",
            f.label,
            first.map(|p| p.id.as_str()).unwrap_or_default(),
            last.map(|p| p.id.as_str()).unwrap_or_default(),
            first
                .and_then(|p| p.height_mm)
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            last.and_then(|p| p.height_mm)
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            s.len(),
            f.outcome.served(family.threshold_mm),
            f.outcome.served_share(family.threshold_mm)
        );
        for file in family_files(&f.family, &f.outcome, provenance)? {
            files.push(ResultFile {
                name: format!("{}/{}", f.label, file.name),
                ..file
            });
        }
    }
    files.push(ResultFile::new("frames.csv", csv));
    let mut log = String::new();
    let _ = writeln!(log, "# {}", provenance.line());
    let _ = writeln!(
        log,
        "try,first_patient,last_patient,from_height_mm,to_height_mm,worst_path_rms_mm,served,patients,serves_all"
    );
    for (i, t) in tries.iter().enumerate() {
        let _ = writeln!(
            log,
            "{},{},{},{},{},{},{},{},{}",
            i + 1,
            family.patients[t.first].id,
            family.patients[t.last].id,
            height(t.first),
            height(t.last),
            t.worst_mm,
            t.served,
            t.last - t.first + 1,
            t.serves_all()
        );
    }
    files.push(ResultFile::new("tries.csv", log));
    let mut lines: Vec<(String, Vec<(f64, f64)>)> = frames
        .iter()
        .map(|f| {
            (
                format!("{} ({} patients)", f.label, f.outcome.settings.len()),
                f.outcome
                    .settings
                    .iter()
                    .map(|s| (s.patient.height_mm.unwrap_or(0.0), s.metrics.path_rms_mm))
                    .collect(),
            )
        })
        .collect();
    let heights: Vec<f64> = family.patients.iter().filter_map(|p| p.height_mm).collect();
    let (lo, hi) = crate::linkage::human::extent(&heights);
    if let Some(t) = family.threshold_mm {
        lines.push((format!("threshold {t} mm"), vec![(lo, t), (hi, t)]));
    }
    let panel = plots::Panel {
        title: format!(
            "{} frame sizes: path RMS of each frame's device",
            frames.len()
        ),
        y_desc: "path RMS (mm)".into(),
        band: None,
        thin: None,
        lines,
    };
    let svg = plots::panels_chart(
        &format!("{}: the fewest frame sizes", family.name),
        "patient height (mm)",
        &[panel],
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "frames.svg".into(),
        reason,
    })?;
    files.push(ResultFile::new("frames.svg", svg));
    Ok(files)
}

/// manifest.json of a `family` run.
pub fn family_manifest(
    family: &Family,
    outcome: &FamilyOutcome,
    provenance: &Provenance,
    wall_s: f64,
    threads: usize,
) -> String {
    to_json(&FamilyManifest {
        tool: Tool::this(),
        family_sha256: provenance.problem_sha256.clone(),
        problem: family.problem_file.display().to_string(),
        seed_designs: InputFile::seeds(&family.problem.seed_designs),
        aggregate: format!("{:?}", family.aggregate),
        adjustments: family
            .adjustments
            .iter()
            .map(|a| format!("{a:?}"))
            .collect(),
        patients: outcome.settings.len(),
        served: outcome.served(family.threshold_mm),
        served_share: outcome.served_share(family.threshold_mm),
        evaluations: outcome.evaluations,
        inner_evaluations: outcome.inner_evaluations,
        wall_time_s: wall_s,
        threads,
        reproducible: family.problem.budget.reproducible(),
    })
}

/// manifest.json of a `family --frames` run.
pub fn frames_manifest(
    family: &Family,
    frames: usize,
    tries: usize,
    provenance: &Provenance,
    wall_s: f64,
    threads: usize,
) -> String {
    to_json(&FramesManifest {
        tool: Tool::this(),
        family_sha256: provenance.problem_sha256.clone(),
        problem: family.problem_file.display().to_string(),
        frames,
        tries,
        evaluations_per_try: family.problem.budget.evaluations,
        path_rms_threshold_mm: family.threshold_mm,
        wall_time_s: wall_s,
        threads,
        reproducible: family.problem.budget.reproducible(),
    })
}

/// The record of a family's device: the shared dimensions, the modes, and each adjustment's
/// slot and the part of it the patients use (none without patients).
///
/// ```no_run
/// # use exosynth::{optimise::optimise_family, problem::parse_family};
/// # let file = std::path::Path::new("problems/family-1500-1900.toml");
/// # let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// # let outcome = optimise_family(&family, &Default::default()).unwrap();
/// let d = exosynth::report::device_record(&family, &outcome).unwrap();
/// assert_eq!(d.patients, outcome.settings.len());
/// assert!(d.shared("AF").is_none() && d.shared("DE").is_some());
/// ```
pub fn device_record(family: &Family, outcome: &FamilyOutcome) -> Option<DeviceRecord> {
    let p = &family.problem;
    let first = outcome.settings.first()?;
    let shared = p.design(
        &outcome.device,
        first.design.af,
        first.design.fm,
        first.design.mode_b,
        first.design.mode_g,
    );
    let used = |f: &dyn Fn(&Setting) -> f64| {
        let v: Vec<f64> = outcome.settings.iter().map(f).collect();
        let (lo, hi) = crate::linkage::human::extent(&v);
        [lo, hi]
    };
    let range = |r: (f64, f64)| [r.0, r.1];
    let mut adjustment = DeviceAdjustments {
        AF: ModuleRange {
            used_mm: used(&|s| s.design.af),
            range_mm: range(p.femur_range_mm),
        },
        FM: ModuleRange {
            used_mm: used(&|s| s.design.fm),
            range_mm: range(p.tibia_range_mm),
        },
        AB: None,
        FG: None,
        D: None,
    };
    for (j, adj) in family.adjustments.iter().enumerate() {
        let (lo, hi) = adj.setting_range();
        let off = used(&|s| s.offsets_mm[j]);
        match *adj {
            Adjustment::Length {
                parameter,
                travel_mm,
            } => {
                let (c, module) = if parameter == "AB" {
                    (shared.ab, "femur")
                } else {
                    (shared.fg, "tibia")
                };
                let slot = LengthSlot {
                    module: module.into(),
                    travel_mm,
                    slot_mm: [c + lo, c + hi],
                    used_mm: [c + off[0], c + off[1]],
                };
                if parameter == "AB" {
                    adjustment.AB = Some(slot);
                } else {
                    adjustment.FG = Some(slot);
                }
            }
            Adjustment::Slot {
                slot_deg,
                travel_mm,
            } => {
                let (sn, cs) = slot_deg.to_radians().sin_cos();
                let end = |t: f64| [shared.d.x + t * cs, shared.d.y + t * sn];
                adjustment.D = Some(PivotSlot {
                    slot_deg,
                    travel_mm,
                    from: end(lo),
                    to: end(hi),
                    used_offsets_mm: off,
                });
            }
        }
    }
    Some(DeviceRecord {
        name: family.name.clone(),
        patients: outcome.settings.len(),
        forward: p.forward.as_str().to_string(),
        omega_rad_s: p.omega_rad_s,
        direction: outcome.direction,
        thigh_reference: p.patient.reference.as_str().to_string(),
        path_rms_threshold_mm: family.threshold_mm,
        constraints: p.constraints,
        mode_B: shared.mode_b.as_int(),
        mode_G: shared.mode_g.as_int(),
        dimensions: shared
            .named_parameters()
            .into_iter()
            .filter(|(k, _)| *k != "AF" && *k != "FM")
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        adjustment,
    })
}
