//! One run of a search as its caller and the search share it, after argmin's split of an
//! executor's state from the solver: the evaluations so far (a progress bar reads them) and a
//! flag that stops the search early. The budget's deadline and the flag end the global stage
//! alike: running restarts finish their generation, no new wave begins, and what was found is
//! refined and kept. Either makes a result that its seed alone does not reproduce, which
//! [`Termination`] says.

use crate::problem::Budget;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// What a running search shares with its caller: evaluations so far and a stop flag.
///
/// ```
/// use exosynth::optimise::RunContext;
/// let run = RunContext::default();
/// assert_eq!(run.evaluations(), 0);
/// run.stop();
/// assert!(run.stop_requested());
/// ```
#[derive(Debug, Default)]
pub struct RunContext {
    /// Objective evaluations so far, across every thread.
    pub progress: AtomicU64,
    stop: Arc<AtomicBool>,
}

impl RunContext {
    /// Evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.progress.load(Ordering::Relaxed)
    }

    /// Asks the search to stop early (from another thread, or a signal handler through
    /// [`RunContext::stop_flag`]).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Whether a stop was asked for.
    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// The flag itself, for a handler that outlives the borrow (a Ctrl-C handler).
    ///
    /// ```
    /// let run = exosynth::optimise::RunContext::default();
    /// run.stop_flag().store(true, std::sync::atomic::Ordering::Relaxed);
    /// assert!(run.stop_requested());
    /// ```
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// The clock of a search under `budget`: its deadline (from the budget's seconds, counted
    /// from now) and this run's stop flag.
    pub(super) fn clock(&self, budget: &Budget) -> Clock {
        Clock {
            deadline: budget
                .seconds
                .map(|s| Instant::now() + Duration::from_secs_f64(s)),
            stop: self.stop.clone(),
        }
    }
}

/// When a search must end before its evaluations are spent: a deadline, a stop flag.
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    deadline: Option<Instant>,
    stop: Arc<AtomicBool>,
}

impl Clock {
    /// The deadline, if the budget has seconds.
    pub(crate) fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    /// The stop flag.
    pub(crate) fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// Whether the search must end now.
    pub(crate) fn expired(&self) -> bool {
        self.stop.load(Ordering::Relaxed) || self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// How a search ended, as clarabel's solver status says how a solve did.
///
/// ```
/// use exosynth::optimise::Termination;
/// assert!(Termination::Budget.reproducible());
/// assert!(!Termination::Deadline.reproducible() && !Termination::Requested.reproducible());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Its evaluation budget spent (or every restart stagnated first).
    Budget,
    /// Its time budget ran out.
    Deadline,
    /// The caller stopped it.
    Requested,
}

impl Termination {
    /// Whether the same problem and seed give the same result again.
    pub fn reproducible(self) -> bool {
        self == Termination::Budget
    }

    /// The ending of a run whose global stage ended `at_deadline` (any restart cut short).
    pub(super) fn of(run: &RunContext, at_deadline: bool) -> Self {
        if run.stop_requested() {
            Termination::Requested
        } else if at_deadline {
            Termination::Deadline
        } else {
            Termination::Budget
        }
    }
}
