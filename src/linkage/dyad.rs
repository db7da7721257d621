//! The RRR Assur dyad, solved as the intersection of two circles.
//!
//! The paper solves each dyad with the half-angle substitution of its Eq. 6, which divides by
//! zero where its coefficient difference vanishes. The circle-circle intersection here is exact
//! and divides only by the base length `d`, which is positive wherever the dyad can assemble.

use nalgebra::{Point2, Vector2};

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
pub struct DyadSolution {
    /// The apex (the inner joint). Where the dyad cannot assemble this is the point of the
    /// base line nearest to both circles, so downstream joints stay finite.
    pub apex: Point2<f64>,
    /// Signed distance, in mm, of the base length from the nearer end of its assemblable
    /// interval `[|r1 - r2|, r1 + r2]`: positive inside, zero at a dead point, negative where
    /// the dyad cannot assemble.
    pub margin: f64,
    /// Cosine of the angle between the two links at the apex (law of cosines; may leave
    /// [-1, 1] where the dyad cannot assemble).
    pub cos_apex: f64,
}

impl DyadSolution {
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
#[inline]
pub fn solve_dyad(
    p: Point2<f64>,
    q: Point2<f64>,
    r_p: f64,
    r_q: f64,
    mode: AssemblyMode,
) -> DyadSolution {
    let base: Vector2<f64> = q - p;
    let d2 = base.norm_squared();
    let d = d2.sqrt();
    // Coincident joints can only assemble when r_p == r_q, and then the apex is anywhere on a
    // circle: the margin is <= 0 there, so a tiny floor on d just keeps the numbers finite.
    let inv_d = 1.0 / d.max(1e-300);
    let rp2 = r_p * r_p;
    let a = (rp2 - r_q * r_q + d2) * 0.5 * inv_d;
    let h = (rp2 - a * a).max(0.0).sqrt();
    let u = base * inv_d;
    let left = Vector2::new(-u.y, u.x);
    let apex = p + u * a + left * (mode.sign() * h);
    let margin = (r_p + r_q - d).min(d - (r_p - r_q).abs());
    let cos_apex = (rp2 + r_q * r_q - d2) / (2.0 * r_p * r_q);
    DyadSolution {
        apex,
        margin,
        cos_apex,
    }
}
