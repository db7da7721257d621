//! The human frame and the wearer's angles: which way the wearer walks in a problem's frame,
//! hip and knee flexion of a pose (docs/design.md §2), and the wearable bands. Every leg mechanism
//! is measured against the wearer by these functions alone, in any number type, so that the
//! search, the metrics and the refinement's derivatives share one definition.

use super::Scalar;
use super::cycle::Cycle;
use nalgebra::Point2;
use std::f64::consts::PI;

/// Which way of the problem's x axis the wearer walks.
///
/// The human target and the flexion angles live in a frame with x forward (docs/design.md §2); a
/// problem written in another frame says so, and only these conversions know about it.
///
/// ```
/// use exosynth::linkage::human::Forward;
/// use nalgebra::Point2;
/// assert_eq!(Forward::MinusX.to_human(Point2::new(3.0, -1.0)), Point2::new(-3.0, -1.0));
/// assert_eq!(Forward::PlusX.to_human(Point2::new(3.0, -1.0)), Point2::new(3.0, -1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Forward {
    /// The wearer walks towards +x.
    PlusX,
    /// The wearer walks towards -x (the seed paper's frame, see problems/paper-leg.toml).
    MinusX,
}

impl Forward {
    /// +1 for `PlusX`, -1 for `MinusX`.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::human::Forward::MinusX.sign(), -1.0);
    /// ```
    pub fn sign(self) -> f64 {
        match self {
            Forward::PlusX => 1.0,
            Forward::MinusX => -1.0,
        }
    }

    /// The problem-file spelling, `"+x"` or `"-x"`.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::human::Forward::PlusX.as_str(), "+x");
    /// ```
    pub fn as_str(self) -> &'static str {
        match self {
            Forward::PlusX => "+x",
            Forward::MinusX => "-x",
        }
    }

    /// A point of the problem's frame in the human frame (x forward, y up).
    ///
    /// ```
    /// use exosynth::linkage::human::Forward;
    /// assert_eq!(Forward::MinusX.to_human(nalgebra::Point2::new(1.0, 2.0)).x, -1.0);
    /// ```
    pub fn to_human(self, p: Point2<f64>) -> Point2<f64> {
        Point2::new(self.sign() * p.x, p.y)
    }
}

/// The wearable band of hip flexion over a whole turn, degrees (docs/design.md §4).
pub const WEARABLE_HIP_DEG: (f64, f64) = (-30.0, 90.0);
/// The wearable band of knee flexion over a whole turn, degrees (docs/design.md §4).
pub const WEARABLE_KNEE_DEG: (f64, f64) = (-5.0, 110.0);

/// Hip flexion of one pose, degrees: the femur A->F from the downward vertical, positive
/// forward (docs/design.md §2).
///
/// ```
/// use exosynth::linkage::human::{hip_flexion_deg, Forward};
/// use nalgebra::Point2;
/// let f = Point2::new(100.0, -100.0); // 45 deg ahead of the hip when +x is forward
/// assert!((hip_flexion_deg(Point2::origin(), f, Forward::PlusX) - 45.0).abs() < 1e-12);
/// assert!((hip_flexion_deg(Point2::origin(), f, Forward::MinusX) + 45.0).abs() < 1e-12);
/// ```
pub fn hip_flexion_deg(hip: Point2<f64>, knee: Point2<f64>, forward: Forward) -> f64 {
    hip_flexion(hip, knee, forward.sign())
}

/// Degrees in a radian, as `f64::to_degrees` multiplies by it.
const TO_DEG: f64 = 180.0 / PI;

/// The angle of the segment `hip -> knee` from the downward vertical, radians, positive
/// forward (see [`hip_flexion_deg`]).
fn thigh_angle<S: Scalar>(hip: Point2<S>, knee: Point2<S>, forward: f64) -> S {
    ((knee.x - hip.x) * forward).atan2(-(knee.y - hip.y))
}

/// A monotone stand-in for `y.atan2(x)` on (-pi, pi], in (-2, 2] (the "diamond angle"): it
/// orders angles as atan2 does, with one division and no transcendental function, so a search
/// can find the extreme of an angle over many poses and take atan2 at that pose alone. (Only
/// `y = -0.0` with `x < 0` sorts at +pi where atan2 says -pi.)
///
/// ```
/// use exosynth::linkage::human::pseudo_angle;
/// let angles: Vec<f64> = (0..720).map(|i| -3.14 + i as f64 * 0.00872).collect();
/// for w in angles.windows(2) {
///     let (a, b) = (pseudo_angle(w[0].sin(), w[0].cos()), pseudo_angle(w[1].sin(), w[1].cos()));
///     assert!(a < b, "{} {}", w[0], w[1]);
/// }
/// assert_eq!(pseudo_angle(0.0, -1.0), 2.0);
/// assert_eq!(pseudo_angle(1.0, 0.0), 1.0);
/// ```
#[inline(always)]
pub fn pseudo_angle(y: f64, x: f64) -> f64 {
    let r = y / (x.abs() + y.abs());
    if x >= 0.0 {
        r
    } else if y >= 0.0 {
        2.0 - r
    } else {
        -2.0 - r
    }
}

/// Hip flexion in degrees, in any number type ([`hip_flexion_deg`]; `forward` +1 or -1).
fn hip_flexion<S: Scalar>(hip: Point2<S>, knee: Point2<S>, forward: f64) -> S {
    thigh_angle(hip, knee, forward) * TO_DEG
}

/// Hip and knee flexion of a pose in degrees, in any number type (`forward` +1 or -1): the
/// one definition the search, the metrics and the refinement's derivatives share.
///
/// ```
/// use exosynth::linkage::human::{flexion_deg, hip_flexion_deg, knee_flexion_deg, Forward};
/// use nalgebra::Point2;
/// let (a, f, m) = (Point2::origin(), Point2::new(50.0, -440.0), Point2::new(-90.0, -850.0));
/// let (h, k) = flexion_deg(a, f, m, -1.0);
/// assert_eq!(h, hip_flexion_deg(a, f, Forward::MinusX));
/// assert_eq!(k, knee_flexion_deg(a, f, m, Forward::MinusX));
/// ```
pub fn flexion_deg<S: Scalar>(
    hip: Point2<S>,
    knee: Point2<S>,
    ankle: Point2<S>,
    forward: f64,
) -> (S, S) {
    let h = thigh_angle(hip, knee, forward);
    let t = thigh_angle(knee, ankle, forward);
    (h * TO_DEG, (h - t).wrap_pi() * TO_DEG)
}

/// Knee flexion of one pose, degrees: the tibia F->M relative to the femur A->F, positive
/// when the shank swings back (docs/design.md §2), wrapped to (-180, 180].
///
/// ```
/// use exosynth::linkage::human::{knee_flexion_deg, Forward};
/// use nalgebra::Point2;
/// let (a, f) = (Point2::origin(), Point2::new(0.0, -450.0));
/// let m = Point2::new(-440.0 * 0.5, -450.0 - 440.0 * 0.75f64.sqrt()); // shank 30 deg back
/// assert!((knee_flexion_deg(a, f, m, Forward::PlusX) - 30.0).abs() < 1e-9);
/// ```
pub fn knee_flexion_deg(
    hip: Point2<f64>,
    knee: Point2<f64>,
    ankle: Point2<f64>,
    forward: Forward,
) -> f64 {
    flexion_deg(hip, knee, ankle, forward.sign()).1
}

/// Unwraps a sequence of angles (radians) into a continuous curve in degrees, starting in
/// (-180, 180].
///
/// ```
/// use exosynth::linkage::human::unwrap_deg;
/// let a = [3.1, -3.1, -3.0]; // crosses the seam at 180 deg
/// let u = unwrap_deg(a.iter().copied());
/// assert!(u[1] > 180.0 && u[2] > u[1]);
/// ```
pub fn unwrap_deg(angles_rad: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    let mut prev: Option<f64> = None;
    for a in angles_rad {
        let v = match prev {
            None => a.wrap_pi(),
            Some(p) => p + (a - p).wrap_pi(),
        };
        out.push(v);
        prev = Some(v);
    }
    out.into_iter().map(f64::to_degrees).collect()
}

/// Hip and knee flexion over a simulated cycle of any leg mechanism, degrees, the knee's
/// unwrapped into one continuous curve: the sampled curves the whole-turn extremes start from.
///
/// ```
/// use exosynth::linkage::{human::flexion_curves, CrankGrid};
/// let d = exosynth::problem::paper_leg();
/// let cycle = d.linkage().unwrap().simulate(&CrankGrid::uniform(36));
/// let (hip, knee) = flexion_curves(&cycle, d.topology.aligned().unwrap(), d.forward);
/// assert_eq!(hip.len(), 36);
/// assert!(knee.iter().all(|k| *k > 0.0)); // the paper's knee always flexes
/// ```
pub fn flexion_curves(cycle: &Cycle, at: super::Aligned, forward: Forward) -> (Vec<f64>, Vec<f64>) {
    let n = cycle.len();
    let hip = (0..n)
        .map(|i| hip_flexion_deg(cycle.joint(i, at.hip), cycle.joint(i, at.knee), forward))
        .collect();
    let knee = unwrap_deg((0..n).map(|i| {
        knee_flexion_deg(
            cycle.joint(i, at.hip),
            cycle.joint(i, at.knee),
            cycle.joint(i, at.ankle),
            forward,
        )
        .to_radians()
    }));
    (hip, knee)
}

/// Smallest and largest value of a curve.
///
/// ```
/// assert_eq!(exosynth::linkage::human::extent(&[2.0, -1.0, 5.0]), (-1.0, 5.0));
/// ```
pub fn extent(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}
