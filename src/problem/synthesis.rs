//! Synthesis problems for any topology file: which of its dimensions are searched and within
//! what bounds, and the goal, which is either a leg's (the patient's ankle path under the
//! leg's constraints, as for the paper's leg) or a list of target points (the path-synthesis
//! literature's benchmark, under the constraints the problem names).
//!
//! ```toml
//! name = "four-bar-leg-synthesis"
//! topology = "topologies/four-bar-leg.toml"   # from this file's folder
//!
//! [patient]                   # a leg goal: the patient's ankle path
//! height_mm = 1750.0
//!
//! [free]                      # searched, with bounds [lo, hi] (angles in degrees)
//! DE = [5.0, 150.0]
//!
//! [fixed]                     # every other dimension but the modules
//! offset_M_deg = 0.0
//!
//! [modules]                   # the topology's femur and tibia: set to the patient's sizes
//! AF = [350.0, 550.0]
//! FM = [350.0, 550.0]
//!
//! [budget]
//! evaluations = 300000
//! ```
//!
//! A point goal replaces `[patient]`, `[modules]` and `[constraints]` by `[target]`:
//! `points` (a CSV of x, y and, for prescribed timing, crank_deg), `timing` ("prescribed",
//! "uniform" with `step_deg`, the first point's crank angle then searched, or "free", every
//! point's crank angle searched in cyclic order, with `closes = true` where the last point
//! repeats the first one turn later) and the constraints it has (`grashof = [four lengths]`,
//! `crank_rotates = true`).

use super::sections::{Ctx, RawBudget, RawConstraints, RawDynamics, RawPatientSection};
use super::{PatientSpec, ProblemError, Seeds, line_of, toml_error};
use crate::dynamics::{DynamicsSpec, Limits};
use crate::fit::Constraints;
use crate::linkage::AssemblyMode;
use crate::linkage::human::Forward;
use crate::linkage::{DimensionKind, Topology};
use nalgebra::Point2;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// A dimension: searched within bounds, or fixed.
///
/// ```
/// use exosynth::problem::Dimension;
/// assert!(matches!(Dimension::Free { lo: 1.0, hi: 2.0 }, Dimension::Free { .. }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dimension {
    /// Searched in `[lo, hi]`.
    Free {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Held at this value.
    Fixed(f64),
}

/// How an assembly mode is chosen.
///
/// ```
/// use exosynth::problem::ModeChoice;
/// assert_eq!(ModeChoice::Search.candidates().len(), 2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeChoice {
    /// Both modes are searched (each gets its own starts).
    Search,
    /// This mode only.
    Fixed(AssemblyMode),
}

impl ModeChoice {
    /// The modes to start from.
    ///
    /// ```
    /// use exosynth::{problem::ModeChoice, linkage::AssemblyMode};
    /// assert_eq!(ModeChoice::Fixed(AssemblyMode::Minus).candidates(), vec![AssemblyMode::Minus]);
    /// ```
    pub fn candidates(self) -> Vec<AssemblyMode> {
        match self {
            ModeChoice::Search => AssemblyMode::BOTH.to_vec(),
            ModeChoice::Fixed(m) => vec![m],
        }
    }
}

/// The search budget.
///
/// ```
/// use exosynth::problem::Budget;
/// let b = Budget { evaluations: 1000, seconds: None, seed: 1, keep: 10 };
/// assert!(b.reproducible());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Budget {
    /// Objective evaluations of the global stage, over all starts.
    pub evaluations: u64,
    /// A wall-clock limit, s; a run stopped by it depends on the machine's speed.
    pub seconds: Option<f64>,
    /// The seed of every random choice.
    pub seed: u64,
    /// How many distinct designs to keep.
    pub keep: usize,
}

impl Budget {
    /// True when the outcome depends only on the problem and the seed (no time limit).
    ///
    /// ```
    /// use exosynth::problem::Budget;
    /// assert!(!Budget { evaluations: 1, seconds: Some(5.0), seed: 1, keep: 1 }.reproducible());
    /// ```
    pub fn reproducible(&self) -> bool {
        self.seconds.is_none()
    }
}

/// When the mechanism must reach each target point.
///
/// ```
/// use exosynth::problem::Timing;
/// let t = Timing::Uniform { step_rad: 20f64.to_radians() };
/// assert!(matches!(t, Timing::Uniform { .. }));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Timing {
    /// At these crank angles, rad (one per point).
    Prescribed(Vec<f64>),
    /// At equal crank steps from a searched start angle.
    Uniform {
        /// The step, rad.
        step_rad: f64,
    },
    /// At searched crank angles, in cyclic increasing order around one turn.
    Free {
        /// The last point is the first one turn later (a closed curve listed with its
        /// closing point).
        closes: bool,
    },
}

/// What a mechanism problem asks of its designs.
///
/// ```
/// # use exosynth::problem::{parse_problem, Goal, Timing};
/// let path = "problems/fourbar-closed-18.toml";
/// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let Goal::Points { points, timing, grashof, .. } = &p.goal else { panic!() };
/// assert_eq!((points.len(), grashof.is_some()), (18, true));
/// assert!(matches!(timing, Timing::Uniform { step_rad } if (step_rad.to_degrees() - 20.0).abs() < 1e-12));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Goal {
    /// A leg's: the ankle traces the patient's path, under the leg's constraints.
    Leg {
        /// The patient.
        patient: PatientSpec,
        /// The femur module's adjustment range, mm.
        femur_range_mm: (f64, f64),
        /// The tibia module's adjustment range, mm.
        tibia_range_mm: (f64, f64),
        /// The constraints.
        constraints: Constraints,
    },
    /// A plain mechanism's: the traced point passes through target points; the objective is
    /// the sum of squared distances.
    Points {
        /// The points, in the topology's frame.
        points: Vec<Point2<f64>>,
        /// When each is reached.
        timing: Timing,
        /// Grashof's condition on these four lengths (indices into the dimensions), if the
        /// problem asks for it: shortest + longest <= the sum of the other two.
        grashof: Option<[usize; 4]>,
        /// The crank must turn fully (`crank_rotates = true`).
        crank_rotates: bool,
        /// The points' file, as the problem names it.
        file: PathBuf,
    },
}

/// A validated synthesis problem of a topology file.
///
/// ```
/// use exosynth::problem::{parse_problem, Goal};
/// let path = "problems/four-bar-leg-synthesis.toml";
/// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// assert_eq!(p.topology.name, "four-bar-leg");
/// assert!(matches!(p.goal, Goal::Leg { .. }));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Name; results go to results/<name>/.
    pub name: String,
    /// The topology.
    pub topology: Arc<Topology>,
    /// The topology file's text, copied into the results so that they are self-contained.
    pub topology_text: String,
    /// Walking direction in the problem's frame.
    pub forward: Forward,
    /// Crank speed, rad/s.
    pub omega_rad_s: f64,
    /// One per topology dimension: searched or fixed (angles in degrees). A leg's modules
    /// are `Fixed(0)` here: the patient sets them.
    pub dimensions: Vec<Dimension>,
    /// One per topology mode.
    pub modes: Vec<ModeChoice>,
    /// What the designs must do.
    pub goal: Goal,
    /// The budget.
    pub budget: Budget,
    /// How the search spends it (the file's `[search]`, defaults elsewhere).
    pub settings: super::SearchSettings,
    /// The mass model, reducer, cadence and ground contact (`[dynamics]`, `[patient] mass_kg`).
    pub dynamics: DynamicsSpec,
    /// Force and walking limits of `[constraints]` (a leg's only).
    pub limits: Limits,
    /// Limits on the walk on the ground (`[constraints]` max_slip_mm and
    /// min_advance_per_turn_mm), checked by simulation on the designs the search refines and
    /// keeps, never in its global stage.
    pub walk_limits: crate::dynamics::ground::WalkLimits,
    /// The ground those are checked on (`[ground]`, as `simulate --ground` reads it).
    pub ground: crate::dynamics::ground::GroundSpec,
    /// Known designs the search starts from, scaled to the patient (`seed_designs`, a leg's
    /// only).
    pub seed_designs: Option<Seeds>,
    /// The crank's schedule: harmonics and speed ratio range (`[schedule]`, constant speed by
    /// default).
    pub schedule: crate::gait::CrankScheduleSpec,
}

impl Problem {
    /// Bounds of the searched dimensions, in dimension order (angles in degrees).
    ///
    /// ```
    /// # use exosynth::problem::parse_problem;
    /// # let path = "problems/four-bar-leg-synthesis.toml";
    /// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// assert_eq!(p.free_bounds()[0], (5.0, 150.0)); // DE
    /// ```
    pub fn free_bounds(&self) -> Vec<(f64, f64)> {
        self.dimensions
            .iter()
            .filter_map(|d| match d {
                Dimension::Free { lo, hi } => Some((*lo, *hi)),
                Dimension::Fixed(_) => None,
            })
            .collect()
    }

    /// How many dimensions are free: the length of [`Problem::free_bounds`], without building
    /// it (the search's cost asks for every design it scores).
    ///
    /// ```
    /// # use exosynth::problem::parse_problem;
    /// # let path = "problems/four-bar-leg-synthesis.toml";
    /// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// assert_eq!(p.free_count(), p.free_bounds().len());
    /// ```
    pub fn free_count(&self) -> usize {
        self.dimensions
            .iter()
            .filter(|d| matches!(d, Dimension::Free { .. }))
            .count()
    }

    /// A leg goal's patient, to change.
    ///
    /// ```
    /// # use exosynth::problem::parse_problem;
    /// # let path = "problems/leg-synthesis.toml";
    /// let mut p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// p.patient_mut().unwrap().height_mm = Some(1600.0);
    /// ```
    pub fn patient_mut(&mut self) -> Option<&mut PatientSpec> {
        match &mut self.goal {
            Goal::Leg { patient, .. } => Some(patient),
            Goal::Points { .. } => None,
        }
    }

    /// A leg goal's patient.
    ///
    /// ```
    /// # use exosynth::problem::parse_problem;
    /// # let path = "problems/leg-synthesis.toml";
    /// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// assert_eq!(p.patient_spec().unwrap().height_mm, Some(1750.0));
    /// ```
    pub fn patient_spec(&self) -> Option<&PatientSpec> {
        match &self.goal {
            Goal::Leg { patient, .. } => Some(patient),
            Goal::Points { .. } => None,
        }
    }

    /// A leg goal's constraints, to change.
    pub fn constraints_mut(&mut self) -> Option<&mut Constraints> {
        match &mut self.goal {
            Goal::Leg { constraints, .. } => Some(constraints),
            Goal::Points { .. } => None,
        }
    }

    /// A leg goal's constraints (the defaults for a point goal, which has none).
    pub fn constraints(&self) -> Constraints {
        match &self.goal {
            Goal::Leg { constraints, .. } => *constraints,
            Goal::Points { .. } => Constraints::default(),
        }
    }

    /// A leg goal's femur and tibia modules' ranges, mm.
    pub fn module_ranges(&self) -> Option<((f64, f64), (f64, f64))> {
        match self.goal {
            Goal::Leg {
                femur_range_mm,
                tibia_range_mm,
                ..
            } => Some((femur_range_mm, tibia_range_mm)),
            Goal::Points { .. } => None,
        }
    }

    /// A design's values from the searched ones (in [`Problem::free_bounds`] order)
    /// and, for a leg, the patient's thigh and shank in the modules.
    ///
    /// ```
    /// # use exosynth::problem::parse_problem;
    /// # let path = "problems/four-bar-leg-synthesis.toml";
    /// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// let free: Vec<f64> = p.free_bounds().iter().map(|b| b.0).collect();
    /// let mut values = vec![0.0; p.dimensions.len()];
    /// p.write_values(&free, (430.0, 440.0), &mut values);
    /// assert_eq!((values[0], values[1], values[3]), (5.0, 430.0, 440.0)); // DE, AF, FM
    /// ```
    pub fn write_values(&self, free: &[f64], modules_mm: (f64, f64), out: &mut [f64]) {
        let mut k = 0;
        for (slot, d) in out.iter_mut().zip(&self.dimensions) {
            *slot = match d {
                Dimension::Free { .. } => {
                    k += 1;
                    free.get(k - 1).copied().unwrap_or(0.0)
                }
                Dimension::Fixed(v) => *v,
            };
        }
        if let Some(r) = &self.topology.roles {
            out[r.femur] = modules_mm.0;
            out[r.tibia] = modules_mm.1;
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMechanism {
    name: Option<Spanned<String>>,
    #[allow(dead_code)]
    description: Option<String>,
    topology: Option<Spanned<String>>,
    seed_designs: Option<Spanned<String>>,
    forward: Option<Spanned<String>>,
    omega_rad_s: Option<Spanned<f64>>,
    patient: Option<RawPatientSection>,
    target: Option<Spanned<super::point_goal::RawTarget>>,
    #[serde(default)]
    free: BTreeMap<String, Spanned<Vec<f64>>>,
    #[serde(default)]
    fixed: BTreeMap<String, Spanned<f64>>,
    modules: Option<Spanned<BTreeMap<String, Spanned<Vec<f64>>>>>,
    #[serde(default)]
    modes: BTreeMap<String, Spanned<toml::Value>>,
    constraints: Option<Spanned<RawConstraints>>,
    dynamics: Option<RawDynamics>,
    budget: RawBudget,
    search: Option<Spanned<super::SearchSettings>>,
    schedule: Option<Spanned<super::sections::RawSchedule>>,
    /// The walk on the ground that `max_slip_mm` and `min_advance_per_turn_mm` are checked in.
    ground: Option<crate::dynamics::ground::GroundSpec>,
    /// Read only to be refused: earlier files had one, and it chose nothing.
    objective: Option<toml::Value>,
}

/// The name of the paper's leg among the built-in topologies: what a file means that names no
/// topology (problems/topologies/paper-second.toml, built into the binary).
///
/// ```
/// assert_eq!(exosynth::problem::BUILT_IN_LEG, "paper-second");
/// ```
pub const BUILT_IN_LEG: &str = "paper-second";

/// A leg file's `topology` key, where it has one: the built-in leg's name, nothing else.
pub(super) fn check_built_in(
    file: &Path,
    text: &str,
    topology: Option<&Spanned<String>>,
) -> Result<(), ProblemError> {
    match topology {
        Some(t) if t.get_ref() != BUILT_IN_LEG => Err(ProblemError::new(
            file,
            Some(super::line_of(text, t.span().start)),
            Some("topology"),
            format!(
                "a file with the leg's own keys names the built-in leg, {BUILT_IN_LEG:?}; a topology file's design gives its file here and its values under [values]"
            ),
        )),
        _ => Ok(()),
    }
}

/// Parses and validates a mechanism problem; `file` names it in messages, and the topology,
/// the gait and the points are found from its folder.
///
/// ```
/// use exosynth::problem::parse_problem;
/// let path = "problems/four-bar-leg-synthesis.toml";
/// let text = std::fs::read_to_string(path).unwrap();
/// let bad = text.replace("DE = [5.0, 150.0]", "DQ = [5.0, 150.0]");
/// let e = parse_problem(path, &bad).unwrap_err();
/// assert!(e.to_string().contains("`free.DQ`"));
/// ```
pub fn parse_problem(file: impl AsRef<Path>, text: &str) -> Result<Problem, ProblemError> {
    let file = file.as_ref();
    let raw: RawMechanism = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let cx = Ctx { file, text };
    if raw.objective.is_some() {
        // the section's header, which is what the user wrote
        let at = text.find("[objective]").unwrap_or(0);
        return Err(cx.err(
            at..at,
            "objective",
            "the search always minimises path_rms_mm (under the constraints): remove the section"
                .into(),
        ));
    }
    let (topology, topology_text, _) = super::built_in::named_topology(&cx, raw.topology.as_ref())?;
    let names = topology.dimension_names().join(", ");
    // The modules, for a leg: set by the patient, never free or fixed.
    let module_names: Vec<&str> = topology
        .roles
        .iter()
        .flat_map(|r| [r.femur, r.tibia])
        .map(|d| topology.dimensions[d].0.as_str())
        .collect();
    for (name, span, section) in raw
        .free
        .iter()
        .map(|(n, v)| (n, v.span(), "free"))
        .chain(raw.fixed.iter().map(|(n, v)| (n, v.span(), "fixed")))
    {
        let key = format!("{section}.{name}");
        if module_names.contains(&name.as_str()) {
            return Err(cx.err(
                span,
                &key,
                "is a module: the patient sets it (give its range in [modules])".into(),
            ));
        }
        if !topology.dimensions.iter().any(|(n, _)| n == name) {
            return Err(cx.err(
                span,
                &key,
                format!("no such dimension; {}'s are {names}", topology.name),
            ));
        }
    }
    let mut dimensions = Vec::with_capacity(topology.dimensions.len());
    for (name, kind) in &topology.dimensions {
        let length = matches!(kind, DimensionKind::Length);
        let d = match (raw.free.get(name), raw.fixed.get(name)) {
            _ if module_names.contains(&name.as_str()) => Dimension::Fixed(0.0),
            (Some(b), None) => {
                let key = format!("free.{name}");
                let (lo, hi) = cx.pair(&key, b)?;
                if length && lo < 0.0 {
                    return Err(cx.err(
                        b.span(),
                        &key,
                        format!("a length's bounds must be >= 0, got [{lo}, {hi}]"),
                    ));
                }
                Dimension::Free { lo, hi }
            }
            (None, Some(v)) => {
                let x = *v.get_ref();
                if !x.is_finite() || (length && x < 0.0) {
                    return Err(cx.err(
                        v.span(),
                        &format!("fixed.{name}"),
                        format!("not a valid value: {x}"),
                    ));
                }
                Dimension::Fixed(x)
            }
            (Some(b), Some(_)) => {
                return Err(cx.err(
                    b.span(),
                    &format!("free.{name}"),
                    "is both free and fixed".into(),
                ));
            }
            (None, None) => {
                return Err(ProblemError::new(
                    file,
                    None,
                    Some(name),
                    format!(
                        "is neither free (in [free]) nor fixed (in [fixed]); every dimension of {} but its modules must be one",
                        topology.name
                    ),
                ));
            }
        };
        dimensions.push(d);
    }
    for (name, v) in &raw.modes {
        if !topology.modes.contains(name) {
            return Err(cx.err(
                v.span(),
                &format!("modes.{name}"),
                format!(
                    "no such mode; {}'s are {}",
                    topology.name,
                    topology.modes.join(", ")
                ),
            ));
        }
    }
    let modes = topology
        .modes
        .iter()
        .map(|m| cx.mode(&format!("modes.{m}"), &raw.modes.get(m).cloned()))
        .collect::<Result<Vec<_>, _>>()?;
    let goal = match (&raw.target, &topology.roles) {
        (Some(t), _) => {
            for (present, key) in [
                (raw.patient.is_some(), "patient"),
                (raw.modules.is_some(), "modules"),
                (raw.constraints.is_some(), "constraints"),
            ] {
                if present {
                    return Err(ProblemError::new(
                        file,
                        Some(line_of(text, t.span().start)),
                        Some(key),
                        "a point target has no patient, modules or leg constraints: name its constraints in [target]",
                    ));
                }
            }
            super::point_goal::points_goal(cx, t, &topology)?
        }
        (None, None) => {
            return Err(ProblemError::new(
                file,
                None,
                Some("target"),
                format!(
                    "{} is a plain mechanism (no [roles]): give a point [target]",
                    topology.name
                ),
            ));
        }
        (None, Some(roles)) => {
            let patient = match &raw.patient {
                Some(p) => {
                    p.modules_set(&cx, false)?;
                    cx.patient(p)?
                }
                None => {
                    return Err(ProblemError::new(
                        file,
                        None,
                        Some("patient"),
                        "missing: a leg's goal is a patient's ankle path (or give a point [target])",
                    ));
                }
            };
            let sizes = patient.patient()?;
            let modules = raw.modules.as_ref().ok_or_else(|| {
                ProblemError::new(
                    file,
                    None,
                    Some("modules"),
                    "missing: the femur and tibia modules' ranges",
                )
            })?;
            let femur = &topology.dimensions[roles.femur].0;
            let tibia = &topology.dimensions[roles.tibia].0;
            for k in modules.get_ref().keys() {
                if k != femur && k != tibia {
                    return Err(cx.err(
                        modules.span(),
                        &format!("modules.{k}"),
                        format!(
                            "{}'s modules are {femur} (femur) and {tibia} (tibia)",
                            topology.name
                        ),
                    ));
                }
            }
            let range = |name: &str, need: f64, what: &str| -> Result<(f64, f64), ProblemError> {
                let key = format!("modules.{name}");
                let v = modules.get_ref().get(name).ok_or_else(|| {
                    cx.err(
                        modules.span(),
                        &key,
                        "missing: the module's range [lo, hi], mm".into(),
                    )
                })?;
                let (lo, hi) = cx.pair(&key, v)?;
                if !(lo..=hi).contains(&need) {
                    return Err(cx.err(
                        v.span(),
                        &key,
                        format!(
                            "the module's range [{lo}, {hi}] mm cannot hold the patient's {what} of {need} mm"
                        ),
                    ));
                }
                Ok((lo, hi))
            };
            Goal::Leg {
                femur_range_mm: range(femur, sizes.thigh_mm, "thigh")?,
                tibia_range_mm: range(tibia, sizes.shank_mm, "shank")?,
                patient,
                constraints: cx.constraints(raw.constraints.as_ref().map(|c| c.get_ref()))?,
            }
        }
    };
    let seed_designs = match &raw.seed_designs {
        None => None,
        Some(f) if !matches!(goal, Goal::Leg { .. }) => {
            return Err(cx.err(
                f.span(),
                "seed_designs",
                "seed designs are a leg's: a point goal has none".into(),
            ));
        }
        Some(f) => {
            let path = file.parent().unwrap_or(Path::new("")).join(f.get_ref());
            if !path.is_file() {
                return Err(cx.err(
                    f.span(),
                    "seed_designs",
                    format!("no file {}", path.display()),
                ));
            }
            Some(Seeds::from_path(&path, &topology)?)
        }
    };
    let schedule = cx.schedule(
        raw.schedule.as_ref(),
        raw.constraints.as_ref().map(|c| c.get_ref()),
        matches!(goal, Goal::Leg { .. }),
    )?;
    let walk_limits = cx.walk_limits(raw.constraints.as_ref().map(|c| c.get_ref()))?;
    if !walk_limits.is_empty() && !matches!(goal, Goal::Leg { .. }) {
        return Err(ProblemError::new(
            file,
            None,
            Some("constraints"),
            "walking limits are a leg's: a point goal does not walk",
        ));
    }
    let ground = raw.ground.clone().unwrap_or_default();
    super::check_ground(file, text, &ground)?;
    let name = super::folder_name(file, text, raw.name, "mechanism")?;
    Ok(Problem {
        name,
        topology: Arc::new(topology),
        topology_text,
        forward: cx.forward(&raw.forward)?,
        omega_rad_s: cx.omega(&raw.omega_rad_s)?,
        dimensions,
        modes,
        goal,
        budget: cx.budget(&raw.budget)?,
        dynamics: cx.dynamics(
            raw.dynamics.as_ref(),
            raw.patient.as_ref().and_then(|p| p.mass_kg()),
        )?,
        limits: cx.limits(raw.constraints.as_ref().map(|c| c.get_ref()))?,
        walk_limits,
        ground,
        seed_designs,
        settings: cx.settings(raw.search.as_ref())?,
        schedule,
    })
}
