//! The report of `exosynth fit` on a topology family's device: the device.toml (a byte copy)
//! and its topology file, settings.csv in the family's columns (so that `verify` re-checks the
//! folder as it does a family's), the patient's design file, the gait it was fitted to, the fit
//! plots and manifest.json.

use super::device_fit::device_fit_plots;
use super::mechanism::TOPOLOGY_FILE;
use super::mechanism_family::{design_file, settings_csv};
use super::records::{Tool, to_json};
use super::{Provenance, ResultFile, copy_gait};
use crate::Error;
use crate::optimise::MechanismSetting;
use crate::problem::{Goal, MechanismDevice, MechanismFamily};
use serde::Serialize;
use std::fmt::Write as _;

/// manifest.json of `exosynth fit` on a topology device.
#[derive(Serialize)]
struct MechanismFitManifest {
    #[serde(flatten)]
    tool: Tool,
    command: String,
    device: String,
    device_sha256: String,
    topology: String,
    patient: String,
    /// The modules, by the topology's names, mm.
    modules_mm: Vec<(String, f64)>,
    gait: String,
    served: bool,
    path_rms_threshold_mm: Option<f64>,
    wall_time_s: f64,
    threads: usize,
}

/// Every result file of a fit to a topology device. `family` is the patient's family of one
/// ([`MechanismDevice::family`]), `setting` its fit, `device_bytes` device.toml as read.
///
/// ```
/// use exosynth::problem::{parse_mechanism_device, SweepPatient};
/// use exosynth::report::{Provenance, mechanism_fit_files};
/// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
/// let bytes = std::fs::read(file).unwrap();
/// let d = parse_mechanism_device(file, std::str::from_utf8(&bytes).unwrap()).unwrap();
/// let who = SweepPatient { id: "h1725".into(), height_mm: Some(1725.0), thigh_mm: None, shank_mm: None, gait: None };
/// let family = d.family(&who, d.patient_spec(Some(1725.0), None, None)).unwrap();
/// let s = exosynth::optimise::fit_mechanism_device(&d, &family).unwrap();
/// let p = Provenance::new("exosynth fit results/family-stephenson-1700-1800 --height-mm 1725", &bytes);
/// let files = mechanism_fit_files(&d, &family, &s, &bytes, &p, 0.0).unwrap();
/// assert!(files.iter().any(|f| f.name == "design-h1725.toml"));
/// ```
pub fn mechanism_fit_files(
    device: &MechanismDevice,
    family: &MechanismFamily,
    setting: &MechanismSetting,
    device_bytes: &[u8],
    provenance: &Provenance,
    wall_s: f64,
) -> Result<Vec<ResultFile>, Error> {
    let Goal::Leg { patient, .. } = &family.problem.goal else {
        return Err(Error::Solver("a fit needs a leg goal".into()));
    };
    let mut files = vec![
        ResultFile::new("device.toml", device_bytes.to_vec()),
        ResultFile::new(TOPOLOGY_FILE, device.topology_text.clone()),
    ];
    let gait = copy_gait(&patient.gait, &mut files)?;
    let modules: Vec<String> = device
        .module_names()
        .iter()
        .map(|m| m.to_string())
        .collect();
    files.push(ResultFile::new(
        "settings.csv",
        settings_csv(
            &modules,
            std::slice::from_ref(setting),
            device.threshold_mm(),
            provenance,
        ),
    ));
    files.push(design_file(family, setting, gait, provenance));
    let target = patient.target()?;
    let linkage = setting
        .mechanism
        .linkage()
        .map_err(|e| Error::Solver(format!("the fitted design does not build: {e}")))?;
    let at = device
        .topology
        .aligned()
        .unwrap_or(crate::linkage::Aligned::LEG);
    let fit = crate::fit::evaluate_aligned(&linkage, at, setting.mechanism.forward, &target);
    let name = format!("{}-{}", device.name, setting.patient.id);
    files.extend(device_fit_plots(&name, &target, &fit, provenance)?);
    let values = setting.mechanism.named_values();
    files.push(ResultFile::new(
        "manifest.json",
        to_json(&MechanismFitManifest {
            tool: Tool::this(),
            command: provenance.command.clone(),
            device: device.file.display().to_string(),
            device_sha256: provenance.problem_sha256.clone(),
            topology: device.topology.name.clone(),
            patient: setting.patient.id.clone(),
            modules_mm: values
                .into_iter()
                .filter(|(k, _)| modules.contains(k))
                .collect(),
            gait: patient.gait.describe(),
            served: setting.served(device.threshold_mm()),
            path_rms_threshold_mm: device.threshold_mm(),
            wall_time_s: wall_s,
            threads: rayon::current_num_threads(),
        }),
    ));
    Ok(files)
}

/// What `exosynth fit` prints for a topology device: the settings to make and the prediction.
///
/// ```
/// # use exosynth::problem::{parse_mechanism_device, SweepPatient};
/// # let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
/// # let d = parse_mechanism_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// # let who = SweepPatient { id: "h1725".into(), height_mm: Some(1725.0), thigh_mm: None, shank_mm: None, gait: None };
/// # let family = d.family(&who, d.patient_spec(Some(1725.0), None, None)).unwrap();
/// let s = exosynth::optimise::fit_mechanism_device(&d, &family).unwrap();
/// let t = exosynth::report::mechanism_fit_table(&d, &s, std::path::Path::new("out"));
/// assert!(t.contains("AF  femur module") && t.contains("served"));
/// ```
pub fn mechanism_fit_table(
    device: &MechanismDevice,
    s: &MechanismSetting,
    dir: &std::path::Path,
) -> String {
    let mut t = String::new();
    let values = s.mechanism.named_values();
    let value = |k: &str| {
        values
            .iter()
            .find(|(n, _)| n == k)
            .map_or(f64::NAN, |v| v.1)
    };
    let [femur, tibia] = device.module_names();
    let _ = writeln!(
        t,
        "patient {}: thigh {:.1} mm, shank {:.1} mm",
        s.patient.id,
        value(femur),
        value(tibia)
    );
    let _ = writeln!(
        t,
        "settings to make on {} ({}):",
        device.name, device.topology.name
    );
    for ((name, what), range) in [(femur, "femur module"), (tibia, "tibia module")]
        .into_iter()
        .zip(device.ranges)
    {
        let _ = writeln!(
            t,
            "  {name:<3} {what:<19} {:>8.2} mm   range [{}, {}] mm",
            value(name),
            range.0,
            range.1
        );
    }
    let _ = writeln!(t, "  every other dimension as device.toml gives it");
    let m = &s.metrics;
    let _ = writeln!(
        t,
        "predicted: path RMS {:.2} mm, shape {:.2} mm, hip range {:+.2} deg, knee range {:+.2} deg, transmission >= {:.1} deg, assembly margin {:.1} mm",
        m.path_rms_mm,
        m.shape_mm,
        m.hip_rom_error_deg,
        m.knee_rom_error_deg,
        m.min_transmission_deg,
        m.assembly_margin_mm
    );
    let threshold = device.threshold_mm();
    let _ = writeln!(
        t,
        "{}",
        super::tables::fit_verdict(s.served(threshold), s.violation, m.path_rms_mm, threshold)
    );
    let _ = writeln!(t, "results: {}", dir.display());
    t
}
