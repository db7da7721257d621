//! device.toml: the record of a built device, self-contained so that `exosynth fit` can set a
//! new patient's adjustments without the family file that made it. It holds the shared
//! dimensions (each adjustable pivot at its slot's centre), the assembly modes and the crank's
//! direction, the walking frame and crank speed, the constraints and the path RMS threshold a
//! patient is served under, and what each patient sets: the femur and tibia modules within
//! their physical ranges, and any sliding pivot or slotted crank pivot with its travel.
//!
//! A family written with `--frames` has several devices, one per frame (S/device.toml, ...),
//! listed in frames.csv; [`read_devices`] reads either.

use super::sections::{Ctx, RawConstraints};
use super::{
    Adjustment, Budget, Dimension, ModeChoice, PARAMETERS, PatientSpec, ProblemError,
    SynthesisProblem, line_of, toml_error,
};
use crate::Error;
use crate::fit::Constraints;
use crate::gait::ThighReference;
use crate::linkage::AssemblyMode;
use crate::linkage::human::Forward;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A length that is set per patient: the range the patients use, and the range it can take.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuleRange {
    /// The lengths the family's patients use, mm.
    pub used_mm: [f64; 2],
    /// What the module can be set to (the problem's range), mm.
    pub range_mm: [f64; 2],
}

/// A pivot that slides along its module (AB on the femur, FG on the tibia).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LengthSlot {
    /// The module it slides on: "femur" or "tibia".
    pub module: String,
    /// The slot's length, mm.
    pub travel_mm: f64,
    /// The slot's ends, as the length, mm.
    pub slot_mm: [f64; 2],
    /// The lengths the family's patients use, mm.
    pub used_mm: [f64; 2],
}

/// The crank pivot D on a straight slotted bracket.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PivotSlot {
    /// The slot's direction, deg from the frame's x axis.
    pub slot_deg: f64,
    /// Its length, mm.
    pub travel_mm: f64,
    /// One end (x, y), mm.
    pub from: [f64; 2],
    /// The other end, mm.
    pub to: [f64; 2],
    /// The offsets from the slot's centre the family's patients use, mm.
    pub used_offsets_mm: [f64; 2],
}

/// What is set per patient on a family's device.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct DeviceAdjustments {
    /// The femur module.
    pub AF: ModuleRange,
    /// The tibia module.
    pub FM: ModuleRange,
    /// B's slot on the femur module, if adjustable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub AB: Option<LengthSlot>,
    /// G's slot on the tibia module, if adjustable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub FG: Option<LengthSlot>,
    /// D's slot, if adjustable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub D: Option<PivotSlot>,
}

/// device.toml, as written and read back: one frame of a family.
///
/// ```
/// use exosynth::problem::device::*;
/// let d = DeviceRecord {
///     name: "clinic".into(),
///     patients: 2,
///     forward: "+x".into(),
///     omega_rad_s: 3.0,
///     direction: 1,
///     thigh_reference: "pelvis".into(),
///     path_rms_threshold_mm: Some(70.0),
///     mode_B: 1, mode_G: -1,
///     dimensions: [("DE".to_string(), 100.0)].into(),
///     constraints: Default::default(),
///     adjustment: DeviceAdjustments {
///         AF: ModuleRange { used_mm: [360.0, 400.0], range_mm: [350.0, 550.0] },
///         FM: ModuleRange { used_mm: [370.0, 410.0], range_mm: [350.0, 550.0] },
///         AB: None, FG: None, D: None,
///     },
/// };
/// let back: DeviceRecord = toml::from_str(&toml::to_string(&d).unwrap()).unwrap();
/// assert_eq!(back, d);
/// assert_eq!(back.shared("DE"), Some(100.0));
/// assert_eq!(back.shared("AF"), None);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct DeviceRecord {
    /// The family's name.
    pub name: String,
    /// Patients the device was designed for.
    pub patients: usize,
    /// Walking direction in the device's frame: "+x" or "-x".
    pub forward: String,
    /// Crank speed, rad/s.
    pub omega_rad_s: f64,
    /// The crank's direction against gait phase the device was searched with (+1 or -1).
    pub direction: i8,
    /// What the gait table's hip flexion is measured against: "pelvis" or "vertical".
    pub thigh_reference: String,
    /// A patient is served when feasible and at or under this path RMS, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_rms_threshold_mm: Option<f64>,
    /// Assembly mode of dyad B.
    pub mode_B: i8,
    /// Assembly mode of dyad G.
    pub mode_G: i8,
    /// Every dimension the patients share (adjustable pivots at their slot's centre), by the
    /// designs.csv names; the modules are not among them.
    pub dimensions: BTreeMap<String, f64>,
    /// The constraints every patient's fit must meet.
    pub constraints: Constraints,
    /// What each patient sets.
    pub adjustment: DeviceAdjustments,
}

impl DeviceRecord {
    /// The value every patient's design must have for dimension `k`: none for a module or an
    /// adjustable pivot, which are set per patient.
    pub fn shared(&self, k: &str) -> Option<f64> {
        let a = &self.adjustment;
        let adjusted = (k == "AB" && a.AB.is_some())
            || (k == "FG" && a.FG.is_some())
            || (k.starts_with("D.") && a.D.is_some());
        if adjusted {
            return None;
        }
        self.dimensions.get(k).copied()
    }
}

/// device.toml read with the positions of its keys, so that a refusal names the line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct RawDevice {
    name: Spanned<String>,
    patients: usize,
    forward: Spanned<String>,
    omega_rad_s: Spanned<f64>,
    direction: Spanned<i64>,
    thigh_reference: Spanned<String>,
    path_rms_threshold_mm: Option<Spanned<f64>>,
    mode_B: Spanned<toml::Value>,
    mode_G: Spanned<toml::Value>,
    dimensions: BTreeMap<String, Spanned<f64>>,
    constraints: RawConstraints,
    adjustment: DeviceAdjustments,
}

/// A device, checked: what `exosynth fit` holds fixed and what it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Device {
    /// The family's name.
    pub name: String,
    /// The device.toml it was read from.
    pub file: PathBuf,
    /// The record as read.
    pub record: DeviceRecord,
    /// Walking direction in the device's frame.
    pub forward: Forward,
    /// Crank speed, rad/s.
    pub omega_rad_s: f64,
    /// Crank direction against gait phase the device was searched with.
    pub direction: i8,
    /// What the patients' gait tables are measured against.
    pub reference: ThighReference,
    /// The path RMS a patient is served under, mm.
    pub threshold_mm: Option<f64>,
    /// Assembly mode of dyad B.
    pub mode_b: AssemblyMode,
    /// Assembly mode of dyad G.
    pub mode_g: AssemblyMode,
    /// The shared dimensions in [`PARAMETERS`] order, each adjustable pivot at its slot's
    /// centre.
    pub parameters: [f64; 11],
    /// The constraints.
    pub constraints: Constraints,
    /// The femur module's physical range, mm.
    pub femur_range_mm: (f64, f64),
    /// The tibia module's physical range, mm.
    pub tibia_range_mm: (f64, f64),
    /// What each patient sets besides the modules, in the order AB, FG, D.
    pub adjustments: Vec<Adjustment>,
}

impl Device {
    /// The synthesis problem of one patient on this device: every dimension fixed at the
    /// device's, the modes fixed, the device's modules' ranges, constraints and frame.
    ///
    /// ```
    /// # let file = std::path::Path::new("results/family-1500-1900/device.toml");
    /// let device = exosynth::problem::device::parse_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let p = device.problem(exosynth::problem::PatientSpec {
    ///     source: "command line".into(), height_mm: Some(1750.0), thigh_mm: None, shank_mm: None,
    ///     gait: exosynth::problem::GaitSource::Normative, reference: device.reference }, 1);
    /// assert_eq!(p.free_count(), 0);
    /// assert_eq!(p.full_parameters(&[]), device.parameters);
    /// ```
    pub fn problem(&self, patient: PatientSpec, seed: u64) -> SynthesisProblem {
        SynthesisProblem {
            name: self.name.clone(),
            forward: self.forward,
            omega_rad_s: self.omega_rad_s,
            dimensions: self.parameters.map(Dimension::Fixed),
            femur_range_mm: self.femur_range_mm,
            tibia_range_mm: self.tibia_range_mm,
            mode_b: ModeChoice::Fixed(self.mode_b),
            mode_g: ModeChoice::Fixed(self.mode_g),
            patient,
            constraints: self.constraints,
            budget: Budget {
                evaluations: 0,
                seconds: None,
                seed,
                keep: 1,
            },
            seed_designs: None,
        }
    }
}

/// Tells a device.toml from before `fit` (which lacks the keys that make it self-contained).
const OLDER: &str = " (a device.toml written before `exosynth fit` existed: run its family again)";

/// Parses and checks device.toml: every shared dimension present and finite, modes and
/// direction +1 or -1, the modules' ranges ordered, each slot consistent with its centre.
///
/// ```
/// use exosynth::problem::device::parse_device;
/// let file = std::path::Path::new("results/family-1500-1900-adjustable/device.toml");
/// let text = std::fs::read_to_string(file).unwrap();
/// let d = parse_device(file, &text).unwrap();
/// assert_eq!(d.adjustments.len(), 3);
/// let bad = text.replace("mode_B = 1", "mode_B = 2");
/// assert!(parse_device(file, &bad).unwrap_err().to_string().contains("mode_B"));
/// ```
pub fn parse_device(file: &Path, text: &str) -> Result<Device, ProblemError> {
    if super::names_topology(text) {
        return Err(ProblemError::new(
            file,
            None,
            Some("topology"),
            "this is a topology family's device, which has no frames: give `exosynth fit` its device.toml or its folder",
        ));
    }
    let raw: RawDevice = toml::from_str(text).map_err(|e| {
        let mut err = toml_error(file, text, &e);
        if e.message().starts_with("missing field") {
            err.reason.push_str(OLDER);
        }
        err
    })?;
    let ctx = Ctx { file, text };
    let at = |s: &std::ops::Range<usize>| Some(line_of(text, s.start));
    let refuse = |key: &str, reason: String| ProblemError::new(file, None, Some(key), reason);
    let forward = ctx.forward(&Some(raw.forward.clone()))?;
    let omega_rad_s = ctx.omega(&Some(raw.omega_rad_s.clone()))?;
    let direction = match *raw.direction.get_ref() {
        1 => 1,
        -1 => -1,
        d => {
            return Err(ProblemError::new(
                file,
                at(&raw.direction.span()),
                Some("direction"),
                format!("the crank's direction is +1 or -1, got {d}"),
            ));
        }
    };
    let reference = ThighReference::parse(raw.thigh_reference.get_ref()).ok_or_else(|| {
        ctx.err(
            raw.thigh_reference.span(),
            "thigh_reference",
            format!(
                "\"pelvis\" or \"vertical\", got {:?}",
                raw.thigh_reference.get_ref()
            ),
        )
    })?;
    let threshold_mm = match &raw.path_rms_threshold_mm {
        None => None,
        Some(t) if t.get_ref().is_finite() && *t.get_ref() > 0.0 => Some(*t.get_ref()),
        Some(t) => {
            return Err(ctx.err(
                t.span(),
                "path_rms_threshold_mm",
                "must be a finite number > 0".into(),
            ));
        }
    };
    let mode = |key: &str, v: &Spanned<toml::Value>| match ctx.mode(key, &Some(v.clone()))? {
        ModeChoice::Fixed(m) => Ok(m),
        ModeChoice::Search => Err(ctx.err(
            v.span(),
            key,
            "a built device has one assembly mode: +1 or -1".into(),
        )),
    };
    let (mode_b, mode_g) = (mode("mode_B", &raw.mode_B)?, mode("mode_G", &raw.mode_G)?);
    let mut parameters = [0.0; 11];
    for (slot, name) in parameters.iter_mut().zip(PARAMETERS) {
        let v = raw.dimensions.get(name).ok_or_else(|| {
            refuse(
                &format!("dimensions.{name}"),
                format!(
                    "missing: a device gives every shared dimension ({})",
                    PARAMETERS.join(", ")
                ),
            )
        })?;
        // a length is >= 0 (CE may be zero), a position or an offset any finite number
        let length = super::synthesis::is_length(name);
        if !v.get_ref().is_finite() || (length && *v.get_ref() < 0.0) {
            let what = if length {
                "a finite number >= 0 mm"
            } else {
                "a finite number"
            };
            return Err(ctx.err(
                v.span(),
                &format!("dimensions.{name}"),
                format!("must be {what}"),
            ));
        }
        *slot = *v.get_ref();
    }
    if let Some((k, v)) = raw
        .dimensions
        .iter()
        .find(|(k, _)| !PARAMETERS.contains(&k.as_str()))
    {
        return Err(ctx.err(
            v.span(),
            &format!("dimensions.{k}"),
            format!("not a shared dimension of the paper's leg (those are {}; the modules AF and FM are set per patient)", PARAMETERS.join(", ")),
        ));
    }
    let constraints = ctx.constraints(Some(&raw.constraints))?;
    let a = &raw.adjustment;
    let range = |key: &str, r: &ModuleRange| {
        let [lo, hi] = r.range_mm;
        if lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi {
            Ok((lo, hi))
        } else {
            Err(refuse(
                key,
                format!("a module's range is 0 < lo <= hi mm, got [{lo}, {hi}]"),
            ))
        }
    };
    let femur_range_mm = range("adjustment.AF.range_mm", &a.AF)?;
    let tibia_range_mm = range("adjustment.FM.range_mm", &a.FM)?;
    let index = |n: &str| PARAMETERS.iter().position(|p| *p == n).unwrap_or(0);
    let travel = |key: &str, t: f64| {
        if t.is_finite() && t > 0.0 {
            Ok(t)
        } else {
            Err(refuse(
                key,
                format!("a travel is a finite number > 0 mm, got {t}"),
            ))
        }
    };
    // A slot's ends must be its centre (the shared dimension) +- half its travel: an edit of
    // one without the other would set patients against a slot that is not there.
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
    let mut adjustments = Vec::new();
    for (name, module, slot) in [("AB", "femur", &a.AB), ("FG", "tibia", &a.FG)] {
        let Some(s) = slot else { continue };
        let t = travel(&format!("adjustment.{name}.travel_mm"), s.travel_mm)?;
        let c = parameters[index(name)];
        if s.module != module {
            return Err(refuse(
                &format!("adjustment.{name}.module"),
                format!("{name} slides on the {module} module, got {:?}", s.module),
            ));
        }
        if !(near(s.slot_mm[0], c - 0.5 * t) && near(s.slot_mm[1], c + 0.5 * t)) {
            return Err(refuse(
                &format!("adjustment.{name}.slot_mm"),
                format!(
                    "the slot's ends must be dimensions.{name} = {c} mm +- half the travel {t} mm, got {:?}",
                    s.slot_mm
                ),
            ));
        }
        let adj = Adjustment::Length {
            parameter: if name == "AB" { "AB" } else { "FG" },
            travel_mm: t,
        };
        adj.check(&parameters.map(Dimension::Fixed))
            .map_err(|r| refuse(&format!("adjustment.{name}.travel_mm"), r))?;
        adjustments.push(adj);
    }
    if let Some(s) = &a.D {
        let t = travel("adjustment.D.travel_mm", s.travel_mm)?;
        if !s.slot_deg.is_finite() {
            return Err(refuse(
                "adjustment.D.slot_deg",
                "must be a finite number".into(),
            ));
        }
        let (sn, cs) = s.slot_deg.to_radians().sin_cos();
        let (x, y) = (parameters[index("D.x")], parameters[index("D.y")]);
        let end = |o: f64| [x + o * cs, y + o * sn];
        let (from, to) = (end(-0.5 * t), end(0.5 * t));
        let same = |p: [f64; 2], q: [f64; 2]| near(p[0], q[0]) && near(p[1], q[1]);
        if !(same(s.from, from) && same(s.to, to)) {
            return Err(refuse(
                "adjustment.D",
                format!(
                    "the slot's ends must be D = ({x}, {y}) +- half the travel {t} mm along {} deg, got from {:?} to {:?}",
                    s.slot_deg, s.from, s.to
                ),
            ));
        }
        adjustments.push(Adjustment::Slot {
            slot_deg: s.slot_deg,
            travel_mm: t,
        });
    }
    let record = DeviceRecord {
        name: raw.name.get_ref().clone(),
        patients: raw.patients,
        forward: forward.as_str().to_string(),
        omega_rad_s,
        direction,
        thigh_reference: raw.thigh_reference.get_ref().clone(),
        path_rms_threshold_mm: threshold_mm,
        mode_B: mode_b.as_int(),
        mode_G: mode_g.as_int(),
        dimensions: raw
            .dimensions
            .iter()
            .map(|(k, v)| (k.clone(), *v.get_ref()))
            .collect(),
        constraints,
        adjustment: raw.adjustment.clone(),
    };
    let name = super::folder_name(file, text, Some(raw.name), "device")?;
    Ok(Device {
        name,
        file: file.to_path_buf(),
        record,
        forward,
        omega_rad_s,
        direction,
        reference,
        threshold_mm,
        mode_b,
        mode_g,
        parameters,
        constraints,
        femur_range_mm,
        tibia_range_mm,
        adjustments,
    })
}

/// Reads device.toml as a plain record (what `verify` compares designs against).
///
/// ```
/// let e = exosynth::problem::device::read_device(std::path::Path::new("/no/device.toml")).unwrap_err();
/// assert_eq!(e.exit_code(), 1);
/// ```
pub fn read_device(path: &Path) -> Result<DeviceRecord, Error> {
    let bytes = crate::store::read(path)?;
    let text = String::from_utf8_lossy(&bytes);
    toml::from_str(&text).map_err(|e| {
        let mut err = toml_error(path, &text, &e);
        if e.message().starts_with("missing field") {
            err.reason.push_str(OLDER);
        }
        err.into()
    })
}

/// One frame of a device: its label (none for a device of one frame) and the device.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceFrame {
    /// The frame's label ("S", "M", ...), from frames.csv; `None` for a lone device.toml.
    pub label: Option<String>,
    /// The device of that frame.
    pub device: Device,
}

/// The device (or devices) at `path`: a device.toml, a family's folder holding one, or a
/// `--frames` folder, whose frames.csv lists a folder per frame with its device.toml.
///
/// ```
/// use exosynth::problem::device::read_devices;
/// let frames = read_devices(std::path::Path::new("results/family-1500-1900-frames")).unwrap();
/// assert_eq!(frames.len(), 3);
/// assert_eq!(frames[0].label.as_deref(), Some("S"));
/// let one = read_devices(std::path::Path::new("results/family-1500-1900")).unwrap();
/// assert_eq!((one.len(), one[0].label.clone()), (1, None));
/// ```
pub fn read_devices(path: &Path) -> Result<Vec<DeviceFrame>, Error> {
    let read = |file: &Path, label: Option<String>| -> Result<DeviceFrame, Error> {
        let text = super::read_text(file)?;
        Ok(DeviceFrame {
            label,
            device: parse_device(file, &text)?,
        })
    };
    if !path.is_dir() {
        return Ok(vec![read(path, None)?]);
    }
    let lone = path.join("device.toml");
    if lone.is_file() {
        return Ok(vec![read(&lone, None)?]);
    }
    let list = path.join("frames.csv");
    if !list.is_file() {
        return Err(ProblemError::new(
            path,
            None,
            None,
            "neither device.toml nor frames.csv is in this folder: give a device.toml, a family's results folder or a --frames folder",
        )
        .into());
    }
    let text = super::read_text(&list)?;
    let (mut reader, headers) = crate::gait::csv_with_headers(&list, &text, false)?;
    if headers.first().map(String::as_str) != Some("frame") {
        return Err(ProblemError::new(
            &list,
            None,
            Some("frame"),
            "the first column must be frame, as `family --frames` writes it",
        )
        .into());
    }
    let mut frames = Vec::new();
    for rec in reader.records() {
        let rec = rec.map_err(|e| {
            ProblemError::new(
                &list,
                e.position().map(|p| p.line() as usize),
                None,
                e.to_string(),
            )
        })?;
        let label = rec.get(0).unwrap_or_default().to_string();
        if !super::valid_folder_name(&label) {
            return Err(ProblemError::new(
                &list,
                None,
                Some("frame"),
                format!("{label:?} is not a frame folder's name"),
            )
            .into());
        }
        frames.push(read(&path.join(&label).join("device.toml"), Some(label))?);
    }
    if frames.is_empty() {
        return Err(ProblemError::new(&list, None, Some("frame"), "lists no frame").into());
    }
    Ok(frames)
}
