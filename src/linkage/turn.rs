//! Full-turn checks that sampling cannot fool: the smallest assembly margin and the smallest
//! transmission angle over a whole crank turn.
//!
//! Sampled values are refined by Brent's method (argmin) around every sampled local minimum that
//! could hide a lower value between its neighbours. The test is the one a smooth function or a
//! V-shaped kink obeys: between two samples `h` apart, a function cannot dip below the lower
//! sample by more than the change it shows over the neighbouring step of length `h` (a
//! parabola changes by at least its dip over one step; a kink by its slope times `h`). We
//! refine wherever the sampled minimum lies within twice that change of the best value found.

use super::{CrankGrid, Cycle, DyadSolution, Linkage};
use crate::numeric::periodic_minimum;
use std::f64::consts::TAU;

/// The smallest value of a quantity over a turn, where it occurs and which dyad holds it.
///
/// ```
/// use exosynth::linkage::{CrankGrid};
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// let grid = CrankGrid::uniform(360);
/// let check = leg.check_turn(&grid, &leg.simulate(&grid));
/// assert!(check.margin.value > 0.0);
/// assert!(check.margin.crank_rad >= 0.0 && check.margin.crank_rad < std::f64::consts::TAU);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnExtreme {
    /// The smallest value (mm for margins, degrees for transmission angles).
    pub value: f64,
    /// The crank angle where it occurs, radians in [0, 2 pi).
    pub crank_rad: f64,
    /// Index, in solve order, of the dyad that holds it.
    pub dyad: usize,
}

/// The full-turn assembly and transmission check of one linkage.
///
/// ```
/// use exosynth::linkage::{CrankGrid};
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// let grid = CrankGrid::uniform(64);
/// let check = leg.check_turn(&grid, &leg.simulate(&grid));
/// assert!(check.assembles());
/// assert!(check.transmission.value > 0.0 && check.transmission.value <= 90.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnCheck {
    /// Smallest assembly margin over the turn, mm; negative means the chain locks.
    pub margin: TurnExtreme,
    /// Smallest transmission angle over the turn, degrees in [0, 90].
    pub transmission: TurnExtreme,
}

impl TurnCheck {
    /// True when every dyad assembles over the whole turn.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// let grid = CrankGrid::uniform(16);
    /// assert!(leg.check_turn(&grid, &leg.simulate(&grid)).assembles());
    /// ```
    pub fn assembles(&self) -> bool {
        self.margin.value >= 0.0
    }
}

/// The margin a dyad contributes: its own, or for a dyad bounded by the knee band (bit k of
/// `knee_band`) only a negative one (it must assemble, nothing more).
#[inline(always)]
pub(crate) fn counted_margin(d: &DyadSolution, k: usize, knee_band: u32) -> f64 {
    if k < 32 && (knee_band >> k) & 1 == 1 && d.margin >= 0.0 {
        f64::INFINITY
    } else {
        d.margin
    }
}

/// The |cos| of a dyad's apex angle that counts against the transmission minimum: none (0)
/// for a dyad bounded by the knee band.
#[inline(always)]
pub(crate) fn counted_cos(d: &DyadSolution, k: usize, knee_band: u32) -> f64 {
    if k < 32 && (knee_band >> k) & 1 == 1 {
        0.0
    } else {
        d.cos_apex.abs()
    }
}

/// Smallest counted margin of a pose and the dyad that holds it.
fn margin_of(dyads: &[DyadSolution], knee_band: u32) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    for (k, d) in dyads.iter().enumerate() {
        let m = counted_margin(d, k, knee_band);
        if m < best.0 {
            best = (m, k);
        }
    }
    best
}

/// Largest counted |cos| of an apex angle (clamped to 1), as a value to minimise: its
/// negation. The smallest transmission angle belongs to the largest |cos|.
fn transmission_key(dyads: &[DyadSolution], knee_band: u32) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    for (k, d) in dyads.iter().enumerate() {
        let key = -counted_cos(d, k, knee_band).min(1.0);
        if key < best.0 {
            best = (key, k);
        }
    }
    best
}

impl Linkage {
    /// The smallest assembly margin and transmission angle over the whole turn.
    ///
    /// `cycle` must be this linkage simulated on `grid`, and `grid` must be sorted and lie
    /// within one turn. Values between samples are found by refinement (see the module
    /// notes), so a lock-up between two samples is still caught.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// let coarse = CrankGrid::uniform(24);
    /// let fine = CrankGrid::uniform(20_000);
    /// let a = leg.check_turn(&coarse, &leg.simulate(&coarse)).margin.value;
    /// let b = leg.check_turn(&fine, &leg.simulate(&fine)).margin.value;
    /// assert!((a - b).abs() < 1e-6);
    /// ```
    pub fn check_turn(&self, grid: &CrankGrid, cycle: &Cycle) -> TurnCheck {
        self.check_turn_counting(grid, cycle, 0)
    }

    /// [`Linkage::check_turn`] where the dyads of bit set `knee_band` (bit k for dyad k) are
    /// bounded by the knee band: they count only where they fail to assemble, and never
    /// against the transmission minimum (see [`super::DyadLimit::KneeBand`]).
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// let grid = CrankGrid::uniform(72);
    /// let cycle = leg.simulate(&grid);
    /// let all = leg.check_turn(&grid, &cycle);
    /// let second = leg.check_turn_counting(&grid, &cycle, 0b01); // dyad 0 not counted
    /// assert_eq!(second.transmission.dyad, 1);
    /// assert!(second.transmission.value >= all.transmission.value);
    /// ```
    pub fn check_turn_counting(
        &self,
        grid: &CrankGrid,
        cycle: &Cycle,
        knee_band: u32,
    ) -> TurnCheck {
        let nd = cycle.dyad_count();
        let solve = |theta: f64| self.pose_at_angle(theta).dyads;
        if nd == 0 || grid.is_empty() {
            let none = TurnExtreme {
                value: f64::INFINITY,
                crank_rad: 0.0,
                dyad: 0,
            };
            return TurnCheck {
                margin: none,
                transmission: TurnExtreme {
                    value: 90.0,
                    ..none
                },
            };
        }
        let angles = grid.angles();
        let (m_at, (m, m_k)) = periodic_minimum(
            angles,
            |i| margin_of(cycle.dyads(i), knee_band),
            |t| margin_of(&solve(t)[..nd], knee_band),
        );
        let (t_at, (t, t_k)) = periodic_minimum(
            angles,
            |i| transmission_key(cycle.dyads(i), knee_band),
            |th| transmission_key(&solve(th)[..nd], knee_band),
        );
        TurnCheck {
            margin: TurnExtreme {
                value: m,
                crank_rad: m_at.rem_euclid(TAU),
                dyad: m_k,
            },
            transmission: TurnExtreme {
                // -0 where no dyad counts: 90 deg
                value: (-t).min(1.0).acos().to_degrees(),
                crank_rad: t_at.rem_euclid(TAU),
                dyad: t_k,
            },
        }
    }
}
