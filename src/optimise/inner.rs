//! The inner optimisation of a family: for a fixed device, one patient's phase offset and
//! settings of the device's adjustments. Each patient is independent of the others once the
//! device is fixed, so the patients are settled one by one (and in parallel by the caller).
//!
//! The search is a small differential evolution over the patient's block (its phase and one
//! setting per adjustment) that starts from the block the caller holds, on the global stage's
//! sampled objective; it can only end at or below that block's key.

use super::DifferentialEvolution;
use super::cost::{Cost, Prepared, leg_case, leg_goal};
use super::family::Scoring;
use super::search::Start;
use crate::Error;
use crate::problem::Aggregate;
use argmin::core::{CostFunction, Error as ArgminError, Executor};
use std::sync::atomic::AtomicU64;

/// One patient's block scored with the device's shared dimensions held.
struct BlockCost<'a> {
    cost: Cost<'a>,
    shared: Vec<f64>,
}

impl CostFunction for BlockCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, block: &Vec<f64>) -> Result<f64, ArgminError> {
        let whole: Vec<f64> = self.shared.iter().chain(block).copied().collect();
        Ok(self.cost.rank(&whole).key())
    }
}

/// Patient `k`'s best block (phase offset, then settings) for the device of `x` (the
/// adjustable layout of `s`), searched from the block `x` holds, with the constraints
/// tightened by `margin` (deg or mm): `x` with that block replaced, and the evaluations spent.
/// Deterministic for a given seed.
pub(crate) fn settle(
    s: &Scoring,
    start: &Start,
    x: &[f64],
    k: usize,
    margin: f64,
    seed: u64,
) -> Result<(Vec<f64>, u64), Error> {
    let p = &s.family.problem;
    let Prepared::Leg { cases, .. } = &s.goal else {
        return Err(Error::Solver("a family needs a leg goal".into()));
    };
    let width = 1 + s.family.adjustments.len();
    let at = s.block(k);
    let mut case = leg_case(p, cases[k].target, cases[k].modules);
    case.quick = crate::fit::QuickFit::new(cases[k].target, p.constraints().tightened(margin));
    let alone = leg_goal(
        p,
        vec![case],
        vec![1.0],
        Aggregate::Worst,
        &s.family.adjustments,
    )?;
    let mut own = s.bounds[..s.nfree].to_vec();
    own.extend_from_slice(&s.bounds[at..at + width]);
    let counter = AtomicU64::new(0);
    let cost = BlockCost {
        cost: Cost::new(p, &alone, start.clone(), &own, false, &counter)?,
        shared: x[..s.nfree].to_vec(),
    };
    let de = DifferentialEvolution::new(own[s.nfree..].to_vec(), seed)
        .and_then(|d| d.with_periodic(0))
        .and_then(|d| d.with_member(x[at..at + width].to_vec()))
        .map_err(|e| Error::Solver(e.to_string()))?;
    let (best, spent) = best_within(cost, de, p.settings.inner_evaluations)?;
    let mut out = x.to_vec();
    out[at..at + width].copy_from_slice(&best);
    Ok((out, spent))
}

/// The other half of a block-coordinate step: the device's shared dimensions and every
/// patient's phase offset searched again with each patient's settings held where `x` has them
/// (their bounds collapse to the one value, which differential evolution then never moves),
/// starting from `x`. Returns the best vector found, never worse than `x` on the sampled
/// objective, and the evaluations spent.
pub(crate) fn polish_device(
    s: &Scoring,
    start: &Start,
    x: &[f64],
    budget: u64,
    seed: u64,
    progress: &AtomicU64,
) -> Result<(Vec<f64>, u64), Error> {
    let m = s.family.adjustments.len();
    let n = s.targets.len();
    let mut bounds = s.bounds.clone();
    for k in 0..n {
        let first = s.block(k) + 1;
        for (b, v) in bounds[first..first + m]
            .iter_mut()
            .zip(&x[first..first + m])
        {
            *b = (*v, *v);
        }
    }
    let searched = s.nfree + n;
    let p = &s.family.problem;
    let cost = Cost::new(p, &s.goal, start.clone(), &bounds, false, progress)?;
    let mut de = DifferentialEvolution::new(bounds.clone(), seed)
        .and_then(|d| d.with_population_size((10 * searched).max(20)))
        .and_then(|d| d.with_member(x.to_vec()))
        .map_err(|e| Error::Solver(e.to_string()))?;
    for k in 0..n {
        de = de
            .with_periodic(s.block(k))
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
        .configure(|c| c.max_iters(generations))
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
