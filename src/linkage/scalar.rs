//! The numbers a linkage can be solved in: `f64` on the search's hot path, and num-dual's
//! dual numbers where a refinement needs exact derivatives. One implementation serves both,
//! so values and derivatives cannot drift apart.
//!
//! The few operations that branch (a floor, a minimum, an absolute value, a clamped square
//! root) branch on the real part for a dual number and compile to the plain `f64` instruction
//! for `f64`: the hot path stays branch-free and its numbers stay bit for bit what they were.

use num_dual::{Dual2_64, DualNum, DualSVec64, DualStruct};
use std::f64::consts::{PI, TAU};

/// A number type the kinematics run in.
///
/// ```
/// use exosynth::linkage::Scalar;
/// assert_eq!(Scalar::at_least(-1.0f64, 0.0), 0.0);
/// assert_eq!(Scalar::smaller(2.0f64, 3.0), 2.0);
/// assert_eq!(Scalar::sqrt_clamped(-4.0f64), 0.0);
/// assert_eq!(Scalar::real(Scalar::magnitude(-2.5f64)), 2.5);
/// ```
pub trait Scalar:
    DualNum<Primitive = f64> + DualStruct<Real = f64> + Copy + std::fmt::Debug + PartialEq + 'static
{
    /// The value (the real part of a dual number).
    fn real(self) -> f64;
    /// `self`, or `lo` where `self` is below it (a constant there: no derivative).
    fn at_least(self, lo: f64) -> Self;
    /// The smaller of the two (by value).
    fn smaller(self, other: Self) -> Self;
    /// The absolute value.
    fn magnitude(self) -> Self;
    /// The square root, 0 where `self` is not positive (with a zero derivative there).
    fn sqrt_clamped(self) -> Self;
    /// An angle in radians wrapped into (-pi, pi] (by its value; the derivative is kept).
    fn wrap_pi(self) -> Self;
}

/// Wraps an angle in radians into (-pi, pi].
#[inline(always)]
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

impl Scalar for f64 {
    #[inline(always)]
    fn real(self) -> f64 {
        self
    }
    #[inline(always)]
    fn at_least(self, lo: f64) -> Self {
        self.max(lo)
    }
    #[inline(always)]
    fn smaller(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline(always)]
    fn magnitude(self) -> Self {
        self.abs()
    }
    #[inline(always)]
    fn sqrt_clamped(self) -> Self {
        self.max(0.0).sqrt()
    }
    #[inline(always)]
    fn wrap_pi(self) -> Self {
        wrap(self)
    }
}

/// The branching operations of a dual number, by its real part; one body for every dual type
/// the kinematics run in (first derivatives in the refinement, second ones in the dynamics).
macro_rules! dual_scalar {
    () => {
        fn real(self) -> f64 {
            self.re
        }
        fn at_least(self, lo: f64) -> Self {
            if self.re >= lo { self } else { Self::from(lo) }
        }
        fn smaller(self, other: Self) -> Self {
            if self.re <= other.re { self } else { other }
        }
        fn magnitude(self) -> Self {
            if self.re >= 0.0 { self } else { -self }
        }
        fn sqrt_clamped(self) -> Self {
            // sqrt's derivative is infinite at 0: a dead point keeps a zero derivative instead
            if self.re > 0.0 {
                self.sqrt()
            } else {
                Self::from(0.0)
            }
        }
        fn wrap_pi(self) -> Self {
            self + (wrap(self.re) - self.re)
        }
    };
}

impl<const N: usize> Scalar for DualSVec64<N> {
    dual_scalar!();
}

/// Second-order duals: position, velocity and acceleration with respect to the crank angle in
/// one pass, for the crank torque.
///
/// ```
/// use exosynth::linkage::Scalar;
/// use num_dual::Dual2_64;
/// let x = Dual2_64::new(-4.0, 1.0, 0.0);
/// assert_eq!(Scalar::sqrt_clamped(x).v1, 0.0); // a dead point: no derivative
/// assert_eq!(Scalar::magnitude(x).v1, -1.0);
/// ```
impl Scalar for Dual2_64 {
    dual_scalar!();
}
