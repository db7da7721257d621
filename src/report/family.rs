//! The report of `exosynth family` on any topology: device.toml (the shared dimensions by the
//! topology's names, the modules and each adjustment with its slot), settings.csv (each
//! patient's modules, settings and metrics), one design-<patient>.toml per patient that
//! `analyse` and `verify` re-check on their own, the topology and the gait copied beside them,
//! coverage.svg and manifest.json; and of `family --frames`, a folder of these per frame with
//! frames.csv, tries.csv and frames.svg.

use super::optimise::{TOPOLOGY_FILE, design_toml};
use super::plots;
use super::records::{FamilyManifest, FramesManifest, InputFile, StartRecord, Tool, to_json};
use super::{Provenance, ResultFile};
use crate::Error;
use crate::fit::Metrics;
use crate::optimise::frames::{Frame, Try};
use crate::optimise::{FamilyOutcome, RankedDesign, Score, Setting};
use crate::problem::{
    Adjustment, AdjustmentKind, AdjustmentRecord, DeviceConstraints, DeviceRecord, Family, Goal,
    ModuleRange, Problem, SearchSettings,
};
use std::collections::BTreeMap;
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
    let Goal::Leg { patient, .. } = &p.goal else {
        return Err(Error::Solver("a family needs a leg goal".into()));
    };
    let mut files = vec![ResultFile::new(TOPOLOGY_FILE, p.topology_text.clone())];
    let gait_file = super::copy_gait(&patient.gait, &mut files)?;
    if let Some(record) = device_record(family, outcome, gait_file) {
        let set: Vec<String> = record
            .modules
            .keys()
            .cloned()
            .chain(family.adjustments.iter().map(|a| a.name.clone()))
            .collect();
        let mut about = format!(
            "One {} frame for {} patients; set {} per patient (settings.csv). [dimensions] holds\n\
             what they share by the topology's names (angles in degrees), each adjustable part at\n\
             its centre; [modules] and [adjustments] what each patient sets.",
            p.topology.name,
            outcome.settings.len(),
            set.join(", ")
        );
        if let Some(m) = family.tolerance.map(|t| t.margin).filter(|m| *m > 0.0) {
            about.push_str(&format!(
                "\n[constraints] are the problem's made {m} (deg or mm) stricter, the workshop's\n\
                 margin: a new patient's settings meet them too."
            ));
        }
        files.push(device_toml(&record, &about, provenance)?);
    }
    files.push(ResultFile::new(
        "settings.csv",
        settings_csv(family, &outcome.settings, family.threshold_mm, provenance),
    ));
    if let (Some(t), false) = (&family.tolerance, outcome.tolerance.is_empty()) {
        let mut csv = String::new();
        let _ = writeln!(csv, "# {}", provenance.line());
        let _ = writeln!(
            csv,
            "# each patient's design built {} times with +-{} mm and +-{} deg",
            t.samples, t.mm, t.deg
        );
        let _ = writeln!(
            csv,
            "patient,nominal_path_rms_mm,median_path_rms_mm,p90_path_rms_mm,worst_path_rms_mm,assembled_share,feasible_share"
        );
        let q = |st: &crate::fit::ToleranceStudy, p: f64| {
            st.quantile_mm(p)
                .map_or(String::new(), |v| format!("{v:?}"))
        };
        for (s, st) in outcome.settings.iter().zip(&outcome.tolerance) {
            let _ = writeln!(
                csv,
                "{},{:?},{},{},{},{:?},{:?}",
                s.patient.id,
                st.nominal.path_rms_mm,
                q(st, 0.5),
                q(st, 0.9),
                q(st, 1.0),
                st.assembled_share(),
                st.feasible_share()
            );
        }
        files.push(ResultFile::new("tolerance.csv", csv));
    }
    for s in &outcome.settings {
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
    // Coverage: path RMS and range errors against height, with the thresholds.
    let heights: Vec<f64> = outcome
        .settings
        .iter()
        .map(|s| s.patient.height_mm.unwrap_or(0.0))
        .collect();
    let metrics: Vec<&Metrics> = outcome.settings.iter().map(|s| &s.metrics).collect();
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
        p.constraints().rom_tolerance_deg,
    );
    // The settings a fitter makes, when there are adjustments: each offset within its travel.
    if !family.adjustments.is_empty() {
        let half = family
            .adjustments
            .iter()
            .map(|a| 0.5 * a.travel)
            .fold(0.0, f64::max);
        panels.push(plots::Panel {
            title: "adjustments set per patient (offset from each one's centre)".into(),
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
                        a.name.clone(),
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
    let title = format!("{}: one {} frame", family.name, p.topology.name);
    files.push(coverage_svg(&title, &panels, provenance)?);
    Ok(files)
}

/// coverage.svg: a family's panels against patient height, titled `<title> across patient
/// heights`.
fn coverage_svg(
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
/// hip and knee range errors (with the allowed band) against height.
fn coverage_panels(
    heights: &[f64],
    metrics: &[&Metrics],
    served: &str,
    threshold_mm: Option<f64>,
    tol: f64,
) -> Vec<plots::Panel> {
    let line = |f: &dyn Fn(&Metrics) -> f64| -> Vec<(f64, f64)> {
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

/// device.toml: the provenance line, `about` as comment lines, then the record.
fn device_toml(
    record: &DeviceRecord,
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

/// A patient's settled design as `design-<id>.toml`, named `<device>-<id>`: a design file
/// `analyse` accepts, with the patient's own sizes. `family` and `fit` write it by this one
/// rule.
pub(crate) fn settled_design_file(
    problem: &Problem,
    device: &str,
    s: &Setting,
    gait_file: Option<&str>,
    provenance: &Provenance,
) -> ResultFile {
    let mut problem = problem.clone();
    if let Some(patient) = problem.patient_mut() {
        patient.height_mm = s.patient.height_mm;
        // the patient's own segments, which a module on positions need not equal
        if let Ok(size) = crate::gait::Patient::new(
            &patient.source,
            s.patient.height_mm,
            s.patient.thigh_mm,
            s.patient.shank_mm,
        ) {
            patient.thigh_mm = Some(size.thigh_mm);
            patient.shank_mm = Some(size.shank_mm);
        }
    }
    let ranked = RankedDesign {
        mechanism: s.mechanism.clone(),
        score: Score::Leg(s.metrics),
        violation: s.violation,
    };
    let name = format!("{device}-{}", s.patient.id);
    ResultFile::new(
        format!("design-{}.toml", s.patient.id),
        design_toml(&problem, &ranked, &name, gait_file, provenance),
    )
}

/// settings.csv: per patient its id, height and weight, the modules and each adjustment (a
/// length's value; a slot's offset from its centre and where that puts the point) by the
/// topology's names, every metric, then whether it is feasible and served. `family` and `fit`
/// write the same table, which `verify` re-checks.
pub(crate) fn settings_csv(
    family: &Family,
    settings: &[Setting],
    threshold_mm: Option<f64>,
    provenance: &Provenance,
) -> String {
    let t = &family.problem.topology;
    let modules: Vec<usize> = t.roles.iter().flat_map(|r| [r.femur, r.tibia]).collect();
    let mut header: Vec<String> = ["patient", "height_mm", "weight"]
        .map(String::from)
        .to_vec();
    header.extend(modules.iter().map(|&i| t.dimensions[i].0.clone()));
    for a in &family.adjustments {
        match a.kind {
            AdjustmentKind::Slot { .. } => {
                header.push(format!("{}_slot_offset_mm", a.name));
                header.extend(a.dimension_names(t).into_iter().map(String::from));
            }
            _ => header.push(a.name.clone()),
        }
    }
    // a device built with positions: each setting's position too (0 at the range's low end)
    for (i, p) in modules.iter().zip(&family.module_positions) {
        if p.is_some() {
            header.push(format!("{}_position", t.dimensions[*i].0));
        }
    }
    for a in family.adjustments.iter().filter(|a| a.positions.is_some()) {
        header.push(format!("{}_position", a.name));
    }
    header.extend(Metrics::NAMES.map(String::from));
    header.extend(["violation", "feasible", "served"].map(String::from));
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(csv, "{}", header.join(","));
    for s in settings {
        let v = &s.mechanism.values;
        let mut row = vec![
            s.patient.id.clone(),
            s.patient
                .height_mm
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            format!("{}", s.weight),
        ];
        row.extend(modules.iter().map(|&i| format!("{:?}", v[i])));
        for (a, off) in family.adjustments.iter().zip(&s.offsets_mm) {
            if matches!(a.kind, AdjustmentKind::Slot { .. }) {
                row.push(format!("{off:?}"));
            }
            row.extend(a.moves.iter().map(|&(i, _)| format!("{:?}", v[i])));
        }
        let position = |p: Option<usize>| p.map_or_else(|| "off".to_string(), |i| i.to_string());
        for (i, p) in modules.iter().zip(&family.module_positions) {
            if let Some(p) = p {
                row.push(position(crate::problem::position_index(p, v[*i])));
            }
        }
        for (a, off) in family.adjustments.iter().zip(&s.offsets_mm) {
            if a.positions.is_some() {
                row.push(position(a.position_of(*off)));
            }
        }
        row.extend(s.metrics.named().iter().map(|(_, x)| format!("{x:?}")));
        row.push(format!("{:?}", s.violation));
        row.push((s.violation <= 0.0).to_string());
        row.push(s.served(threshold_mm).to_string());
        let _ = writeln!(csv, "{}", row.join(","));
    }
    csv
}

/// The record of a family's device: every dimension but the modules (each adjustable part at
/// its centre), the modes, each module's range and the lengths its patients use, each
/// adjustment with its slot and the part of it the patients use, and the constraints;
/// `gait_file` is the family's gait as copied beside it (none for the built-in table). `None`
/// without patients.
///
/// ```no_run
/// # use exosynth::{optimise::optimise_family, problem::parse_family};
/// # let file = std::path::Path::new("problems/family-stephenson-1700-1800.toml");
/// # let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// # let out = optimise_family(&family, &Default::default()).unwrap();
/// let d = exosynth::report::device_record(&family, &out, Some("gait.csv")).unwrap();
/// assert!(d.shared("AF").is_none() && d.shared("DE").is_some());
/// ```
pub fn device_record(
    family: &Family,
    outcome: &FamilyOutcome,
    gait_file: Option<&str>,
) -> Option<DeviceRecord> {
    let p = &family.problem;
    let t = &p.topology;
    let first = outcome.settings.first()?;
    let roles = t.roles?;
    let Goal::Leg {
        patient,
        femur_range_mm,
        tibia_range_mm,
        constraints,
    } = &p.goal
    else {
        return None;
    };
    let used = |f: &dyn Fn(&Setting) -> f64| {
        let v: Vec<f64> = outcome.settings.iter().map(f).collect();
        let (lo, hi) = crate::linkage::human::extent(&v);
        [lo, hi]
    };
    let mut modules = BTreeMap::new();
    for ((i, range), positions) in [(roles.femur, femur_range_mm), (roles.tibia, tibia_range_mm)]
        .into_iter()
        .zip(&family.module_positions)
    {
        modules.insert(
            t.dimensions[i].0.clone(),
            ModuleRange {
                used_mm: used(&|s| s.mechanism.values[i]),
                range_mm: [range.0, range.1],
                positions_mm: positions.clone(),
            },
        );
    }
    // the family's smallest and largest patient, by thigh and shank together
    let size = |s: &Setting| {
        crate::gait::Patient::new(
            &family.file,
            s.patient.height_mm,
            s.patient.thigh_mm,
            s.patient.shank_mm,
        )
        .map_or(0.0, |p| p.thigh_mm + p.shank_mm)
    };
    let ends = {
        let by_size = |a: &&Setting, b: &&Setting| size(a).total_cmp(&size(b));
        let small = outcome.settings.iter().min_by(by_size);
        let large = outcome.settings.iter().max_by(by_size);
        small.zip(large)
    };
    let mut adjustments = BTreeMap::new();
    for (j, a) in family.adjustments.iter().enumerate() {
        let mut r = adjustment_record(a, &outcome.device, used(&|s| s.offsets_mm[j]));
        let trend = ends.map(|(lo, hi)| [lo.offsets_mm[j], hi.offsets_mm[j]]);
        if a.kind == AdjustmentKind::Turn {
            r.trend_deg = trend;
        } else {
            r.trend_mm = trend;
        }
        adjustments.insert(a.name.clone(), r);
    }
    let trend_size_mm = ends
        .filter(|_| !family.adjustments.is_empty())
        .map(|(lo, hi)| [size(lo), size(hi)]);
    let dimensions = t
        .dimensions
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != roles.femur && *i != roles.tibia)
        .map(|(i, (n, _))| (n.clone(), outcome.device[i]))
        .collect();
    Some(DeviceRecord {
        name: family.name.clone(),
        topology: TOPOLOGY_FILE.into(),
        topology_name: t.name.clone(),
        patients: outcome.settings.len(),
        forward: p.forward.as_str().to_string(),
        omega_rad_s: p.omega_rad_s,
        direction: outcome.direction,
        thigh_reference: patient.reference.as_str().to_string(),
        gait: gait_file.map(str::to_string),
        path_rms_threshold_mm: family.threshold_mm,
        modes: first.mechanism.named_modes().into_iter().collect(),
        dimensions,
        modules,
        adjustments,
        constraints: DeviceConstraints {
            leg: *constraints,
            limits: p.limits,
        },
        // force limits are computed with the mass model: a device with limits carries it
        dynamics: (!p.limits.is_empty()).then_some(p.dynamics),
        trend_size_mm,
        search: (p.settings != SearchSettings::default()).then_some(p.settings),
    })
}

/// One adjustment's record: its slot around the device's centre and the part its patients
/// use (`off`: the lowest and highest setting among them, mm).
fn adjustment_record(a: &Adjustment, device: &[f64], off: [f64; 2]) -> AdjustmentRecord {
    let (lo, hi) = a.setting_range();
    let mut r = AdjustmentRecord::new(a.kind.name(), a.travel);
    let positions = a
        .positions
        .as_ref()
        .map(|p| p.iter().map(|o| o - lo).collect());
    match a.kind {
        AdjustmentKind::Slot { slot_deg } => {
            let c = [device[a.moves[0].0], device[a.moves[1].0]];
            let end = |o: f64| [c[0] + o * a.moves[0].1, c[1] + o * a.moves[1].1];
            r.slot_deg = Some(slot_deg);
            r.from = Some(end(lo));
            r.to = Some(end(hi));
            r.used_offsets_mm = Some(off);
            r.positions_mm = positions;
        }
        _ => {
            let c = device[a.moves[0].0];
            r.set(
                positions,
                Some([c + lo, c + hi]),
                Some([c + off[0], c + off[1]]),
                None,
            );
        }
    }
    r
}

/// manifest.json of a `family` run.
pub fn family_manifest(
    family: &Family,
    outcome: &FamilyOutcome,
    provenance: &Provenance,
    wall_s: f64,
    threads: usize,
) -> String {
    let p = &family.problem;
    to_json(&FamilyManifest {
        tool: Tool::this(),
        command: provenance.command.clone(),
        family_sha256: provenance.problem_sha256.clone(),
        problem: family.problem_file.display().to_string(),
        topology: p.topology.name.clone(),
        topology_sha256: crate::store::sha256_hex(p.topology_text.as_bytes()),
        seed_designs: InputFile::seeds(&p.seed_designs),
        aggregate: format!("{:?}", family.aggregate),
        adjustments: family
            .adjustments
            .iter()
            .map(|a| {
                format!(
                    "{} {} {} {}",
                    a.name,
                    a.kind.name(),
                    a.travel,
                    a.kind.unit()
                )
            })
            .collect(),
        seed: p.budget.seed,
        evaluations_budget: p.budget.evaluations,
        patients: outcome.settings.len(),
        served: outcome.served(family.threshold_mm),
        served_share: outcome.served_share(family.threshold_mm),
        evaluations: outcome.evaluations,
        inner_evaluations: outcome.inner_evaluations,
        wall_time_s: wall_s,
        threads,
        search: p.settings,
        termination: format!("{:?}", outcome.termination).to_lowercase(),
        reproducible: p.budget.reproducible() && outcome.termination.reproducible(),
        starts: outcome
            .stages
            .iter()
            .map(|s| StartRecord::of(s, &p.topology.modes))
            .collect(),
    })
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

/// The line of one try of `family --plan`: its adjustments and what the device gives.
///
/// ```no_run
/// use exosynth::{optimise::plan, problem::parse_family};
/// let file = std::path::Path::new("problems/clinic-1500-1900-plan.toml");
/// let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let p = plan(&family, 1, &Default::default(), |_| {}).unwrap();
/// let line = exosynth::report::plan_try_line(&family, &p.tries[0]);
/// assert!(line.contains("worst"));
/// ```
pub fn plan_try_line(family: &Family, t: &crate::optimise::PlanTry) -> String {
    let o = &t.outcome;
    let set = if t.adjustments.is_empty() {
        "modules only".to_string()
    } else {
        t.adjustments.join(" + ")
    };
    format!(
        "{} adjustment{} ({set}): worst {:.2} mm, mean {:.2} mm, {} of {} served{}",
        t.adjustments.len(),
        if t.adjustments.len() == 1 { "" } else { "s" },
        o.worst_mm(),
        mean_mm(o),
        o.served(family.threshold_mm),
        o.settings.len(),
        if o.feasible() {
            ""
        } else {
            " (misses the constraints)"
        }
    )
}

/// The weighted mean path RMS of a family's patients, mm.
fn mean_mm(o: &FamilyOutcome) -> f64 {
    let (mut sum, mut total) = (0.0, 0.0);
    for s in &o.settings {
        sum += s.weight * s.metrics.path_rms_mm;
        total += s.weight;
    }
    if total > 0.0 { sum / total } else { f64::NAN }
}

/// The files of `family --plan`: frontier.csv (per number of adjustments chosen: the set, the
/// worst and mean path RMS, the patients served, and the same set on two frames), tries.csv
/// (every family search of the plan), frontier.svg, each frontier point's family in k<i>/ (the
/// files `family` writes, so that `fit` and `verify` take it) and its two frames in
/// k<i>-frames/ (the files `family --frames` writes). `two` holds each frontier point's two
/// frames, if any ([`crate::optimise::two_frames`]).
pub fn plan_files(
    family: &Family,
    plan: &crate::optimise::Plan,
    two: &[Option<crate::optimise::TwoFrames>],
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let row = |t: &crate::optimise::PlanTry| {
        let o = &t.outcome;
        format!(
            "{},{:?},{:?},{},{:?},{}",
            t.adjustments.join("+"),
            o.worst_mm(),
            mean_mm(o),
            o.served(family.threshold_mm),
            o.served_share(family.threshold_mm),
            o.feasible()
        )
    };
    let mut frontier = String::new();
    let _ = writeln!(frontier, "# {}", provenance.line());
    let _ = writeln!(
        frontier,
        "chosen,added,adjustments,worst_path_rms_mm,mean_path_rms_mm,served,served_share,feasible,\
         two_frames_split_mm,two_frames_worst_path_rms_mm,two_frames_served"
    );
    // the taller frame's shortest patient, the worst over both frames, the patients served
    let two_of = |i: usize| -> Option<(f64, f64, usize)> {
        let ([short, tall], _) = two.get(i)?.as_ref()?;
        let split = tall.family.patients.first()?.height_mm?;
        let worst = short.outcome.worst_mm().max(tall.outcome.worst_mm());
        let served =
            short.outcome.served(family.threshold_mm) + tall.outcome.served(family.threshold_mm);
        Some((split, worst, served))
    };
    for (i, step) in plan.frontier.iter().enumerate() {
        let t = plan.kept(step);
        let added = t.candidate.clone().unwrap_or_default();
        let frames = two_of(i).map_or(",,".to_string(), |(h, w, n)| format!("{h},{w:?},{n}"));
        let _ = writeln!(frontier, "{},{added},{},{frames}", step.chosen, row(t));
    }
    let mut tries = String::new();
    let _ = writeln!(tries, "# {}", provenance.line());
    let _ = writeln!(
        tries,
        "step,candidate,adjustments,worst_path_rms_mm,mean_path_rms_mm,served,served_share,feasible,evaluations"
    );
    for t in &plan.tries {
        let _ = writeln!(
            tries,
            "{},{},{},{}",
            t.step,
            t.candidate.clone().unwrap_or_default(),
            row(t),
            t.outcome.evaluations + t.outcome.inner_evaluations
        );
    }
    let mut files = vec![
        ResultFile::new("frontier.csv", frontier),
        ResultFile::new("tries.csv", tries),
    ];
    let line = |f: &dyn Fn(&FamilyOutcome) -> f64| -> Vec<(f64, f64)> {
        plan.frontier
            .iter()
            .map(|s| (s.chosen as f64, f(&plan.kept(s).outcome)))
            .collect()
    };
    let mut lines = vec![
        ("worst patient", line(&|o| o.worst_mm())),
        ("weighted mean", line(&mean_mm)),
    ];
    let on_two: Vec<(f64, f64)> = plan
        .frontier
        .iter()
        .enumerate()
        .filter_map(|(i, s)| two_of(i).map(|(_, w, _)| (s.chosen as f64, w)))
        .collect();
    if !on_two.is_empty() {
        lines.push(("worst patient, 2 frames", on_two));
    }
    if let Some(t) = family.threshold_mm {
        let n = plan.frontier.len().max(1) as f64;
        lines.push(("served threshold", vec![(0.0, t), (n - 1.0, t)]));
    }
    let svg = plots::line_chart(
        &format!("{}: path RMS against adjustments chosen", family.name),
        "adjustments besides the modules",
        "path RMS (mm)",
        &lines,
        provenance,
    )
    .map_err(|e| Error::Solver(e.to_string()))?;
    files.push(ResultFile::new("frontier.svg", svg));
    for step in &plan.frontier {
        let t = plan.kept(step);
        let f = crate::optimise::with_adjustments(
            family,
            &family
                .plan_candidates
                .iter()
                .filter(|c| t.adjustments.contains(&c.name))
                .cloned()
                .collect::<Vec<_>>(),
        );
        for file in family_files(&f, &t.outcome, provenance)? {
            files.push(ResultFile {
                name: format!("k{}/{}", step.chosen, file.name),
                bytes: file.bytes,
            });
        }
    }
    for (step, frames) in plan.frontier.iter().zip(two) {
        let Some((frames, tries)) = frames else {
            continue;
        };
        for file in frames_files(family, frames, tries, provenance)? {
            files.push(ResultFile {
                name: format!("k{}-frames/{}", step.chosen, file.name),
                bytes: file.bytes,
            });
        }
    }
    Ok(files)
}

/// manifest.json of `family --plan`.
pub fn plan_manifest(
    family: &Family,
    plan: &crate::optimise::Plan,
    provenance: &Provenance,
    wall_s: f64,
    threads: usize,
) -> String {
    let chosen = plan
        .frontier
        .iter()
        .filter_map(|s| plan.kept(s).candidate.clone())
        .collect();
    to_json(&super::records::PlanManifest {
        tool: Tool::this(),
        command: provenance.command.clone(),
        family_sha256: provenance.problem_sha256.clone(),
        problem: family.problem_file.display().to_string(),
        candidates: family
            .plan_candidates
            .iter()
            .map(|a| a.name.clone())
            .collect(),
        chosen,
        searches: plan.tries.len(),
        evaluations_per_search: family.problem.budget.evaluations,
        path_rms_threshold_mm: family.threshold_mm,
        wall_time_s: wall_s,
        threads,
        reproducible: family.problem.budget.reproducible()
            && plan
                .tries
                .iter()
                .all(|t| t.outcome.termination.reproducible()),
    })
}
