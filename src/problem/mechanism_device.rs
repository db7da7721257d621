//! device.toml of a topology family: what `exosynth fit` holds fixed for a new patient (every
//! dimension the family's patients share, by the topology's names, the modes, the crank
//! direction, the constraints and force limits) and what it sets (the femur and tibia modules,
//! to the patient's thigh and shank, within their ranges). The topology file lies beside it.
//!
//! ```toml
//! name = "family-stephenson-1700-1800"
//! topology = "topology.toml"
//! topology_name = "stephenson-leg"
//! direction = -1
//! [modes]
//! mode_B = -1
//! [dimensions]
//! DE = 84.96
//! [modules.AF]
//! used_mm = [416.5, 441.0]
//! range_mm = [350.0, 550.0]
//! [constraints]
//! min_transmission_deg = 30.0
//! ```

use super::family::sizes_in_range;
use super::sections::{Ctx, RawConstraints};
use super::{
    Aggregate, Budget, Dimension, Goal, MechanismFamily, MechanismProblem, ModeChoice, PatientSpec,
    ProblemError, SweepPatient, device::ModuleRange, line_of, toml_error,
};
use crate::dynamics::{DynamicsSpec, Limits};
use crate::fit::Constraints;
use crate::gait::ThighReference;
use crate::linkage::{AssemblyMode, DimensionKind, Topology};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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

/// device.toml of a topology family, as written and read back: the topology file (copied next
/// to it), the dimensions every patient shares by their topology names (angles in degrees), the
/// modes, the crank direction it was searched with, each module's range and the lengths the
/// patients use, and the constraints.
///
/// ```
/// let d = exosynth::problem::read_mechanism_device(std::path::Path::new("results/family-stephenson-1700-1800/device.toml")).unwrap();
/// assert_eq!(d.topology_name, "stephenson-leg");
/// assert!(d.shared("DE").is_some() && d.shared("AF").is_none());
/// assert_eq!(d.constraints.leg.min_transmission_deg, 30.0);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanismDeviceRecord {
    /// The family's name.
    pub name: String,
    /// The topology file, relative to device.toml.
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
    pub path_rms_threshold_mm: Option<f64>,
    /// The assembly modes, by the topology's names.
    pub modes: BTreeMap<String, i64>,
    /// What every patient shares, by the topology's names (angles in degrees).
    pub dimensions: BTreeMap<String, f64>,
    /// The femur and tibia modules, set per patient.
    pub modules: BTreeMap<String, ModuleRange>,
    /// The constraints every patient's fit must meet.
    pub constraints: DeviceConstraints,
    /// The mass model the force limits are computed with (only with force limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicsSpec>,
}

impl MechanismDeviceRecord {
    /// The value every patient's design must have for dimension `k`: none for a module.
    ///
    /// ```
    /// # let d = exosynth::problem::read_mechanism_device(std::path::Path::new("results/family-stephenson-1700-1800/device.toml")).unwrap();
    /// assert_eq!(d.shared("FM"), None); // the tibia module, set per patient
    /// ```
    pub fn shared(&self, k: &str) -> Option<f64> {
        self.dimensions.get(k).copied()
    }
}

/// Reads a topology family's device.toml as a plain record (what `verify` compares designs
/// against); errors name the file, the key and the line.
///
/// ```
/// let e = exosynth::problem::read_mechanism_device(std::path::Path::new("/no/device.toml")).unwrap_err();
/// assert_eq!(e.exit_code(), 2); // a file that is not there is bad input
/// ```
pub fn read_mechanism_device(path: &Path) -> Result<MechanismDeviceRecord, crate::Error> {
    let text = super::read_text(path)?;
    toml::from_str(&text).map_err(|e| toml_error(path, &text, &e).into())
}

/// A topology family's device, checked: what `exosynth fit` holds fixed and what it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct MechanismDevice {
    /// The family's name.
    pub name: String,
    /// The device.toml it was read from.
    pub file: PathBuf,
    /// The record as read.
    pub record: MechanismDeviceRecord,
    /// The topology.
    pub topology: Arc<Topology>,
    /// The topology file's text.
    pub topology_text: String,
    /// Every value in the topology's order (the modules 0: the patient sets them).
    pub values: Vec<f64>,
    /// The modes, in the topology's order.
    pub modes: Vec<AssemblyMode>,
    /// The crank direction the device was searched with.
    pub direction: i8,
    /// The femur and tibia modules' ranges, mm.
    pub ranges: [(f64, f64); 2],
    /// The gait the family was fitted to.
    pub gait: super::GaitSource,
    /// What the gait's hip flexion is relative to.
    pub reference: ThighReference,
    /// The problem every patient's fit is scored by: each dimension fixed at the device's.
    problem: MechanismProblem,
}

impl MechanismDevice {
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
    /// to its thigh and shank, which must lie in the device's ranges.
    ///
    /// ```
    /// # use exosynth::problem::{parse_mechanism_device, SweepPatient};
    /// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
    /// let d = parse_mechanism_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let who = SweepPatient { id: "h1725".into(), height_mm: Some(1725.0), thigh_mm: None, shank_mm: None, gait: None };
    /// let f = d.family(&who, d.patient_spec(Some(1725.0), None, None)).unwrap();
    /// assert_eq!(f.problem.free_bounds().len(), 0);
    /// let giant = SweepPatient { height_mm: Some(2400.0), ..who };
    /// assert!(d.family(&giant, d.patient_spec(Some(2400.0), None, None)).is_err());
    /// ```
    pub fn family(
        &self,
        who: &SweepPatient,
        spec: PatientSpec,
    ) -> Result<MechanismFamily, ProblemError> {
        let mut problem = self.problem.clone();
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
        Ok(MechanismFamily {
            name: self.name.clone(),
            problem,
            problem_file: self.file.clone(),
            file: self.file.clone(),
            patients: vec![patient],
            sizes,
            aggregate: Aggregate::Worst,
            threshold_mm: self.threshold_mm(),
            weights: vec![1.0],
        })
    }

    /// A patient of these sizes on the family's gait and thigh reference.
    ///
    /// ```
    /// # use exosynth::problem::parse_mechanism_device;
    /// # let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
    /// let d = parse_mechanism_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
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
struct RawMechanismDevice {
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
    modes: BTreeMap<String, toml::Spanned<i64>>,
    dimensions: BTreeMap<String, toml::Spanned<f64>>,
    modules: BTreeMap<String, toml::Spanned<ModuleRange>>,
    constraints: RawConstraints,
    dynamics: Option<toml::Spanned<DynamicsSpec>>,
}

/// Parses and checks a topology family's device.toml and the topology file it names: every
/// shared dimension of the topology present and finite (a length >= 0), no other; each mode
/// and the direction +1 or -1; the modules the topology's femur and tibia, their ranges
/// ordered; the constraints as a problem file's. Errors name the file, the key and the line.
///
/// ```
/// use exosynth::problem::parse_mechanism_device;
/// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
/// let text = std::fs::read_to_string(file).unwrap();
/// let d = parse_mechanism_device(file, &text).unwrap();
/// assert_eq!((d.topology.name.as_str(), d.direction), ("stephenson-leg", -1));
/// let bad = text.replace("mode_B = -1", "mode_B = 2");
/// let e = parse_mechanism_device(file, &bad).unwrap_err();
/// assert_eq!((e.key.as_deref(), e.line), (Some("modes.mode_B"), Some(16)));
/// ```
pub fn parse_mechanism_device(file: &Path, text: &str) -> Result<MechanismDevice, ProblemError> {
    let raw: RawMechanismDevice = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let cx = Ctx { file, text };
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let refuse = |span: std::ops::Range<usize>, key: &str, reason: String| {
        ProblemError::new(file, at(span), Some(key), reason)
    };
    let folder = file.parent().unwrap_or(Path::new(""));
    let topology_path = folder.join(raw.topology.get_ref());
    let topology_text = std::fs::read_to_string(&topology_path).map_err(|e| {
        refuse(
            raw.topology.span(),
            "topology",
            format!("cannot read {}: {e}", topology_path.display()),
        )
    })?;
    let topology = super::parse_topology(&topology_path, &topology_text)?;
    if topology.name != *raw.topology_name.get_ref() {
        return Err(refuse(
            raw.topology_name.span(),
            "topology_name",
            format!(
                "{:?}, but {} is {:?}",
                raw.topology_name.get_ref(),
                topology_path.display(),
                topology.name
            ),
        ));
    }
    let Some(roles) = topology.roles else {
        return Err(refuse(
            raw.topology.span(),
            "topology",
            format!(
                "{} has no [roles]: a device is a leg",
                topology_path.display()
            ),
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
    for (range, name) in ranges.iter_mut().zip(&module_names) {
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
    let gait = match &raw.gait {
        Some(g) => super::GaitSource::File(folder.join(g.get_ref())),
        None => super::GaitSource::Normative,
    };
    let record: MechanismDeviceRecord =
        toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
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
    let problem = MechanismProblem {
        name: name.clone(),
        topology: topology.clone(),
        topology_text: topology_text.clone(),
        forward,
        omega_rad_s,
        dimensions: values.iter().map(|v| Dimension::Fixed(*v)).collect(),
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
        seed_designs: None,
    };
    Ok(MechanismDevice {
        name,
        file: file.to_path_buf(),
        record,
        topology,
        topology_text,
        values,
        modes,
        direction,
        ranges,
        gait,
        reference,
        problem,
    })
}
