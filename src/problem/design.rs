//! Design files of any topology (what a mechanism search writes as design-<rank>.toml): the
//! topology file, every value under its name, the modes, and the design's goal -- the
//! patient, or the target points with the crank angle of each -- so that `exosynth analyse`
//! re-checks a design from its own folder.

use super::sections::{Ctx, RawDynamics, RawPatientSection};
use super::{PatientSpec, ProblemError, toml_error};
use crate::linkage::Mechanism;
use nalgebra::Point2;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

/// What a design file says its design must do.
///
/// ```
/// # use exosynth::problem::{parse_design, DesignGoal};
/// let path = "results/four-bar-leg-synthesis/design-1.toml";
/// let d = parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// assert!(matches!(d.goal, DesignGoal::Patient(p) if p.height_mm == Some(1750.0)));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum DesignGoal {
    /// Nothing given: simulate only.
    None,
    /// A leg's patient.
    Patient(PatientSpec),
    /// Target points, each with its crank angle (rad).
    Points {
        /// The points.
        points: Vec<Point2<f64>>,
        /// The crank angle of each, rad.
        crank_rad: Vec<f64>,
    },
}

/// A design file of a topology, read.
///
/// ```
/// use exosynth::problem::{parse_design, DesignGoal};
/// let path = "results/fourbar-arc-5/design-1.toml";
/// let d = parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// assert_eq!(d.mechanism.topology.name, "four-bar");
/// assert!(matches!(d.goal, DesignGoal::Points { .. }));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The file it was read from, for messages.
    pub file: std::path::PathBuf,
    /// Name; results go to results/<name>/.
    pub name: String,
    /// The design.
    pub mechanism: Mechanism,
    /// Its goal.
    pub goal: DesignGoal,
    /// The mass model, reducer, cadence and ground contact (`[dynamics]`, `[patient] mass_kg`).
    pub dynamics: crate::dynamics::DynamicsSpec,
    /// Whether the file gives the modes; without them `analyse` picks the wearable ones.
    pub modes_given: bool,
    /// Whether the femur and tibia modules keep the lengths of `[values]` (`[patient] modules
    /// = "set"`, a device's positions) instead of the patient's thigh and shank.
    pub modules_set: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDesign {
    name: Option<Spanned<String>>,
    description: Option<String>,
    topology: Option<Spanned<String>>,
    forward: Option<Spanned<String>>,
    omega_rad_s: Option<Spanned<f64>>,
    values: Spanned<BTreeMap<String, Spanned<f64>>>,
    #[serde(default)]
    modes: BTreeMap<String, Spanned<toml::Value>>,
    patient: Option<RawPatientSection>,
    target: Option<Spanned<RawTargetPoints>>,
    dynamics: Option<RawDynamics>,
    schedule: Option<Spanned<crate::gait::CrankSchedule>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTargetPoints {
    points: Vec<[f64; 2]>,
    crank_deg: Vec<f64>,
}

/// Parses a design file of a topology; the topology and any gait file are found from its
/// folder. Every value and mode of the topology must be given, and nothing else.
///
/// ```
/// use exosynth::problem::parse_design;
/// let path = "results/fourbar-arc-5/design-1.toml";
/// let text = std::fs::read_to_string(path).unwrap();
/// let e = parse_design(path, &text.replace("\"r1\" =", "\"r9\" =")).unwrap_err();
/// assert!(e.to_string().contains("values.r9"));
/// ```
pub fn parse_design(file: impl AsRef<Path>, text: &str) -> Result<Design, ProblemError> {
    let file = file.as_ref();
    // a design of the paper's leg as earlier versions wrote it: its numbers at the top level
    let table: Option<toml::Table> = text.parse().ok();
    if table
        .as_ref()
        .is_some_and(|t| !t.contains_key("values") && t.contains_key("DE"))
    {
        return super::compat::leg_design(file, text);
    }
    let raw: RawDesign = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let _ = raw.description;
    let cx = Ctx { file, text };
    let (topology, _, _) = super::built_in::named_topology(&cx, raw.topology.as_ref())?;
    let topology = Arc::new(topology);
    let given = raw.values.get_ref();
    for (k, v) in given {
        if !topology.dimensions.iter().any(|(n, _)| n == k) {
            return Err(cx.err(
                v.span(),
                &format!("values.{k}"),
                format!(
                    "no such dimension; {}'s are {}",
                    topology.name,
                    topology.dimension_names().join(", ")
                ),
            ));
        }
    }
    let mut values = Vec::with_capacity(topology.dimensions.len());
    for (n, _) in &topology.dimensions {
        let v = given
            .get(n)
            .ok_or_else(|| cx.err(raw.values.span(), &format!("values.{n}"), "missing".into()))?;
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(cx.err(
                v.span(),
                &format!("values.{n}"),
                format!("not a finite number: {x}"),
            ));
        }
        values.push(x);
    }
    // without modes the analysis picks the wearable ones
    let modes_given = !raw.modes.is_empty();
    let modes = if modes_given {
        cx.built_modes(&topology.modes, &raw.modes)?
    } else {
        vec![crate::linkage::AssemblyMode::Minus; topology.modes.len()]
    };
    let mut modules_set = false;
    let goal = match (&raw.patient, &raw.target) {
        (Some(_), Some(t)) => {
            return Err(cx.err(
                t.span(),
                "target",
                "give a [patient] or a [target], not both".into(),
            ));
        }
        (Some(p), None) => {
            modules_set = p.modules_set(&cx, true)?;
            DesignGoal::Patient(cx.patient(p)?)
        }
        (None, Some(t)) => {
            let t2 = t.get_ref();
            if t2.points.len() != t2.crank_deg.len() || t2.points.is_empty() {
                return Err(cx.err(
                    t.span(),
                    "target.crank_deg",
                    format!(
                        "one crank angle per point: {} points, {} angles",
                        t2.points.len(),
                        t2.crank_deg.len()
                    ),
                ));
            }
            if t2
                .points
                .iter()
                .flatten()
                .chain(&t2.crank_deg)
                .any(|v| !v.is_finite())
            {
                return Err(cx.err(t.span(), "target", "every number must be finite".into()));
            }
            DesignGoal::Points {
                points: t2.points.iter().map(|p| Point2::new(p[0], p[1])).collect(),
                crank_rad: t2.crank_deg.iter().map(|a| a.to_radians()).collect(),
            }
        }
        (None, None) => DesignGoal::None,
    };
    let mechanism = Mechanism {
        topology,
        values,
        modes,
        forward: cx.forward(&raw.forward)?,
        omega_rad_s: cx.omega(&raw.omega_rad_s)?,
        schedule: match &raw.schedule {
            None => Default::default(),
            Some(s) => cx.crank_schedule(s, matches!(goal, DesignGoal::Patient(_)))?,
        },
    };
    mechanism.linkage().map_err(|e| {
        ProblemError::new(
            file,
            None,
            Some("values"),
            format!("not a valid linkage: {e}"),
        )
    })?;
    Ok(Design {
        file: file.to_path_buf(),
        name: super::folder_name(file, text, raw.name, "design")?,
        mechanism,
        goal,
        dynamics: cx.dynamics(
            raw.dynamics.as_ref(),
            raw.patient.as_ref().and_then(|p| p.mass_kg()),
        )?,
        modes_given,
        modules_set,
    })
}
