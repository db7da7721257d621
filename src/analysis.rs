//! `exosynth analyse`: one leg design over a full crank turn, in each of its assembly modes.

use crate::dynamics::{
    Drive, DynamicsSpec, Forces, NORMATIVE_CADENCE_STRIDES_PER_MIN, analyse_forces,
};
use crate::fit::{Fit, evaluate};
use crate::gait::{Target, ThighReference};
use crate::linkage::leg::{LegCurves, LegDesign, ModeSummary, analyse_modes, joints};
use crate::linkage::{CrankGrid, Cycle};
use crate::problem::{GaitSource, LegProblem, PatientSpec, ProblemError};
use std::path::{Path, PathBuf};

/// Patient settings from the command line; each given one overrides the file's `[patient]`.
/// Any size flag replaces all of the file's sizes (a height given on the command line is not
/// mixed with a thigh measured in the file).
///
/// ```
/// use exosynth::analysis::PatientOverrides;
/// assert!(PatientOverrides::default().is_empty());
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PatientOverrides {
    /// `--height-mm`.
    pub height_mm: Option<f64>,
    /// `--thigh-mm`.
    pub thigh_mm: Option<f64>,
    /// `--shank-mm`.
    pub shank_mm: Option<f64>,
    /// `--gait`: a gait table, or gait-lab files (empty: the file's gait).
    pub gait: Vec<PathBuf>,
    /// `--side`: the leg of gait-lab files.
    pub side: Option<crate::gait::opensim::Side>,
    /// `--angle-labels`: the C3D angle labels of gait-lab files.
    pub angle_labels: Option<crate::gait::c3d::AngleLabels>,
    /// `--thigh-reference`.
    pub reference: Option<ThighReference>,
}

impl PatientOverrides {
    /// True when no flag is given.
    ///
    /// ```
    /// use exosynth::analysis::PatientOverrides;
    /// let o = PatientOverrides { height_mm: Some(1700.0), ..Default::default() };
    /// assert!(!o.is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        *self == PatientOverrides::default()
    }

    /// The patient to fit: the file's, with these flags applied; `None` when neither the file
    /// nor the flags describe one.
    ///
    /// ```
    /// use exosynth::analysis::PatientOverrides;
    /// let o = PatientOverrides { height_mm: Some(1700.0), ..Default::default() };
    /// let spec = o.apply(None).unwrap().unwrap();
    /// assert_eq!(spec.height_mm, Some(1700.0));
    /// ```
    pub fn apply(&self, file: Option<&PatientSpec>) -> Result<Option<PatientSpec>, ProblemError> {
        let sizes_given =
            self.height_mm.is_some() || self.thigh_mm.is_some() || self.shank_mm.is_some();
        let mut spec = match (file, sizes_given) {
            (None, false) if self.is_empty() => return Ok(None),
            (None, false) => {
                return Err(ProblemError::new(
                    "command line",
                    None,
                    Some("--height-mm"),
                    "a gait or thigh reference without a patient: give --height-mm, or --thigh-mm and --shank-mm",
                ));
            }
            (Some(f), _) => f.clone(),
            (None, true) => PatientSpec {
                source: "command line".into(),
                height_mm: None,
                thigh_mm: None,
                shank_mm: None,
                gait: GaitSource::Normative,
                reference: ThighReference::Pelvis,
            },
        };
        if sizes_given {
            spec.source = "command line".into();
            spec.height_mm = self.height_mm;
            spec.thigh_mm = self.thigh_mm;
            spec.shank_mm = self.shank_mm;
            // name the flag, not a file key, in messages
            spec.patient().map_err(|e| ProblemError {
                key: e.key.map(|k| format!("--{}", k.replace('_', "-"))),
                ..e
            })?;
        }
        if !self.gait.is_empty() {
            spec.gait = GaitSource::of_files(self.gait.clone(), self.side).map_err(|reason| {
                ProblemError::new("command line", None, Some("--gait"), reason)
            })?;
        } else if self.side.is_some() {
            return Err(ProblemError::new(
                "command line",
                None,
                Some("--side"),
                "a side without gait-lab files in --gait",
            ));
        }
        if let Some(labels) = &self.angle_labels {
            // the labels apply to the lab files of --gait, or else of the file's [patient]
            spec.gait = spec.gait.with_labels(labels.clone()).map_err(|reason| {
                ProblemError::new("command line", None, Some("--angle-labels"), reason)
            })?;
        }
        if let Some(r) = self.reference {
            spec.reference = r;
        }
        Ok(Some(spec))
    }
}

/// The chosen mode's fit to a patient.
#[derive(Debug, Clone)]
pub struct PatientFit {
    /// The patient as resolved.
    pub spec: PatientSpec,
    /// The patient's target.
    pub target: Target,
    /// The design's fit to it.
    pub fit: Fit,
}

/// The analysis of one leg design file.
///
/// ```
/// use exosynth::analysis::analyse_leg;
/// use exosynth::problem::parse_leg_problem;
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let p = parse_leg_problem("problems/paper-leg.toml", &text).unwrap();
/// let a = analyse_leg("problems/paper-leg.toml", p, 360, &Default::default()).unwrap();
/// assert!(a.modes[a.chosen].wearable);
/// ```
#[derive(Debug, Clone)]
pub struct LegAnalysis {
    /// The problem as parsed.
    pub problem: LegProblem,
    /// All four assembly modes, in the order (+,+), (+,-), (-,+), (-,-).
    pub modes: Vec<ModeSummary>,
    /// Index in `modes` of the mode whose curves follow: the file's modes where it gives
    /// them, else the wearable one.
    pub chosen: usize,
    /// The design in the chosen modes.
    pub design: LegDesign,
    /// The crank angles of the curves.
    pub grid: CrankGrid,
    /// The chosen mode simulated on `grid`.
    pub cycle: Cycle,
    /// Link angles and flexion of the chosen mode.
    pub curves: LegCurves,
    /// The chosen mode's fit to the patient, where one is given.
    pub patient: Option<PatientFit>,
    /// Crank torque and walking on `grid` (`None` for an odd number of samples: the other
    /// leg is half a turn away).
    pub forces: Option<Forces>,
}

/// The cadence the forces are also given at: the file's, else the normative table's when that
/// is the patient's gait (built in, or a file holding exactly its text, as results folders
/// copy it), else the patient's own mean stride time when the gait is gait-lab trials.
///
/// ```
/// use exosynth::analysis::cadence;
/// use exosynth::dynamics::{DynamicsSpec, NORMATIVE_CADENCE_STRIDES_PER_MIN};
/// use exosynth::problem::GaitSource;
/// let d = DynamicsSpec::default();
/// assert_eq!(cadence(&d, Some(&GaitSource::Normative)), Some(NORMATIVE_CADENCE_STRIDES_PER_MIN));
/// assert_eq!(cadence(&d, None), None);
/// let copy = GaitSource::File("problems/gait/normative.csv".into());
/// assert_eq!(cadence(&d, Some(&copy)), Some(NORMATIVE_CADENCE_STRIDES_PER_MIN));
/// let mine = DynamicsSpec { cadence_strides_per_min: Some(40.0), ..d };
/// assert_eq!(cadence(&mine, Some(&GaitSource::Normative)), Some(40.0));
/// ```
pub fn cadence(spec: &DynamicsSpec, gait: Option<&GaitSource>) -> Option<f64> {
    let of_gait = match gait {
        Some(GaitSource::Normative) => Some(NORMATIVE_CADENCE_STRIDES_PER_MIN),
        Some(GaitSource::File(p)) => std::fs::read(p)
            .is_ok_and(|bytes| bytes == crate::gait::NORMATIVE_CSV.as_bytes())
            .then_some(NORMATIVE_CADENCE_STRIDES_PER_MIN),
        // the patient's own stride time, from the lab trials' cycles
        Some(lab @ GaitSource::Lab { .. }) => lab.import().ok().flatten().and_then(|lab| {
            let d = &lab.averaged.strides;
            let mean = d.iter().map(|s| s.duration_s).sum::<f64>() / d.len().max(1) as f64;
            (mean > 0.0).then(|| 60.0 / mean)
        }),
        None => None,
    };
    spec.cadence_strides_per_min.or(of_gait)
}

fn lock_description(m: &ModeSummary) -> String {
    let dyad = ["B", "G"].get(m.turn.margin.dyad).copied().unwrap_or("?");
    format!(
        "mode_B {:+} mode_G {:+} locks (worst at crank {:.2} deg, where dyad {dyad} misses by {:.3} mm)",
        m.mode_b.as_int(),
        m.mode_g.as_int(),
        m.turn.margin.crank_rad.to_degrees(),
        -m.turn.margin.value,
    )
}

/// Analyses every assembly mode on `samples` crank angles and picks the mode to report.
///
/// Refuses (as bad input, naming `file`) a design that assembles in no mode over a full turn,
/// and a file whose own modes lock; the message says where each mode locks.
///
/// ```
/// use exosynth::analysis::analyse_leg;
/// use exosynth::problem::parse_leg_problem;
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let mut p = parse_leg_problem("problems/paper-leg.toml", &text).unwrap();
/// p.design.de = 200.0; // a crank far too long for the dyads
/// let err = analyse_leg("problems/paper-leg.toml", p, 360, &Default::default()).unwrap_err();
/// assert!(err.to_string().contains("assembles in no mode"));
/// ```
pub fn analyse_leg(
    file: impl AsRef<Path>,
    problem: LegProblem,
    samples: usize,
    overrides: &PatientOverrides,
) -> Result<LegAnalysis, ProblemError> {
    let file = file.as_ref();
    // The patient first: bad patient input fails before any work.
    let spec = overrides.apply(problem.patient.as_ref())?;
    let target = spec.as_ref().map(PatientSpec::target).transpose()?;
    let modes = analyse_modes(&problem.design, samples)
        .map_err(|e| ProblemError::new(file, None, None, e.to_string()))?;
    if !modes.iter().any(|m| m.turn.assembles()) {
        let locks: Vec<String> = modes.iter().map(lock_description).collect();
        return Err(ProblemError::new(
            file,
            None,
            None,
            format!(
                "the design assembles in no mode over a full turn: {}",
                locks.join("; ")
            ),
        ));
    }
    let given =
        |m: &ModeSummary| m.mode_b == problem.design.mode_b && m.mode_g == problem.design.mode_g;
    let chosen = if problem.modes_given {
        let i = modes.iter().position(given).unwrap_or(0);
        if !modes[i].turn.assembles() {
            return Err(ProblemError::new(
                file,
                None,
                Some("mode_B"),
                format!(
                    "the file's assembly modes do not assemble over a full turn: {}",
                    lock_description(&modes[i])
                ),
            ));
        }
        i
    } else {
        modes
            .iter()
            .position(|m| m.wearable)
            .or_else(|| modes.iter().position(|m| m.turn.assembles()))
            .unwrap_or(0)
    };
    let design = problem
        .design
        .with_modes(modes[chosen].mode_b, modes[chosen].mode_g);
    let linkage = design
        .linkage()
        .map_err(|e| ProblemError::new(file, None, None, e.to_string()))?;
    debug_assert_eq!(linkage.joint_names(), joints::NAMES);
    let grid = CrankGrid::uniform(samples);
    let cycle = linkage.simulate(&grid);
    let curves = LegCurves::new(&design, &cycle);
    let patient = match (spec, target) {
        (Some(spec), Some(target)) => {
            let fit = evaluate(&design, &target)
                .map_err(|e| ProblemError::new(file, None, None, e.to_string()))?;
            Some(PatientFit { spec, target, fit })
        }
        _ => None,
    };
    // the crank turns the way the fit's gait phase runs (forwards without a patient)
    let forces = analyse_forces(
        &linkage,
        Some(crate::linkage::Aligned::LEG),
        Drive {
            forward: design.forward,
            omega_rad_s: design.omega_rad_s,
            direction: patient.as_ref().map_or(1, |p| p.fit.metrics.direction),
        },
        &problem.dynamics,
        cadence(&problem.dynamics, patient.as_ref().map(|p| &p.spec.gait)),
        samples,
    );
    Ok(LegAnalysis {
        problem,
        modes,
        chosen,
        design,
        grid,
        cycle,
        curves,
        patient,
        forces,
    })
}

/// A design of any topology analysed: its full-turn assembly and transmission check, and its
/// goal re-checked -- the leg's full metrics against the patient, or each target point's
/// distance.
///
/// ```
/// # use exosynth::analysis::*;
/// # let path = "results/fourbar-arc-5/design-1.toml";
/// # let d = exosynth::problem::parse_mechanism_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let a = analyse_mechanism(d, &PatientOverrides::default()).unwrap();
/// assert_eq!(a.points.len(), 5);
/// assert!(a.points.iter().all(|p| p.assembles) && a.fit.is_none());
/// ```
#[derive(Debug, Clone)]
pub struct MechanismAnalysis {
    /// The design, its modules set to the patient where one is given.
    pub design: crate::problem::MechanismDesign,
    /// Assembly margin and transmission over the whole turn (the topology's rules).
    pub turn: crate::linkage::TurnCheck,
    /// The leg's fit, where the design has a patient.
    pub fit: Option<(PatientSpec, Fit)>,
    /// Each target point: the traced point at its crank angle, and the distance.
    pub points: Vec<PointCheck>,
    /// Crank torque (and, for a leg, walking) over 360 crank angles.
    pub forces: Forces,
}

/// One target point re-checked (see [`MechanismAnalysis`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointCheck {
    /// The target point.
    pub target: nalgebra::Point2<f64>,
    /// Its crank angle, rad.
    pub crank_rad: f64,
    /// Where the traced point is.
    pub traced: nalgebra::Point2<f64>,
    /// Whether every dyad assembles there.
    pub assembles: bool,
}

impl MechanismAnalysis {
    /// The sum of squared distances to the target points (0 without points).
    ///
    /// ```
    /// # use exosynth::analysis::*;
    /// # let path = "results/fourbar-arc-5/design-1.toml";
    /// # let d = exosynth::problem::parse_mechanism_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// let a = analyse_mechanism(d, &PatientOverrides::default()).unwrap();
    /// assert!((a.sum_sq() - 7.4157513e-7).abs() < 1e-9);
    /// ```
    pub fn sum_sq(&self) -> f64 {
        self.points
            .iter()
            .map(|p| (p.traced - p.target).norm_squared())
            .sum()
    }
}

/// Analyses a design file of a topology: the full turn by the topology's dyad rules, and its
/// goal (a patient, overridable as for the leg, whose thigh and shank then set the modules;
/// or the target points).
///
/// ```
/// use exosynth::analysis::{analyse_mechanism, PatientOverrides};
/// let path = "results/four-bar-leg-synthesis/design-1.toml";
/// let d = exosynth::problem::parse_mechanism_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let a = analyse_mechanism(d.clone(), &PatientOverrides::default()).unwrap();
/// assert!(a.turn.assembles() && a.fit.is_some() && a.points.is_empty());
/// // another patient: the modules follow the patient's thigh and shank
/// let taller = PatientOverrides { height_mm: Some(1900.0), ..Default::default() };
/// let b = analyse_mechanism(d, &taller).unwrap();
/// assert!((b.design.mechanism.values[1] - 0.245 * 1900.0).abs() < 1e-9); // AF, the thigh
/// ```
pub fn analyse_mechanism(
    mut design: crate::problem::MechanismDesign,
    overrides: &PatientOverrides,
) -> Result<MechanismAnalysis, ProblemError> {
    use crate::problem::DesignGoal;
    let file_patient = match &design.goal {
        DesignGoal::Patient(p) => Some(p),
        _ => None,
    };
    let patient = match &design.mechanism.topology.roles {
        Some(_) => overrides.apply(file_patient)?,
        None => None,
    };
    let mut fit = None;
    if let (Some(spec), Some(roles)) = (patient, design.mechanism.topology.roles) {
        let sizes = spec.patient()?;
        design.mechanism.values[roles.femur] = sizes.thigh_mm;
        design.mechanism.values[roles.tibia] = sizes.shank_mm;
        let linkage = linkage_of(&design)?;
        let at = design
            .mechanism
            .topology
            .aligned()
            .unwrap_or(crate::linkage::Aligned::LEG);
        let target = spec.target()?;
        fit = Some((
            spec,
            crate::fit::evaluate_aligned(&linkage, at, design.mechanism.forward, &target),
        ));
    }
    let linkage = linkage_of(&design)?;
    let grid = CrankGrid::uniform(360);
    let gait = fit
        .as_ref()
        .map(|(spec, _): &(PatientSpec, Fit)| spec.gait.clone());
    let forces = analyse_forces(
        &linkage,
        design.mechanism.topology.aligned(),
        Drive {
            forward: design.mechanism.forward,
            omega_rad_s: design.mechanism.omega_rad_s,
            direction: fit.as_ref().map_or(1, |(_, f)| f.metrics.direction),
        },
        &design.dynamics,
        cadence(&design.dynamics, gait.as_ref()),
        grid.len(),
    )
    .ok_or_else(|| {
        ProblemError::new(design.name.as_str(), None, None, "no forces on an odd grid")
    })?;
    let knee_band = design.mechanism.topology.knee_band_dyads();
    let turn = linkage.check_turn_counting(&grid, &linkage.simulate(&grid), knee_band);
    let points = match &design.goal {
        DesignGoal::Points { points, crank_rad } => points
            .iter()
            .zip(crank_rad)
            .map(|(p, a)| {
                let pose = linkage.pose_at_angle(*a);
                let n = linkage.dyad_apexes().len();
                PointCheck {
                    target: *p,
                    crank_rad: *a,
                    traced: pose.joints[design.mechanism.topology.trace],
                    assembles: pose.dyads[..n].iter().all(|d| d.margin >= 0.0),
                }
            })
            .collect(),
        _ => Vec::new(),
    };
    Ok(MechanismAnalysis {
        design,
        turn,
        fit,
        points,
        forces,
    })
}

/// The design's linkage, or why its values do not make one.
fn linkage_of(
    design: &crate::problem::MechanismDesign,
) -> Result<crate::linkage::Linkage, ProblemError> {
    design.mechanism.linkage().map_err(|e| {
        ProblemError::new(
            design.name.as_str(),
            None,
            Some("values"),
            format!("not a valid linkage: {e}"),
        )
    })
}
