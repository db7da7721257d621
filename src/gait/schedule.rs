//! The crank's schedule over the gait cycle: a drive with an encoder can follow any monotone
//! crank angle, so the crank need not turn at constant speed. At gait phase `p` (a fraction of
//! the cycle) the crank has turned the fraction
//!
//! `u(p) = p + f(p)`,  `f(p) = sum_k a_k cos(2 pi k p) + b_k sin(2 pi k p)`,  k = 1..K,
//!
//! of its turn from its offset (the crank angle is `offset + direction * 2 pi * u(p)`). `f` is
//! periodic, so a cycle is still one turn; a constant term would only move the offset, so there
//! is none. The speed ratio (local crank speed over mean) is `u'(p) = 1 + f'(p)`; kept within
//! `[lo, hi]` with `lo > 0`, the crank never stops or turns back. `K = 0` is constant speed.

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Phases at which the speed ratio's bounds are imposed and checked (the schedules this tool
/// fits have at most a few dozen terms, so 256 samples resolve every oscillation).
pub const SPEED_SAMPLES: usize = 256;

/// The default speed ratio range: the crank's speed within half and one and a half times its
/// mean. A geared DC drive with an encoder follows that at gait frequencies (about 1 Hz) with
/// its speed loop's bandwidth to spare; the peak speed a motor must reach is 1.5 times the
/// constant-speed drive's.
pub const DEFAULT_SPEED_RATIO: (f64, f64) = (0.5, 1.5);

/// A crank schedule: `cos[k-1]` and `sin[k-1]` are `a_k` and `b_k` (fractions of a turn).
/// Empty is constant speed.
///
/// ```
/// use exosynth::gait::CrankSchedule;
/// let s = CrankSchedule { cos: vec![0.0], sin: vec![0.05] };
/// assert_eq!(CrankSchedule::constant().crank_fraction(0.3), 0.3);
/// // the speed ratio is the derivative of the crank fraction
/// let h = 1e-6;
/// let slope = (s.crank_fraction(0.3 + h) - s.crank_fraction(0.3 - h)) / (2.0 * h);
/// assert!((slope - s.speed_ratio(0.3)).abs() < 1e-8);
/// // a cycle is still one turn
/// assert!((s.crank_fraction(1.2) - s.crank_fraction(0.2) - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrankSchedule {
    /// Cosine coefficients `a_1..a_K`, fractions of a turn.
    pub cos: Vec<f64>,
    /// Sine coefficients `b_1..b_K`, fractions of a turn.
    pub sin: Vec<f64>,
}

impl CrankSchedule {
    /// Constant crank speed.
    ///
    /// ```
    /// assert_eq!(exosynth::gait::CrankSchedule::constant().terms(), 0);
    /// ```
    pub fn constant() -> Self {
        CrankSchedule::default()
    }

    /// `terms` harmonics, all zero: constant speed with the room to change it.
    ///
    /// ```
    /// let s = exosynth::gait::CrankSchedule::zeros(3);
    /// assert_eq!((s.terms(), s.speed_ratio(0.4)), (3, 1.0));
    /// ```
    pub fn zeros(terms: usize) -> Self {
        CrankSchedule {
            cos: vec![0.0; terms],
            sin: vec![0.0; terms],
        }
    }

    /// The number of harmonics, K.
    ///
    /// ```
    /// assert_eq!(exosynth::gait::CrankSchedule::zeros(2).terms(), 2);
    /// ```
    pub fn terms(&self) -> usize {
        self.cos.len().min(self.sin.len())
    }

    /// Whether the crank turns at constant speed (no terms, or every coefficient zero).
    ///
    /// ```
    /// use exosynth::gait::CrankSchedule;
    /// assert!(CrankSchedule::zeros(4).is_constant());
    /// assert!(!CrankSchedule { cos: vec![0.01], sin: vec![0.0] }.is_constant());
    /// ```
    pub fn is_constant(&self) -> bool {
        self.cos.iter().chain(&self.sin).all(|&c| c == 0.0)
    }

    /// The basis functions of the given harmonics at phase `p`: the derivative of the crank
    /// fraction by each coefficient (the cosines of each harmonic, then the sines), and of the
    /// speed ratio by each.
    ///
    /// ```
    /// let (u, s) = exosynth::gait::CrankSchedule::basis_of(&[1], 0.25);
    /// assert!(u[0].abs() < 1e-15 && (u[1] - 1.0).abs() < 1e-15); // cos, sin of pi/2
    /// assert!((s[0] + std::f64::consts::TAU).abs() < 1e-12 && s[1].abs() < 1e-12);
    /// let (u, _) = exosynth::gait::CrankSchedule::basis_of(&[2], 0.125);
    /// assert!(u[0].abs() < 1e-15 && (u[1] - 1.0).abs() < 1e-15);
    /// ```
    pub fn basis_of(harmonics: &[usize], p: f64) -> (Vec<f64>, Vec<f64>) {
        let n = harmonics.len();
        let (mut u, mut s) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
        for (j, &k) in harmonics.iter().enumerate() {
            let w = TAU * k as f64;
            let (sn, cs) = (w * p).sin_cos();
            u[j] = cs;
            u[n + j] = sn;
            s[j] = -w * sn;
            s[n + j] = w * cs;
        }
        (u, s)
    }

    /// The schedule whose harmonics `harmonics` have the coefficients `c` (their cosines, then
    /// their sines), every other harmonic zero.
    ///
    /// ```
    /// let s = exosynth::gait::CrankSchedule::of_harmonics(&[2, 4], &[0.1, 0.2, 0.3, 0.4]);
    /// assert_eq!((s.cos, s.sin), (vec![0.0, 0.1, 0.0, 0.2], vec![0.0, 0.3, 0.0, 0.4]));
    /// ```
    pub fn of_harmonics(harmonics: &[usize], c: &[f64]) -> Self {
        let n = harmonics.len();
        let top = harmonics.iter().copied().max().unwrap_or(0);
        let mut s = CrankSchedule::zeros(top);
        for (j, &k) in harmonics.iter().enumerate() {
            s.cos[k - 1] = c[j];
            s.sin[k - 1] = c[n + j];
        }
        s
    }

    /// Whether one shaft can drive both legs on this schedule, the cranks half a turn apart:
    /// the other leg's crank is then at `u(p) + 1/2` when its own gait phase is `p + 1/2`,
    /// which is its schedule `u(p + 1/2)` only if `f(p + 1/2) = f(p)`, that is, every odd
    /// harmonic zero.
    ///
    /// ```
    /// use exosynth::gait::CrankSchedule;
    /// assert!(CrankSchedule { cos: vec![0.0, 0.02], sin: vec![0.0, 0.01] }.shaft_compatible());
    /// assert!(!CrankSchedule { cos: vec![0.01], sin: vec![0.0] }.shaft_compatible());
    /// ```
    pub fn shaft_compatible(&self) -> bool {
        (0..self.terms())
            .step_by(2)
            .all(|i| self.cos[i] == 0.0 && self.sin[i] == 0.0)
    }

    /// The fraction of its turn the crank has made at gait phase `p`: `p + f(p)`. Exactly `p`
    /// at constant speed, so a schedule of no terms changes no result by a bit.
    pub fn crank_fraction(&self, p: f64) -> f64 {
        if self.terms() == 0 {
            return p;
        }
        p + self.sum(p, |k, w, p| {
            let (s, c) = (w * p).sin_cos();
            self.cos[k] * c + self.sin[k] * s
        })
    }

    /// The speed ratio at gait phase `p`: the crank's speed over its mean speed, `1 + f'(p)`.
    pub fn speed_ratio(&self, p: f64) -> f64 {
        1.0 + self.sum(p, |k, w, p| {
            let (s, c) = (w * p).sin_cos();
            w * (self.sin[k] * c - self.cos[k] * s)
        })
    }

    /// The crank's angular acceleration over the mean speed squared at `p`, per radian:
    /// `f''(p) / (2 pi)`, so that `alpha = omega_mean^2 * this` (omega_mean in rad/s).
    ///
    /// ```
    /// use exosynth::gait::CrankSchedule;
    /// let s = CrankSchedule { cos: vec![0.01, 0.0], sin: vec![0.02, -0.01] };
    /// let h = 1e-5;
    /// let ds = (s.speed_ratio(0.37 + h) - s.speed_ratio(0.37 - h)) / (2.0 * h);
    /// assert!((s.acceleration_ratio(0.37) - ds / std::f64::consts::TAU).abs() < 1e-7);
    /// ```
    pub fn acceleration_ratio(&self, p: f64) -> f64 {
        self.sum(p, |k, w, p| {
            let (s, c) = (w * p).sin_cos();
            -w * w * (self.cos[k] * c + self.sin[k] * s)
        }) / TAU
    }

    /// The smallest and largest speed ratio over [`SPEED_SAMPLES`] phases of the cycle.
    ///
    /// ```
    /// let s = exosynth::gait::CrankSchedule { cos: vec![0.0], sin: vec![0.05] };
    /// let (lo, hi) = s.speed_ratio_range();
    /// let amp = std::f64::consts::TAU * 0.05;
    /// assert!((lo - (1.0 - amp)).abs() < 1e-12 && (hi - (1.0 + amp)).abs() < 1e-12);
    /// ```
    pub fn speed_ratio_range(&self) -> (f64, f64) {
        (0..SPEED_SAMPLES)
            .map(|i| self.speed_ratio(i as f64 / SPEED_SAMPLES as f64))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// The gait phase at which the crank has made the fraction `u` of its turn (the inverse of
    /// [`CrankSchedule::crank_fraction`], for a schedule that keeps its speed ratio positive), by
    /// Newton's method from `u` safeguarded by bisection.
    ///
    /// ```
    /// let s = exosynth::gait::CrankSchedule { cos: vec![0.03], sin: vec![-0.04] };
    /// let p = s.phase_at(0.61);
    /// assert!((s.crank_fraction(p) - 0.61).abs() < 1e-12);
    /// ```
    pub fn phase_at(&self, u: f64) -> f64 {
        if self.terms() == 0 {
            return u;
        }
        // f is bounded by the sum of its amplitudes, so the root lies within that of u
        let bound: f64 = (0..self.terms())
            .map(|k| self.cos[k].hypot(self.sin[k]))
            .sum();
        let (mut lo, mut hi) = (u - bound - 1e-12, u + bound + 1e-12);
        let mut p = u;
        for _ in 0..100 {
            let g = self.crank_fraction(p) - u;
            if g.abs() < 1e-14 {
                break;
            }
            if g > 0.0 {
                hi = p;
            } else {
                lo = p;
            }
            let step = p - g / self.speed_ratio(p);
            p = if step > lo && step < hi {
                step
            } else {
                0.5 * (lo + hi)
            };
        }
        p
    }

    /// `sum_k term(k, 2 pi (k+1), p)` over the harmonics.
    fn sum(&self, p: f64, term: impl Fn(usize, f64, f64) -> f64) -> f64 {
        (0..self.terms())
            .map(|k| term(k, TAU * (k + 1) as f64, p))
            .sum()
    }
}

/// What drives the cranks, which decides the harmonics a schedule may have.
///
/// ```
/// use exosynth::gait::ScheduleDrive;
/// assert_eq!(ScheduleDrive::Shaft.harmonics(2), vec![2, 4]);
/// assert_eq!(ScheduleDrive::PerLeg.harmonics(3), vec![1, 2, 3]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScheduleDrive {
    /// One motor turns both cranks half a turn apart through a shaft (the paper's drive):
    /// even harmonics only, so the other leg follows the same schedule half a cycle later
    /// ([`CrankSchedule::shaft_compatible`]).
    #[default]
    Shaft,
    /// A motor per leg: every harmonic.
    PerLeg,
}

impl ScheduleDrive {
    /// The harmonics of a schedule of `terms` terms: 2, 4, .., 2K on a shaft, 1..K per leg.
    pub fn harmonics(self, terms: usize) -> Vec<usize> {
        match self {
            ScheduleDrive::Shaft => (1..=terms).map(|k| 2 * k).collect(),
            ScheduleDrive::PerLeg => (1..=terms).collect(),
        }
    }

    /// As a file writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            ScheduleDrive::Shaft => "shaft",
            ScheduleDrive::PerLeg => "per-leg",
        }
    }
}

/// What a problem asks of the crank's schedule: `[schedule] terms = K` harmonics (0, the
/// default, is constant speed), `drive` (which harmonics) and `[constraints] speed_ratio =
/// [lo, hi]`.
///
/// ```
/// let s = exosynth::gait::CrankScheduleSpec::default();
/// assert_eq!((s.terms, s.speed_ratio), (0, exosynth::gait::schedule::DEFAULT_SPEED_RATIO));
/// assert!(!s.is_scheduled());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrankScheduleSpec {
    /// Terms (harmonics) of the crank's correction.
    pub terms: usize,
    /// The speed ratio's range.
    pub speed_ratio: (f64, f64),
    /// What drives the cranks.
    pub drive: ScheduleDrive,
}

impl Default for CrankScheduleSpec {
    fn default() -> Self {
        CrankScheduleSpec {
            terms: 0,
            speed_ratio: DEFAULT_SPEED_RATIO,
            drive: ScheduleDrive::Shaft,
        }
    }
}

/// The most harmonics a crank schedule may have.
pub const MAX_TERMS: usize = 16;

impl CrankScheduleSpec {
    /// A whole number of harmonics from 0 (constant speed) to [`MAX_TERMS`], or why not.
    ///
    /// ```
    /// use exosynth::gait::CrankScheduleSpec;
    /// assert_eq!(CrankScheduleSpec::terms_from(4), Ok(4));
    /// assert!(CrankScheduleSpec::terms_from(-1).unwrap_err().contains("whole number"));
    /// ```
    pub fn terms_from(terms: i64) -> Result<usize, String> {
        match usize::try_from(terms) {
            Ok(k) if k <= MAX_TERMS => Ok(k),
            _ => Err(format!(
                "a whole number of harmonics from 0 (constant speed) to {MAX_TERMS}, got {terms}"
            )),
        }
    }

    /// A speed ratio range `0 < lo <= 1 <= hi`, or why not: a crank that stops or turns back,
    /// or can never run at its mean speed, has no schedule.
    ///
    /// ```
    /// use exosynth::gait::CrankScheduleSpec;
    /// assert!(CrankScheduleSpec::check_speed_ratio(0.5, 1.5).is_ok());
    /// assert!(CrankScheduleSpec::check_speed_ratio(1.1, 1.5).unwrap_err().contains("excludes 1"));
    /// assert!(CrankScheduleSpec::check_speed_ratio(0.0, 1.5).unwrap_err().contains("> 0"));
    /// ```
    pub fn check_speed_ratio(lo: f64, hi: f64) -> Result<(), String> {
        if !(lo.is_finite() && hi.is_finite()) || lo > hi {
            Err(format!(
                "expected two finite numbers lo <= hi, got [{lo}, {hi}]"
            ))
        } else if lo <= 0.0 {
            Err(format!(
                "lo must be > 0 (at {lo} the crank would stop or turn back)"
            ))
        } else if !(lo..=hi).contains(&1.0) {
            Err(format!(
                "[{lo}, {hi}] excludes 1: the crank's mean speed ratio is 1 by definition"
            ))
        } else {
            Ok(())
        }
    }

    /// Whether the crank is given any freedom.
    pub fn is_scheduled(&self) -> bool {
        self.terms > 0
    }

    /// The harmonics the schedule is fitted with.
    ///
    /// ```
    /// let s = exosynth::gait::CrankScheduleSpec { terms: 2, ..Default::default() };
    /// assert_eq!(s.harmonics(), vec![2, 4]); // a shaft drives both legs
    /// ```
    pub fn harmonics(&self) -> Vec<usize> {
        self.drive.harmonics(self.terms)
    }

    /// The bound on each coefficient of harmonic `k` (1-based) that the speed ratio's range
    /// implies: `|a_k|, |b_k| <= 2 d / (2 pi k)`, with `d` the range's larger excursion from 1
    /// (a Fourier coefficient of `f'` is at most twice its largest value).
    ///
    /// ```
    /// let s = exosynth::gait::CrankScheduleSpec { terms: 2, speed_ratio: (0.5, 1.5), ..Default::default() };
    /// assert!((s.coefficient_bound(1) - 1.0 / std::f64::consts::TAU).abs() < 1e-15);
    /// ```
    pub fn coefficient_bound(&self, k: usize) -> f64 {
        let d = (1.0 - self.speed_ratio.0).max(self.speed_ratio.1 - 1.0);
        2.0 * d / (TAU * k.max(1) as f64)
    }

    /// How far `schedule`'s speed ratio leaves the range, over [`SPEED_SAMPLES`] phases (0
    /// within it).
    ///
    /// ```
    /// use exosynth::gait::{CrankSchedule, CrankScheduleSpec};
    /// let spec = CrankScheduleSpec { terms: 1, speed_ratio: (0.9, 1.1), ..Default::default() };
    /// let s = CrankSchedule { cos: vec![0.0], sin: vec![0.2 / std::f64::consts::TAU] }; // 0.8 to 1.2
    /// assert!((spec.speed_excess(&s) - 0.2).abs() < 1e-12);
    /// ```
    pub fn speed_excess(&self, schedule: &CrankSchedule) -> f64 {
        if schedule.terms() == 0 {
            return 0.0;
        }
        let (lo, hi) = schedule.speed_ratio_range();
        (self.speed_ratio.0 - lo).max(0.0) + (hi - self.speed_ratio.1).max(0.0)
    }
}
