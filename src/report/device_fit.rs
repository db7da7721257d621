//! The report of `exosynth fit`: one new patient on a device that exists, of any topology. The
//! folder holds the chosen frame's device.toml (a byte copy) and its topology, settings.csv in
//! the family's columns (so that `verify` re-checks it as it does a family), the patient's
//! design file, the gait it was fitted to, the fit plots and manifest.json.

use super::family::{settings_csv, settled_design_file};
use super::fit_plots::fit_plots;
use super::optimise::TOPOLOGY_FILE;
use super::records::{Tool, to_json};
use super::{Provenance, ResultFile};
use crate::Error;
use crate::optimise::FrameChoice;
use crate::problem::{Device, DeviceFrame, PatientSpec, SweepPatient};
use serde::{Deserialize, Serialize};

/// One frame's outcome in manifest.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// The frame's label, if the device has several.
    pub frame: Option<String>,
    /// The path RMS of its best setting, mm (none for a frame that could not take the patient).
    pub path_rms_mm: Option<f64>,
    /// Its constraint shortfall.
    pub violation: Option<f64>,
    /// Why it could not take the patient.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
}

/// manifest.json of `exosynth fit`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitManifest {
    /// Tool and version.
    #[serde(flatten)]
    pub tool: Tool,
    /// The command that makes this folder.
    pub command: String,
    /// The chosen frame's device.toml, as given.
    pub device: String,
    /// Its sha256.
    pub device_sha256: String,
    /// The chosen frame.
    pub frame: Option<String>,
    /// The patient's id.
    pub patient: String,
    /// The modules, by the topology's names, mm.
    pub modules_mm: Vec<(String, f64)>,
    /// The gait the fit is against.
    pub gait: String,
    /// The seed of the inner searches.
    pub seed: u64,
    /// Feasible, and within the device's threshold where it has one.
    pub served: bool,
    /// The device's threshold, mm.
    pub path_rms_threshold_mm: Option<f64>,
    /// Path RMS with every adjustment at its slot's centre, mm.
    pub centre_path_rms_mm: f64,
    /// Every frame tried, in the device's order.
    pub frames: Vec<FrameRecord>,
    /// Evaluations of the inner searches over all frames.
    pub inner_evaluations: u64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// Every result file of a fit: device.toml, settings.csv, design-<patient>.toml, gait.csv (a
/// patient's own gait), fit-path.svg, fit-angles.svg and manifest.json. `device_bytes` are the
/// chosen frame's device.toml as read.
///
/// ```no_run
/// # use exosynth::problem::{read_devices, SweepPatient};
/// # use exosynth::report::{Provenance, fit_files};
/// let frames = read_devices(std::path::Path::new("results/family-1500-1900")).unwrap();
/// let spec = frames[0].device.patient_spec(Some(1725.0), None, None);
/// let who = SweepPatient { id: "h1725".into(), height_mm: Some(1725.0), thigh_mm: None, shank_mm: None, gait: None };
/// let choice = exosynth::optimise::fit_frames(&frames, &who, &spec, 1).unwrap();
/// let bytes = std::fs::read("results/family-1500-1900/device.toml").unwrap();
/// let p = Provenance::new("exosynth fit results/family-1500-1900 --height-mm 1725", &bytes);
/// let files = fit_files(&frames, &choice, &spec, 1, &bytes, &p, 0.0).unwrap();
/// assert!(files.iter().any(|f| f.name == "design-h1725.toml"));
/// ```
pub fn fit_files(
    frames: &[DeviceFrame],
    choice: &FrameChoice,
    spec: &PatientSpec,
    seed: u64,
    device_bytes: &[u8],
    provenance: &Provenance,
    wall_s: f64,
) -> Result<Vec<ResultFile>, Error> {
    let best = choice.best();
    let s = &best.setting;
    let device = chosen_device(frames, choice);
    let who = SweepPatient {
        gait: None,
        ..s.patient.clone()
    };
    let family = device.family(&who, spec.clone(), seed)?;
    let mut files = vec![
        ResultFile::new("device.toml", device_bytes.to_vec()),
        ResultFile::new(TOPOLOGY_FILE, device.topology_text.clone()),
    ];
    let gait_file = super::copy_gait(&spec.gait, &mut files)?;
    files.push(ResultFile::new(
        "settings.csv",
        settings_csv(
            &family,
            std::slice::from_ref(s),
            device.threshold_mm(),
            provenance,
        ),
    ));
    let name = format!("{}-{}", device.name, s.patient.id);
    files.push(settled_design_file(
        &family.problem,
        &device.name,
        s,
        gait_file,
        provenance,
    ));
    let target = spec.target()?;
    let linkage = s
        .mechanism
        .linkage()
        .map_err(|e| Error::Solver(format!("the fitted design does not build: {e}")))?;
    let at = device
        .topology
        .aligned()
        .ok_or_else(|| Error::Solver(format!("{} has no [roles]", device.topology.name)))?;
    let target = target.scheduled(&s.mechanism.schedule).into_owned();
    let fit = crate::fit::evaluate_aligned(&linkage, at, s.mechanism.forward, &target);
    files.extend(device_fit_plots(&name, &target, &fit, provenance)?);
    // a patient's crank schedule, for the drive: the device's mass model, the patient's cadence
    if s.mechanism.schedule.terms() > 0 {
        let dynamics = family.problem.dynamics;
        let drive = crate::dynamics::Drive {
            forward: s.mechanism.forward,
            omega_rad_s: s.mechanism.omega_rad_s,
            direction: fit.metrics.direction,
        };
        let cadence = crate::analysis::cadence(&dynamics, Some(&spec.gait));
        let on =
            crate::dynamics::analyse_forces(&linkage, Some(at), drive, &dynamics, cadence, 360)
                .and_then(|f| {
                    crate::analysis::DriveOnSchedule::new(
                        &f,
                        &s.mechanism.schedule,
                        fit.metrics.phase_offset_deg.to_radians(),
                        fit.metrics.direction,
                    )
                });
        if let Some(on) = on {
            files.extend(super::schedule::schedule_files(&name, &on, provenance)?);
        }
    }
    files.push(ResultFile::new(
        "settings.svg",
        settings_svg(device, s, &linkage, provenance).map_err(|reason| Error::Plot {
            name: "settings.svg".into(),
            reason,
        })?,
    ));
    let mut tried: Vec<FrameRecord> = choice
        .fits
        .iter()
        .map(|f| FrameRecord {
            frame: f.frame.clone(),
            path_rms_mm: Some(f.setting.metrics.path_rms_mm),
            violation: Some(f.setting.violation),
            refused: None,
        })
        .chain(choice.unfit.iter().map(|u| FrameRecord {
            frame: u.frame.clone(),
            path_rms_mm: None,
            violation: None,
            refused: Some(u.reason.clone()),
        }))
        .collect();
    // in the device's order
    let order = |f: &Option<String>| frames.iter().position(|d| &d.label == f);
    tried.sort_by_key(|r| order(&r.frame));
    files.push(ResultFile::new(
        "manifest.json",
        to_json(&FitManifest {
            tool: Tool::this(),
            command: provenance.command.clone(),
            device: device.file.display().to_string(),
            device_sha256: provenance.problem_sha256.clone(),
            frame: best.frame.clone(),
            patient: s.patient.id.clone(),
            modules_mm: s
                .mechanism
                .named_values()
                .into_iter()
                .filter(|(k, _)| device.module_names().contains(&k.as_str()))
                .collect(),
            gait: spec.gait.describe(),
            seed,
            served: s.served(device.threshold_mm()),
            path_rms_threshold_mm: device.threshold_mm(),
            centre_path_rms_mm: best.centre.metrics.path_rms_mm,
            frames: tried,
            inner_evaluations: choice.fits.iter().map(|f| f.inner_evaluations).sum(),
            wall_time_s: wall_s,
            threads: rayon::current_num_threads(),
        }),
    ));
    Ok(files)
}

/// The device of the chosen frame.
pub(crate) fn chosen_device<'a>(frames: &'a [DeviceFrame], choice: &FrameChoice) -> &'a Device {
    let label = &choice.best().frame;
    frames
        .iter()
        .find(|f| &f.label == label)
        .map(|f| &f.device)
        .unwrap_or(&frames[0].device)
}

/// A fit's plots, fit-path.svg and fit-angles.svg, for the paper leg's device and a topology's.
pub(super) fn device_fit_plots(
    name: &str,
    target: &crate::gait::Target,
    fit: &crate::fit::Fit,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    fit_plots(
        name,
        "device",
        ["fit-path.svg", "fit-angles.svg"],
        target,
        fit,
        provenance,
    )
}

/// settings.svg: the device at this patient's settings (crank at 0), each module and
/// adjustment labelled beside its part with the value to set (and its position, on a device
/// built with them), each slot drawn with its travel.
fn settings_svg(
    device: &Device,
    s: &crate::optimise::Setting,
    linkage: &crate::linkage::Linkage,
    provenance: &Provenance,
) -> Result<String, crate::report::plots::PlotError> {
    use crate::problem::{AdjustmentKind, position_index};
    let cycle = linkage.simulate(&crate::linkage::CrankGrid::uniform(4));
    let pose: Vec<(f64, f64)> = cycle.pose(0).iter().map(|p| (p.x, p.y)).collect();
    let names: Vec<&str> = linkage.joint_names().iter().map(String::as_str).collect();
    let joint = |n: &str| names.iter().position(|j| *j == n).map(|i| pose[i]);
    // a length named by its two joints ("EC": E and C) is labelled at their midpoint
    let at = |dim: &str| -> (f64, f64) {
        for i in 1..dim.len() {
            let (a, b) = dim.split_at(i);
            if let (Some(p), Some(q)) = (joint(a), joint(b)) {
                return (0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1));
            }
        }
        joint(dim).unwrap_or((0.0, 0.0))
    };
    let v = &s.mechanism.values;
    let t = &device.topology;
    let index = |n: &str| t.dimensions.iter().position(|(k, _)| k == n).unwrap_or(0);
    let position = |p: Option<&[f64]>, value: f64| -> String {
        p.and_then(|p| position_index(p, value))
            .map_or(String::new(), |i| format!(", position {i}"))
    };
    let mut labels = Vec::new();
    for (name, positions) in device
        .module_names()
        .into_iter()
        .zip(&device.module_positions)
    {
        let value = v[index(name)];
        labels.push((
            format!(
                "{name} {value:.2} mm{}",
                position(positions.as_deref(), value)
            ),
            at(name),
        ));
    }
    let mut slots = Vec::new();
    for (a, off) in device.adjustments.iter().zip(&s.offsets_mm) {
        let h = 0.5 * a.travel;
        let here = position(a.positions.as_deref(), *off);
        match a.kind {
            AdjustmentKind::Slot { .. } => {
                let p = (v[a.moves[0].0], v[a.moves[1].0]);
                let (dx, dy) = (a.moves[0].1, a.moves[1].1);
                let c = (p.0 - off * dx, p.1 - off * dy);
                slots.push(((c.0 - h * dx, c.1 - h * dy), (c.0 + h * dx, c.1 + h * dy)));
                labels.push((
                    format!("{} {off:+.2} mm on its slot (+-{h}){here}", a.name),
                    (p.0 + 8.0, p.1),
                ));
            }
            kind => labels.push((
                format!(
                    "{} {:.2} {u} ({off:+.2} of +-{h}){here}",
                    a.name,
                    v[a.moves[0].0],
                    u = kind.unit()
                ),
                at(&a.name),
            )),
        }
    }
    let links: Vec<&[usize]> = linkage.links().iter().map(Vec::as_slice).collect();
    crate::report::plots::labelled_pose(
        &format!(
            "{} set for {}: path RMS {:.1} mm",
            device.name, s.patient.id, s.metrics.path_rms_mm
        ),
        &pose,
        &links,
        &names,
        &labels,
        &slots,
        provenance,
    )
}
