//! The RRR Assur dyad, solved as the intersection of two circles.
//!
//! The paper solves each dyad with the half-angle substitution of its Eq. 6, which divides by
//! zero where its coefficient difference vanishes. The circle-circle intersection here is exact
//! and divides only by the base length `d`, which is positive wherever the dyad can assemble.

use super::Scalar;
use nalgebra::Point2;

/// Which of the two intersections of the dyad's circles is taken.
///
/// `Plus` puts the apex to the left of the directed base (from the first known joint to the
/// second), `Minus` to the right. This is the +/- of the paper's Eq. 6.
///
/// ```
/// use exosynth::linkage::AssemblyMode;
/// assert_eq!(AssemblyMode::Plus.sign(), 1.0);
/// assert_eq!(AssemblyMode::from_sign(-1), Some(AssemblyMode::Minus));
/// assert_eq!(AssemblyMode::from_sign(0), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AssemblyMode {
    /// Apex to the left of the directed base.
    Plus,
    /// Apex to the right of the directed base.
    Minus,
}

impl AssemblyMode {
    /// Both modes, `Plus` first.
    ///
    /// ```
    /// use exosynth::linkage::AssemblyMode;
    /// assert_eq!(AssemblyMode::BOTH.len(), 2);
    /// ```
    pub const BOTH: [AssemblyMode; 2] = [AssemblyMode::Plus, AssemblyMode::Minus];

    /// +1.0 or -1.0.
    ///
    /// ```
    /// use exosynth::linkage::AssemblyMode;
    /// assert_eq!(AssemblyMode::Minus.sign(), -1.0);
    /// ```
    pub fn sign(self) -> f64 {
        match self {
            AssemblyMode::Plus => 1.0,
            AssemblyMode::Minus => -1.0,
        }
    }

    /// The mode as the integer a problem file writes, +1 or -1.
    ///
    /// ```
    /// use exosynth::linkage::AssemblyMode;
    /// assert_eq!(AssemblyMode::Plus.as_int(), 1);
    /// ```
    pub fn as_int(self) -> i8 {
        match self {
            AssemblyMode::Plus => 1,
            AssemblyMode::Minus => -1,
        }
    }

    /// Parses +1 or -1; anything else is `None`.
    ///
    /// ```
    /// use exosynth::linkage::AssemblyMode;
    /// assert_eq!(AssemblyMode::from_sign(1), Some(AssemblyMode::Plus));
    /// assert_eq!(AssemblyMode::from_sign(2), None);
    /// ```
    pub fn from_sign(value: i64) -> Option<AssemblyMode> {
        match value {
            1 => Some(AssemblyMode::Plus),
            -1 => Some(AssemblyMode::Minus),
            _ => None,
        }
    }
}

/// One solved pose of a dyad.
///
/// ```
/// use exosynth::linkage::{solve_dyad, AssemblyMode};
/// use nalgebra::Point2;
/// let s = solve_dyad(Point2::new(0.0, 0.0), Point2::new(4.0, 0.0), 5.0, 3.0, AssemblyMode::Plus);
/// assert!(s.assembles());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DyadSolution<S: Scalar = f64> {
    /// The apex (the inner joint). Where the dyad cannot assemble this is the point of the
    /// base line nearest to both circles, so downstream joints stay finite.
    pub apex: Point2<S>,
    /// Signed distance, in mm, of the base length from the nearer end of its assemblable
    /// interval `[|r1 - r2|, r1 + r2]`: positive inside, zero at a dead point, negative where
    /// the dyad cannot assemble.
    pub margin: S,
    /// Cosine of the angle between the two links at the apex (law of cosines; may leave
    /// [-1, 1] where the dyad cannot assemble).
    pub cos_apex: S,
}

impl DyadSolution<f64> {
    /// A placeholder for buffers that poses are solved into.
    ///
    /// ```
    /// use exosynth::linkage::DyadSolution;
    /// assert_eq!(DyadSolution::UNSOLVED.margin, 0.0);
    /// ```
    pub const UNSOLVED: DyadSolution = DyadSolution {
        apex: Point2::new(0.0, 0.0),
        margin: 0.0,
        cos_apex: 0.0,
    };

    /// True where the two circles meet (margin >= 0).
    ///
    /// ```
    /// use exosynth::linkage::{solve_dyad, AssemblyMode};
    /// use nalgebra::Point2;
    /// let far = solve_dyad(Point2::origin(), Point2::new(10.0, 0.0), 3.0, 3.0, AssemblyMode::Plus);
    /// assert!(!far.assembles());
    /// assert!((far.margin + 4.0).abs() < 1e-12);
    /// ```
    pub fn assembles(&self) -> bool {
        self.margin >= 0.0
    }

    /// The transmission angle in degrees: the apex angle folded into [0, 90]
    /// (90 is best, 0 is a dead point; 0 where the dyad cannot assemble).
    ///
    /// ```
    /// use exosynth::linkage::{solve_dyad, AssemblyMode};
    /// use nalgebra::Point2;
    /// // A 3-4-5 triangle: the apex between the legs of length 3 and 4 is square.
    /// let s = solve_dyad(Point2::origin(), Point2::new(5.0, 0.0), 3.0, 4.0, AssemblyMode::Plus);
    /// assert!((s.transmission_deg() - 90.0).abs() < 1e-9);
    /// ```
    pub fn transmission_deg(&self) -> f64 {
        transmission_deg_from_cos(self.cos_apex)
    }
}

/// Folds the cosine of an apex angle into a transmission angle in [0, 90] degrees.
///
/// ```
/// use exosynth::linkage::transmission_deg_from_cos;
/// assert!((transmission_deg_from_cos(0.5) - 60.0).abs() < 1e-12);
/// assert!((transmission_deg_from_cos(-0.5) - 60.0).abs() < 1e-12);
/// assert_eq!(transmission_deg_from_cos(1.7), 0.0);
/// ```
pub fn transmission_deg_from_cos(cos_apex: f64) -> f64 {
    cos_apex.abs().min(1.0).acos().to_degrees()
}

/// Solves the RRR dyad with known joints `p` and `q`, link `r_p` from `p` to the apex and link
/// `r_q` from `q` to the apex.
///
/// Branch-free on the hot path: where the circles do not meet, the height is clamped to zero
/// and the (negative) margin says by how much they miss.
///
/// ```
/// use exosynth::linkage::{solve_dyad, AssemblyMode};
/// use nalgebra::Point2;
/// // 3-4-5 triangle on the base (0,0)-(5,0): the apex is (1.8, +-2.4).
/// let up = solve_dyad(Point2::origin(), Point2::new(5.0, 0.0), 3.0, 4.0, AssemblyMode::Plus);
/// assert!((up.apex - Point2::new(1.8, 2.4)).norm() < 1e-12);
/// let down = solve_dyad(Point2::origin(), Point2::new(5.0, 0.0), 3.0, 4.0, AssemblyMode::Minus);
/// assert!((down.apex - Point2::new(1.8, -2.4)).norm() < 1e-12);
/// ```
pub fn solve_dyad(
    p: Point2<f64>,
    q: Point2<f64>,
    r_p: f64,
    r_q: f64,
    mode: AssemblyMode,
) -> DyadSolution {
    DyadConstants::new(r_p, r_q, mode).solve(p, q)
}

/// A dyad's lengths with everything that does not depend on the pose computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DyadConstants<S: Scalar = f64> {
    rp2: S,
    rq2: S,
    sum: S,
    diff: S,
    inv_2rr: S,
    sign: f64,
}

impl<S: Scalar> DyadConstants<S> {
    pub(crate) fn new(r_p: S, r_q: S, mode: AssemblyMode) -> Self {
        DyadConstants {
            rp2: r_p * r_p,
            rq2: r_q * r_q,
            sum: r_p + r_q,
            diff: (r_p - r_q).magnitude(),
            inv_2rr: S::from(0.5) / (r_p * r_q),
            sign: mode.sign(),
        }
    }

    /// Two square roots and one division: the whole cost of a dyad. The apex is written in
    /// multiples of the base vector and its normal, which needs 1/d^2 rather than 1/d, so
    /// the division does not wait for a square root: the critical path is one division and
    /// one square root.
    #[inline(always)]
    pub(crate) fn solve(&self, p: Point2<S>, q: Point2<S>) -> DyadSolution<S> {
        let (bx, by) = (q.x - p.x, q.y - p.y);
        let d2 = bx * bx + by * by;
        // Coincident joints can only assemble when r_p == r_q, and then the apex is anywhere
        // on a circle: the margin is <= 0 there, so a tiny floor keeps the numbers finite.
        let inv_d2 = d2.at_least(1e-300).recip();
        // along = a / d and across = h / d, with a and h the apex's distances along and
        // across the base.
        let along = (self.rp2 - self.rq2 + d2) * 0.5 * inv_d2;
        let across = (self.rp2 * inv_d2 - along * along).sqrt_clamped() * self.sign;
        let d = d2.sqrt();
        DyadSolution {
            // the normal of the base is (-by, bx)
            apex: Point2::new(
                p.x + bx * along + -by * across,
                p.y + by * along + bx * across,
            ),
            margin: (self.sum - d).smaller(d - self.diff),
            cos_apex: (self.rp2 + self.rq2 - d2) * self.inv_2rr,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    // Each expected apex below is solved by hand from the triangle, not by this code.

    #[test]
    fn right_triangle_3_4_5_both_modes() {
        // |PA| = 3, |QA| = 4, |PQ| = 5: the foot of the altitude is 9/5 along the base and
        // the altitude is 12/5.
        let up = solve_dyad(p(0.0, 0.0), p(5.0, 0.0), 3.0, 4.0, AssemblyMode::Plus);
        assert!((up.apex - p(1.8, 2.4)).norm() < 1e-12);
        let down = solve_dyad(p(0.0, 0.0), p(5.0, 0.0), 3.0, 4.0, AssemblyMode::Minus);
        assert!((down.apex - p(1.8, -2.4)).norm() < 1e-12);
        assert!((up.transmission_deg() - 90.0).abs() < 1e-9);
        // margin: min(3 + 4 - 5, 5 - 1) = 2
        assert!((up.margin - 2.0).abs() < 1e-12);
    }

    #[test]
    fn left_of_a_directed_base_that_points_up() {
        // Base from (1,1) up to (1,6): "left" is -x.
        let s = solve_dyad(p(1.0, 1.0), p(1.0, 6.0), 3.0, 4.0, AssemblyMode::Plus);
        assert!((s.apex - p(1.0 - 2.4, 1.0 + 1.8)).norm() < 1e-12);
        // Reversing the base flips the side for the same mode.
        let r = solve_dyad(p(1.0, 6.0), p(1.0, 1.0), 4.0, 3.0, AssemblyMode::Plus);
        assert!((r.apex - p(1.0 + 2.4, 1.0 + 1.8)).norm() < 1e-12);
    }

    #[test]
    fn equilateral_triangle_has_60_degree_transmission() {
        let s = solve_dyad(p(0.0, 0.0), p(2.0, 0.0), 2.0, 2.0, AssemblyMode::Plus);
        assert!((s.apex - p(1.0, 3f64.sqrt())).norm() < 1e-12);
        assert!((s.transmission_deg() - 60.0).abs() < 1e-9);
    }

    #[test]
    fn obtuse_apex_folds_into_0_90() {
        // Sides 1, 1 and base sqrt(3): the apex angle is 120 deg, folded to 60.
        let s = solve_dyad(
            p(0.0, 0.0),
            p(3f64.sqrt(), 0.0),
            1.0,
            1.0,
            AssemblyMode::Minus,
        );
        assert!((s.apex - p(3f64.sqrt() / 2.0, -0.5)).norm() < 1e-12);
        assert!((s.transmission_deg() - 60.0).abs() < 1e-9);
    }

    #[test]
    fn dead_point_is_zero_margin_and_zero_transmission() {
        let s = solve_dyad(p(0.0, 0.0), p(7.0, 0.0), 3.0, 4.0, AssemblyMode::Plus);
        assert!(s.assembles());
        assert!(s.margin.abs() < 1e-12);
        assert!((s.apex - p(3.0, 0.0)).norm() < 1e-6);
        assert!(s.transmission_deg() < 1e-6);
    }

    #[test]
    fn circles_too_far_apart_give_a_finite_negative_margin() {
        let s = solve_dyad(p(0.0, 0.0), p(10.0, 0.0), 3.0, 4.0, AssemblyMode::Plus);
        assert!(!s.assembles());
        assert!((s.margin - (7.0 - 10.0)).abs() < 1e-12);
        assert!(s.apex.x.is_finite() && s.apex.y.is_finite());
        assert_eq!(s.transmission_deg(), 0.0);
    }

    #[test]
    fn one_circle_inside_the_other_gives_a_negative_margin() {
        // |r_p - r_q| = 5 > d = 1.
        let s = solve_dyad(p(0.0, 0.0), p(1.0, 0.0), 8.0, 3.0, AssemblyMode::Minus);
        assert!((s.margin - (1.0 - 5.0)).abs() < 1e-12);
        assert!(s.apex.x.is_finite() && s.apex.y.is_finite());
    }

    #[test]
    fn coincident_joints_stay_finite() {
        let s = solve_dyad(p(2.0, 2.0), p(2.0, 2.0), 3.0, 4.0, AssemblyMode::Plus);
        assert!((s.margin + 1.0).abs() < 1e-12);
        assert!(s.apex.x.is_finite() && s.apex.y.is_finite() && s.cos_apex.is_finite());
    }
}
