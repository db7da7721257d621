//! Several poses of one linkage solved in one pass: the hot path's way to keep the processor
//! busy. One pose is a chain of dependent divisions and square roots (crank, dyad, point on a
//! link, dyad), so a single pose waits on their latency; [`LANES`] independent poses solved
//! side by side fill those waits. Each lane runs exactly the scalar operations of
//! [`Program::pose`] (the same functions, in the same order), so every lane's numbers are the
//! scalar pose's bit for bit.

use super::program::{Op, turned};
use super::{MAX_JOINTS, Program};
use nalgebra::{Point2, Vector2};

/// How many poses [`Program::pose_lanes`] solves at once.
pub const LANES: usize = 8;

/// One joint (or crank direction) in each of [`LANES`] poses, as separate x and y arrays.
///
/// ```
/// use exosynth::linkage::{JointLanes, LANES};
/// let j = JointLanes::splat(nalgebra::Point2::new(1.0, 2.0));
/// assert_eq!(j.at(LANES - 1), nalgebra::Point2::new(1.0, 2.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLanes {
    /// x of each lane.
    pub x: [f64; LANES],
    /// y of each lane.
    pub y: [f64; LANES],
}

impl JointLanes {
    /// The origin in every lane.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::JointLanes::ZERO.x, [0.0; exosynth::linkage::LANES]);
    /// ```
    pub const ZERO: JointLanes = JointLanes {
        x: [0.0; LANES],
        y: [0.0; LANES],
    };

    /// The same point in every lane.
    ///
    /// ```
    /// let j = exosynth::linkage::JointLanes::splat(nalgebra::Point2::new(3.0, 4.0));
    /// assert_eq!(j.y[0], 4.0);
    /// ```
    #[inline(always)]
    pub fn splat(p: Point2<f64>) -> Self {
        JointLanes {
            x: [p.x; LANES],
            y: [p.y; LANES],
        }
    }

    /// Crank directions (or points) for a block of `used` poses: lane `l` is `at(l)`, and the
    /// spare lanes of a short block repeat the last one (solved again, never read).
    ///
    /// ```
    /// use exosynth::linkage::{JointLanes, LANES};
    /// let j = JointLanes::from_fn(2, |l| nalgebra::Vector2::new(l as f64, 0.0));
    /// assert_eq!((j.x[0], j.x[1], j.x[LANES - 1]), (0.0, 1.0, 1.0));
    /// ```
    #[inline(always)]
    pub fn from_fn(used: usize, at: impl Fn(usize) -> Vector2<f64>) -> Self {
        let mut lanes = JointLanes::ZERO;
        for l in 0..LANES {
            let v = at(l.min(used.max(1) - 1));
            lanes.x[l] = v.x;
            lanes.y[l] = v.y;
        }
        lanes
    }

    /// Lane `l` as a point.
    ///
    /// ```
    /// let mut j = exosynth::linkage::JointLanes::ZERO;
    /// j.set(1, nalgebra::Point2::new(5.0, 6.0));
    /// assert_eq!(j.at(1), nalgebra::Point2::new(5.0, 6.0));
    /// ```
    #[inline(always)]
    pub fn at(&self, l: usize) -> Point2<f64> {
        Point2::new(self.x[l], self.y[l])
    }

    /// Writes lane `l`.
    ///
    /// ```
    /// let mut j = exosynth::linkage::JointLanes::ZERO;
    /// j.set(0, nalgebra::Point2::new(-1.0, 0.5));
    /// assert_eq!((j.x[0], j.y[0]), (-1.0, 0.5));
    /// ```
    #[inline(always)]
    pub fn set(&mut self, l: usize, p: Point2<f64>) {
        self.x[l] = p.x;
        self.y[l] = p.y;
    }
}

/// One dyad's assembly margin and apex cosine in each of [`LANES`] poses (its apex is a joint
/// of the [`JointLanes`]).
///
/// ```
/// assert_eq!(exosynth::linkage::DyadLanes::ZERO.margin[0], 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DyadLanes {
    /// The margin of each lane (see [`super::DyadSolution::margin`]).
    pub margin: [f64; LANES],
    /// The apex cosine of each lane (see [`super::DyadSolution::cos_apex`]).
    pub cos_apex: [f64; LANES],
}

impl DyadLanes {
    /// Zero in every lane: a placeholder for buffers.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::DyadLanes::ZERO.cos_apex[1], 0.0);
    /// ```
    pub const ZERO: DyadLanes = DyadLanes {
        margin: [0.0; LANES],
        cos_apex: [0.0; LANES],
    };
}

/// Buffers for one [`Program::pose_lanes`] call: every joint and every dyad, [`LANES`] poses.
///
/// ```
/// let b = exosynth::linkage::PoseLanes::new();
/// assert_eq!(b.joints.len(), exosynth::linkage::MAX_JOINTS);
/// ```
#[derive(Debug, Clone)]
pub struct PoseLanes {
    /// Joints in step order.
    pub joints: [JointLanes; MAX_JOINTS],
    /// Dyads in solve order.
    pub dyads: [DyadLanes; MAX_JOINTS],
}

impl PoseLanes {
    /// Zeroed buffers.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::PoseLanes::new().dyads[0].margin[0], 0.0);
    /// ```
    pub fn new() -> Self {
        PoseLanes {
            joints: [JointLanes::ZERO; MAX_JOINTS],
            dyads: [DyadLanes::ZERO; MAX_JOINTS],
        }
    }
}

impl Default for PoseLanes {
    fn default() -> Self {
        PoseLanes::new()
    }
}

impl Program<f64> {
    /// Solves [`LANES`] poses at once, lane `l` at crank direction `(dirs.x[l], dirs.y[l])`
    /// (cos, sin): each lane equals [`Program::pose`] at that direction bit for bit. No
    /// allocation, no failure (a dyad that cannot assemble reports a negative margin).
    ///
    /// ```
    /// use exosynth::linkage::{JointLanes, PoseLanes, Program, LANES};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// let program = Program::compile(leg.steps());
    /// let mut dirs = JointLanes::ZERO;
    /// for l in 0..LANES {
    ///     let (s, c) = (l as f64).sin_cos();
    ///     dirs.set(l, nalgebra::Point2::new(c, s));
    /// }
    /// let mut out = PoseLanes::new();
    /// program.pose_lanes(&dirs, &mut out);
    /// assert_eq!(out.joints[7].at(3), leg.pose_at_angle(3.0).joints[7]);
    /// ```
    #[inline]
    pub fn pose_lanes(&self, dirs: &JointLanes, out: &mut PoseLanes) {
        let mut k = 0;
        for (j, op) in self.ops.iter().enumerate() {
            let mut at = JointLanes::ZERO;
            match *op {
                Op::Fixed(p) => at = JointLanes::splat(p),
                Op::Crank { pivot, arm } => {
                    let o = out.joints[pivot];
                    for l in 0..LANES {
                        at.set(l, turned(o.at(l), arm, (dirs.x[l], dirs.y[l])));
                    }
                }
                Op::Dyad { p, q, constants } => {
                    let (jp, jq) = (out.joints[p], out.joints[q]);
                    let mut d = DyadLanes::ZERO;
                    for l in 0..LANES {
                        let s = constants.solve(jp.at(l), jq.at(l));
                        at.set(l, s.apex);
                        d.margin[l] = s.margin;
                        d.cos_apex[l] = s.cos_apex;
                    }
                    out.dyads[k] = d;
                    k += 1;
                }
                Op::OnRigidRay {
                    origin,
                    toward,
                    arm,
                } => {
                    let (o, t) = (out.joints[origin], out.joints[toward]);
                    for l in 0..LANES {
                        let (o, t) = (o.at(l), t.at(l));
                        at.set(l, turned(o, arm, (t.x - o.x, t.y - o.y)));
                    }
                }
                Op::OnLink {
                    origin,
                    toward,
                    arm,
                } => {
                    let (o, t) = (out.joints[origin], out.joints[toward]);
                    for l in 0..LANES {
                        let (o, t) = (o.at(l), t.at(l));
                        at.set(l, super::program::on_unit_ray(o, t, arm));
                    }
                }
            }
            out.joints[j] = at;
        }
    }
}
