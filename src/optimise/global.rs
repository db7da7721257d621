//! The global stage: restarts of differential evolution per start, shared out by a
//! [`Schedule`], each stopped when it stagnates.

use super::DeError;
use super::{
    Aggregate, Candidate, Case, DifferentialEvolution, GlobalCost, Layout, MAX_CASES, RunResult,
    Schedule, StageReport, starts,
};
use crate::Error;
use crate::problem::SynthesisProblem;
use argmin::core::{CostFunction, Executor, TerminationReason, TerminationStatus};
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;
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

/// The global stage: independent differential-evolution restarts per start, over the shared
/// dimensions and each patient's phase offset, shared out by a [`Schedule`].
///
/// A restart with a small population (5 per dimension) settles in one basin within some
/// 20,000 evaluations and stops there on stagnation; a long run would only polish it, which
/// the local refinement does for a few hundred evaluations' cost. So the budget buys many
/// restarts, and most of them go to the starts whose results are best so far. `seeds` are
/// known designs (a searched vector for a start): each goes into the first population of its
/// own restart of its start, which then ends no worse. Returns each start's report and the
/// best members of every restart, best first by the stage's own key.
pub(super) fn global_stage(
    problem: &SynthesisProblem,
    cases: &[Case],
    aggregate: Aggregate,
    progress: &AtomicU64,
    seeds: &[Candidate],
) -> Result<(Vec<StageReport>, Vec<Candidate>), Error> {
    if cases.is_empty() || cases.len() > MAX_CASES {
        return Err(Error::Solver(format!(
            "a search serves 1 to {MAX_CASES} patients, got {}",
            cases.len()
        )));
    }
    let starts = starts(problem);
    let mut bounds = problem.free_bounds();
    let layout = Layout {
        nfree: bounds.len(),
        adjustments: &[],
    };
    // one phase offset per patient
    bounds.extend(std::iter::repeat_n((0.0, TAU), cases.len()));
    let (population, schedule, deadline) = plan(bounds.len(), &problem.budget);
    // One restart of a start: its index among the start's restarts gives its seed and its
    // seed design, if the start has that many.
    let run = |si: usize, index: usize, cap: u64| -> Result<RunResult<Restart>, Error> {
        let start = starts[si];
        let cost = GlobalCost::new(problem, cases, layout, aggregate, start, progress)?;
        let seed = start
            .seed
            .wrapping_add((index as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9));
        let periodic: Vec<usize> = (0..cases.len()).map(|k| layout.block(k)).collect();
        let mut mine = seeds.iter().filter(|(s, _)| {
            (s.mode_b, s.mode_g, s.direction) == (start.mode_b, start.mode_g, start.direction)
        });
        let restart = Restart::spec(&bounds, &periodic, population, seed, deadline);
        restart.run(cost, mine.nth(index).map(|(_, x)| x.clone()), cap)
    };
    let done = schedule.run(starts.len(), deadline, run)?;
    let (summaries, pool) = summarise(&done, starts.len());
    let stages = starts
        .iter()
        .zip(summaries)
        .map(|(start, s)| StageReport {
            start: *start,
            evaluations: s.evaluations,
            stopped: s.stopped,
            best: crate::fit::Rank::from_key(s.best),
            history: s.history,
        })
        .collect();
    Ok((
        stages,
        pool.into_iter().map(|(_, si, x)| (starts[si], x)).collect(),
    ))
}

/// The plan of a global stage over `dimensions` searched variables: each restart's population
/// (5 per dimension, at least 20), the schedule that shares out the budget's evaluations, and
/// the deadline its seconds set.
pub(super) fn plan(
    dimensions: usize,
    budget: &crate::problem::Budget,
) -> (usize, Schedule, Option<Instant>) {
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
