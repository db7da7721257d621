//! A linkage's steps compiled for solving: the one interpreter, generic over the number type,
//! that the search runs in `f64` and the refinement in dual numbers. Each step's trigonometry
//! is done once at compile time; solving a pose is then a few multiplications per joint, two
//! square roots and a division per dyad, and no allocation.

use super::{DyadConstants, DyadSolution, JointId, Scalar, Step};
use nalgebra::{Point2, Vector2};

/// A step with its trigonometry done once, for the hot path.
#[derive(Debug, Clone, Copy)]
pub(super) enum Op<S: Scalar> {
    Fixed(Point2<S>),
    Crank {
        pivot: JointId,
        // length * (cos, sin)(phase): the crank vector at crank angle zero.
        arm: (S, S),
    },
    Dyad {
        p: JointId,
        q: JointId,
        constants: DyadConstants<S>,
    },
    /// A point on a link whose reference ray has a length fixed by the description (a dyad
    /// link, the crank, or two fixed joints): no normalisation at run time.
    OnRigidRay {
        origin: JointId,
        toward: JointId,
        // distance / |ray| * (cos, sin)(angle), applied to the ray origin -> toward itself.
        arm: (S, S),
    },
    /// A point on a link whose reference ray has no fixed length known here.
    OnLink {
        origin: JointId,
        toward: JointId,
        // distance * (cos, sin)(angle), applied to the unit ray origin -> toward.
        arm: (S, S),
    },
}

/// The distance between two joints where the description fixes it: the two ends of a crank
/// or a dyad link, an on-link point and its origin, or two fixed joints.
fn fixed_distance<S: Scalar>(steps: &[Step<S>], a: JointId, b: JointId) -> Option<S> {
    let known = |j: JointId, other: JointId| match steps[j] {
        Step::Crank { pivot, length, .. } if pivot == other => Some(length),
        Step::Dyad { p, r_p, .. } if p == other => Some(r_p),
        Step::Dyad { q, r_q, .. } if q == other => Some(r_q),
        Step::OnLink {
            origin, distance, ..
        } if origin == other => Some(distance),
        _ => None,
    };
    match (&steps[a], &steps[b]) {
        (Step::Fixed { at: pa }, Step::Fixed { at: pb }) => {
            let (dx, dy) = (pa.x - pb.x, pa.y - pb.y);
            Some((dx * dx + dy * dy).sqrt())
        }
        _ => known(a, b).or_else(|| known(b, a)),
    }
}

impl<S: Scalar> Op<S> {
    pub(super) fn compile(steps: &[Step<S>], step: &Step<S>) -> Op<S> {
        match *step {
            Step::Fixed { at } => Op::Fixed(at),
            Step::Crank {
                pivot,
                length,
                phase_rad,
            } => {
                let (sin, cos) = phase_rad.sin_cos();
                Op::Crank {
                    pivot,
                    arm: (cos * length, sin * length),
                }
            }
            Step::Dyad {
                p,
                q,
                r_p,
                r_q,
                mode,
            } => Op::Dyad {
                p,
                q,
                constants: DyadConstants::new(r_p, r_q, mode),
            },
            Step::OnLink {
                origin,
                toward,
                distance,
                angle_rad,
            } => {
                let (sin, cos) = angle_rad.sin_cos();
                let arm = (cos * distance, sin * distance);
                match fixed_distance(steps, origin, toward) {
                    Some(len) if len.real() > 0.0 => Op::OnRigidRay {
                        origin,
                        toward,
                        arm: (arm.0 / len, arm.1 / len),
                    },
                    _ => Op::OnLink {
                        origin,
                        toward,
                        arm,
                    },
                }
            }
        }
    }
}

/// `o` plus `arm` turned (and scaled) by the complex factor `by`: how every step but a dyad
/// places its joint.
#[inline(always)]
pub(super) fn turned<S: Scalar>(o: Point2<S>, arm: (S, S), by: (S, S)) -> Point2<S> {
    Point2::new(
        o.x + (arm.0 * by.0 - arm.1 * by.1),
        o.y + (arm.0 * by.1 + arm.1 * by.0),
    )
}

/// `o` plus `arm` turned by the unit ray from `o` to `t`: a point on a link whose reference
/// ray's length is not fixed.
#[inline(always)]
pub(super) fn on_unit_ray<S: Scalar>(o: Point2<S>, t: Point2<S>, arm: (S, S)) -> Point2<S> {
    let (rx, ry) = (t.x - o.x, t.y - o.y);
    let norm = (rx * rx + ry * ry).sqrt().at_least(1e-300);
    turned(o, arm, (rx / norm, ry / norm))
}

/// A linkage's steps compiled for solving in the number type `S`: `f64` for the search, a
/// dual number where a refinement needs derivatives. Both run the same code ([`Linkage`]
/// holds the `f64` one).
///
/// ```
/// use exosynth::linkage::{Program, DyadSolution};
/// use nalgebra::{Point2, Vector2};
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// let program = Program::compile(leg.steps());
/// let mut joints = [Point2::origin(); 8];
/// let mut dyads = [DyadSolution::UNSOLVED; 2];
/// program.pose(Vector2::new(1.0, 0.0), &mut joints, &mut dyads);
/// assert_eq!(joints[7], leg.pose_at_angle(0.0).joints[7]);
/// ```
#[derive(Debug, Clone)]
pub struct Program<S: Scalar> {
    pub(super) ops: Vec<Op<S>>,
}

impl<S: Scalar> Program<S> {
    /// Compiles steps (already validated, as a [`Linkage`]'s are, or built by the same rules).
    pub fn compile(steps: &[Step<S>]) -> Self {
        Program {
            ops: steps.iter().map(|s| Op::compile(steps, s)).collect(),
        }
    }

    /// Solves one pose. `crank_dir` is `(cos, sin)` of the crank angle; `joints` receives every
    /// joint and `dyads` each dyad's solution, in step order. No allocation, no failure: a
    /// dyad that cannot assemble reports a negative margin.
    #[inline]
    pub fn pose(
        &self,
        crank_dir: Vector2<S>,
        joints: &mut [Point2<S>],
        dyads: &mut [DyadSolution<S>],
    ) {
        let mut k = 0;
        for (j, op) in self.ops.iter().enumerate() {
            joints[j] = match *op {
                Op::Fixed(at) => at,
                // the zero-angle arm turned by the crank angle
                Op::Crank { pivot, arm } => turned(joints[pivot], arm, (crank_dir.x, crank_dir.y)),
                Op::Dyad { p, q, constants } => {
                    let s = constants.solve(joints[p], joints[q]);
                    dyads[k] = s;
                    k += 1;
                    s.apex
                }
                Op::OnRigidRay {
                    origin,
                    toward,
                    arm,
                } => {
                    // Where a dyad cannot assemble its apex is not at its link length; the
                    // point is then wrong but finite, and the pose is already infeasible.
                    let (o, t) = (joints[origin], joints[toward]);
                    turned(o, arm, (t.x - o.x, t.y - o.y))
                }
                Op::OnLink {
                    origin,
                    toward,
                    arm,
                } => on_unit_ray(joints[origin], joints[toward], arm),
            };
        }
    }
}
