//! The report of `exosynth family` on a topology file: device.toml (the shared dimensions by
//! the topology's names), settings.csv (each patient's modules and metrics), one
//! design-<patient>.toml per patient that `analyse` and `verify` re-check on their own, the
//! topology and the gait copied beside them, coverage.svg and manifest.json.

use super::family::{coverage_panels, coverage_svg};
use super::mechanism::{StartRecord, TOPOLOGY_FILE, design_toml};
use super::records::{InputFile, Tool, to_json};
use super::{Provenance, ResultFile, copy_gait};
use crate::Error;
use crate::fit::Metrics;
use crate::optimise::{MechanismFamilyOutcome, MechanismScore, MechanismSetting, RankedMechanism};
use crate::problem::device::ModuleRange;
use crate::problem::{DeviceConstraints, Goal, MechanismDeviceRecord, MechanismFamily};
use serde::Serialize;
use std::fmt::Write as _;

/// Every result file of a topology family's run, the manifest included.
///
/// ```no_run
/// use exosynth::report::{Provenance, mechanism_family_files};
/// use exosynth::{optimise::optimise_mechanism_family, problem::parse_mechanism_family};
/// let file = std::path::Path::new("problems/family-stephenson-1700-1800.toml");
/// let text = std::fs::read_to_string(file).unwrap();
/// let family = parse_mechanism_family(file, &text).unwrap();
/// let out = optimise_mechanism_family(&family, &Default::default()).unwrap();
/// let files = mechanism_family_files(&family, &out, &Provenance::new("exosynth family", text.as_bytes()), 1.0, 2).unwrap();
/// assert!(files.iter().any(|f| f.name == "settings.csv"));
/// ```
pub fn mechanism_family_files(
    family: &MechanismFamily,
    outcome: &MechanismFamilyOutcome,
    provenance: &Provenance,
    wall_time_s: f64,
    threads: usize,
) -> Result<Vec<ResultFile>, Error> {
    let p = &family.problem;
    let Goal::Leg {
        patient,
        constraints,
        ..
    } = &p.goal
    else {
        return Err(Error::Solver("a family needs a leg goal".into()));
    };
    let mut files = vec![ResultFile::new(TOPOLOGY_FILE, p.topology_text.clone())];
    let gait = copy_gait(&patient.gait, &mut files)?;
    let record = mechanism_device_record(family, outcome, gait);
    let about = format!(
        "One frame of {} for {} patients; set {} per patient (settings.csv).\n\
         [dimensions] holds what they share, by the topology's names (angles in degrees).",
        p.topology.name,
        outcome.settings.len(),
        record
            .modules
            .keys()
            .cloned()
            .collect::<Vec<_>>()
            .join(" and ")
    );
    files.push(super::family::device_toml(&record, &about, provenance)?);
    let modules: Vec<String> = record.modules.keys().cloned().collect();
    for st in &outcome.settings {
        files.push(design_file(family, st, gait, provenance));
    }
    files.push(ResultFile::new(
        "settings.csv",
        settings_csv(&modules, &outcome.settings, family.threshold_mm, provenance),
    ));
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
    let panels = coverage_panels(
        &heights,
        &metrics,
        &served,
        family.threshold_mm,
        constraints.rom_tolerance_deg,
    );
    let title = format!("{}: one {} frame", family.name, p.topology.name);
    files.push(coverage_svg(&title, &panels, provenance)?);
    files.push(ResultFile::new(
        "manifest.json",
        manifest(family, outcome, provenance, wall_time_s, threads),
    ));
    Ok(files)
}

/// settings.csv of a topology family (and of a fit to its device): per patient, the modules by
/// the topology's names and every metric.
pub(super) fn settings_csv(
    modules: &[String],
    settings: &[MechanismSetting],
    threshold_mm: Option<f64>,
    provenance: &Provenance,
) -> String {
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(
        csv,
        "patient,height_mm,weight,{},{},violation,feasible,served",
        modules.join(","),
        Metrics::NAMES.join(",")
    );
    for s in settings {
        let values = s.mechanism.named_values();
        let module_values: Vec<String> = modules
            .iter()
            .map(|m| {
                let v = values
                    .iter()
                    .find(|(k, _)| k == m)
                    .map_or(f64::NAN, |x| x.1);
                format!("{v:?}")
            })
            .collect();
        let metrics: Vec<String> = s
            .metrics
            .named()
            .iter()
            .map(|(_, v)| format!("{v:?}"))
            .collect();
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:?},{},{}",
            s.patient.id,
            s.patient
                .height_mm
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            s.weight,
            module_values.join(","),
            metrics.join(","),
            s.violation,
            s.violation <= 0.0,
            s.served(threshold_mm)
        );
    }
    csv
}

/// A patient's design as `design-<id>.toml`: the mechanism design file `analyse` accepts, with
/// the patient's own sizes.
pub(super) fn design_file(
    family: &MechanismFamily,
    s: &MechanismSetting,
    gait: Option<&str>,
    provenance: &Provenance,
) -> ResultFile {
    let mut problem = family.problem.clone();
    if let Goal::Leg { patient, .. } = &mut problem.goal {
        patient.height_mm = s.patient.height_mm;
    }
    let ranked = RankedMechanism {
        mechanism: s.mechanism.clone(),
        score: MechanismScore::Leg(s.metrics),
        violation: s.violation,
    };
    let name = format!("{}-{}", family.name, s.patient.id);
    ResultFile::new(
        format!("design-{}.toml", s.patient.id),
        design_toml(&problem, &ranked, &name, gait, provenance),
    )
}

/// The record of a topology family's device: every dimension but the modules, the modes, and
/// each module's range and the lengths its patients use; `gait_file` is the family's gait as
/// copied beside it (none for the built-in table).
///
/// ```no_run
/// # use exosynth::{optimise::optimise_mechanism_family, problem::parse_mechanism_family};
/// # let file = std::path::Path::new("problems/family-stephenson-1700-1800.toml");
/// # let family = parse_mechanism_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// # let out = optimise_mechanism_family(&family, &Default::default()).unwrap();
/// let d = exosynth::report::mechanism_device_record(&family, &out, Some("gait.csv"));
/// assert!(d.shared("AF").is_none() && d.shared("DE").is_some());
/// ```
pub fn mechanism_device_record(
    family: &MechanismFamily,
    outcome: &MechanismFamilyOutcome,
    gait_file: Option<&str>,
) -> MechanismDeviceRecord {
    let p = &family.problem;
    let t = &p.topology;
    let (femur, tibia, reference, ranges, leg) = match (&t.roles, &p.goal) {
        (
            Some(r),
            Goal::Leg {
                patient,
                femur_range_mm,
                tibia_range_mm,
                constraints,
            },
        ) => (
            Some(r.femur),
            Some(r.tibia),
            patient.reference.as_str().to_string(),
            [*femur_range_mm, *tibia_range_mm],
            *constraints,
        ),
        _ => (
            None,
            None,
            String::new(),
            [(0.0, 0.0); 2],
            crate::fit::Constraints::default(),
        ),
    };
    let module = |i: usize, range: (f64, f64)| {
        let v: Vec<f64> = outcome
            .settings
            .iter()
            .map(|s| s.mechanism.values[i])
            .collect();
        let (lo, hi) = crate::linkage::human::extent(&v);
        ModuleRange {
            used_mm: [lo, hi],
            range_mm: [range.0, range.1],
        }
    };
    let mut modules = std::collections::BTreeMap::new();
    for (i, range) in [femur, tibia].into_iter().zip(ranges) {
        if let Some(i) = i {
            modules.insert(t.dimensions[i].0.clone(), module(i, range));
        }
    }
    let first = outcome.settings.first();
    MechanismDeviceRecord {
        name: family.name.clone(),
        topology: TOPOLOGY_FILE.into(),
        topology_name: t.name.clone(),
        patients: outcome.settings.len(),
        forward: p.forward.as_str().to_string(),
        omega_rad_s: p.omega_rad_s,
        direction: outcome.direction,
        thigh_reference: reference,
        gait: gait_file.map(str::to_string),
        path_rms_threshold_mm: family.threshold_mm,
        modes: first
            .map(|s| {
                s.mechanism
                    .named_modes()
                    .into_iter()
                    .map(|(k, v)| (k, i64::from(v)))
                    .collect()
            })
            .unwrap_or_default(),
        dimensions: first
            .map(|s| {
                s.mechanism
                    .named_values()
                    .into_iter()
                    .filter(|(k, _)| !modules.contains_key(k))
                    .collect()
            })
            .unwrap_or_default(),
        modules,
        constraints: DeviceConstraints {
            leg,
            limits: p.limits,
        },
        // force limits are computed with the mass model: a device with limits carries it
        dynamics: (!p.limits.is_empty()).then_some(p.dynamics),
    }
}

/// manifest.json of a topology family's run.
#[derive(Serialize)]
struct MechanismFamilyManifest {
    #[serde(flatten)]
    tool: Tool,
    command: String,
    family_sha256: String,
    problem: String,
    topology: String,
    topology_sha256: String,
    seed_designs: Option<InputFile>,
    aggregate: String,
    seed: u64,
    evaluations_budget: u64,
    patients: usize,
    served: usize,
    served_share: f64,
    evaluations: u64,
    wall_time_s: f64,
    threads: usize,
    reproducible: bool,
    starts: Vec<StartRecord>,
}

fn manifest(
    family: &MechanismFamily,
    outcome: &MechanismFamilyOutcome,
    provenance: &Provenance,
    wall_time_s: f64,
    threads: usize,
) -> String {
    let p = &family.problem;
    to_json(&MechanismFamilyManifest {
        tool: Tool::this(),
        command: provenance.command.clone(),
        family_sha256: provenance.problem_sha256.clone(),
        problem: family.problem_file.display().to_string(),
        topology: p.topology.name.clone(),
        topology_sha256: crate::store::sha256_hex(p.topology_text.as_bytes()),
        seed_designs: InputFile::mechanism_seeds(&p.seed_designs),
        aggregate: format!("{:?}", family.aggregate),
        seed: p.budget.seed,
        evaluations_budget: p.budget.evaluations,
        patients: outcome.settings.len(),
        served: outcome.served(family.threshold_mm),
        served_share: outcome.served_share(family.threshold_mm),
        evaluations: outcome.evaluations,
        wall_time_s,
        threads,
        reproducible: p.budget.reproducible(),
        starts: outcome
            .stages
            .iter()
            .map(|s| StartRecord::of(s, &p.topology.modes))
            .collect(),
    })
}
