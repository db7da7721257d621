//! The human target of one patient: the ankle path relative to the hip and the hip and knee
//! curves, at the gait table's own samples.

use super::CrankSchedule;
use super::{GaitTable, Patient, PeriodicSpline};
use crate::input::ProblemError;
use nalgebra::Point2;

/// What the table's hip flexion is measured against.
///
/// ```
/// use exosynth::gait::ThighReference;
/// assert_eq!(ThighReference::parse("vertical"), Some(ThighReference::Vertical));
/// assert_eq!(ThighReference::parse("sideways"), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThighReference {
    /// Thigh relative to the pelvis, as gait tables give it (the exoskeleton's frame rides on
    /// the pelvis).
    Pelvis,
    /// Thigh relative to the vertical: the table's hip flexion minus its anterior pelvic tilt.
    Vertical,
}

impl ThighReference {
    /// Parses `"pelvis"` or `"vertical"`.
    ///
    /// ```
    /// use exosynth::gait::ThighReference;
    /// assert_eq!(ThighReference::parse("pelvis"), Some(ThighReference::Pelvis));
    /// ```
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "pelvis" => Some(ThighReference::Pelvis),
            "vertical" => Some(ThighReference::Vertical),
            _ => None,
        }
    }

    /// The file spelling, which [`ThighReference::parse`] reads back.
    ///
    /// ```
    /// use exosynth::gait::ThighReference;
    /// assert_eq!(ThighReference::parse(ThighReference::Vertical.as_str()), Some(ThighReference::Vertical));
    /// ```
    pub fn as_str(self) -> &'static str {
        match self {
            ThighReference::Pelvis => "pelvis",
            ThighReference::Vertical => "vertical",
        }
    }
}

/// The ankle relative to the hip (x forward, y up, mm) for hip flexion `h` and knee flexion
/// `k` in degrees: knee = thigh (sin h, -cos h), ankle = knee + shank (sin(h - k), -cos(h - k)).
///
/// ```
/// use exosynth::gait::ankle_position;
/// let a = ankle_position(400.0, 400.0, 0.0, 0.0); // standing straight
/// assert!((a.x).abs() < 1e-12 && (a.y + 800.0).abs() < 1e-12);
/// let b = ankle_position(400.0, 400.0, 90.0, 90.0); // thigh forward, shank down
/// assert!((b.x - 400.0).abs() < 1e-9 && (b.y + 400.0).abs() < 1e-9);
/// ```
pub fn ankle_position(thigh_mm: f64, shank_mm: f64, hip_deg: f64, knee_deg: f64) -> Point2<f64> {
    let (h, s) = (hip_deg.to_radians(), (hip_deg - knee_deg).to_radians());
    Point2::new(
        thigh_mm * h.sin() + shank_mm * s.sin(),
        -thigh_mm * h.cos() - shank_mm * s.cos(),
    )
}

/// A patient's target.
///
/// ```
/// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// let patient = Patient::from_height("p.toml", 1750.0).unwrap();
/// let t = Target::new(patient, &table, ThighReference::Pelvis).unwrap();
/// let (lo, hi) = t.ankle_extent_x_mm();
/// assert!(hi - lo > 700.0 && hi - lo < 820.0); // about 760 mm forward-back (docs/design.md §3)
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The patient.
    pub patient: Patient,
    /// What hip flexion is measured against.
    pub reference: ThighReference,
    /// Phase of each sample, fraction of the cycle.
    pub phase: Vec<f64>,
    /// The fraction of its turn the crank has made at each sample, from its offset: the phase
    /// itself at constant speed, `schedule`'s crank fraction otherwise. Every timed fit reads
    /// this, never `phase`.
    pub timing: Vec<f64>,
    /// The crank's schedule over the cycle ([`Target::with_schedule`]).
    pub schedule: CrankSchedule,
    /// Hip flexion at each sample, deg (after the reference is applied).
    pub hip_deg: Vec<f64>,
    /// Knee flexion at each sample, deg.
    pub knee_deg: Vec<f64>,
    /// Spread of hip flexion, deg, where the table gives one.
    pub hip_spread_deg: Option<Vec<f64>>,
    /// Spread of knee flexion, deg.
    pub knee_spread_deg: Option<Vec<f64>>,
    /// The ankle relative to the hip at each sample, mm.
    pub ankle: Vec<Point2<f64>>,
    hip: PeriodicSpline,
    knee: PeriodicSpline,
}

impl Target {
    /// The target of `patient` walking as `table` says. With [`ThighReference::Vertical`] the
    /// table's pelvic tilt is subtracted from hip flexion; a table without a tilt column is
    /// then refused.
    ///
    /// ```
    /// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// let t = GaitTable::parse("g.csv", "phase,hip,knee\n0,10,0\n0.25,5,20\n0.5,-5,40\n0.75,0,10\n").unwrap();
    /// let p = Patient::from_height("p.toml", 1700.0).unwrap();
    /// let e = Target::new(p, &t, ThighReference::Vertical).unwrap_err();
    /// assert!(e.to_string().contains("pelvic_tilt_deg"));
    /// ```
    pub fn new(
        patient: Patient,
        table: &GaitTable,
        reference: ThighReference,
    ) -> Result<Self, ProblemError> {
        let hip_deg: Vec<f64> = match reference {
            ThighReference::Pelvis => table.hip_deg.clone(),
            ThighReference::Vertical => {
                let tilt = table.pelvic_tilt_deg.as_ref().ok_or_else(|| {
                    ProblemError::new(
                        &table.source,
                        None,
                        Some("pelvic_tilt_deg"),
                        "thigh angles relative to the vertical need a pelvic_tilt_deg column to subtract",
                    )
                })?;
                table.hip_deg.iter().zip(tilt).map(|(h, t)| h - t).collect()
            }
        };
        let ankle = hip_deg
            .iter()
            .zip(&table.knee_deg)
            .map(|(&h, &k)| ankle_position(patient.thigh_mm, patient.shank_mm, h, k))
            .collect();
        let spline = |y: &[f64]| {
            PeriodicSpline::new(&table.phase, y).ok_or_else(|| {
                ProblemError::new(
                    &table.source,
                    None,
                    None,
                    "the gait table cannot be interpolated",
                )
            })
        };
        Ok(Target {
            patient,
            reference,
            phase: table.phase.clone(),
            timing: table.phase.clone(),
            schedule: CrankSchedule::constant(),
            hip: spline(&hip_deg)?,
            knee: spline(&table.knee_deg)?,
            hip_deg,
            knee_deg: table.knee_deg.clone(),
            hip_spread_deg: table.hip_spread_deg.clone(),
            knee_spread_deg: table.knee_spread_deg.clone(),
            ankle,
        })
    }

    /// The same target with the crank on `schedule`: the ankle must be where it is at each
    /// phase, the crank reaches each sample at the schedule's crank fraction.
    ///
    /// ```
    /// use exosynth::gait::{CrankSchedule, GaitTable, Patient, Target, ThighReference};
    /// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert_eq!(t.clone().with_schedule(CrankSchedule::zeros(2)).timing, t.phase);
    /// let s = CrankSchedule { cos: vec![0.02], sin: vec![0.0] };
    /// let w = t.clone().with_schedule(s.clone());
    /// assert_eq!(w.timing[7], s.crank_fraction(t.phase[7]));
    /// assert_eq!((w.ankle, w.phase), (t.ankle, t.phase));
    /// ```
    pub fn with_schedule(mut self, schedule: CrankSchedule) -> Target {
        self.timing = self
            .phase
            .iter()
            .map(|&p| schedule.crank_fraction(p))
            .collect();
        self.schedule = schedule;
        self
    }

    /// This target with the crank on `schedule`: itself where that is its schedule already
    /// (no copy), a scheduled copy otherwise.
    ///
    /// ```
    /// use exosynth::gait::{CrankSchedule, GaitTable, Patient, Target, ThighReference};
    /// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert!(matches!(t.scheduled(&CrankSchedule::constant()), std::borrow::Cow::Borrowed(_)));
    /// let s = CrankSchedule { cos: vec![0.01], sin: vec![0.0] };
    /// assert_eq!(t.scheduled(&s).schedule, s);
    /// ```
    pub fn scheduled(&self, schedule: &CrankSchedule) -> std::borrow::Cow<'_, Target> {
        if *schedule == self.schedule {
            std::borrow::Cow::Borrowed(self)
        } else {
            std::borrow::Cow::Owned(self.clone().with_schedule(schedule.clone()))
        }
    }

    /// Number of samples.
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert_eq!(t.len(), 50);
    /// ```
    pub fn len(&self) -> usize {
        self.phase.len()
    }

    /// True when there are no samples (never, for a built target).
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert!(!t.is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.phase.is_empty()
    }

    /// Hip flexion range of motion over the samples, deg.
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert!((t.hip_rom_deg() - (34.401 + 9.751)).abs() < 1e-9);
    /// ```
    pub fn hip_rom_deg(&self) -> f64 {
        range(&self.hip_deg)
    }

    /// Knee flexion range of motion over the samples, deg.
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert!((t.knee_rom_deg() - (63.994 - 0.384)).abs() < 1e-9);
    /// ```
    pub fn knee_rom_deg(&self) -> f64 {
        range(&self.knee_deg)
    }

    /// Forward-back extent of the ankle path over the samples, mm.
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert!(t.ankle_extent_x_mm().0 < 0.0);
    /// ```
    pub fn ankle_extent_x_mm(&self) -> (f64, f64) {
        crate::linkage::human::extent(&self.ankle.iter().map(|p| p.x).collect::<Vec<_>>())
    }

    /// Hip and knee flexion anywhere in the cycle (periodic cubic through the samples).
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let (h, k) = t.angles_at(t.phase[3]);
    /// assert!((h - t.hip_deg[3]).abs() < 1e-12 && (k - t.knee_deg[3]).abs() < 1e-12);
    /// ```
    pub fn angles_at(&self, phase: f64) -> (f64, f64) {
        (self.hip.eval(phase), self.knee.eval(phase))
    }

    /// The ankle anywhere in the cycle.
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert!((t.ankle_at(t.phase[5]) - t.ankle[5]).norm() < 1e-9);
    /// ```
    pub fn ankle_at(&self, phase: f64) -> Point2<f64> {
        let (h, k) = self.angles_at(phase);
        ankle_position(self.patient.thigh_mm, self.patient.shank_mm, h, k)
    }

    /// The closed ankle path at `n` equally spaced phases.
    ///
    /// ```
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert_eq!(t.dense_ankle_path(360).len(), 360);
    /// ```
    pub fn dense_ankle_path(&self, n: usize) -> Vec<Point2<f64>> {
        (0..n).map(|i| self.ankle_at(i as f64 / n as f64)).collect()
    }
}

fn range(v: &[f64]) -> f64 {
    let (lo, hi) = crate::linkage::human::extent(v);
    hi - lo
}
