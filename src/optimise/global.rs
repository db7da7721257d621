//! The pieces of the global stage: the plan of its restarts (population, schedule, deadline),
//! one restart of differential evolution, stopped when it stagnates, and the summary of every
//! start's restarts. [`super::search::global_stage`] puts them together.
//!
//! A restart with a small population (5 per dimension) settles in one basin within some
//! 20,000 evaluations and stops there on stagnation; a long run would only polish it, which
//! the local refinement does for a few hundred evaluations' cost. So the budget buys many
//! restarts, and most of them go to the starts whose results are best so far.

use super::DeError;
use super::{DifferentialEvolution, RunResult, Schedule};
use crate::Error;
use crate::problem::Budget;
use argmin::core::{CostFunction, Executor, TerminationReason, TerminationStatus};
use std::time::{Duration, Instant};

/// Members of each restart's final population re-evaluated with the full metrics.
const CANDIDATES_PER_RUN: usize = 4;
/// Population of each restart, per searched dimension (at least 20 in all).
const POPULATION_PER_DIMENSION: usize = 5;
/// A restart stops when its best key improved by at most [`STAGNATION_TOLERANCE`] over this
/// many generations.
const STAGNATION_GENERATIONS: usize = 30;
/// In rank-key units: mm of path RMS, or deg + mm of shortfall.
pub(super) const STAGNATION_TOLERANCE: f64 = 0.01;
/// A wave whose restarts would get fewer generations than this is not started.
const MIN_GENERATIONS: u64 = 40;

/// The plan of a global stage over `dimensions` searched variables: each restart's population
/// (5 per dimension, at least 20), the schedule that shares out the budget's evaluations, and
/// the deadline its seconds set.
pub(super) fn plan(dimensions: usize, budget: &Budget) -> (usize, Schedule, Option<Instant>) {
    let population = (POPULATION_PER_DIMENSION * dimensions).max(20);
    let schedule = Schedule {
        min_run: MIN_GENERATIONS * population as u64,
        ..Schedule::new(budget.evaluations)
    };
    let deadline = budget
        .seconds
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    (population, schedule, deadline)
}

/// What the restarts of one start did, summed.
pub(super) struct StartSummary {
    /// Evaluations over its restarts.
    pub(super) evaluations: u64,
    /// How its restarts stopped.
    pub(super) stopped: String,
    /// Its best key.
    pub(super) best: f64,
    /// (evaluations, best key so far) over its restarts in turn.
    pub(super) history: Vec<(u64, f64)>,
}

/// The best members of every restart: (key, start index, searched vector).
pub(super) type Pool = Vec<(f64, usize, Vec<f64>)>;

/// Each start's summary, and the pool of every restart's best members as (key, start, x),
/// best first by key (ties keep start and restart order).
pub(super) fn summarise(
    done: &[(usize, RunResult<Restart>)],
    starts: usize,
) -> (Vec<StartSummary>, Pool) {
    let mut summaries = Vec::with_capacity(starts);
    let mut pool: Pool = Vec::new();
    for si in 0..starts {
        let mine: Vec<&RunResult<Restart>> =
            done.iter().filter(|r| r.0 == si).map(|r| &r.1).collect();
        // The start's convergence: best so far over its restarts, evaluations summed.
        let mut history = Vec::new();
        let (mut offset, mut best) = (0u64, f64::INFINITY);
        for r in &mine {
            for &(e, k) in &r.payload.history {
                best = best.min(k);
                history.push((offset + e, best));
            }
            offset += r.evaluations;
            pool.extend(r.payload.members.iter().map(|(k, x)| (*k, si, x.clone())));
        }
        let count = |s: Stop| mine.iter().filter(|r| r.payload.stop == s).count();
        summaries.push(StartSummary {
            evaluations: offset,
            stopped: format!(
                "{} restarts: {} stagnated, {} at their cap, {} at the deadline",
                mine.len(),
                count(Stop::Stagnated),
                count(Stop::Cap),
                count(Stop::Deadline)
            ),
            best,
            history,
        });
    }
    pool.sort_by(|a, b| a.0.total_cmp(&b.0));
    (summaries, pool)
}

/// Why a restart stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Stop {
    /// Its best stopped improving.
    Stagnated,
    /// It spent its share of the budget.
    Cap,
    /// The problem's time budget ran out.
    Deadline,
}

/// One restart's settings: the searched box, which variables are periodic (phase angles),
/// the population, the seed and the deadline.
pub(super) struct RestartSpec<'a> {
    bounds: &'a [(f64, f64)],
    periodic: &'a [usize],
    population: usize,
    seed: u64,
    deadline: Option<Instant>,
    tolerance: f64,
}

impl Restart {
    /// The settings of one restart.
    pub(super) fn spec<'a>(
        bounds: &'a [(f64, f64)],
        periodic: &'a [usize],
        population: usize,
        seed: u64,
        deadline: Option<Instant>,
    ) -> RestartSpec<'a> {
        RestartSpec {
            bounds,
            periodic,
            population,
            seed,
            deadline,
            tolerance: STAGNATION_TOLERANCE,
        }
    }
}

impl RestartSpec<'_> {
    /// The same restart, stopped when its best improved by at most `tolerance` (in key
    /// units) over the stagnation window.
    pub(super) fn with_tolerance(self, tolerance: f64) -> Self {
        RestartSpec { tolerance, ..self }
    }

    /// Runs differential evolution on `cost` until it stagnates, spends `cap` evaluations or
    /// meets the deadline; `member` (a known design) joins its first population.
    pub(super) fn run<C>(
        &self,
        cost: C,
        member: Option<Vec<f64>>,
        cap: u64,
    ) -> Result<RunResult<Restart>, Error>
    where
        C: CostFunction<Param = Vec<f64>, Output = f64>,
    {
        let solver = |e: DeError| Error::Solver(e.to_string());
        let mut de = DifferentialEvolution::new(self.bounds.to_vec(), self.seed)
            .and_then(|d| d.with_population_size(self.population))
            .and_then(|d| d.with_stagnation(STAGNATION_GENERATIONS, self.tolerance))
            .map_err(solver)?;
        for &i in self.periodic {
            de = de.with_periodic(i).map_err(solver)?;
        }
        if let Some(x) = member {
            de = de.with_member(x).map_err(solver)?;
        }
        if let Some(d) = self.deadline {
            de = de.with_deadline(d);
        }
        let generations = (cap / self.population as u64).saturating_sub(1).max(1);
        let res = Executor::new(cost, de)
            .configure(|s| s.max_iters(generations))
            .timer(false)
            .run()
            .map_err(|e| Error::Solver(e.to_string()))?;
        let stop = match &res.state().termination_status {
            TerminationStatus::Terminated(
                TerminationReason::SolverExit(_) | TerminationReason::SolverConverged,
            ) => Stop::Stagnated,
            TerminationStatus::Terminated(TerminationReason::Timeout) => Stop::Deadline,
            _ => Stop::Cap,
        };
        let solver = res.solver;
        let history = solver.history().to_vec();
        Ok(RunResult {
            best: history.last().map(|h| h.1).unwrap_or(f64::INFINITY),
            evaluations: history.last().map(|h| h.0).unwrap_or(0),
            payload: Restart {
                history,
                stop,
                members: solver
                    .ranked_population()
                    .into_iter()
                    .take(CANDIDATES_PER_RUN)
                    .collect(),
            },
        })
    }
}

/// What the global stage keeps of one restart.
pub(super) struct Restart {
    /// (evaluations, best key) after each generation.
    pub(super) history: Vec<(u64, f64)>,
    /// Why it stopped.
    pub(super) stop: Stop,
    /// The best members of its final population, with their keys.
    pub(super) members: Vec<(f64, Vec<f64>)>,
}
