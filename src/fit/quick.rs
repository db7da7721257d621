//! The optimiser's inner-loop objective: path RMS and constraint shortfall of one design at one
//! timing, from the gait samples' poses alone. No allocation, no phase search (the offset is a
//! variable of the search), no refinement between samples: for a uniformly sampled table the
//! samples are a uniform grid over the crank turn, and the final ranking re-checks every kept
//! design with the full metrics of [`crate::fit::evaluate`].

use super::phase::crank_dir;
use super::{ConstraintValues, Constraints, phase_units};
use crate::gait::Target;
use crate::linkage::human::{Forward, hip_flexion_deg, knee_flexion_deg, pseudo_angle};
use crate::linkage::{
    Aligned, DyadSolution, JointLanes, LANES, Linkage, PoseLanes, counted_cos, counted_margin,
};
use nalgebra::{Point2, Vector2};
use std::cell::RefCell;

/// Pseudo-angles beyond this (within about 0.6 deg of +-180 deg) take the exact flexion: near
/// the cut, the pseudo-angle and the difference of two atan2 may round to opposite sides.
const NEAR_CUT: f64 = 1.99;
/// Pseudo-angles closer than this are a near-tie, settled by the exact flexion (rounding
/// errors are some 1e-15; this is far above them and far below any real difference).
const NEAR_TIE: f64 = 1e-9;

/// The running minimum (or maximum) of a flexion over the samples, kept by pseudo-angle: the
/// pose that holds it, its exact value once computed, and the exact extreme of the poses
/// near +-180 deg, which are compared exactly.
struct Extreme {
    /// -1 for a minimum, +1 for a maximum.
    sign: f64,
    /// The held pose's pseudo-angle, times `sign` (so that larger is better).
    key: f64,
    pose: Option<[Point2<f64>; 3]>,
    /// The held pose's exact value, if computed (NaN if not).
    exact: f64,
    /// The best exact value among poses near the cut, times `sign`.
    cut: f64,
}

impl Extreme {
    fn low() -> Self {
        Extreme {
            sign: -1.0,
            key: f64::NEG_INFINITY,
            pose: None,
            exact: f64::NAN,
            cut: f64::NEG_INFINITY,
        }
    }

    fn high() -> Self {
        Extreme {
            sign: 1.0,
            ..Extreme::low()
        }
    }

    /// Offers a pose with pseudo-angle `p`; `exact` gives a pose's flexion, deg.
    #[inline(always)]
    fn offer(
        &mut self,
        p: f64,
        pose: &[Point2<f64>; 3],
        exact: &impl Fn(&[Point2<f64>; 3]) -> f64,
    ) {
        if p.is_nan() || p.abs() > NEAR_CUT {
            // near the cut, or 0/0: exactly
            self.cut = self.cut.max(self.sign * exact(pose));
            return;
        }
        let key = self.sign * p;
        if key > self.key + NEAR_TIE {
            *self = Extreme {
                key,
                pose: Some(*pose),
                exact: f64::NAN,
                ..*self
            };
        } else if key >= self.key - NEAR_TIE {
            // a near-tie: settled by the exact values
            let held = match self.pose {
                Some(q) if self.exact.is_nan() => exact(&q),
                _ => self.exact,
            };
            let v = exact(pose);
            if self.sign * v > self.sign * held {
                *self = Extreme {
                    key,
                    pose: Some(*pose),
                    exact: v,
                    ..*self
                };
            } else {
                self.exact = held;
            }
        }
    }

    /// The extreme's exact value (+-infinity where no pose counted, as f64::min gives).
    fn value(&self, exact: &impl Fn(&[Point2<f64>; 3]) -> f64) -> f64 {
        let held = match self.pose {
            Some(q) if self.exact.is_nan() => self.sign * exact(&q),
            Some(_) => self.sign * self.exact,
            None => f64::NEG_INFINITY,
        };
        self.sign * held.max(self.cut)
    }
}

thread_local! {
    /// Each thread's pose buffers for the quick score (scratch only: every entry read is
    /// written first by the same call).
    static POSES: RefCell<PoseLanes> = RefCell::new(PoseLanes::new());
}

/// A design's quick score.
///
/// ```
/// let s = exosynth::fit::QuickScore { path_rms_mm: 40.0, violation: 0.0 };
/// assert!(s.feasible());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuickScore {
    /// RMS distance of M from the ankle over the samples, mm.
    pub path_rms_mm: f64,
    /// Total constraint shortfall, deg + mm (0 when feasible).
    pub violation: f64,
}

impl QuickScore {
    /// True when every constraint holds at the samples.
    ///
    /// ```
    /// assert!(!exosynth::fit::QuickScore { path_rms_mm: 1.0, violation: 0.1 }.feasible());
    /// ```
    pub fn feasible(&self) -> bool {
        self.violation <= 0.0
    }

    /// Its rank by the feasibility rules ([`super::Rank`]).
    ///
    /// ```
    /// use exosynth::fit::QuickScore;
    /// let good = QuickScore { path_rms_mm: 500.0, violation: 0.0 };
    /// let bad = QuickScore { path_rms_mm: 10.0, violation: 0.01 };
    /// assert!(good.rank() < bad.rank());
    /// ```
    pub fn rank(&self) -> super::Rank {
        super::Rank::new(self.path_rms_mm, self.violation)
    }
}

/// The target's samples prepared for quick scoring.
///
/// ```
/// use exosynth::fit::{QuickFit, Constraints};
/// use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
/// let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// let t = Target::new(Patient::new("p", None, Some(450.0), Some(440.0)).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let q = QuickFit::new(&t, Constraints::default());
/// let d = exosynth::problem::paper_leg();
/// let m = exosynth::fit::evaluate(&d, &t).unwrap().metrics;
/// let at = d.topology.aligned().unwrap();
/// let s = q.score_aligned(&d.linkage().unwrap(), at, d.forward, m.phase_offset_deg.to_radians(), m.direction);
/// assert!((s.path_rms_mm - m.path_rms_mm).abs() < 1e-9); // same timing, same samples
/// ```
#[derive(Debug, Clone)]
pub struct QuickFit {
    units: Vec<Vector2<f64>>,
    ankle: Vec<Point2<f64>>,
    hip_rom: f64,
    knee_rom: f64,
    constraints: Constraints,
}

impl QuickFit {
    /// Prepares `target` for scoring under `constraints`.
    ///
    /// ```
    /// # use exosynth::fit::{QuickFit, Constraints};
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let q = QuickFit::new(&t, Constraints::default());
    /// assert_eq!(q.samples(), 50);
    /// ```
    pub fn new(target: &Target, constraints: Constraints) -> Self {
        QuickFit {
            units: phase_units(&target.timing),
            ankle: target.ankle.clone(),
            hip_rom: target.hip_rom_deg(),
            knee_rom: target.knee_rom_deg(),
            constraints,
        }
    }

    /// Number of gait samples.
    ///
    /// ```
    /// # use exosynth::fit::{QuickFit, Constraints};
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// assert_eq!(QuickFit::new(&t, Constraints::default()).samples(), t.len());
    /// ```
    pub fn samples(&self) -> usize {
        self.units.len()
    }

    /// The score of a leg mechanism at one timing: `at` names its hip, knee and ankle and the
    /// dyads the knee band bounds; the crank runs `direction` against gait phase from
    /// `offset_rad`.
    ///
    /// ```
    /// # use exosynth::fit::{QuickFit, Constraints};
    /// # use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let t = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let q = QuickFit::new(&t, Constraints::default());
    /// let d = exosynth::problem::paper_leg();
    /// let s = q.score_aligned(&d.linkage().unwrap(), d.topology.aligned().unwrap(), d.forward, 1.0, 1);
    /// assert!(!s.feasible()); // the paper's design misses the ranges by far
    /// ```
    #[inline]
    pub fn score_aligned(
        &self,
        linkage: &Linkage,
        at: Aligned,
        forward: Forward,
        offset_rad: f64,
        direction: i8,
    ) -> QuickScore {
        // The pose buffers (8 lanes x 32 joints) are the thread's own and reused: zeroing
        // 8 KB per design cost as much as the four-bar leg's poses.
        POSES.with_borrow_mut(|poses| {
            self.score_with(linkage, at, forward, offset_rad, direction, poses)
        })
    }

    /// [`QuickFit::score_aligned`] into given pose buffers.
    #[inline(always)]
    fn score_with(
        &self,
        linkage: &Linkage,
        at: Aligned,
        forward: Forward,
        offset_rad: f64,
        direction: i8,
        poses: &mut PoseLanes,
    ) -> QuickScore {
        let (so, co) = offset_rad.sin_cos();
        let d = f64::from(direction);
        let n_dyads = linkage.dyad_apexes().len();
        let mut sum2: f64 = 0.0;
        // The flexion extremes are found by a monotone pseudo-angle (no atan2 per sample); the
        // exact flexion is computed at the extreme poses, at near-ties and near +-180 deg only,
        // so the values are the ones atan2 at every sample gives (a test checks it bit for bit).
        let fwd = forward.sign();
        let (mut hip_lo, mut hip_hi) = (Extreme::low(), Extreme::high());
        let (mut knee_lo, mut knee_hi) = (Extreme::low(), Extreme::high());
        let hip_of = |p: &[Point2<f64>; 3]| hip_flexion_deg(p[0], p[1], forward);
        let knee_of = |p: &[Point2<f64>; 3]| knee_flexion_deg(p[0], p[1], p[2], forward);
        let mut margin = f64::INFINITY;
        let mut max_cos: f64 = 0.0;
        // LANES samples are posed at once (a short last block repeats its last sample in the
        // spare lanes, which are not read); each sample is then taken in order, as one at a
        // time would, so every sum and extreme is the same bit for bit.
        let n = self.units.len();
        for first in (0..n).step_by(LANES) {
            let used = (n - first).min(LANES);
            let dirs = JointLanes::from_fn(used, |l| crank_dir(self.units[first + l], so, co, d));
            linkage.pose_lanes(&dirs, poses);
            for l in 0..used {
                let (h, k, m) = (
                    poses.joints[at.hip].at(l),
                    poses.joints[at.knee].at(l),
                    poses.joints[at.ankle].at(l),
                );
                let mh = forward.to_human(m);
                sum2 += (mh - self.ankle[first + l]).norm_squared();
                // thigh and shank as atan2's (x, y) arguments of flexion_deg
                let (tx, ty) = (-(k.y - h.y), (k.x - h.x) * fwd);
                let (sx, sy) = (-(m.y - k.y), (m.x - k.x) * fwd);
                let pose = [h, k, m];
                let hip = pseudo_angle(ty, tx);
                hip_lo.offer(hip, &pose, &hip_of);
                hip_hi.offer(hip, &pose, &hip_of);
                // the knee is the thigh's angle less the shank's: the angle of thigh * conj(shank)
                let knee = pseudo_angle(ty * sx - tx * sy, tx * sx + ty * sy);
                knee_lo.offer(knee, &pose, &knee_of);
                knee_hi.offer(knee, &pose, &knee_of);
                let dyads = &poses.dyads[..n_dyads];
                if at.knee_band == 0 {
                    for s in dyads {
                        margin = margin.min(s.margin[l]);
                        max_cos = max_cos.max(s.cos_apex[l].abs());
                    }
                } else {
                    for (k, s) in dyads.iter().enumerate() {
                        let s = DyadSolution {
                            apex: Point2::origin(),
                            margin: s.margin[l],
                            cos_apex: s.cos_apex[l],
                        };
                        margin = margin.min(counted_margin(&s, k, at.knee_band));
                        max_cos = max_cos.max(counted_cos(&s, k, at.knee_band));
                    }
                }
            }
        }
        let (hip_lo, hip_hi) = (hip_lo.value(&hip_of), hip_hi.value(&hip_of));
        let (knee_lo, knee_hi) = (knee_lo.value(&knee_of), knee_hi.value(&knee_of));
        let values = ConstraintValues {
            hip_rom_error_deg: (hip_hi - hip_lo) - self.hip_rom,
            knee_rom_error_deg: (knee_hi - knee_lo) - self.knee_rom,
            min_transmission_deg: max_cos.min(1.0).acos().to_degrees(),
            assembly_margin_mm: margin,
            hip_flexion_deg: (hip_lo, hip_hi),
            knee_flexion_deg: (knee_lo, knee_hi),
        };
        let rms = (sum2 / self.units.len().max(1) as f64).sqrt();
        QuickScore {
            path_rms_mm: if rms.is_finite() { rms } else { 1e6 },
            violation: self.constraints.violation(&values),
        }
    }
}
