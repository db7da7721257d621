//! The optimiser: from a problem (any topology's: a leg's patient, or target points) to a
//! ranked list of distinct designs, and from a family of patients to one device.
//!
//! Global stage: many short, independent differential-evolution restarts per start, a start
//! being an assembly mode of each dyad and, for a leg, a crank direction (the phase offset is a
//! searched variable), shared out by a deterministic [`Schedule`] that gives most restarts to
//! the starts with the best results so far; the problem's seed designs, scaled to the patient,
//! start restarts of their own. Each restart has its own seed, derived from the problem's, its
//! start and its index, so rayon spreads a wave of them over the cores and the outcome is the
//! same on one thread or many. Constraints are handled by feasibility rules (Deb): a feasible
//! design beats any infeasible one, feasible designs compare by the objective, infeasible ones
//! by their total shortfall.
//!
//! The global stage checks a leg's constraints at the gait samples only, a little stricter
//! than the problem states them (`SAMPLING_SLACK`, 0.03 deg or mm), because extremes between
//! samples can only widen. The best members of every restart are then re-ranked by the full
//! score (continuous timing, checks refined between samples, force limits), refined by SQP
//! and polished by Nelder-Mead ([`mechanism`]).

pub mod compare;
mod continuation;
mod cost;
mod de;
mod device_fit;
mod family;
pub mod frames;
mod global;
mod inner;
mod limits;
mod linearise;
mod pareto;
mod plan;
mod points;
mod polish;
mod positions;
mod qp;
mod refine;
mod refine_device;
mod restarts;
mod run;
mod schedule;
mod search;
mod sqp;
mod walk;

pub use crate::problem::Aggregate;
pub use compare::{CompareRun, compare};
pub use de::{DeError, DifferentialEvolution};
pub use device_fit::{DeviceFit, FIT_MARGINS, FrameChoice, Unfit, fit_device, fit_frames};
pub use family::{
    FamilyOutcome, FamilyStages, Setting, optimise_family, optimise_family_from,
    optimise_family_with, weighted_share,
};
pub use global::RestartStops;
pub use pareto::{DEFAULT_LEVELS, ParetoPoint, design_forces, pareto};
pub use plan::{Plan, PlanStep, PlanTry, TwoFrames, plan, two_frames, with_adjustments};
pub use restarts::{RunResult, Schedule};
pub use run::{RunContext, Termination};
pub use schedule::{ScheduleFit, fit_schedule};
pub use search::{
    Outcome, RankedDesign, RefinementReport, Score, StageReport, Stages, Start, optimise,
    optimise_with, random_search, starts_of,
};
pub use sqp::SqpStop;

/// The most patients one search serves: the family file's limit.
pub const MAX_CASES: usize = crate::problem::MAX_PATIENTS;

/// The seed of start `index` of a problem seeded `seed`: spread by a large odd multiplier so
/// that neighbouring problem seeds do not share streams (unit test below).
pub(crate) fn start_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(index as u64)
}

/// How much stricter (deg, mm) the global stage's sampled constraints are than the problem's.
pub(crate) const SAMPLING_SLACK: f64 = 0.03;
/// Whether two searched vectors are one design: closer than `distinct` (the settings'
/// `distinct`, 0.05 by default) in the unit box of the bounds (`spans` their widths; unit test
/// below).
pub(crate) fn near(spans: &[f64], a: &[f64], b: &[f64], distinct: f64) -> bool {
    a.iter()
        .zip(b)
        .zip(spans)
        .map(|((a, b), span)| ((a - b) / span).powi(2))
        .sum::<f64>()
        .sqrt()
        < distinct
}

/// The first `count` of `list` (best first) that are not `same` as one kept before them.
pub(crate) fn pick_distinct<T>(
    list: impl IntoIterator<Item = T>,
    count: usize,
    same: impl Fn(&T, &T) -> bool,
) -> Vec<T> {
    let mut kept: Vec<T> = Vec::new();
    for cand in list {
        if !kept.iter().any(|k| same(k, &cand)) {
            kept.push(cand);
        }
        if kept.len() == count {
            break;
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_is_a_distance_in_the_unit_box_and_picking_keeps_the_first_of_each() {
        // 0.4 of a span of 10 is 0.04 < 0.05; 1.0 is 0.1
        assert!(near(&[10.0], &[1.0], &[1.4], 0.05) && !near(&[10.0], &[1.0], &[2.0], 0.05));
        let list = [1.0, 1.2, 3.0, 3.1, 9.0];
        let kept = pick_distinct(list, 10, |a: &f64, b: &f64| {
            near(&[10.0], &[*a], &[*b], 0.05)
        });
        assert_eq!(kept, [1.0, 3.0, 9.0]);
        assert_eq!(
            pick_distinct(list, 2, |a: &f64, b: &f64| a == b),
            [1.0, 1.2]
        );
    }

    #[test]
    fn start_seeds_of_neighbouring_problem_seeds_do_not_collide() {
        let mut all: Vec<u64> = (0..50u64)
            .flat_map(|s| (0..16).map(move |i| start_seed(s, i)))
            .collect();
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
        assert_eq!(start_seed(1, 3), 0x9E37_79B9_7F4A_7C15 + 3);
    }
}
