//! `exosynth analyse`: one design of any topology over a full crank turn, in every
//! combination of its dyads' assembly modes; the chosen combination's curves, its fit to a
//! patient (a leg's) or its target points (a plain mechanism's), and its forces.

use crate::dynamics::{
    Drive, DynamicsSpec, Forces, NORMATIVE_CADENCE_STRIDES_PER_MIN, analyse_forces,
};
use crate::fit::{Fit, evaluate_aligned};
use crate::gait::{Target, ThighReference};
use crate::linkage::human::{
    WEARABLE_HIP_DEG, WEARABLE_KNEE_DEG, extent, flexion_curves, unwrap_deg,
};
use crate::linkage::{
    AssemblyMode, CrankGrid, Cycle, Linkage, Mechanism, TurnCheck, turn_flexion_extremes,
};
use crate::problem::{Design, DesignGoal, GaitSource, PatientSpec, ProblemError};
use std::path::PathBuf;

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

    /// Whether the command line gives the patient's sizes (which then set the modules).
    ///
    /// ```
    /// assert!(!exosynth::analysis::PatientOverrides::default().sizes_given());
    /// ```
    pub fn sizes_given(&self) -> bool {
        self.height_mm.is_some() || self.thigh_mm.is_some() || self.shank_mm.is_some()
    }

    /// The patient to fit: the file's, with these flags applied; `None` when neither the file
    /// nor the flags describe one.
    ///
    /// ```
    /// use exosynth::analysis::PatientOverrides;
    /// let o = PatientOverrides { height_mm: Some(1700.0), ..Default::default() };
    /// assert!(o.sizes_given());
    /// let spec = o.apply(None).unwrap().unwrap();
    /// assert_eq!(spec.height_mm, Some(1700.0));
    /// ```
    pub fn apply(&self, file: Option<&PatientSpec>) -> Result<Option<PatientSpec>, ProblemError> {
        let sizes_given = self.sizes_given();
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

/// The chosen modes' fit to a patient.
#[derive(Debug, Clone)]
pub struct PatientFit {
    /// The patient as resolved.
    pub spec: PatientSpec,
    /// The patient's target.
    pub target: Target,
    /// The design's fit to it.
    pub fit: Fit,
}

/// One combination of a design's assembly modes, analysed over a full turn.
///
/// ```
/// use exosynth::analysis::analyse_modes;
/// let modes = analyse_modes(&exosynth::problem::paper_leg(), 360).unwrap();
/// assert_eq!(modes.len(), 4);
/// assert_eq!(modes.iter().filter(|m| m.wearable).count(), 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSummary {
    /// The modes, in the topology's order.
    pub modes: Vec<AssemblyMode>,
    /// Full-turn assembly margin and transmission angle, by the topology's dyad rules.
    pub turn: TurnCheck,
    /// A leg's hip flexion (min, max) over the turn, refined between samples, degrees.
    pub hip_deg: Option<(f64, f64)>,
    /// A leg's knee flexion (min, max), degrees.
    pub knee_deg: Option<(f64, f64)>,
    /// The traced point's x (min, max) in the design's frame, mm (a leg's ankle).
    pub trace_x_mm: (f64, f64),
    /// Its y (min, max), mm.
    pub trace_y_mm: (f64, f64),
    /// Assembles over the whole turn and, for a leg, keeps the hip and knee within the
    /// wearable bands.
    pub wearable: bool,
}

impl ModeSummary {
    /// Analyses `mechanism` in its own modes on `samples` crank angles; `None` when its values
    /// do not make a linkage.
    ///
    /// ```
    /// let m = exosynth::analysis::ModeSummary::new(&exosynth::problem::paper_leg(), 360).unwrap();
    /// assert!(m.wearable && m.turn.assembles());
    /// ```
    pub fn new(mechanism: &Mechanism, samples: usize) -> Option<Self> {
        let linkage = mechanism.linkage().ok()?;
        let grid = CrankGrid::uniform(samples);
        let cycle = linkage.simulate(&grid);
        let t = &mechanism.topology;
        let turn = linkage.check_turn_counting(&grid, &cycle, t.knee_band_dyads());
        let flexion = t
            .aligned()
            .map(|at| turn_flexion_extremes(&linkage, at, mechanism.forward, &grid, &cycle));
        let xs: Vec<f64> = (0..cycle.len())
            .map(|i| cycle.joint(i, t.trace).x)
            .collect();
        let ys: Vec<f64> = (0..cycle.len())
            .map(|i| cycle.joint(i, t.trace).y)
            .collect();
        let within = |(lo, hi): (f64, f64), (blo, bhi): (f64, f64)| lo >= blo && hi <= bhi;
        let wearable = turn.assembles()
            && flexion
                .is_none_or(|[h, k]| within(h, WEARABLE_HIP_DEG) && within(k, WEARABLE_KNEE_DEG));
        Some(ModeSummary {
            modes: mechanism.modes.clone(),
            turn,
            hip_deg: flexion.map(|f| f[0]),
            knee_deg: flexion.map(|f| f[1]),
            trace_x_mm: extent(&xs),
            trace_y_mm: extent(&ys),
            wearable,
        })
    }
}

/// Every combination of a design's assembly modes, the first mode varying slowest and +1
/// before -1 (for the paper's leg: (+,+), (+,-), (-,+), (-,-)); a combination whose values do
/// not make a linkage is refused with the linkage's reason.
///
/// ```
/// use exosynth::{analysis::analyse_modes, linkage::AssemblyMode::Minus};
/// let modes = analyse_modes(&exosynth::problem::paper_leg(), 360).unwrap();
/// let wearable: Vec<_> = modes.iter().filter(|m| m.wearable).collect();
/// assert_eq!(wearable[0].modes, [Minus, Minus]);
/// ```
pub fn analyse_modes(mechanism: &Mechanism, samples: usize) -> Result<Vec<ModeSummary>, String> {
    let mut combos: Vec<Vec<AssemblyMode>> = vec![Vec::new()];
    for _ in &mechanism.topology.modes {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                AssemblyMode::BOTH.iter().map(move |m| {
                    let mut c = c.clone();
                    c.push(*m);
                    c
                })
            })
            .collect();
    }
    combos
        .into_iter()
        .map(|modes| {
            let m = Mechanism {
                modes,
                ..mechanism.clone()
            };
            ModeSummary::new(&m, samples).ok_or_else(|| match m.linkage() {
                Err(e) => e.to_string(),
                Ok(_) => "does not build".into(),
            })
        })
        .collect()
}

/// One target point re-checked.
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

/// The analysis of one design file.
///
/// ```
/// use exosynth::analysis::analyse;
/// let path = "problems/paper-leg.toml";
/// let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let a = analyse(d, 360, &Default::default()).unwrap();
/// assert!(a.modes[a.chosen].wearable);
/// assert_eq!(a.angles.len(), 4); // the paper's phi2..phi5
/// ```
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The design in the chosen modes, a leg's modules set to the patient where one is given.
    pub design: Design,
    /// Every combination of modes (see [`analyse_modes`]).
    pub modes: Vec<ModeSummary>,
    /// Index in `modes` of the combination the curves follow: the file's modes where it
    /// gives them, else the wearable one, else the first that assembles.
    pub chosen: usize,
    /// The crank angles of the curves.
    pub grid: CrankGrid,
    /// The chosen modes simulated on `grid`.
    pub cycle: Cycle,
    /// The topology's named link directions over the turn, continuous, degrees.
    pub angles: Vec<Vec<f64>>,
    /// A leg's hip and knee flexion over the turn, degrees.
    pub flexion: Option<(Vec<f64>, Vec<f64>)>,
    /// The fit to the patient, where a leg's design has one.
    pub patient: Option<PatientFit>,
    /// A point design's target points, each re-checked.
    pub points: Vec<PointCheck>,
    /// Crank torque (and, for a leg, walking) on `grid` (`None` for an odd number of
    /// samples: the other leg is half a turn away).
    pub forces: Option<Forces>,
    /// A leg's drive on its crank schedule, where its file gives one.
    pub drive: Option<DriveOnSchedule>,
}

/// A crank schedule as the drive sees it over one gait cycle, at the file's crank speed and
/// at the patient's cadence: the shaft of both legs (one motor, the cranks half a turn apart)
/// where the schedule allows one ([`crate::gait::CrankSchedule::shaft_compatible`]), else one
/// leg's own motor.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveOnSchedule {
    /// The schedule.
    pub schedule: crate::gait::CrankSchedule,
    /// Whether one shaft drives both legs (else a motor per leg).
    pub shared_shaft: bool,
    /// At the file's mean crank speed.
    pub at_file_speed: crate::dynamics::ScheduledTorque,
    /// The same instants at constant speed, for comparison.
    pub constant_at_file_speed: crate::dynamics::ScheduledTorque,
    /// At the cadence's mean crank speed, where a cadence is known.
    pub at_cadence: Option<crate::dynamics::ScheduledTorque>,
}

/// Time samples of a gait cycle in a drive's schedule.
pub const DRIVE_SAMPLES: usize = 200;

impl DriveOnSchedule {
    /// The shaft of `forces` (both legs) on `schedule`, the crank at `offset_rad` at gait
    /// phase 0 and turning `direction` (the patient's fit gives both); `None` for a constant
    /// speed or an empty curve.
    ///
    /// ```
    /// use exosynth::analysis::DriveOnSchedule;
    /// use exosynth::dynamics::{analyse_forces, Drive, DynamicsSpec};
    /// let d = exosynth::problem::paper_leg();
    /// let f = analyse_forces(&d.linkage().unwrap(), d.topology.aligned(), Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 }, &DynamicsSpec::default(), None, 90).unwrap();
    /// let s = exosynth::gait::CrankSchedule { cos: vec![0.0, 0.01], sin: vec![0.0, 0.0] };
    /// let on = DriveOnSchedule::new(&f, &s, 0.0, 1).unwrap();
    /// assert!(on.at_cadence.is_none() && on.at_file_speed.time_s.len() == exosynth::analysis::DRIVE_SAMPLES);
    /// assert!(DriveOnSchedule::new(&f, &Default::default(), 0.0, 1).is_none());
    /// ```
    pub fn new(
        forces: &Forces,
        schedule: &crate::gait::CrankSchedule,
        offset_rad: f64,
        direction: i8,
    ) -> Option<Self> {
        if schedule.terms() == 0 {
            return None;
        }
        let shared_shaft = schedule.shaft_compatible();
        let shaft = if shared_shaft {
            &forces.shaft
        } else {
            &forces.crank
        };
        let constant = crate::gait::CrankSchedule::constant();
        Some(DriveOnSchedule {
            schedule: schedule.clone(),
            shared_shaft,
            at_file_speed: shaft.on_schedule(schedule, offset_rad, direction, DRIVE_SAMPLES)?,
            constant_at_file_speed: shaft.on_schedule(
                &constant,
                offset_rad,
                direction,
                DRIVE_SAMPLES,
            )?,
            at_cadence: forces.at_cadence.as_ref().and_then(|(omega, _)| {
                shaft
                    .at_speed(*omega)
                    .on_schedule(schedule, offset_rad, direction, DRIVE_SAMPLES)
            }),
        })
    }
}

impl Analysis {
    /// The sum of squared distances to the target points (0 without points).
    ///
    /// ```
    /// # use exosynth::analysis::*;
    /// # let path = "results/fourbar-arc-5/design-1.toml";
    /// # let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// let a = analyse(d, 360, &PatientOverrides::default()).unwrap();
    /// assert!((a.sum_sq() - 7.4157513e-7).abs() < 1e-9);
    /// ```
    pub fn sum_sq(&self) -> f64 {
        self.points
            .iter()
            .map(|p| (p.traced - p.target).norm_squared())
            .sum()
    }

    /// The chosen modes' full-turn check.
    pub fn turn(&self) -> &TurnCheck {
        &self.modes[self.chosen].turn
    }

    /// The chosen design's linkage (it built when analysed).
    pub fn linkage(&self) -> Result<Linkage, ProblemError> {
        linkage_of(&self.design)
    }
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

/// Where a mode combination locks, for a refusal.
fn lock_description(names: &[String], apexes: &[String], m: &ModeSummary) -> String {
    let modes: Vec<String> = names
        .iter()
        .zip(&m.modes)
        .map(|(n, v)| format!("{n} {:+}", v.as_int()))
        .collect();
    let dyad = apexes.get(m.turn.margin.dyad).map_or("?", String::as_str);
    format!(
        "{} locks (worst at crank {:.2} deg, where dyad {dyad} misses by {:.3} mm)",
        modes.join(" "),
        m.turn.margin.crank_rad.to_degrees(),
        -m.turn.margin.value,
    )
}

/// Analyses a design in every combination of its modes on `samples` crank angles, and the
/// chosen one's curves, goal and forces. A leg's patient (the file's, or the command line's
/// `overrides`) sets its modules to the patient's thigh and shank.
///
/// Refuses, naming the design: values that make no linkage, a design that assembles in no
/// combination over a full turn, and a file whose own modes lock; the message says where each
/// locks.
///
/// ```
/// use exosynth::analysis::analyse;
/// let path = "problems/paper-leg.toml";
/// let text = std::fs::read_to_string(path).unwrap().replace("DE = 12.5", "DE = 200.0");
/// let d = exosynth::problem::parse_design(path, &text).unwrap();
/// let err = analyse(d, 360, &Default::default()).unwrap_err();
/// assert!(err.to_string().contains("assembles in no mode"));
/// ```
pub fn analyse(
    design: Design,
    samples: usize,
    overrides: &PatientOverrides,
) -> Result<Analysis, ProblemError> {
    let mut design = design;
    let file = design.file.clone();
    let topology = design.mechanism.topology.clone();
    // The patient first: bad patient input fails before any work.
    let file_patient = match &design.goal {
        DesignGoal::Patient(p) => Some(p),
        _ => None,
    };
    let spec = match &topology.roles {
        Some(_) => overrides.apply(file_patient)?,
        None => None,
    };
    let target = spec.as_ref().map(PatientSpec::target).transpose()?;
    // a patient of the command line always sets the modules; the file's own keeps them where
    // the file says they are set
    let keep = design.modules_set && !overrides.sizes_given();
    if let (Some(spec), Some(roles), false) = (&spec, &topology.roles, keep) {
        let sizes = spec.patient()?;
        design.mechanism.values[roles.femur] = sizes.thigh_mm;
        design.mechanism.values[roles.tibia] = sizes.shank_mm;
    }
    linkage_of(&design)?;
    let modes = analyse_modes(&design.mechanism, samples).map_err(|e| {
        ProblemError::new(
            &file,
            None,
            Some("values"),
            format!("not a valid linkage: {e}"),
        )
    })?;
    let apexes: Vec<String> = {
        let l = linkage_of(&design)?;
        l.dyad_apexes()
            .iter()
            .map(|&j| l.joint_names()[j].clone())
            .collect()
    };
    let describe = |m: &ModeSummary| lock_description(&topology.modes, &apexes, m);
    if !modes.iter().any(|m| m.turn.assembles()) {
        let locks: Vec<String> = modes.iter().map(describe).collect();
        return Err(ProblemError::new(
            &file,
            None,
            None,
            format!(
                "the design assembles in no mode over a full turn: {}",
                locks.join("; ")
            ),
        ));
    }
    let chosen = if design.modes_given {
        let i = modes
            .iter()
            .position(|m| m.modes == design.mechanism.modes)
            .unwrap_or(0);
        if !modes[i].turn.assembles() {
            let key = topology.modes.first().map(|m| format!("modes.{m}"));
            return Err(ProblemError::new(
                &file,
                None,
                key.as_deref(),
                format!(
                    "the file's assembly modes do not assemble over a full turn: {}",
                    describe(&modes[i])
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
    design.mechanism.modes = modes[chosen].modes.clone();
    let linkage = linkage_of(&design)?;
    let grid = CrankGrid::uniform(samples);
    let cycle = linkage.simulate(&grid);
    let heading = |i: usize, from: usize, to: usize| {
        let v = cycle.joint(i, to) - cycle.joint(i, from);
        v.y.atan2(v.x)
    };
    let angles = topology
        .angles
        .iter()
        .map(|a| unwrap_deg((0..cycle.len()).map(|i| heading(i, a.from, a.to))))
        .collect();
    let at = topology.aligned();
    let flexion = at.map(|at| flexion_curves(&cycle, at, design.mechanism.forward));
    let patient = match (spec, target, at) {
        (Some(spec), Some(target), Some(at)) => {
            // the crank on the design's schedule (constant speed unless its file gives one)
            let target = target.with_schedule(design.mechanism.schedule.clone());
            let fit = evaluate_aligned(&linkage, at, design.mechanism.forward, &target);
            Some(PatientFit { spec, target, fit })
        }
        _ => None,
    };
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
                    traced: pose.joints[topology.trace],
                    assembles: pose.dyads[..n].iter().all(|d| d.margin >= 0.0),
                }
            })
            .collect(),
        _ => Vec::new(),
    };
    // the crank turns the way the fit's gait phase runs (forwards without a patient)
    let forces = analyse_forces(
        &linkage,
        at,
        Drive {
            forward: design.mechanism.forward,
            omega_rad_s: design.mechanism.omega_rad_s,
            direction: patient.as_ref().map_or(1, |p| p.fit.metrics.direction),
        },
        &design.dynamics,
        cadence(&design.dynamics, patient.as_ref().map(|p| &p.spec.gait)),
        samples,
    );
    let drive = match (&forces, &patient) {
        (Some(f), Some(p)) => DriveOnSchedule::new(
            f,
            &design.mechanism.schedule,
            p.fit.metrics.phase_offset_deg.to_radians(),
            p.fit.metrics.direction,
        ),
        _ => None,
    };
    Ok(Analysis {
        design,
        modes,
        chosen,
        grid,
        cycle,
        angles,
        flexion,
        patient,
        points,
        forces,
        drive,
    })
}

/// The design's linkage, or why its values do not make one.
fn linkage_of(design: &Design) -> Result<Linkage, ProblemError> {
    design.mechanism.linkage().map_err(|e| {
        ProblemError::new(
            &design.file,
            None,
            Some("values"),
            format!("not a valid linkage: {e}"),
        )
    })
}
