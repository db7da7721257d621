//! Point targets, the path-synthesis literature's benchmark: the traced point of a plain
//! mechanism should pass through given points, at given crank angles, at equal steps from a
//! searched start, or at angles searched in cyclic order (the untimed cases). The objective is
//! the sum of squared distances; the constraints are that every dyad assembles at every point,
//! the points keep their order, and where asked Grashof's condition on four lengths and a
//! crank that turns fully.

use super::Rank;
use crate::linkage::{DyadSolution, JointId, Linkage, MAX_JOINTS};
use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;

/// When a [`PointTarget`]'s points are reached: the part of the searched vector after the
/// free dimensions (its "timing tail") gives the crank angles.
///
/// ```
/// use exosynth::fit::PointTiming;
/// assert_eq!(PointTiming::Free { closes: true }.variables(4), 3); // 3 distinct points
/// assert_eq!(PointTiming::Uniform(vec![0.0, 0.5]).variables(2), 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum PointTiming {
    /// At these crank angles (rad), nothing searched.
    Prescribed(Vec<f64>),
    /// At these angles (rad) after a searched start angle, the tail's one number.
    Uniform(Vec<f64>),
    /// Each point's angle searched, in cyclic increasing order around one turn. The tail is
    /// the first point's angle, then each next distinct point's increment (at least 0, the
    /// increments summing to at most a turn). With `closes` the last point is the first one
    /// turn later, at no variable of its own.
    Free {
        /// The last point repeats the first one turn later.
        closes: bool,
    },
}

impl PointTiming {
    /// How many numbers of the searched vector this timing takes for `n` listed points.
    ///
    /// ```
    /// use exosynth::fit::PointTiming;
    /// assert_eq!(PointTiming::Prescribed(vec![0.0; 5]).variables(5), 0);
    /// assert_eq!(PointTiming::Free { closes: false }.variables(6), 6);
    /// ```
    pub fn variables(&self, n: usize) -> usize {
        match self {
            PointTiming::Prescribed(_) => 0,
            PointTiming::Uniform(_) => 1,
            PointTiming::Free { closes } => n - usize::from(*closes && n > 0),
        }
    }

    /// The bounds of this timing's numbers, and which of them are angles that wrap round the
    /// turn (indices from 0, the tail's first number).
    ///
    /// ```
    /// use exosynth::fit::PointTiming;
    /// let (b, periodic) = PointTiming::Free { closes: false }.bounds(3);
    /// assert_eq!((b.len(), periodic), (3, vec![0]));
    /// assert_eq!(b[1], (0.0, std::f64::consts::TAU)); // an increment
    /// ```
    pub fn bounds(&self, n: usize) -> (Vec<(f64, f64)>, Vec<usize>) {
        let k = self.variables(n);
        let b = vec![(0.0, TAU); k];
        (b, if k > 0 { vec![0] } else { vec![] })
    }
}

/// A point target prepared for scoring.
///
/// ```
/// use exosynth::fit::PointTarget;
/// use nalgebra::Point2;
/// let t = PointTarget::prescribed(vec![Point2::new(1.0, 0.0)], vec![0.0]);
/// assert_eq!(t.len(), 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PointTarget {
    points: Vec<Point2<f64>>,
    timing: PointTiming,
    /// Four length indices whose Grashof condition must hold.
    grashof: Option<[usize; 4]>,
    /// How a full turn of the crank is checked, where the problem asks for one.
    rotates: Option<Rotation>,
}

/// How [`PointTarget`] checks that the crank turns fully (`crank_rotates`).
///
/// ```
/// use exosynth::fit::Rotation;
/// assert_ne!(Rotation::Turn, Rotation::Shortest { crank: 1, others: [0, 2, 3] });
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rotation {
    /// A four-bar under Grashof's condition: the crank (a length index) is the shortest of
    /// the four links. Exact and cheap.
    Shortest {
        /// The crank's length.
        crank: usize,
        /// The other three links' lengths.
        others: [usize; 3],
    },
    /// Any chain: every dyad assembles at [`ROTATION_SAMPLES`] crank angles over the turn.
    Turn,
}

/// A crank (a length index) and the three lengths it must not exceed.
pub(crate) type CrankShortest = (usize, [usize; 3]);

/// Crank angles at which [`Rotation::Turn`] checks a chain.
pub const ROTATION_SAMPLES: usize = 72;
/// What a design scores against a [`PointTarget`].
///
/// ```
/// let s = exosynth::fit::PointScore { sum_sq: 0.5, violation: 0.0 };
/// assert!(s.rank() < exosynth::fit::PointScore { sum_sq: 0.1, violation: 1.0 }.rank());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointScore {
    /// Sum over the points of the squared distance of the traced point, in the topology's
    /// units squared.
    pub sum_sq: f64,
    /// Total shortfall: failed assembly (by how much, summed over points and dyads) and the
    /// Grashof excess.
    pub violation: f64,
}

impl PointScore {
    /// Its rank by the feasibility rules.
    ///
    /// ```
    /// let s = exosynth::fit::PointScore { sum_sq: 0.5, violation: 0.0 };
    /// assert_eq!(s.rank().objective, 0.5);
    /// ```
    pub fn rank(&self) -> Rank {
        Rank::new(self.sum_sq, self.violation)
    }
}

impl PointTarget {
    /// Points reached at the given crank angles (rad).
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::prescribed(vec![nalgebra::Point2::origin(); 2], vec![0.1, 0.2]);
    /// assert_eq!(t.angles(&[]), vec![0.1, 0.2]); // a prescribed timing has nothing to search
    /// ```
    pub fn prescribed(points: Vec<Point2<f64>>, angles: Vec<f64>) -> Self {
        PointTarget::new(points, PointTiming::Prescribed(angles))
    }

    /// Points reached at equal crank steps of `step_rad`, the first at a start angle the
    /// search chooses.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::uniform(vec![nalgebra::Point2::origin(); 3], 0.5);
    /// assert_eq!(t.angles(&[0.25]), vec![0.25, 0.75, 1.25]);
    /// ```
    pub fn uniform(points: Vec<Point2<f64>>, step_rad: f64) -> Self {
        let angles = (0..points.len()).map(|i| i as f64 * step_rad).collect();
        PointTarget::new(points, PointTiming::Uniform(angles))
    }

    /// Points reached in cyclic order at crank angles the search chooses ([`PointTiming::Free`]).
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::free(vec![nalgebra::Point2::origin(); 3], true);
    /// // the first at 1, the second 2 later; the third closes the curve one turn after the first
    /// let a = t.angles(&[1.0, 2.0]);
    /// assert_eq!(a, vec![1.0, 3.0, 1.0 + std::f64::consts::TAU]);
    /// ```
    pub fn free(points: Vec<Point2<f64>>, closes: bool) -> Self {
        PointTarget::new(points, PointTiming::Free { closes })
    }

    fn new(points: Vec<Point2<f64>>, timing: PointTiming) -> Self {
        PointTarget {
            points,
            timing,
            grashof: None,
            rotates: None,
        }
    }

    /// The same target with Grashof's condition on four lengths (indices into a design's
    /// values).
    ///
    /// ```
    /// use exosynth::fit::PointTarget;
    /// use exosynth::linkage::LinkageBuilder;
    /// let l = LinkageBuilder::new().fixed("O", nalgebra::Point2::origin()).unwrap()
    ///     .crank("P", "O", 2.0, 0.0).unwrap().build().unwrap();
    /// let t = PointTarget::prescribed(vec![nalgebra::Point2::new(2.0, 0.0)], vec![0.0])
    ///     .with_grashof([0, 1, 2, 3]);
    /// // links 1, 4, 3, 3.5 miss Grashof's condition by nothing; 1, 5, 2, 2 by 2
    /// assert_eq!(t.score(&l, 1, &[1.0, 4.0, 3.0, 3.5], &[]).violation, 0.0);
    /// assert_eq!(t.score(&l, 1, &[1.0, 5.0, 2.0, 2.0], &[]).violation, 2.0);
    /// ```
    pub fn with_grashof(mut self, lengths: [usize; 4]) -> Self {
        self.grashof = Some(lengths);
        self
    }

    /// The same target with the crank required to turn fully, checked as `rotation` says.
    ///
    /// ```
    /// use exosynth::fit::{PointTarget, Rotation};
    /// use exosynth::linkage::LinkageBuilder;
    /// let l = LinkageBuilder::new().fixed("O", nalgebra::Point2::origin()).unwrap()
    ///     .crank("P", "O", 2.0, 0.0).unwrap().build().unwrap();
    /// let t = PointTarget::prescribed(vec![nalgebra::Point2::new(2.0, 0.0)], vec![0.0])
    ///     .with_rotation(Rotation::Shortest { crank: 1, others: [0, 2, 3] });
    /// // a crank of 2 against a shortest other link of 1.5 misses by 0.5
    /// assert_eq!(t.score(&l, 1, &[3.0, 2.0, 1.5, 4.0], &[]).violation, 0.5);
    /// ```
    pub fn with_rotation(mut self, rotation: Rotation) -> Self {
        self.rotates = Some(rotation);
        self
    }

    /// Number of points.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// assert_eq!(PointTarget::uniform(vec![nalgebra::Point2::origin(); 4], 0.1).len(), 4);
    /// ```
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no points.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// assert!(PointTarget::uniform(vec![], 0.1).is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let p = nalgebra::Point2::new(1.0, 2.0);
    /// assert_eq!(PointTarget::uniform(vec![p], 0.1).points(), &[p]);
    /// ```
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// The timing.
    ///
    /// ```
    /// # use exosynth::fit::{PointTarget, PointTiming};
    /// let t = PointTarget::free(vec![nalgebra::Point2::origin(); 3], false);
    /// assert_eq!(t.timing(), &PointTiming::Free { closes: false });
    /// ```
    pub fn timing(&self) -> &PointTiming {
        &self.timing
    }

    /// The crank angle (rad) of each point for the timing tail `tail` (see [`PointTiming`]).
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::uniform(vec![nalgebra::Point2::origin(); 2], 1.0);
    /// assert_eq!(t.angles(&[0.5]), vec![0.5, 1.5]);
    /// ```
    pub fn angles(&self, tail: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.points.len());
        self.each_angle(tail, 0.0, |_, a| out.push(a));
        out
    }

    /// Calls `f(i, angle)` for each point in order, without allocating. Generic over the
    /// number type, so that the SQP takes the angles' derivatives by the same rule.
    pub(crate) fn each_angle<T>(&self, tail: &[T], zero: T, mut f: impl FnMut(usize, T))
    where
        T: Copy + std::ops::Add<Output = T> + std::ops::Add<f64, Output = T>,
    {
        let start = tail.first().copied().unwrap_or(zero);
        match &self.timing {
            PointTiming::Prescribed(a) => a.iter().enumerate().for_each(|(i, a)| f(i, zero + *a)),
            PointTiming::Uniform(a) => a.iter().enumerate().for_each(|(i, a)| f(i, start + *a)),
            PointTiming::Free { closes } => {
                let mut angle = start;
                let n = self.points.len();
                for i in 0..n {
                    if *closes && i + 1 == n && i > 0 {
                        f(i, start + TAU);
                        break;
                    }
                    if i > 0 {
                        angle = angle + tail.get(i).copied().unwrap_or(zero);
                    }
                    f(i, angle);
                }
            }
        }
    }

    /// The Grashof and crank-rotation checks that need no pose, for the SQP: the four
    /// Grashof lengths in the order shortest, longest, then the other two (the excess is the
    /// first two less the others), and the crank with the lengths it must not exceed.
    pub(crate) fn length_checks(
        &self,
        values: &[f64],
    ) -> (Option<[usize; 4]>, Option<CrankShortest>) {
        let grashof = self.grashof.map(|g| {
            let mut s = g;
            let v = |i: usize| values.get(i).copied().unwrap_or(0.0);
            s.sort_by(|a, b| v(*a).total_cmp(&v(*b)));
            [s[0], s[3], s[1], s[2]]
        });
        let shortest = match self.rotates {
            Some(Rotation::Shortest { crank, others }) => Some((crank, others)),
            _ => None,
        };
        (grashof, shortest)
    }

    /// Whether the crank's full turn is checked over the turn ([`Rotation::Turn`]).
    pub(crate) fn checks_turn(&self) -> bool {
        self.rotates == Some(Rotation::Turn)
    }

    /// How far a free timing's increments overrun one turn (zero for any other timing, or
    /// within a turn). The increments' own bounds keep them at least zero, so this is the
    /// one constraint that keeps the points in cyclic order.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::free(vec![nalgebra::Point2::origin(); 3], false);
    /// assert_eq!(t.order_excess(&[0.0, 4.0, 3.0]), 7.0 - std::f64::consts::TAU);
    /// assert_eq!(t.order_excess(&[0.0, 1.0, 2.0]), 0.0);
    /// ```
    pub fn order_excess(&self, tail: &[f64]) -> f64 {
        match self.timing {
            PointTiming::Free { .. } => {
                let sum: f64 = tail.iter().skip(1).sum();
                (sum - TAU).max(0.0)
            }
            _ => 0.0,
        }
    }

    /// How far four lengths miss Grashof's condition: shortest + longest minus the other two
    /// (zero or less when it holds).
    ///
    /// ```
    /// use exosynth::fit::PointTarget;
    /// assert_eq!(PointTarget::grashof_excess([1.0, 4.0, 3.0, 3.5]), -1.5);
    /// ```
    pub fn grashof_excess(l: [f64; 4]) -> f64 {
        let mut s = l;
        s.sort_by(f64::total_cmp);
        s[0] + s[3] - s[1] - s[2]
    }

    /// The Grashof and crank-rotation shortfalls of `values` that need no pose (the
    /// closed-form checks), each at least zero.
    fn length_shortfall(&self, values: &[f64]) -> f64 {
        let v = |i: usize| values.get(i).copied().unwrap_or(0.0);
        let grashof = match self.grashof {
            Some([a, b, c, d]) => PointTarget::grashof_excess([v(a), v(b), v(c), v(d)]).max(0.0),
            None => 0.0,
        };
        let shortest = match self.rotates {
            Some(Rotation::Shortest { crank, others }) => {
                let min = others.iter().map(|&i| v(i)).fold(f64::INFINITY, f64::min);
                (v(crank) - min).max(0.0)
            }
            _ => 0.0,
        };
        grashof + shortest
    }

    /// The assembly shortfall of every dyad over [`ROTATION_SAMPLES`] crank angles (zero when
    /// the crank turns fully, as far as the samples see), for [`Rotation::Turn`].
    fn turn_shortfall(
        &self,
        linkage: &Linkage,
        joints: &mut [Point2<f64>],
        dyads: &mut [DyadSolution<f64>],
    ) -> f64 {
        if self.rotates != Some(Rotation::Turn) {
            return 0.0;
        }
        let n_dyads = linkage.dyad_apexes().len();
        let mut locked = 0.0;
        for i in 0..ROTATION_SAMPLES {
            let (s, c) = (i as f64 * TAU / ROTATION_SAMPLES as f64).sin_cos();
            linkage.pose(Vector2::new(c, s), joints, dyads);
            for d in &dyads[..n_dyads] {
                locked += (-d.margin).max(0.0);
            }
        }
        locked
    }

    /// Scores a linkage whose point `trace` should meet the points; `values` are the
    /// design's (for the length checks) and `tail` the timing's numbers of the searched
    /// vector (see [`PointTiming`]). No allocation.
    ///
    /// ```
    /// use exosynth::fit::PointTarget;
    /// use exosynth::linkage::LinkageBuilder;
    /// use nalgebra::Point2;
    /// let l = LinkageBuilder::new().fixed("O", Point2::origin()).unwrap()
    ///     .crank("P", "O", 2.0, 0.0).unwrap().build().unwrap();
    /// // the crank pin at 0 and 90 deg: (2, 0) and (0, 2); targets 0.1 off each
    /// let t = PointTarget::prescribed(vec![Point2::new(2.1, 0.0), Point2::new(0.0, 1.9)],
    ///                                 vec![0.0, std::f64::consts::FRAC_PI_2]);
    /// let s = t.score(&l, 1, &[], &[]);
    /// assert!((s.sum_sq - 0.02).abs() < 1e-12 && s.violation == 0.0);
    /// ```
    pub fn score(
        &self,
        linkage: &Linkage,
        trace: JointId,
        values: &[f64],
        tail: &[f64],
    ) -> PointScore {
        let mut joints = [Point2::origin(); MAX_JOINTS];
        let mut dyads = [DyadSolution::UNSOLVED; MAX_JOINTS];
        let n_dyads = linkage.dyad_apexes().len();
        let (mut sum_sq, mut locked) = (0.0, 0.0);
        self.each_angle(tail, 0.0, |i, a| {
            let (s, c) = a.sin_cos();
            linkage.pose(Vector2::new(c, s), &mut joints, &mut dyads);
            sum_sq += (joints[trace] - self.points[i]).norm_squared();
            for d in &dyads[..n_dyads] {
                locked += (-d.margin).max(0.0);
            }
        });
        let turn = self.turn_shortfall(linkage, &mut joints, &mut dyads);
        let violation = locked + turn + self.length_shortfall(values) + self.order_excess(tail);
        PointScore {
            sum_sq: if sum_sq.is_finite() { sum_sq } else { 1e6 },
            violation: if violation.is_finite() {
                violation
            } else {
                1e6
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linkage::{AssemblyMode, Mechanism};
    use std::sync::Arc;

    /// The plain four-bar topology with values given by name (theta0 in degrees).
    fn four_bar(named: &[(&str, f64)], mode: AssemblyMode) -> Mechanism {
        let path = "problems/topologies/four-bar.toml";
        let text = std::fs::read_to_string(path).unwrap();
        let t = Arc::new(crate::problem::parse_topology(path, &text).unwrap());
        let mut m = Mechanism::example(t.clone()).unwrap();
        for (k, v) in named {
            let i = t.dimensions.iter().position(|(n, _)| n == k).unwrap();
            m.values[i] = *v;
        }
        m.modes = vec![mode];
        m
    }

    fn index(m: &Mechanism, name: &str) -> usize {
        let d = &m.topology.dimensions;
        d.iter().position(|(n, _)| n == name).unwrap()
    }

    /// A closed free timing scores its closing point at the first point's angle one turn
    /// later: the same sum as a prescribed target listing those angles, which is the first
    /// point's squared distance twice plus the others'.
    #[test]
    fn a_closing_point_is_the_first_one_turn_later() {
        let m = four_bar(&[], AssemblyMode::Plus);
        let l = m.linkage().unwrap();
        let trace = m.topology.trace;
        let pts = vec![
            Point2::new(1.0, 2.0),
            Point2::new(2.0, 2.5),
            Point2::new(0.5, 3.0),
            Point2::new(1.0, 2.0),
        ];
        let tail = [0.3, 1.2, 2.0];
        let free = PointTarget::free(pts.clone(), true);
        let angles = free.angles(&tail);
        assert_eq!(angles, vec![0.3, 1.5, 3.5, 0.3 + TAU]);
        let by_prescribed = PointTarget::prescribed(pts.clone(), angles.clone());
        let a = free.score(&l, trace, &m.values, &tail);
        let b = by_prescribed.score(&l, trace, &m.values, &[]);
        assert_eq!(a.sum_sq.to_bits(), b.sum_sq.to_bits());
        // by hand: each point's own distance at its angle, the first counted twice
        let d = |i: usize, t: f64| (l.pose_at_angle(t).joints[trace] - pts[i]).norm_squared();
        let hand = 2.0 * d(0, 0.3) + d(1, 1.5) + d(2, 3.5);
        assert!(
            (a.sum_sq - hand).abs() < 1e-12 * hand,
            "{} vs {hand}",
            a.sum_sq
        );
        // increments past a turn are the order's shortfall
        assert_eq!(free.score(&l, trace, &m.values, &tail).violation, 0.0);
        let over = free.score(&l, trace, &m.values, &[0.3, 4.0, 3.0]);
        assert!((over.violation - (7.0 - TAU)).abs() < 1e-12, "{over:?}");
    }

    /// The crank's full turn, by the closed form (Grashof, the crank shortest) and by the
    /// sampled turn, agrees on four-bars away from the boundary: 400 pseudo-random link sets.
    /// Where the ground link is the shortest (a drag link) the crank turns too: the sampled
    /// check passes it and the literature's closed form, which asks for the crank shortest,
    /// does not.
    #[test]
    fn the_crank_turns_by_the_closed_form_exactly_when_it_does_over_the_turn() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            0.3 + 2.7 * (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut agreed, mut drag_links) = (0, 0);
        for _ in 0..400 {
            let r = [next(), next(), next(), next()];
            let m = four_bar(
                &[("r1", r[0]), ("r2", r[1]), ("r3", r[2]), ("r4", r[3])],
                AssemblyMode::Minus,
            );
            let l = m.linkage().unwrap();
            let lengths = [
                index(&m, "r1"),
                index(&m, "r2"),
                index(&m, "r3"),
                index(&m, "r4"),
            ];
            // no angles: only the rotation checks score
            let pts = vec![Point2::origin()];
            let shortest = PointTarget::prescribed(pts.clone(), vec![])
                .with_grashof(lengths)
                .with_rotation(Rotation::Shortest {
                    crank: lengths[1],
                    others: [lengths[0], lengths[2], lengths[3]],
                });
            let turn = PointTarget::prescribed(pts, vec![]).with_rotation(Rotation::Turn);
            let (a, b) = (
                shortest
                    .score(&l, m.topology.trace, &m.values, &[])
                    .violation,
                turn.score(&l, m.topology.trace, &m.values, &[]).violation,
            );
            let mut s = r;
            s.sort_by(f64::total_cmp);
            let excess = s[0] + s[3] - s[1] - s[2];
            let min_other = if r[1] == s[0] { s[1] } else { s[0] };
            let crank_margin = r[1] - min_other;
            if excess.abs() < 0.05 || crank_margin.abs() < 0.05 {
                continue;
            }
            if excess < 0.0 && r[0] == s[0] {
                // a drag link: the crank turns, but is not the shortest
                assert!(b == 0.0 && a > 0.0, "drag link {r:?}: {a} {b}");
                drag_links += 1;
                continue;
            }
            assert_eq!(
                a == 0.0,
                b == 0.0,
                "{r:?}: closed form {a}, over the turn {b}"
            );
            agreed += 1;
        }
        assert!(agreed > 150 && drag_links > 5, "{agreed} {drag_links}");
    }
}
