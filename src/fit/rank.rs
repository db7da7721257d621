//! How designs are ranked (the feasibility rules of Deb): any design that meets every
//! constraint beats any that does not; feasible designs compare by their objective (path RMS,
//! or a family's aggregate of it), infeasible ones by how far they miss.

use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

/// A design's place in the ranking: its constraint shortfall, then its objective.
///
/// ```
/// use exosynth::fit::Rank;
/// let good = Rank::new(500.0, 0.0);
/// let bad = Rank::new(10.0, 0.01);
/// let worse = Rank::new(1.0, 0.5);
/// assert!(good < bad && bad < worse && good.feasible() && !bad.feasible());
/// assert!(Rank::new(40.0, 0.0) < Rank::new(41.0, 0.0));
/// assert!(worse < Rank::UNEVALUATED);
/// ```
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Rank {
    /// Constraint shortfall, deg and mm summed (0 when every constraint is met).
    pub violation: f64,
    /// The objective, mm (path RMS, or a family's aggregate of it).
    pub objective: f64,
}

/// Infeasible keys start here: above any path RMS a leg can have.
const INFEASIBLE: f64 = 1e6;

impl Rank {
    /// A design that could not be evaluated at all: after every other.
    pub const UNEVALUATED: Rank = Rank {
        violation: f64::INFINITY,
        objective: f64::INFINITY,
    };

    /// The rank of a design with this objective and this shortfall (a shortfall of 0 or less
    /// is none).
    pub fn new(objective: f64, violation: f64) -> Self {
        Rank {
            violation: violation.max(0.0),
            objective,
        }
    }

    /// Whether every constraint is met.
    pub fn feasible(&self) -> bool {
        self.violation <= 0.0
    }

    /// The rank as one number that orders the same way, for a search whose cost must be a
    /// float (argmin's): the objective when feasible, 10^6 plus the shortfall otherwise.
    ///
    /// ```
    /// use exosynth::fit::Rank;
    /// assert_eq!(Rank::new(41.5, 0.0).key(), 41.5);
    /// assert_eq!(Rank::new(41.5, 0.25).key(), 1e6 + 0.25);
    /// assert_eq!(Rank::UNEVALUATED.key(), f64::INFINITY);
    /// ```
    pub fn key(&self) -> f64 {
        if self.feasible() {
            self.objective
        } else {
            INFEASIBLE + self.violation
        }
    }

    /// The rank a [`Rank::key`] stands for (an infeasible key keeps only the shortfall).
    ///
    /// ```
    /// use exosynth::fit::Rank;
    /// assert!(Rank::from_key(41.5).feasible());
    /// assert_eq!(Rank::from_key(1e6 + 0.25).violation, 0.25);
    /// assert!(!Rank::from_key(f64::INFINITY).feasible());
    /// ```
    pub fn from_key(key: f64) -> Self {
        if key < INFEASIBLE {
            Rank::new(key, 0.0)
        } else {
            Rank {
                violation: key - INFEASIBLE,
                objective: f64::INFINITY,
            }
        }
    }

    /// The feasible objective, if the design is feasible.
    pub fn feasible_objective(&self) -> Option<f64> {
        self.feasible().then_some(self.objective)
    }

    /// As a person reads it: the objective in mm, or how far the constraints are missed.
    ///
    /// ```
    /// use exosynth::fit::Rank;
    /// assert_eq!(Rank::new(41.2345, 0.0).text(), "41.234 mm");
    /// assert_eq!(Rank::new(3.0, 0.5).text(), "misses by 5.0e-1");
    /// ```
    pub fn text(&self) -> String {
        if self.feasible() {
            format!("{:.3} mm", self.objective)
        } else {
            format!("misses by {:.1e}", self.violation)
        }
    }
}

impl Ord for Rank {
    fn cmp(&self, other: &Self) -> Ordering {
        match (self.feasible(), other.feasible()) {
            (true, true) => self.objective.total_cmp(&other.objective),
            (false, false) => self.violation.total_cmp(&other.violation),
            (true, false) => Ordering::Less,
            (false, true) => Ordering::Greater,
        }
    }
}

impl PartialOrd for Rank {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Rank {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Rank {}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Where two float keys differ, the ranks order the same way, for objectives a leg
        /// can have: the one float the search minimises and the rank everything else compares
        /// agree (keys may tie where shortfalls differ by less than a float step at 10^6).
        /// A key read back gives the same key.
        #[test]
        fn rank_orders_as_its_key(a in 0.0..1e5f64, va in prop_oneof![Just(0.0), 0.0..1e3f64],
                                  b in 0.0..1e5f64, vb in prop_oneof![Just(0.0), 0.0..1e3f64]) {
            let (x, y) = (Rank::new(a, va), Rank::new(b, vb));
            if x.key() != y.key() {
                prop_assert_eq!(x.cmp(&y), x.key().total_cmp(&y.key()));
            }
            prop_assert_eq!(Rank::from_key(x.key()).key(), x.key());
            prop_assert_eq!(Rank::from_key(x.key()).feasible(), x.feasible());
        }
    }
}
