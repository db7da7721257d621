//! device.toml: the record of a built device of any topology, self-contained so that
//! `exosynth fit` can set a new patient without the family file that made it. It names its
//! topology (a file beside it, or a built-in one), and holds every dimension the patients share
//! (each adjustable part at its centre), the modes, the crank direction it was searched with,
//! the walking frame and crank speed, the constraints and force limits, the path RMS threshold a
//! patient is served under, and what each patient sets: the femur and tibia modules within
//! their physical ranges, and each adjustment with its travel.
//!
//! ```toml
//! name = "family-1500-1900-adjustable"
//! topology = "topology.toml"
//! topology_name = "paper-second"
//! direction = 1
//! [modes]
//! mode_B = 1
//! mode_G = 1
//! [dimensions]
//! AB = 295.6          # a slide's centre
//! "D.x" = -170.4      # a slot's centre
//! [modules.AF]
//! used_mm = [367.5, 465.5]
//! range_mm = [350.0, 550.0]
//! [adjustments.AB]
//! kind = "slide"
//! travel_mm = 40.0
//! slot_mm = [275.6, 315.6]
//! used_mm = [295.9, 315.6]
//! [adjustments.D]
//! kind = "slot"
//! slot_deg = 90.0
//! travel_mm = 40.0
//! from = [-170.4, -361.4]
//! to = [-170.4, -321.4]
//! used_offsets_mm = [-20.0, 16.3]
//! ```
//!
//! A family written with `--frames` has several devices, one per frame (S/device.toml, ...),
//! listed in frames.csv; [`read_devices`] reads either. A device.toml of the paper's leg as
//! earlier versions wrote it (its modes and `[adjustment.*]` at the top) is read too.

use super::sections::{Ctx, RawConstraints};
use super::{
    Adjustment, AdjustmentKind, Aggregate, Budget, Dimension, Family, Goal, ModeChoice,
    PatientSpec, Problem, ProblemError, SweepPatient, family::sizes_in_range, line_of,
    positions_from, toml_error,
};
use crate::Error;
use crate::dynamics::{DynamicsSpec, Limits};
use crate::fit::Constraints;
use crate::gait::ThighReference;
use crate::linkage::{AssemblyMode, DimensionKind, Topology};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A length set per patient: the range the patients use, and the range it can take.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModuleRange {
    /// The lengths the family's patients use, mm.
    pub used_mm: [f64; 2],
    /// What the module can be set to (the problem's range), mm.
    pub range_mm: [f64; 2],
    /// The lengths it can be set to, mm ascending, each within the range (none: any length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions_mm: Option<Vec<f64>>,
}

/// The constraints every patient's fit must meet: the leg's, and the force and walking limits
/// (a problem file's `[constraints]` keys).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeviceConstraints {
    /// The kinematic constraints.
    #[serde(flatten)]
    pub leg: Constraints,
    /// The force and walking limits.
    #[serde(flatten)]
    pub limits: Limits,
}

/// One adjustment in device.toml: its kind and travel; a length's slot ends and the lengths its
/// patients use; a point's slot direction, ends and the offsets its patients use; a turn's
/// range and the angles its patients use (its keys end in `_deg`, every other's in `_mm`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdjustmentRecord {
    /// "slide", "telescope", "slot" or "turn".
    pub kind: String,
    /// Total travel, mm (every kind but a turn).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel_mm: Option<f64>,
    /// A turn's total travel, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel_deg: Option<f64>,
    /// A slot's direction, deg from the frame's +x axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot_deg: Option<f64>,
    /// A length's ends: its centre +- half the travel, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot_mm: Option<[f64; 2]>,
    /// A turn's ends: its centre +- half the travel, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_deg: Option<[f64; 2]>,
    /// The lengths the family's patients use, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub used_mm: Option<[f64; 2]>,
    /// The angles a turn's patients use, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub used_deg: Option<[f64; 2]>,
    /// A slot's one end (x, y), mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<[f64; 2]>,
    /// Its other end, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<[f64; 2]>,
    /// The offsets from the slot's centre the family's patients use, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub used_offsets_mm: Option<[f64; 2]>,
    /// The settings a workshop can make, mm from the travel's low end (position 0), ascending
    /// (none: any setting within the travel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions_mm: Option<Vec<f64>>,
    /// A turn's, deg from its low end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions_deg: Option<Vec<f64>>,
    /// The setting (offset from the centre, mm) of the family's smallest and of its largest
    /// patient (by thigh and shank together, `DeviceRecord::trend_size_mm`): where a new
    /// patient's fit starts, in proportion to its size.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trend_mm: Option<[f64; 2]>,
    /// A turn's, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trend_deg: Option<[f64; 2]>,
}

impl AdjustmentRecord {
    /// An empty record of this kind and travel (in the kind's unit: deg for a turn).
    ///
    /// ```
    /// let r = exosynth::problem::AdjustmentRecord::new("turn", 10.0);
    /// assert_eq!((r.travel_deg, r.travel_mm, r.travel()), (Some(10.0), None, Some(10.0)));
    /// ```
    pub fn new(kind: &str, travel: f64) -> Self {
        let turn = kind == "turn";
        AdjustmentRecord {
            kind: kind.to_string(),
            travel_mm: (!turn).then_some(travel),
            travel_deg: turn.then_some(travel),
            slot_deg: None,
            slot_mm: None,
            range_deg: None,
            used_mm: None,
            used_deg: None,
            from: None,
            to: None,
            used_offsets_mm: None,
            positions_mm: None,
            positions_deg: None,
            trend_mm: None,
            trend_deg: None,
        }
    }

    fn turn(&self) -> bool {
        self.kind == "turn"
    }

    /// Its travel, in its unit (`None` where the key of its unit is missing).
    pub fn travel(&self) -> Option<f64> {
        if self.turn() {
            self.travel_deg
        } else {
            self.travel_mm
        }
    }

    /// Its positions from the low end, in its unit.
    pub fn positions(&self) -> Option<&[f64]> {
        if self.turn() {
            self.positions_deg.as_deref()
        } else {
            self.positions_mm.as_deref()
        }
    }

    /// A length's or a turn's ends, in its unit.
    pub fn ends(&self) -> Option<[f64; 2]> {
        if self.turn() {
            self.range_deg
        } else {
            self.slot_mm
        }
    }

    /// The setting of the smallest and the largest patient, in its unit.
    pub fn trend(&self) -> Option<[f64; 2]> {
        if self.turn() {
            self.trend_deg
        } else {
            self.trend_mm
        }
    }

    /// Sets the positions, the used values or ends and the trend in its unit's keys.
    pub fn set(
        &mut self,
        positions: Option<Vec<f64>>,
        ends: Option<[f64; 2]>,
        used: Option<[f64; 2]>,
        trend: Option<[f64; 2]>,
    ) {
        if self.turn() {
            (
                self.positions_deg,
                self.range_deg,
                self.used_deg,
                self.trend_deg,
            ) = (positions, ends, used, trend);
        } else {
            (self.positions_mm, self.slot_mm, self.used_mm, self.trend_mm) =
                (positions, ends, used, trend);
        }
    }
}

/// device.toml, as written and read back (see the module notes).
///
/// ```
/// let d = exosynth::problem::read_device_record(std::path::Path::new("results/family-stephenson-1700-1800/device.toml")).unwrap();
/// assert_eq!(d.topology_name, "stephenson-leg");
/// assert!(d.shared("DE").is_some() && d.shared("AF").is_none());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceRecord {
    /// The family's name.
    pub name: String,
    /// The topology: a file relative to device.toml, or a built-in topology's name.
    pub topology: String,
    /// The topology's name.
    pub topology_name: String,
    /// Patients it was searched for.
    pub patients: usize,
    /// Walking direction in the device's frame.
    pub forward: String,
    /// Crank speed, rad/s.
    pub omega_rad_s: f64,
    /// The crank direction against gait phase it was searched with.
    pub direction: i8,
    /// What the gait's hip flexion is relative to.
    pub thigh_reference: String,
    /// The gait table the family was fitted to, relative to device.toml (none: the normative
    /// one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<String>,
    /// A patient is served when feasible and at or under this path RMS, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_rms_threshold_mm: Option<f64>,
    /// The assembly modes, by the topology's names.
    pub modes: BTreeMap<String, i8>,
    /// What every patient shares, by the topology's names (angles in degrees); each
    /// adjustable part at its centre.
    pub dimensions: BTreeMap<String, f64>,
    /// The femur and tibia modules, set per patient.
    pub modules: BTreeMap<String, ModuleRange>,
    /// The adjustments set per patient, by their dimension names.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub adjustments: BTreeMap<String, AdjustmentRecord>,
    /// The constraints every patient's fit must meet.
    pub constraints: DeviceConstraints,
    /// The mass model the force limits are computed with (only with force limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicsSpec>,
    /// The thigh and shank together of the family's smallest and largest patient, mm (with
    /// adjustments): the sizes each adjustment's `trend_mm` belongs to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trend_size_mm: Option<[f64; 2]>,
    /// The search settings of the family, which each new patient's fit uses too (only where
    /// they differ from the defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<super::SearchSettings>,
}

impl DeviceRecord {
    /// The value every patient's design must have for dimension `k`: none for a module or an
    /// adjusted dimension (a slot's point: both coordinates), which are set per patient.
    ///
    /// ```
    /// # let d = exosynth::problem::read_device_record(std::path::Path::new("results/family-stephenson-1700-1800/device.toml")).unwrap();
    /// assert_eq!(d.shared("FM"), None); // the tibia module, set per patient
    /// ```
    pub fn shared(&self, k: &str) -> Option<f64> {
        let base = k
            .strip_suffix(".x")
            .or_else(|| k.strip_suffix(".y"))
            .unwrap_or(k);
        if self.adjustments.contains_key(k) || self.adjustments.contains_key(base) {
            return None;
        }
        self.dimensions.get(k).copied()
    }
}

/// The text of a device.toml in the one form: itself, or the paper leg's record of earlier
/// versions translated (its modes, modules and `[adjustment.*]` moved to the one form's keys,
/// the built-in paper-second topology named).
fn one_form(text: &str) -> Option<String> {
    let mut t: toml::Table = text.parse().ok()?;
    if t.contains_key("topology") || !t.contains_key("adjustment") {
        return None;
    }
    let take = |t: &mut toml::Table, k: &str| t.remove(k);
    let mut modes = toml::Table::new();
    for m in ["mode_B", "mode_G"] {
        if let Some(v) = take(&mut t, m) {
            modes.insert(m.into(), v);
        }
    }
    let mut modules = toml::Table::new();
    let mut adjustments = toml::Table::new();
    if let Some(toml::Value::Table(mut a)) = take(&mut t, "adjustment") {
        for m in ["AF", "FM"] {
            if let Some(v) = a.remove(m) {
                modules.insert(m.into(), v);
            }
        }
        for (name, v) in a {
            let toml::Value::Table(mut entry) = v else {
                continue;
            };
            let kind = if entry.contains_key("slot_deg") {
                "slot"
            } else {
                "slide"
            };
            entry.remove("module");
            entry.insert("kind".into(), kind.into());
            adjustments.insert(name, toml::Value::Table(entry));
        }
    }
    t.insert("topology".into(), super::BUILT_IN_LEG.into());
    t.insert("topology_name".into(), super::BUILT_IN_LEG.into());
    t.insert("modes".into(), toml::Value::Table(modes));
    t.insert("modules".into(), toml::Value::Table(modules));
    if !adjustments.is_empty() {
        t.insert("adjustments".into(), toml::Value::Table(adjustments));
    }
    toml::to_string(&t).ok()
}

/// Reads device.toml as a plain record (what `verify` compares designs against); errors name
/// the file, the key and the line.
///
/// ```
/// let e = exosynth::problem::read_device_record(std::path::Path::new("/no/device.toml")).unwrap_err();
/// assert_eq!(e.exit_code(), 2); // a file that is not there is bad input
/// ```
pub fn read_device_record(path: &Path) -> Result<DeviceRecord, Error> {
    let text = super::read_text(path)?;
    let text = one_form(&text).unwrap_or(text);
    toml::from_str(&text).map_err(|e| toml_error(path, &text, &e).into())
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
    /// The topology.
    pub topology: Arc<Topology>,
    /// The topology file's text.
    pub topology_text: String,
    /// Every value in the topology's order (each adjustment at its centre; the modules 0, the
    /// patient sets them).
    pub values: Vec<f64>,
    /// The modes, in the topology's order.
    pub modes: Vec<AssemblyMode>,
    /// The crank direction the device was searched with.
    pub direction: i8,
    /// The femur and tibia modules' ranges, mm.
    pub ranges: [(f64, f64); 2],
    /// What each patient sets besides the modules, in the topology's order.
    pub adjustments: Vec<Adjustment>,
    /// The femur and tibia modules' positions, mm (none: any length within the range).
    pub module_positions: [Option<Vec<f64>>; 2],
    /// The gait the family was fitted to.
    pub gait: super::GaitSource,
    /// What the gait's hip flexion is relative to.
    pub reference: ThighReference,
    /// The problem every patient's fit is scored by: each dimension fixed at the device's.
    problem: Problem,
}

impl Device {
    /// Fits each new patient's crank schedule as `spec` says (constant speed by default).
    ///
    /// ```
    /// # use exosynth::problem::parse_device;
    /// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
    /// let mut d = parse_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// d.set_schedule(exosynth::gait::CrankScheduleSpec { terms: 2, ..Default::default() });
    /// assert_eq!(d.schedule().terms, 2);
    /// ```
    pub fn set_schedule(&mut self, spec: crate::gait::CrankScheduleSpec) {
        self.problem.schedule = spec;
    }

    /// What each new patient's crank schedule is fitted with.
    pub fn schedule(&self) -> crate::gait::CrankScheduleSpec {
        self.problem.schedule
    }

    /// The path RMS a patient is served under, mm.
    pub fn threshold_mm(&self) -> Option<f64> {
        self.record.path_rms_threshold_mm
    }

    /// The femur and tibia modules' names.
    pub fn module_names(&self) -> [&str; 2] {
        let r = self.topology.roles;
        let name = |i: usize| self.topology.dimensions[i].0.as_str();
        r.map_or(["", ""], |r| [name(r.femur), name(r.tibia)])
    }

    /// The family of one patient on this device: nothing searched, the patient's modules set
    /// to its thigh and shank, which must lie in the device's ranges; its adjustments are the
    /// device's.
    ///
    /// ```
    /// # use exosynth::problem::{parse_device, SweepPatient};
    /// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
    /// let d = parse_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let who = SweepPatient { id: "h1725".into(), height_mm: Some(1725.0), thigh_mm: None, shank_mm: None, gait: None };
    /// let f = d.family(&who, d.patient_spec(Some(1725.0), None, None), 1).unwrap();
    /// assert_eq!(f.problem.free_bounds().len(), 0);
    /// let giant = SweepPatient { height_mm: Some(2400.0), ..who };
    /// assert!(d.family(&giant, d.patient_spec(Some(2400.0), None, None), 1).is_err());
    /// ```
    pub fn family(
        &self,
        who: &SweepPatient,
        spec: PatientSpec,
        seed: u64,
    ) -> Result<Family, ProblemError> {
        let mut problem = self.problem.clone();
        problem.budget.seed = seed;
        let [femur, tibia] = self.module_names();
        let patient = SweepPatient {
            height_mm: spec.height_mm,
            thigh_mm: spec.thigh_mm,
            shank_mm: spec.shank_mm,
            ..who.clone()
        };
        let key = format!("modules.{femur}.range_mm");
        let sizes = sizes_in_range(
            &self.file,
            &spec.source,
            std::slice::from_ref(&patient),
            (femur, tibia),
            (self.ranges[0], self.ranges[1]),
        )
        .map_err(|e| ProblemError {
            key: Some(key),
            ..e
        })?;
        if let Goal::Leg { patient, .. } = &mut problem.goal {
            *patient = spec;
        }
        Ok(Family {
            name: self.name.clone(),
            problem,
            problem_file: self.file.clone(),
            file: self.file.clone(),
            patients: vec![patient],
            sizes,
            aggregate: Aggregate::Worst,
            threshold_mm: self.threshold_mm(),
            weights: vec![1.0],
            adjustments: self.adjustments.clone(),
            module_positions: self.module_positions.clone(),
            plan_candidates: Vec::new(),
            tolerance: None,
            built_constraints: self.problem.constraints(),
        })
    }

    /// A patient of these sizes on the family's gait and thigh reference.
    ///
    /// ```
    /// # use exosynth::problem::parse_device;
    /// # let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
    /// let d = parse_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let p = d.patient_spec(Some(1750.0), None, None);
    /// assert!((p.patient().unwrap().thigh_mm - 428.75).abs() < 1e-9);
    /// ```
    pub fn patient_spec(
        &self,
        height_mm: Option<f64>,
        thigh_mm: Option<f64>,
        shank_mm: Option<f64>,
    ) -> PatientSpec {
        PatientSpec {
            source: self.file.clone(),
            height_mm,
            thigh_mm,
            shank_mm,
            gait: self.gait.clone(),
            reference: self.reference,
        }
    }
}

/// device.toml read with the positions of its keys, so that a refusal names the line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDevice {
    name: toml::Spanned<String>,
    topology: toml::Spanned<String>,
    topology_name: toml::Spanned<String>,
    #[allow(dead_code)]
    patients: usize,
    forward: toml::Spanned<String>,
    omega_rad_s: toml::Spanned<f64>,
    direction: toml::Spanned<i64>,
    thigh_reference: toml::Spanned<String>,
    gait: Option<toml::Spanned<String>>,
    path_rms_threshold_mm: Option<toml::Spanned<f64>>,
    modes: BTreeMap<String, toml::Spanned<toml::Value>>,
    dimensions: BTreeMap<String, toml::Spanned<f64>>,
    modules: BTreeMap<String, toml::Spanned<ModuleRange>>,
    #[serde(default)]
    adjustments: BTreeMap<String, toml::Spanned<AdjustmentRecord>>,
    constraints: RawConstraints,
    dynamics: Option<toml::Spanned<DynamicsSpec>>,
    /// Read through the record: where a fit starts, never a check.
    #[allow(dead_code)]
    trend_size_mm: Option<[f64; 2]>,
    /// Read and validated through the record: the search settings the device was made with
    /// (written where they differ from the defaults).
    #[allow(dead_code)]
    search: Option<toml::Value>,
}

/// Parses and checks device.toml and the topology it names: every shared dimension of the
/// topology present and finite (a length >= 0), no other; each mode and the direction +1 or
/// -1; the modules the topology's femur and tibia, their ranges ordered; each adjustment one
/// of the topology's, its travel > 0 and its slot's ends its centre +- half the travel; the
/// constraints as a problem file's. Errors name the file, the key and the line.
///
/// ```
/// use exosynth::problem::parse_device;
/// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
/// let text = std::fs::read_to_string(file).unwrap();
/// let d = parse_device(file, &text).unwrap();
/// assert_eq!((d.topology.name.as_str(), d.direction), ("stephenson-leg", -1));
/// let bad = text.replace("mode_B = -1", "mode_B = 2");
/// let e = parse_device(file, &bad).unwrap_err();
/// assert_eq!(e.key.as_deref(), Some("modes.mode_B"));
/// ```
pub fn parse_device(file: &Path, text: &str) -> Result<Device, ProblemError> {
    let translated = one_form(text);
    let text = translated.as_deref().unwrap_or(text);
    // A device written before `exosynth fit` existed lacks what a fit needs (its name and
    // crank direction): say so, rather than name the first missing key.
    if let Ok(t) = text.parse::<toml::Table>()
        && !t.contains_key("name")
        && !t.contains_key("direction")
    {
        return Err(ProblemError::new(
            file,
            None,
            Some("direction"),
            "written before `exosynth fit` existed, it lacks the family's name and crank \
             direction: run its family again to write a device.toml a fit can use",
        ));
    }
    let raw: RawDevice = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let cx = Ctx { file, text };
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let refuse = |span: std::ops::Range<usize>, key: &str, reason: String| {
        ProblemError::new(file, at(span), Some(key), reason)
    };
    let (topology, topology_text, source) =
        super::built_in::named_topology(&cx, Some(&raw.topology))?;
    if topology.name != *raw.topology_name.get_ref() {
        return Err(refuse(
            raw.topology_name.span(),
            "topology_name",
            format!(
                "{:?}, but {} is {:?}",
                raw.topology_name.get_ref(),
                source.display(),
                topology.name
            ),
        ));
    }
    let Some(roles) = topology.roles else {
        return Err(refuse(
            raw.topology.span(),
            "topology",
            format!("{} has no [roles]: a device is a leg", source.display()),
        ));
    };
    let module_names = [roles.femur, roles.tibia].map(|i| topology.dimensions[i].0.clone());
    let forward = cx.forward(&Some(raw.forward.clone()))?;
    let omega_rad_s = cx.omega(&Some(raw.omega_rad_s.clone()))?;
    let direction = match *raw.direction.get_ref() {
        d @ (1 | -1) => d as i8,
        d => {
            return Err(refuse(
                raw.direction.span(),
                "direction",
                format!("the crank's direction is +1 or -1, got {d}"),
            ));
        }
    };
    let reference = ThighReference::parse(raw.thigh_reference.get_ref()).ok_or_else(|| {
        refuse(
            raw.thigh_reference.span(),
            "thigh_reference",
            format!(
                "\"pelvis\" or \"vertical\", got {:?}",
                raw.thigh_reference.get_ref()
            ),
        )
    })?;
    if let Some(t) = &raw.path_rms_threshold_mm
        && !(t.get_ref().is_finite() && *t.get_ref() > 0.0)
    {
        return Err(refuse(
            t.span(),
            "path_rms_threshold_mm",
            "must be a finite number > 0".into(),
        ));
    }
    let modes = cx.built_modes(&topology.modes, &raw.modes)?;
    let mut values = vec![0.0; topology.dimensions.len()];
    for (slot, (name, kind)) in values.iter_mut().zip(&topology.dimensions) {
        if module_names.contains(name) {
            continue;
        }
        let key = format!("dimensions.{name}");
        let v = raw.dimensions.get(name).ok_or_else(|| {
            ProblemError::new(
                file,
                None,
                Some(&key),
                "missing: a device gives every dimension its patients share",
            )
        })?;
        let x = *v.get_ref();
        let length = matches!(kind, DimensionKind::Length);
        if !x.is_finite() || (length && x < 0.0) {
            let what = if length {
                "a finite number >= 0 mm"
            } else {
                "a finite number"
            };
            return Err(refuse(v.span(), &key, format!("must be {what}")));
        }
        *slot = x;
    }
    if let Some((k, v)) = raw.dimensions.iter().find(|(k, _)| {
        module_names.contains(k) || !topology.dimensions.iter().any(|(n, _)| n == *k)
    }) {
        let why = if module_names.contains(k) {
            "a module is set per patient: give its range in [modules]".to_string()
        } else {
            format!(
                "no such dimension; {}'s are {}",
                topology.name,
                topology.dimension_names().join(", ")
            )
        };
        return Err(refuse(v.span(), &format!("dimensions.{k}"), why));
    }
    let mut ranges = [(0.0, 0.0); 2];
    let mut module_positions = [None, None];
    for ((range, name), positions) in ranges
        .iter_mut()
        .zip(&module_names)
        .zip(&mut module_positions)
    {
        let key = format!("modules.{name}.range_mm");
        let m = raw.modules.get(name).ok_or_else(|| {
            ProblemError::new(
                file,
                None,
                Some(&key),
                format!("missing: {name} is a module of {}", topology.name),
            )
        })?;
        let [lo, hi] = m.get_ref().range_mm;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi) {
            return Err(refuse(
                m.span(),
                &key,
                format!("a module's range is 0 < lo <= hi mm, got [{lo}, {hi}]"),
            ));
        }
        *range = (lo, hi);
        if let Some(list) = &m.get_ref().positions_mm {
            let from_low: Vec<f64> = list.iter().map(|x| x - lo).collect();
            positions_from(hi - lo, None, Some(&from_low), "mm").map_err(|reason| {
                refuse(
                    m.span(),
                    &format!("modules.{name}.positions_mm"),
                    format!("{reason} (the module's range is {lo} to {hi} mm)"),
                )
            })?;
            *positions = Some(list.clone());
        }
    }
    if let Some((k, v)) = raw.modules.iter().find(|(k, _)| !module_names.contains(k)) {
        return Err(refuse(
            v.span(),
            &format!("modules.{k}"),
            format!(
                "not a module of {}: its modules are {} and {}",
                topology.name, module_names[0], module_names[1]
            ),
        ));
    }
    let fixed: Vec<Dimension> = values.iter().map(|v| Dimension::Fixed(*v)).collect();
    let mut adjustments = Vec::new();
    // A slot's ends must be its centre (the shared dimension) +- half its travel: an edit of
    // one without the other would set patients against a slot that is not there.
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
    for (name, r) in &raw.adjustments {
        let key = format!("adjustments.{name}");
        let rec = r.get_ref();
        let unit = if rec.turn() { "deg" } else { "mm" };
        let travel = rec
            .travel()
            .ok_or_else(|| refuse(r.span(), &format!("{key}.travel_{unit}"), "missing".into()))?;
        let adj = Adjustment::of(
            &topology,
            name,
            Some(rec.kind.as_str()),
            travel,
            rec.slot_deg,
        )
        .and_then(|a| a.with_positions(None, rec.positions()))
        .map_err(|reason| refuse(r.span(), &key, reason))?;
        adj.check(&fixed)
            .map_err(|reason| refuse(r.span(), &format!("{key}.travel_{unit}"), reason))?;
        let (lo, hi) = adj.setting_range();
        match adj.kind {
            AdjustmentKind::Slot { .. } => {
                let c = [values[adj.moves[0].0], values[adj.moves[1].0]];
                let end = |o: f64| [c[0] + o * adj.moves[0].1, c[1] + o * adj.moves[1].1];
                let same = |p: Option<[f64; 2]>, q: [f64; 2]| {
                    p.is_some_and(|p| near(p[0], q[0]) && near(p[1], q[1]))
                };
                if !(same(rec.from, end(lo)) && same(rec.to, end(hi))) {
                    return Err(refuse(
                        r.span(),
                        &key,
                        format!(
                            "the slot's ends must be {name} = ({}, {}) +- half the travel {} mm along its slot_deg, got from {:?} to {:?}",
                            c[0], c[1], adj.travel, rec.from, rec.to
                        ),
                    ));
                }
            }
            _ => {
                let c = values[adj.moves[0].0];
                let (ends, u) = if rec.turn() {
                    ("range_deg", "deg")
                } else {
                    ("slot_mm", "mm")
                };
                if !rec
                    .ends()
                    .is_some_and(|s| near(s[0], c + lo) && near(s[1], c + hi))
                {
                    return Err(refuse(
                        r.span(),
                        &format!("{key}.{ends}"),
                        format!(
                            "the ends must be dimensions.{name} = {c} {u} +- half the travel {} {u}, got {:?}",
                            adj.travel,
                            rec.ends()
                        ),
                    ));
                }
            }
        }
        adjustments.push(adj);
    }
    adjustments.sort_by_key(|a| a.moves.first().map_or(usize::MAX, |m| m.0));
    let constraints = cx.constraints(Some(&raw.constraints))?;
    let limits = cx.limits(Some(&raw.constraints))?;
    let dynamics = match &raw.dynamics {
        Some(d) => {
            let s = d.get_ref();
            let numbers = [
                s.mass_kg,
                s.link_kg_per_m,
                s.gravity_m_s2,
                s.stance_load_share,
                s.reducer_efficiency,
                s.contact_tol_mm,
            ];
            if numbers.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(refuse(
                    d.span(),
                    "dynamics",
                    "every number must be finite and >= 0".into(),
                ));
            }
            *s
        }
        None if !limits.is_empty() => {
            return Err(ProblemError::new(
                file,
                None,
                Some("dynamics"),
                "missing: force limits need the mass model they were computed with",
            ));
        }
        None => DynamicsSpec::default(),
    };
    let folder = file.parent().unwrap_or(Path::new(""));
    let gait = match &raw.gait {
        Some(g) => super::GaitSource::File(folder.join(g.get_ref())),
        None => super::GaitSource::Normative,
    };
    let record: DeviceRecord = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    if let Some(search) = &record.search {
        search.validate().map_err(|(field, why)| {
            let line = text.find("[search]").map(|at| super::line_of(text, at));
            ProblemError::new(file, line, Some(&format!("search.{field}")), why)
        })?;
    }
    let name = super::folder_name(file, text, Some(raw.name), "device")?;
    let topology = Arc::new(topology);
    let goal = Goal::Leg {
        patient: PatientSpec {
            source: file.to_path_buf(),
            height_mm: None,
            thigh_mm: None,
            shank_mm: None,
            gait: gait.clone(),
            reference,
        },
        femur_range_mm: ranges[0],
        tibia_range_mm: ranges[1],
        constraints,
    };
    let problem = Problem {
        name: name.clone(),
        topology: topology.clone(),
        topology_text: topology_text.clone(),
        forward,
        omega_rad_s,
        dimensions: fixed,
        modes: modes.iter().map(|m| ModeChoice::Fixed(*m)).collect(),
        goal,
        budget: Budget {
            evaluations: 0,
            seconds: None,
            seed: 1,
            keep: 1,
        },
        dynamics,
        limits,
        walk_limits: Default::default(),
        ground: Default::default(),
        seed_designs: None,
        settings: record.search.unwrap_or_default(),
        // a new patient's crank schedule is `fit`'s choice (its --schedule-terms)
        schedule: Default::default(),
    };
    Ok(Device {
        name,
        file: file.to_path_buf(),
        record,
        topology,
        topology_text,
        values,
        modes,
        direction,
        ranges,
        module_positions,
        adjustments,
        gait,
        reference,
        problem,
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
/// use exosynth::problem::read_devices;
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
