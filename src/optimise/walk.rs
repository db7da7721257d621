//! The walking limits of a leg search (`[constraints]` max_slip_mm and
//! min_advance_per_turn_mm): checked by simulating the walk on the ground, which takes about a
//! second a design, so only on the designs the search refines and on enough of the rest to fill
//! its list -- never in the global stage, where a million evaluations would take days.

use super::cost::{Prepared, design_of};
use super::search::Start;
use crate::dynamics::Drive;
use crate::dynamics::ground::simulate;
use crate::fit::{Rank, evaluate_aligned};
use crate::problem::Problem;
use rayon::prelude::*;

/// A shortfall that ranks a design that cannot be simulated after every one that can.
const UNSIMULATED: f64 = 1e6;

/// How far the design at `x` of `start` misses the problem's walking limits, mm: its walk on
/// the problem's `[ground]`, driven the way its fit to the (first) patient turns the crank,
/// exactly as `exosynth simulate` drives its design file.
pub(super) fn walk_violation(problem: &Problem, goal: &Prepared, start: &Start, x: &[f64]) -> f64 {
    let Prepared::Leg { cases, at, .. } = goal else {
        return 0.0;
    };
    let mut mechanism = design_of(problem, goal, start, x, 0);
    mechanism.modes = start.modes.clone();
    let Ok(linkage) = mechanism.linkage() else {
        return UNSIMULATED;
    };
    let fit = evaluate_aligned(&linkage, *at, mechanism.forward, cases[0].target).metrics;
    let drive = Drive {
        forward: mechanism.forward,
        omega_rad_s: mechanism.omega_rad_s,
        direction: fit.direction,
    };
    match simulate(
        &linkage,
        *at,
        drive,
        &problem.dynamics,
        &problem.ground,
        &mut |_| {},
    ) {
        Ok(sim) => problem.walk_limits.violation(&sim.figures),
        Err(_) => UNSIMULATED,
    }
}

/// `ranked` (best first) with the walking limits' shortfall added to the first `count`
/// distinct designs' ranks (simulated on all cores, order kept), re-sorted; the designs not
/// simulated are dropped, so every design the search keeps has walked. Unchanged without
/// walking limits.
pub(super) fn walk_checked(
    problem: &Problem,
    goal: &Prepared,
    starts: &[Start],
    ranked: Vec<(usize, Vec<f64>, Rank)>,
    count: usize,
    same: impl Fn(&(usize, Vec<f64>, Rank), &(usize, Vec<f64>, Rank)) -> bool,
) -> Vec<(usize, Vec<f64>, Rank)> {
    if problem.walk_limits.is_empty() || !matches!(goal, Prepared::Leg { .. }) {
        return ranked;
    }
    let chosen = super::pick_distinct(ranked, count, same);
    let mut checked: Vec<(usize, Vec<f64>, Rank)> = chosen
        .into_par_iter()
        .map(|(si, x, rank)| {
            let v = walk_violation(problem, goal, &starts[si], &x);
            let rank = Rank::new(rank.objective, rank.violation + v);
            (si, x, rank)
        })
        .collect();
    checked.sort_by_key(|a| a.2);
    checked
}
