//! One design's forces and walking together, as `analyse` reports them and the optimiser's
//! force and walking constraints bound them.

use super::{Body, DynamicsSpec, TorqueCurve, TorqueSummary, Walking, bodies, crank_torque, walk};
use crate::linkage::human::Forward;
use crate::linkage::{Aligned, CrankGrid, Linkage};
use std::f64::consts::TAU;

/// The normative table's cadence: 0.851 strides per second in its source (`normal.gcd` of
/// gaitutils 0.13.9, problems/gait/README.md), as strides per minute.
pub const NORMATIVE_CADENCE_STRIDES_PER_MIN: f64 = 0.851 * 60.0;

/// Upper bounds on force and walking figures, as optimiser constraints (each off by
/// default). A shortfall adds to a design's violation in N m and mm.
///
/// ```
/// use exosynth::dynamics::Limits;
/// assert!(Limits::default().is_empty());
/// let l = Limits { max_peak_torque_nm: Some(2.0), ..Default::default() };
/// assert_eq!(l.violation(3.5, 0.0), 1.5);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Limits {
    /// Peak torque of the shaft that drives both legs (what the motor sees), at the file's
    /// crank speed, N m.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub max_peak_torque_nm: Option<f64>,
    /// The hip's vertical excursion walking on the ground, mm.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub max_hip_vertical_excursion_mm: Option<f64>,
}

impl Limits {
    /// True when no limit is set: the search then never computes a force.
    pub fn is_empty(&self) -> bool {
        self.max_peak_torque_nm.is_none() && self.max_hip_vertical_excursion_mm.is_none()
    }

    /// The summed shortfall for a peak shaft torque and a hip excursion.
    pub fn violation(&self, peak_torque_nm: f64, hip_excursion_mm: f64) -> f64 {
        let over = |limit: Option<f64>, v: f64| limit.map_or(0.0, |l| (v - l).max(0.0));
        over(self.max_peak_torque_nm, peak_torque_nm)
            + over(self.max_hip_vertical_excursion_mm, hip_excursion_mm)
    }
}

/// A torque curve's figures at one speed, for one leg's crank and for the shaft of both.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SpeedFigures {
    /// One leg's crank.
    pub crank: TorqueSummary,
    /// The shaft driving both legs half a turn apart: what the motor sees.
    pub shaft: TorqueSummary,
    /// The shaft's peak torque on the motor side of the reducer, N m (where one is given):
    /// `peak / (ratio * efficiency)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_peak_torque_nm: Option<f64>,
    /// Motor speed, rpm (where a reducer is given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_speed_rpm: Option<f64>,
}

/// The forces and walking of one design.
///
/// ```
/// use exosynth::dynamics::{analyse_forces, Drive, DynamicsSpec};
/// use exosynth::linkage::{Aligned, {human::Forward}};
/// let d = exosynth::problem::paper_leg();
/// let f = analyse_forces(&d.linkage().unwrap(), Some(exosynth::problem::paper_leg().topology.aligned().unwrap()), Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 }, &DynamicsSpec::default(), Some(51.06), 360).unwrap();
/// assert!(f.at_cadence.is_some() && f.walking.is_some());
/// // faster is harder: inertia grows with the square of the speed
/// assert!(f.at_cadence.unwrap().1.crank.inertia_peak_crank_torque_nm > f.at_file_speed.crank.inertia_peak_crank_torque_nm);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Forces {
    /// The bodies carried.
    pub bodies: Vec<Body>,
    /// One leg's crank torque at the file's crank speed.
    pub crank: TorqueCurve,
    /// The shaft's torque at the file's crank speed.
    pub shaft: TorqueCurve,
    /// Figures at the file's crank speed.
    pub at_file_speed: SpeedFigures,
    /// The cadence's crank speed (rad/s) and the figures there, where a cadence is known.
    pub at_cadence: Option<(f64, SpeedFigures)>,
    /// How two such legs walk on the ground (legs only), sampled in time order (see
    /// [`Forces::sample_of`]).
    pub walking: Option<Walking>,
    /// Which way the crank turns: +1 with the crank angle, -1 against it (a leg fitted with
    /// its gait phase running against the crank angle is driven that way).
    pub direction: i8,
}

impl Forces {
    /// The crank sample (index into the uniform grid of the torque curves) at time step `k`
    /// of the walk.
    ///
    /// ```
    /// # use exosynth::dynamics::{analyse_forces, Drive, DynamicsSpec};
    /// # use exosynth::linkage::{Aligned};
    /// # let d = exosynth::problem::paper_leg();
    /// let back = analyse_forces(&d.linkage().unwrap(), Some(exosynth::problem::paper_leg().topology.aligned().unwrap()), Drive { forward: d.forward, omega_rad_s: 3.0, direction: -1 }, &DynamicsSpec::default(), None, 8).unwrap();
    /// assert_eq!((0..8).map(|k| back.sample_of(k)).collect::<Vec<_>>(), [0, 7, 6, 5, 4, 3, 2, 1]);
    /// ```
    pub fn sample_of(&self, k: usize) -> usize {
        let n = self.crank.crank_rad.len().max(1);
        if self.direction < 0 {
            (n - k % n) % n
        } else {
            k % n
        }
    }

    /// The violation of `limits` by these figures.
    pub fn violation(&self, limits: &Limits) -> f64 {
        let hip = self
            .walking
            .as_ref()
            .map_or(0.0, |w| w.hip_vertical_excursion_mm);
        limits.violation(self.at_file_speed.shaft.peak_crank_torque_nm, hip)
    }
}

fn figures(crank: &TorqueCurve, shaft: &TorqueCurve, spec: &DynamicsSpec) -> SpeedFigures {
    let shaft_summary = shaft.summary();
    SpeedFigures {
        crank: crank.summary(),
        shaft: shaft_summary,
        motor_peak_torque_nm: spec
            .reducer_ratio
            .map(|r| shaft_summary.peak_crank_torque_nm / (r * spec.reducer_efficiency)),
        motor_speed_rpm: spec
            .reducer_ratio
            .map(|r| shaft.omega_rad_s * r * 60.0 / TAU),
    }
}

/// How the crank is driven: the wearer's walking direction in the linkage's frame, the crank
/// speed, and whether the crank turns with the crank angle (`direction` +1) or against it
/// (-1: torques are then those the crank needs turning that way, and the walk runs through
/// the samples backwards).
///
/// ```
/// use exosynth::dynamics::Drive;
/// use exosynth::linkage::human::Forward;
/// let d = Drive { forward: Forward::PlusX, omega_rad_s: 3.0, direction: 1 };
/// assert_eq!(d.direction, 1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Which way the wearer walks in the linkage's frame.
    pub forward: Forward,
    /// Crank speed, rad/s (> 0).
    pub omega_rad_s: f64,
    /// +1 or -1, see above.
    pub direction: i8,
}

/// Forces and walking of `linkage` driven by `drive` on `samples` crank angles (even), with
/// the cadence in strides per minute where one is known. `aligned` names a leg's hip, knee
/// and ankle: the patient's segments are carried and the legs walk; a plain mechanism gets
/// its bars' torque only. `None` for an odd or zero `samples`.
pub fn analyse_forces(
    linkage: &Linkage,
    aligned: Option<Aligned>,
    drive: Drive,
    spec: &DynamicsSpec,
    cadence_strides_per_min: Option<f64>,
    samples: usize,
) -> Option<Forces> {
    if samples == 0 || samples % 2 == 1 {
        return None;
    }
    let bodies = bodies(linkage, aligned, spec);
    let walking = aligned.and_then(|at| walking_of(linkage, at, drive, spec, samples));
    let crank = torque_of(
        linkage,
        &bodies,
        aligned,
        walking.as_ref(),
        drive,
        spec,
        samples,
    );
    // both legs follow the same contact rule at their own crank angle, so the other leg's
    // curve is this one half a turn later
    let shaft = crank.shaft(&crank)?;
    let at_file_speed = figures(&crank, &shaft, spec);
    let at_cadence = cadence_strides_per_min.map(|c| {
        let omega = TAU * c / 60.0;
        (
            omega,
            figures(&crank.at_speed(omega), &shaft.at_speed(omega), spec),
        )
    });
    Some(Forces {
        bodies,
        crank,
        shaft,
        at_file_speed,
        at_cadence,
        walking,
        direction: if drive.direction < 0 { -1 } else { 1 },
    })
}

/// How far a design misses `limits`, computing only what they bound: the shaft's torque for
/// a torque limit, the walk for a hip limit (and for the torque where a stance load needs
/// the ground contact). 0 without limits; infinite for an odd grid.
///
/// ```
/// use exosynth::dynamics::{Drive, DynamicsSpec, Limits, limit_violation, analyse_forces};
/// use exosynth::linkage::{Aligned};
/// let d = exosynth::problem::paper_leg();
/// let l = d.linkage().unwrap();
/// let drive = Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 };
/// let spec = DynamicsSpec::default();
/// let limits = Limits { max_peak_torque_nm: Some(0.5), max_hip_vertical_excursion_mm: Some(40.0) };
/// let all = analyse_forces(&l, Some(exosynth::problem::paper_leg().topology.aligned().unwrap()), drive, &spec, None, 90).unwrap();
/// assert_eq!(limit_violation(&l, exosynth::problem::paper_leg().topology.aligned().unwrap(), drive, &spec, &limits, 90), all.violation(&limits));
/// ```
pub fn limit_violation(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    spec: &DynamicsSpec,
    limits: &Limits,
    samples: usize,
) -> f64 {
    if limits.is_empty() {
        return 0.0;
    }
    if samples == 0 || samples % 2 == 1 {
        return f64::INFINITY;
    }
    let f = limited_figures(linkage, at, drive, spec, limits, samples);
    let peak = match f.shaft {
        Some(shaft) => shaft.map_or(f64::INFINITY, |s| s.summary().peak_crank_torque_nm),
        None => 0.0,
    };
    let hip = f
        .walking
        .as_ref()
        .map_or(0.0, |w| w.hip_vertical_excursion_mm);
    limits.violation(peak, hip)
}

/// The figures `limits` bound, each as a constraint value `c <= 0` when met, for a refinement
/// to linearise: per crank sample the shaft torque's magnitude less the torque limit, then the
/// hip excursion less its limit (each where declared). `None` for an odd or zero grid or a
/// walk that cannot be computed; empty without limits.
///
/// ```
/// use exosynth::dynamics::{Drive, DynamicsSpec, Limits, limit_values, limit_violation};
/// let d = exosynth::problem::paper_leg();
/// let (l, at) = (d.linkage().unwrap(), d.topology.aligned().unwrap());
/// let drive = Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 };
/// let spec = DynamicsSpec::default();
/// let limits = Limits { max_peak_torque_nm: Some(0.5), max_hip_vertical_excursion_mm: None };
/// let c = limit_values(&l, at, drive, &spec, &limits, 90).unwrap();
/// assert_eq!(c.len(), 90);
/// // the largest is the peak's shortfall, what the violation sums
/// let worst = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
/// let v = limit_violation(&l, at, drive, &spec, &limits, 90);
/// assert!((worst.max(0.0) - v).abs() < 1e-9 * (1.0 + v), "{worst} {v}");
/// ```
pub fn limit_values(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    spec: &DynamicsSpec,
    limits: &Limits,
    samples: usize,
) -> Option<Vec<f64>> {
    if limits.is_empty() {
        return Some(Vec::new());
    }
    if samples == 0 || samples % 2 == 1 {
        return None;
    }
    let f = limited_figures(linkage, at, drive, spec, limits, samples);
    if f.walk_failed {
        return None;
    }
    let mut out = Vec::new();
    if let (Some(limit), Some(shaft)) = (limits.max_peak_torque_nm, f.shaft) {
        let shaft = shaft?;
        out.extend((0..samples).map(|i| shaft.total(i).abs() - limit));
    }
    if let (Some(limit), Some(w)) = (limits.max_hip_vertical_excursion_mm, &f.walking) {
        out.push(w.hip_vertical_excursion_mm - limit);
    }
    Some(out)
}

/// What a design's limits need of it, computed once for [`limit_violation`] and
/// [`limit_values`].
struct LimitedFigures {
    /// The walk, where a hip limit or a stance load needs it (`None` also when it could not be
    /// computed, which `walk_failed` tells).
    walking: Option<Walking>,
    walk_failed: bool,
    /// The shaft's torque curve where a torque limit is set (`None` inside for an odd grid).
    shaft: Option<Option<TorqueCurve>>,
}

/// The walk for a hip limit (and for the torque where a stance load needs the ground
/// contact), and the shaft's torque for a torque limit.
fn limited_figures(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    spec: &DynamicsSpec,
    limits: &Limits,
    samples: usize,
) -> LimitedFigures {
    let walk_needed = limits.max_hip_vertical_excursion_mm.is_some()
        || (limits.max_peak_torque_nm.is_some() && spec.stance_load_share > 0.0);
    let walking = if walk_needed {
        walking_of(linkage, at, drive, spec, samples)
    } else {
        None
    };
    let shaft = limits.max_peak_torque_nm.map(|_| {
        let bodies = bodies(linkage, Some(at), spec);
        let crank = torque_of(
            linkage,
            &bodies,
            Some(at),
            walking.as_ref(),
            drive,
            spec,
            samples,
        );
        crank.shaft(&crank)
    });
    LimitedFigures {
        walk_failed: walk_needed && walking.is_none(),
        walking,
        shaft,
    }
}

/// The crank sample at time step `k` of `n`, the crank turning `direction`; its own inverse.
fn sample_of(k: usize, n: usize, direction: i8) -> usize {
    if direction < 0 { (n - k) % n } else { k }
}

/// The walk of two such legs, in time order.
fn walking_of(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    spec: &DynamicsSpec,
    n: usize,
) -> Option<Walking> {
    let grid = CrankGrid::uniform(n);
    let ankle: Vec<_> = (0..n)
        .map(|k| {
            let p = linkage.pose_at(grid.dirs()[sample_of(k, n, drive.direction)]);
            drive.forward.to_human(nalgebra::Point2::from(
                p.joints[at.ankle] - p.joints[at.hip],
            ))
        })
        .collect();
    walk(&ankle, spec.contact_tol_mm, drive.omega_rad_s)
}

/// One crank's torque on a uniform grid of `n`, in the turning direction, with the stance
/// load where the spec asks for one and the walk gives the ground contact.
fn torque_of(
    linkage: &Linkage,
    bodies: &[Body],
    aligned: Option<Aligned>,
    walking: Option<&Walking>,
    drive: Drive,
    spec: &DynamicsSpec,
    n: usize,
) -> TorqueCurve {
    // the stance leg carries its share of body weight while its ankle is on the ground
    let load: Option<(usize, Vec<f64>)> = match (aligned, walking) {
        (Some(at), Some(w)) if spec.stance_load_share > 0.0 => {
            let f = spec.stance_load_share * spec.mass_kg * spec.gravity_m_s2;
            Some((
                at.ankle,
                (0..n)
                    .map(|s| {
                        if w.contact[sample_of(s, n, drive.direction)][0] {
                            f
                        } else {
                            0.0
                        }
                    })
                    .collect(),
            ))
        }
        _ => None,
    };
    let mut crank = crank_torque(
        linkage,
        bodies,
        &CrankGrid::uniform(n),
        drive.omega_rad_s,
        spec.gravity_m_s2,
        load.as_ref().map(|(j, f)| (*j, f.as_slice())),
    );
    if drive.direction < 0 {
        // the torque about the crank angle, taken in the turning direction
        for v in [
            &mut crank.gravity_nm,
            &mut crank.inertia_nm,
            &mut crank.load_nm,
        ] {
            v.iter_mut().for_each(|t| *t = -*t);
        }
    }
    crank
}
