//! The inner optimisation of a family: for a fixed device, one patient's phase offset and
//! settings of the device's adjustments. Each patient is independent of the others once the
//! device is fixed, so the patients are settled one by one (and in parallel by the caller).
//!
//! The search is a small differential evolution over the patient's block (at most four
//! numbers) that starts from the block the global stage found, on the global stage's sampled
//! objective; it can only end at or below that block's key.

use super::{Aggregate, Case, DifferentialEvolution, GlobalCost, Layout, Start};
use crate::Error;
use crate::linkage::Linkage;
use crate::problem::SynthesisProblem;
use argmin::core::{CostFunction, Error as ArgminError, Executor};
use std::cell::RefCell;
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;

/// Objective evaluations spent on one patient's settings.
pub(crate) const INNER_EVALUATIONS: u64 = 3000;

struct InnerCost<'a> {
    problem: &'a SynthesisProblem,
    layout: Layout<'a>,
    device: [f64; 11],
    case: &'a Case,
    start: Start,
    linkage: RefCell<Linkage>,
}

impl CostFunction for InnerCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, block: &Vec<f64>) -> Result<f64, ArgminError> {
        let mut all = self.device;
        for (a, s) in self.layout.adjustments.iter().zip(&block[1..]) {
            a.apply(&mut all, *s);
        }
        let design = self.problem.design(
            &all,
            self.case.thigh_mm,
            self.case.shank_mm,
            self.start.mode_b,
            self.start.mode_g,
        );
        let mut linkage = self.linkage.borrow_mut();
        design.retune(&mut linkage);
        Ok(self
            .case
            .quick
            .score(&linkage, design.forward, block[0], self.start.direction)
            .rank()
            .key())
    }
}

/// Patient `k`'s best block (phase offset, then settings) for the device of `x`, searched from
/// the block `x` holds: `x` with that block replaced, and the evaluations spent.
/// Deterministic for a given seed.
pub(crate) fn settle(
    problem: &SynthesisProblem,
    layout: Layout<'_>,
    case: &Case,
    start: Start,
    x: &[f64],
    k: usize,
    seed: u64,
) -> Result<(Vec<f64>, u64), Error> {
    let width = 1 + layout.adjustments.len();
    let at = layout.block(k);
    let linkage = super::template_design(problem, case.thigh_mm, case.shank_mm)
        .linkage()
        .map_err(|e| Error::Solver(format!("the template design does not assemble: {e}")))?;
    let cost = InnerCost {
        problem,
        layout,
        device: problem.full_parameters(&x[..layout.nfree]),
        case,
        start,
        linkage: RefCell::new(linkage),
    };
    let de = DifferentialEvolution::new(layout.block_bounds(), seed)
        .and_then(|d| d.with_periodic(0))
        .and_then(|d| d.with_member(x[at..at + width].to_vec()))
        .map_err(|e| Error::Solver(e.to_string()))?;
    let (best, spent) = best_within(cost, de, INNER_EVALUATIONS)?;
    let mut out = x.to_vec();
    out[at..at + width].copy_from_slice(&best);
    Ok((out, spent))
}

/// The other half of a block-coordinate step: the device's shared dimensions and every
/// patient's phase offset searched again with each patient's settings held where `x` has them
/// (their bounds collapse to the one value, which differential evolution then never moves),
/// starting from `x`. Returns the best vector found, never worse than `x` on the sampled
/// objective, and the evaluations spent.
#[allow(clippy::too_many_arguments)]
pub(crate) fn polish_device(
    problem: &SynthesisProblem,
    cases: &[Case],
    layout: Layout<'_>,
    aggregate: Aggregate,
    start: Start,
    x: &[f64],
    budget: u64,
    seed: u64,
    progress: &AtomicU64,
) -> Result<(Vec<f64>, u64), Error> {
    let mut bounds = problem.free_bounds();
    for k in 0..cases.len() {
        bounds.push((0.0, TAU));
        let first = layout.block(k) + 1;
        bounds.extend(
            x[first..first + layout.adjustments.len()]
                .iter()
                .map(|&v| (v, v)),
        );
    }
    let searched = layout.nfree + cases.len();
    let cost = GlobalCost::new(problem, cases, layout, aggregate, start, progress)?;
    let mut de = DifferentialEvolution::new(bounds, seed)
        .and_then(|d| d.with_population_size((10 * searched).max(20)))
        .and_then(|d| d.with_member(x.to_vec()))
        .map_err(|e| Error::Solver(e.to_string()))?;
    for k in 0..cases.len() {
        de = de
            .with_periodic(layout.block(k))
            .map_err(|e| Error::Solver(e.to_string()))?;
    }
    best_within(cost, de, budget)
}

/// Runs `de` on `cost` for about `budget` evaluations (the first population included); its
/// best member and the evaluations spent.
fn best_within<C>(cost: C, de: DifferentialEvolution, budget: u64) -> Result<(Vec<f64>, u64), Error>
where
    C: CostFunction<Param = Vec<f64>, Output = f64>,
{
    let generations = (budget / de.population_size() as u64)
        .saturating_sub(1)
        .max(1);
    let res = Executor::new(cost, de)
        .configure(|s| s.max_iters(generations))
        .timer(false)
        .run()
        .map_err(|e| Error::Solver(e.to_string()))?;
    let spent = res.solver.history().last().map_or(0, |h| h.0);
    let best = res
        .solver
        .ranked_population()
        .into_iter()
        .next()
        .map(|(_, b)| b)
        .ok_or_else(|| Error::Solver("the search kept no member".into()))?;
    Ok((best, spent))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::QuickFit;
    use crate::linkage::AssemblyMode::Minus;
    use crate::problem::{Adjustment, parse_synthesis_problem};

    /// From any start, the settled block scores no worse than the block it started from, and
    /// keeps the shared dimensions untouched.
    #[test]
    fn settling_never_makes_a_patient_worse() {
        let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
        let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
        let adjustments = [
            Adjustment::Length {
                parameter: "AB",
                travel_mm: 40.0,
            },
            Adjustment::Slot {
                slot_deg: 90.0,
                travel_mm: 40.0,
            },
        ];
        let target = p.patient.target().unwrap();
        let sizes = p.patient.patient().unwrap();
        let case = Case {
            quick: QuickFit::new(&target, p.constraints.tightened(0.03)),
            thigh_mm: sizes.thigh_mm,
            shank_mm: sizes.shank_mm,
            weight: 1.0,
        };
        let layout = Layout {
            nfree: p.free_count(),
            adjustments: &adjustments,
        };
        let start = Start {
            mode_b: Minus,
            mode_g: Minus,
            direction: 1,
            seed: 0,
        };
        let bounds = p.free_bounds();
        let key = |x: &[f64]| {
            let cost = InnerCost {
                problem: &p,
                layout,
                device: p.full_parameters(&x[..layout.nfree]),
                case: &case,
                start,
                linkage: RefCell::new(
                    super::super::template_design(&p, case.thigh_mm, case.shank_mm)
                        .linkage()
                        .unwrap(),
                ),
            };
            cost.cost(&x[layout.nfree..].to_vec()).unwrap()
        };
        let mut improved = 0;
        for trial in 0..12u64 {
            // a spread of devices across the bounds, the patient's block at mid-travel
            let t = (trial as f64 + 0.5) / 12.0;
            let mut x: Vec<f64> = bounds
                .iter()
                .enumerate()
                .map(|(i, (lo, hi))| lo + (hi - lo) * ((t + 0.37 * i as f64) % 1.0))
                .collect();
            x.extend([1.0, 0.0, 0.0]);
            let (y, spent) = settle(&p, layout, &case, start, &x, 0, trial).unwrap();
            assert_eq!(&y[..layout.nfree], &x[..layout.nfree]);
            assert!(spent > 0 && spent <= INNER_EVALUATIONS);
            assert!((-20.0..=20.0).contains(&y[layout.nfree + 1]));
            let (before, after) = (key(&x), key(&y));
            assert!(after <= before, "{after} > {before}");
            improved += usize::from(after < before);
        }
        assert!(improved > 0, "the inner search never improved a block");
    }
}
