//! Metrics and constraints of a leg design against a patient's target (docs/design.md §4),
//! computed the same way everywhere. The fit knows linkages and targets, nothing of
//! optimisers.
//!
//! The mechanism is evaluated at the exact crank angle of each gait sample,
//! `offset + direction * 2 pi * phase`; the offset is found continuously and the direction is
//! the better of the two. Assembly, transmission and the flexion extremes are taken over the
//! whole turn.

mod phase;
mod points;
mod quick;
mod rank;
mod shape;
mod tolerance;

pub use phase::{PhaseFit, best_phase, crank_dirs, phase_units};
pub use points::{PointScore, PointTarget, PointTiming, ROTATION_SAMPLES, Rotation};
pub use quick::{QuickFit, QuickScore};
pub use rank::Rank;
pub use shape::{mean_closest_distance, shape_distance};
pub use tolerance::{BuiltSample, ToleranceStudy, tolerance_study};

use crate::gait::Target;
use crate::linkage::{
    Aligned, CrankGrid, Cycle, Linkage, LinkageError, MAX_JOINTS, TurnCheck, turn_flexion_extremes,
};
use crate::linkage::{
    Mechanism,
    human::{Forward, hip_flexion_deg, knee_flexion_deg},
};
use nalgebra::Point2;
use serde::Serialize;

/// Crank angles per turn for the full-turn checks, the dense path and the shape metric.
pub const TURN_SAMPLES: usize = 360;
/// Offsets scored in the coarse pass of the phase search (every 5 deg).
pub const COARSE_OFFSETS: usize = 72;

/// The constraints every design must meet (docs/design.md §4; their defaults are docs/method.md's, "The optimiser").
///
/// ```
/// use exosynth::fit::Constraints;
/// let c = Constraints::default();
/// assert_eq!((c.rom_tolerance_deg, c.min_transmission_deg), (2.0, 30.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Constraints {
    /// Hip and knee ranges within this many degrees of the target's.
    pub rom_tolerance_deg: f64,
    /// Smallest transmission angle over the turn, deg.
    pub min_transmission_deg: f64,
    /// Smallest assembly margin over the turn, mm.
    pub min_assembly_margin_mm: f64,
    /// Knee flexion band over the whole turn, deg.
    pub knee_flexion_deg: (f64, f64),
    /// Hip flexion band over the whole turn, deg.
    pub hip_flexion_deg: (f64, f64),
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            rom_tolerance_deg: 2.0,
            min_transmission_deg: 30.0,
            min_assembly_margin_mm: 1.0,
            knee_flexion_deg: (-5.0, 110.0),
            hip_flexion_deg: (-30.0, 90.0),
        }
    }
}

/// How far a design misses the constraints: the sum, in degrees and millimetres, of each
/// constraint's shortfall (zero when it is met).
///
/// ```
/// use exosynth::fit::{Constraints, ConstraintValues};
/// let c = Constraints::default();
/// let v = ConstraintValues {
///     hip_rom_error_deg: 3.0, knee_rom_error_deg: -1.0, min_transmission_deg: 25.0,
///     assembly_margin_mm: 2.0, hip_flexion_deg: (-10.0, 30.0), knee_flexion_deg: (-7.0, 60.0),
/// };
/// // hip range 1 deg too far, transmission 5 deg short, knee 2 deg too far forward
/// assert!((c.violation(&v) - 8.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintValues {
    /// Mechanism's hip range minus the target's, deg.
    pub hip_rom_error_deg: f64,
    /// Mechanism's knee range minus the target's, deg.
    pub knee_rom_error_deg: f64,
    /// Smallest transmission angle, deg.
    pub min_transmission_deg: f64,
    /// Smallest assembly margin, mm.
    pub assembly_margin_mm: f64,
    /// Hip flexion (min, max), deg.
    pub hip_flexion_deg: (f64, f64),
    /// Knee flexion (min, max), deg.
    pub knee_flexion_deg: (f64, f64),
}

impl Constraints {
    /// The same constraints, each made stricter by `by` (deg or mm). The global search sees
    /// the turn only at the gait samples, where extremes and ranges can only look smaller than
    /// they are between samples; searching with a little slack left keeps its designs feasible
    /// when the full metrics refine those values.
    ///
    /// ```
    /// use exosynth::fit::Constraints;
    /// let t = Constraints::default().tightened(0.25);
    /// assert_eq!((t.rom_tolerance_deg, t.min_transmission_deg), (1.75, 30.25));
    /// assert_eq!(t.knee_flexion_deg, (-4.75, 109.75));
    /// ```
    pub fn tightened(&self, by: f64) -> Constraints {
        Constraints {
            rom_tolerance_deg: (self.rom_tolerance_deg - by).max(0.0),
            min_transmission_deg: self.min_transmission_deg + by,
            min_assembly_margin_mm: self.min_assembly_margin_mm + by,
            knee_flexion_deg: (self.knee_flexion_deg.0 + by, self.knee_flexion_deg.1 - by),
            hip_flexion_deg: (self.hip_flexion_deg.0 + by, self.hip_flexion_deg.1 - by),
        }
    }

    /// The total shortfall; zero for a feasible design. Never NaN: a NaN input counts as a
    /// large miss.
    ///
    /// ```
    /// use exosynth::fit::{Constraints, ConstraintValues};
    /// let ok = ConstraintValues {
    ///     hip_rom_error_deg: 0.5, knee_rom_error_deg: -1.5, min_transmission_deg: 40.0,
    ///     assembly_margin_mm: 3.0, hip_flexion_deg: (-10.0, 30.0), knee_flexion_deg: (0.0, 60.0),
    /// };
    /// assert_eq!(Constraints::default().violation(&ok), 0.0);
    /// ```
    pub fn violation(&self, v: &ConstraintValues) -> f64 {
        let over = |x: f64| if x.is_nan() { 1e6 } else { x.max(0.0) };
        over(v.hip_rom_error_deg.abs() - self.rom_tolerance_deg)
            + over(v.knee_rom_error_deg.abs() - self.rom_tolerance_deg)
            + over(self.min_transmission_deg - v.min_transmission_deg)
            + over(self.min_assembly_margin_mm - v.assembly_margin_mm)
            + over(self.hip_flexion_deg.0 - v.hip_flexion_deg.0)
            + over(v.hip_flexion_deg.1 - self.hip_flexion_deg.1)
            + over(self.knee_flexion_deg.0 - v.knee_flexion_deg.0)
            + over(v.knee_flexion_deg.1 - self.knee_flexion_deg.1)
    }
}

impl Metrics {
    /// The values the constraints are checked on.
    ///
    /// ```
    /// # use exosynth::fit::evaluate;
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let m = evaluate(&exosynth::problem::paper_leg(), &target).unwrap().metrics;
    /// assert_eq!(m.constraint_values().assembly_margin_mm, m.assembly_margin_mm);
    /// ```
    pub fn constraint_values(&self) -> ConstraintValues {
        ConstraintValues {
            hip_rom_error_deg: self.hip_rom_error_deg,
            knee_rom_error_deg: self.knee_rom_error_deg,
            min_transmission_deg: self.min_transmission_deg,
            assembly_margin_mm: self.assembly_margin_mm,
            hip_flexion_deg: (self.hip_flexion_min_deg, self.hip_flexion_max_deg),
            knee_flexion_deg: (self.knee_flexion_min_deg, self.knee_flexion_max_deg),
        }
    }
}

/// Every metric of one design against one target. Field names are the `--json` keys.
///
/// ```
/// use exosynth::fit::{evaluate, Metrics};
/// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// let patient = Patient::new("p", None, Some(450.0), Some(440.0)).unwrap();
/// let target = Target::new(patient, &table, ThighReference::Pelvis).unwrap();
/// let m: Metrics = evaluate(&exosynth::problem::paper_leg(), &target).unwrap().metrics;
/// assert!(m.path_rms_mm > 100.0); // the published design is far from a walking ankle
/// assert!(m.path_max_mm >= m.path_rms_mm);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Metrics {
    /// RMS over the samples of the distance between M and the ankle, mm.
    pub path_rms_mm: f64,
    /// Largest such distance, mm.
    pub path_max_mm: f64,
    /// Symmetric mean closest-point distance between M's path and the ankle path, mm.
    pub shape_mm: f64,
    /// Hip flexion range over a turn, deg.
    pub hip_rom_deg: f64,
    /// Knee flexion range over a turn, deg.
    pub knee_rom_deg: f64,
    /// The target's hip range over its samples, deg.
    pub target_hip_rom_deg: f64,
    /// The target's knee range over its samples, deg.
    pub target_knee_rom_deg: f64,
    /// hip_rom_deg - target_hip_rom_deg.
    pub hip_rom_error_deg: f64,
    /// knee_rom_deg - target_knee_rom_deg.
    pub knee_rom_error_deg: f64,
    /// RMS of hip flexion against the target at the samples (same timing as the path), deg.
    pub hip_rms_deg: f64,
    /// RMS of knee flexion against the target, deg.
    pub knee_rms_deg: f64,
    /// Smallest transmission angle of either dyad over a turn, deg.
    pub min_transmission_deg: f64,
    /// Smallest hip flexion over a turn, deg.
    pub hip_flexion_min_deg: f64,
    /// Largest hip flexion over a turn, deg.
    pub hip_flexion_max_deg: f64,
    /// Smallest knee flexion over a turn, deg.
    pub knee_flexion_min_deg: f64,
    /// Largest knee flexion over a turn, deg.
    pub knee_flexion_max_deg: f64,
    /// Smallest distance of either dyad from its assembly limit over a turn, mm (negative:
    /// the chain locks).
    pub assembly_margin_mm: f64,
    /// Crank angle at gait phase 0, deg in [0, 360).
    pub phase_offset_deg: f64,
    /// +1 when gait phase advances with the crank angle, -1 against it.
    pub direction: i8,
}

impl Metrics {
    /// Every metric's name, in the order of designs.csv's columns (the `--json` names).
    pub const NAMES: [&'static str; 19] = [
        "path_rms_mm",
        "path_max_mm",
        "shape_mm",
        "hip_rom_deg",
        "knee_rom_deg",
        "target_hip_rom_deg",
        "target_knee_rom_deg",
        "hip_rom_error_deg",
        "knee_rom_error_deg",
        "hip_rms_deg",
        "knee_rms_deg",
        "min_transmission_deg",
        "hip_flexion_min_deg",
        "hip_flexion_max_deg",
        "knee_flexion_min_deg",
        "knee_flexion_max_deg",
        "assembly_margin_mm",
        "phase_offset_deg",
        "direction",
    ];

    /// Every metric with its name, in [`Metrics::NAMES`] order (the direction as +1.0 or -1.0).
    ///
    /// ```
    /// # use exosynth::{fit::*, gait::*};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let m = evaluate(&exosynth::problem::paper_leg(), &target).unwrap().metrics;
    /// assert_eq!(m.named()[0], ("path_rms_mm", m.path_rms_mm));
    /// assert_eq!(m.get("direction"), Some(f64::from(m.direction)));
    /// assert_eq!(m.get("no such metric"), None);
    /// ```
    pub fn named(&self) -> [(&'static str, f64); 19] {
        let m = self;
        let values = [
            m.path_rms_mm,
            m.path_max_mm,
            m.shape_mm,
            m.hip_rom_deg,
            m.knee_rom_deg,
            m.target_hip_rom_deg,
            m.target_knee_rom_deg,
            m.hip_rom_error_deg,
            m.knee_rom_error_deg,
            m.hip_rms_deg,
            m.knee_rms_deg,
            m.min_transmission_deg,
            m.hip_flexion_min_deg,
            m.hip_flexion_max_deg,
            m.knee_flexion_min_deg,
            m.knee_flexion_max_deg,
            m.assembly_margin_mm,
            m.phase_offset_deg,
            f64::from(m.direction),
        ];
        let mut out = [("", 0.0); 19];
        for (i, o) in out.iter_mut().enumerate() {
            *o = (Self::NAMES[i], values[i]);
        }
        out
    }

    /// One metric by its name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.named()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }
}

/// A design's fit: its metrics and the curves behind them.
///
/// ```
/// # use exosynth::fit::evaluate;
/// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let fit = evaluate(&exosynth::problem::paper_leg(), &target).unwrap();
/// assert_eq!(fit.ankle.len(), target.len());
/// assert_eq!(fit.path.len(), exosynth::fit::TURN_SAMPLES);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// All metrics.
    pub metrics: Metrics,
    /// M at each sample's crank angle, human frame, mm.
    pub ankle: Vec<Point2<f64>>,
    /// Hip flexion at each sample, deg.
    pub hip_deg: Vec<f64>,
    /// Knee flexion at each sample, deg.
    pub knee_deg: Vec<f64>,
    /// M over a whole turn at [`TURN_SAMPLES`] equally spaced crank angles, human frame.
    pub path: Vec<Point2<f64>>,
    /// The full-turn assembly and transmission check.
    pub turn: TurnCheck,
}

/// RMS difference of two equally long series.
///
/// ```
/// assert!((exosynth::fit::rms_difference(&[0.0, 0.0], &[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-12);
/// ```
pub fn rms_difference(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / n as f64).sqrt()
}

/// Evaluates a design against a target: every metric of docs/design.md §4.
///
/// Fails only if the design's dimensions are not a valid linkage; a design that locks is a
/// value (negative `assembly_margin_mm`), never an error.
///
/// ```
/// use exosynth::fit::evaluate;
/// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let m = evaluate(&exosynth::problem::paper_leg(), &target).unwrap().metrics;
/// assert!(m.assembly_margin_mm > 0.0 && m.min_transmission_deg > 20.0);
/// ```
pub fn evaluate(design: &Mechanism, target: &Target) -> Result<Fit, LinkageError> {
    let at = design
        .topology
        .aligned()
        .ok_or_else(|| LinkageError::NotALeg {
            name: design.topology.name.clone(),
        })?;
    Ok(evaluate_aligned(
        &design.linkage()?,
        at,
        design.forward,
        &target.scheduled(&design.schedule),
    ))
}

/// [`evaluate`] for any leg mechanism: `at` names its hip, knee and ankle joints and the dyads
/// the knee band bounds.
///
/// ```
/// use exosynth::fit::{evaluate, evaluate_aligned};
/// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let d = exosynth::problem::paper_leg();
/// let at = d.topology.aligned().unwrap();
/// let a = evaluate_aligned(&d.linkage().unwrap(), at, d.forward, &target);
/// assert_eq!(a.metrics, evaluate(&d, &target).unwrap().metrics);
/// ```
pub fn evaluate_aligned(linkage: &Linkage, at: Aligned, forward: Forward, target: &Target) -> Fit {
    let (hip_j, knee_j, ankle_j) = (at.hip, at.knee, at.ankle);
    let Timed {
        path,
        phase,
        turn,
        extremes: [(hip_min, hip_max), (knee_min, knee_max)],
    } = timed(linkage, at, forward, target);
    // The samples at the best timing.
    let mut dirs = Vec::new();
    crank_dirs(
        &phase_units(&target.timing),
        phase.offset_rad,
        phase.direction,
        &mut dirs,
    );
    let poses: Vec<[Point2<f64>; MAX_JOINTS]> =
        dirs.iter().map(|&d| linkage.pose_at(d).joints).collect();
    let ankle: Vec<Point2<f64>> = poses.iter().map(|p| forward.to_human(p[ankle_j])).collect();
    let hip_deg: Vec<f64> = poses
        .iter()
        .map(|p| hip_flexion_deg(p[hip_j], p[knee_j], forward))
        .collect();
    let knee_deg: Vec<f64> = poses
        .iter()
        .map(|p| knee_flexion_deg(p[hip_j], p[knee_j], p[ankle_j], forward))
        .collect();
    // A whole number of points per sample interval, so the target's polyline passes through
    // its own samples (and the shape metric does not depend on where the table starts) --
    // exact for uniformly spaced tables.
    let dense_target = target.dense_ankle_path(target.len() * TURN_SAMPLES.div_ceil(target.len()));
    let (hip_rom, knee_rom) = (hip_max - hip_min, knee_max - knee_min);
    let metrics = Metrics {
        path_rms_mm: phase.rms_mm,
        path_max_mm: phase.max_mm,
        shape_mm: shape_distance(&path, &dense_target),
        hip_rom_deg: hip_rom,
        knee_rom_deg: knee_rom,
        target_hip_rom_deg: target.hip_rom_deg(),
        target_knee_rom_deg: target.knee_rom_deg(),
        hip_rom_error_deg: hip_rom - target.hip_rom_deg(),
        knee_rom_error_deg: knee_rom - target.knee_rom_deg(),
        hip_rms_deg: rms_difference(&hip_deg, &target.hip_deg),
        knee_rms_deg: rms_difference(&knee_deg, &target.knee_deg),
        min_transmission_deg: turn.transmission.value,
        hip_flexion_min_deg: hip_min,
        hip_flexion_max_deg: hip_max,
        knee_flexion_min_deg: knee_min,
        knee_flexion_max_deg: knee_max,
        assembly_margin_mm: turn.margin.value,
        phase_offset_deg: phase.offset_rad.to_degrees(),
        direction: phase.direction,
    };
    Fit {
        metrics,
        ankle,
        hip_deg,
        knee_deg,
        path,
        turn,
    }
}

/// What a design's rank needs from a turn: M's path, its best timing, the assembly and
/// transmission check, and the hip and knee flexion extremes.
struct Timed {
    path: Vec<Point2<f64>>,
    phase: PhaseFit,
    turn: TurnCheck,
    extremes: [(f64, f64); 2],
}

/// The part of [`evaluate_aligned`] a rank reads; both go through it, so that the search's
/// full score and the reported metrics agree to the bit.
fn timed(linkage: &Linkage, at: Aligned, forward: Forward, target: &Target) -> Timed {
    let grid = CrankGrid::uniform(TURN_SAMPLES);
    let mut cycle = Cycle::default();
    linkage.simulate_into(&grid, &mut cycle);
    let turn = linkage.check_turn_counting(&grid, &cycle, at.knee_band);
    let path: Vec<Point2<f64>> = (0..cycle.len())
        .map(|i| forward.to_human(cycle.joint(i, at.ankle)))
        .collect();
    let phase = best_phase(
        &target.timing,
        &target.ankle,
        &path,
        COARSE_OFFSETS,
        |dirs, out| {
            linkage.trace(dirs, at.ankle, out);
            for p in out.iter_mut() {
                *p = forward.to_human(*p);
            }
        },
    );
    let extremes = turn_flexion_extremes(linkage, at, forward, &grid, &cycle);
    Timed {
        path,
        phase,
        turn,
        extremes,
    }
}

/// A design's path RMS (mm) and constraint values, exactly as [`evaluate_aligned`] gives them,
/// without the figures only a report reads (the shape distance, the flexion RMS, the samples
/// at the best timing): the search's full score calls this thousands of times in its polish.
///
/// ```
/// use exosynth::fit::{evaluate_aligned, rank_aligned};
/// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let d = exosynth::problem::paper_leg();
/// let (at, linkage) = (d.topology.aligned().unwrap(), d.linkage().unwrap());
/// let m = evaluate_aligned(&linkage, at, d.forward, &target).metrics;
/// assert_eq!(rank_aligned(&linkage, at, d.forward, &target), (m.path_rms_mm, m.constraint_values()));
/// ```
pub fn rank_aligned(
    linkage: &Linkage,
    at: Aligned,
    forward: Forward,
    target: &Target,
) -> (f64, ConstraintValues) {
    let Timed {
        phase,
        turn,
        extremes: [hip, knee],
        ..
    } = timed(linkage, at, forward, target);
    (
        phase.rms_mm,
        ConstraintValues {
            hip_rom_error_deg: (hip.1 - hip.0) - target.hip_rom_deg(),
            knee_rom_error_deg: (knee.1 - knee.0) - target.knee_rom_deg(),
            min_transmission_deg: turn.transmission.value,
            assembly_margin_mm: turn.margin.value,
            hip_flexion_deg: hip,
            knee_flexion_deg: knee,
        },
    )
}
