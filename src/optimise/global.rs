//! The pieces of the global stage: the plan of its restarts (population, schedule, deadline),
//! one restart of differential evolution, stopped when it stagnates, and the summary of every
//! start's restarts. [`super::search::global_stage`] puts them together.
//!
//! A restart with a small population (5 per dimension) settles in one basin within some
//! 20,000 evaluations and stops there on stagnation; a long run would only polish it, which
//! the local refinement does for a few hundred evaluations' cost. So the budget buys many
//! restarts, and most of them go to the starts whose results are best so far.

use super::DeError;
use super::run::Clock;
use super::{DifferentialEvolution, RunResult, Schedule};
use crate::Error;
use crate::problem::{Budget, SearchSettings};
use argmin::core::{CostFunction, Executor, TerminationReason, TerminationStatus};

/// The plan of a global stage over `dimensions` searched variables: each restart's population
/// (5 per dimension, at least 20, by default), the schedule that shares out the budget's
/// evaluations.
pub(super) fn plan(
    dimensions: usize,
    budget: &Budget,
    settings: &SearchSettings,
) -> (usize, Schedule) {
    let population = (settings.population_per_dimension * dimensions).max(settings.min_population);
    let schedule = Schedule {
        min_run: settings.min_generations * population as u64,
        ..Schedule::new(budget.evaluations)
    };
    (population, schedule)
}

/// What the restarts of one start did, summed.
pub(super) struct StartSummary {
    /// Evaluations over its restarts.
    pub(super) evaluations: u64,
    /// How its restarts stopped.
    pub(super) stopped: RestartStops,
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
            stopped: RestartStops {
                restarts: mine.len(),
                stagnated: count(Stop::Stagnated),
                at_cap: count(Stop::Cap),
                at_deadline: count(Stop::Deadline),
            },
            best,
            history,
        });
    }
    pool.sort_by(|a, b| a.0.total_cmp(&b.0));
    (summaries, pool)
}

/// How one start's restarts of differential evolution stopped, counted.
///
/// ```
/// use exosynth::optimise::RestartStops;
/// let s = RestartStops { restarts: 3, stagnated: 2, at_cap: 1, at_deadline: 0 };
/// assert_eq!(s.to_string(), "3 restarts: 2 stagnated, 1 at their cap, 0 at the deadline");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct RestartStops {
    /// Restarts run.
    pub restarts: usize,
    /// Those whose best stopped improving.
    pub stagnated: usize,
    /// Those that spent their share of the budget.
    pub at_cap: usize,
    /// Those cut short by the time budget or a stop.
    pub at_deadline: usize,
}

impl std::fmt::Display for RestartStops {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} restarts: {} stagnated, {} at their cap, {} at the deadline",
            self.restarts, self.stagnated, self.at_cap, self.at_deadline
        )
    }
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
/// the population, the seed, the clock and the search's settings.
pub(super) struct RestartSpec<'a> {
    bounds: &'a [(f64, f64)],
    periodic: &'a [usize],
    population: usize,
    seed: u64,
    clock: &'a Clock,
    tolerance: f64,
    settings: &'a SearchSettings,
}

impl Restart {
    /// The settings of one restart.
    pub(super) fn spec<'a>(
        bounds: &'a [(f64, f64)],
        periodic: &'a [usize],
        population: usize,
        seed: u64,
        clock: &'a Clock,
        settings: &'a SearchSettings,
    ) -> RestartSpec<'a> {
        RestartSpec {
            bounds,
            periodic,
            population,
            seed,
            clock,
            tolerance: settings.stagnation_tolerance,
            settings,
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
            .and_then(|d| d.with_stagnation(self.settings.stagnation_generations, self.tolerance))
            .map_err(solver)?;
        for &i in self.periodic {
            de = de.with_periodic(i).map_err(solver)?;
        }
        if let Some(x) = member {
            de = de.with_member(x).map_err(solver)?;
        }
        if let Some(d) = self.clock.deadline() {
            de = de.with_deadline(d);
        }
        de = de.with_stop(self.clock.stop_flag());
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
                    .take(self.settings.candidates_per_run)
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
