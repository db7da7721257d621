//! A deterministic restart schedule for a global search with several arms (an arm is what a
//! restart is drawn from: for the leg, a start, that is assembly modes and crank direction).
//!
//! A short local-basin search such as a small-population DE that stops on stagnation lands in
//! one basin per restart. The budget buys many restarts, in waves: each wave gives a number of
//! restarts to each of the arms with the best results so far, and the waves narrow (every arm,
//! then the best 6, the best 4, then the best 3 until the budget is spent), a successive
//! halving that gives an arm whose first restarts were unlucky more chances before it is
//! dropped. Which arms get a wave depends only on results already in, and each restart knows
//! its arm and its index within the arm (its seed derives from them), so the outcome does not
//! depend on the number of threads that run a wave.

use rayon::prelude::*;

/// What a restart reports to the schedule, with what the caller wants kept of it.
///
/// ```
/// let r = exosynth::optimise::RunResult { best: 1.5, evaluations: 400, payload: "x" };
/// assert_eq!(r.payload, "x");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult<T> {
    /// The best cost the restart reached.
    pub best: f64,
    /// Evaluations it spent.
    pub evaluations: u64,
    /// Whatever the caller keeps of it.
    pub payload: T,
}

/// The schedule's settings.
///
/// ```
/// use exosynth::optimise::Schedule;
/// let s = Schedule::new(1_000_000);
/// assert_eq!(s.cap, 1_000_000 / 16);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schedule {
    /// Evaluations to spend in all (a wave may overrun it by at most its own last restarts).
    pub budget: u64,
    /// Evaluations one restart may spend at most.
    pub cap: u64,
    /// The waves: (arms, restarts per arm), the arms being the best so far; the last wave
    /// repeats until the budget is spent.
    pub waves: Vec<(usize, usize)>,
    /// A wave whose restarts would each get fewer evaluations than this is not started.
    pub min_run: u64,
}

impl Schedule {
    /// The schedule the optimiser uses for a budget: a restart may spend a sixteenth of it;
    /// 2 restarts of every arm, then 2 of each of the best 6, then 2 of each of the best 4,
    /// then 2 of each of the best 3 until the budget is spent.
    ///
    /// ```
    /// let s = exosynth::optimise::Schedule::new(300_000);
    /// assert_eq!(s.waves.last(), Some(&(3, 2)));
    /// ```
    pub fn new(budget: u64) -> Self {
        Schedule {
            budget,
            cap: budget / 16,
            waves: vec![(usize::MAX, 2), (6, 2), (4, 2), (3, 2)],
            min_run: 1,
        }
    }

    /// Runs the schedule over `arms` arms. `run(arm, index, cap)` makes restart `index` of
    /// `arm` with at most `cap` evaluations. Returns every restart as (arm, result), in the
    /// order they were scheduled. No new wave starts once `expired()` says so (a deadline
    /// passed, a stop asked for).
    ///
    /// ```
    /// use exosynth::optimise::{RunResult, Schedule};
    /// // Arm 2 is the best; after the first wave, the waves go to the best three arms.
    /// let s = Schedule { budget: 10_000, cap: 100, waves: vec![(5, 1), (3, 2)], min_run: 10 };
    /// let done = s
    ///     .run(5, || false, |arm, index, cap| {
    ///         Ok::<_, ()>(RunResult { best: (arm as f64 - 2.0).abs(), evaluations: cap, payload: index })
    ///     })
    ///     .unwrap();
    /// let spent: u64 = done.iter().map(|r| r.1.evaluations).sum();
    /// assert!((9_900..=10_000).contains(&spent));
    /// assert!(done[5..].iter().all(|(arm, _)| (1..=3).contains(arm)));
    /// ```
    pub fn run<T, E, F>(
        &self,
        arms: usize,
        expired: impl Fn() -> bool,
        run: F,
    ) -> Result<Vec<(usize, RunResult<T>)>, E>
    where
        T: Send,
        E: Send,
        F: Fn(usize, usize, u64) -> Result<RunResult<T>, E> + Sync,
    {
        let mut done: Vec<(usize, RunResult<T>)> = Vec::new();
        if arms == 0 || self.waves.is_empty() {
            return Ok(done);
        }
        let mut count = vec![0usize; arms];
        let mut spent = 0u64;
        for w in 0.. {
            let (width, each) = self.waves[w.min(self.waves.len() - 1)];
            // The arms in order of their best result so far (ties: arm order).
            let mut best = vec![f64::INFINITY; arms];
            for (arm, r) in &done {
                best[*arm] = best[*arm].min(r.best);
            }
            let mut order: Vec<usize> = (0..arms).collect();
            order.sort_by(|&a, &b| best[a].total_cmp(&best[b]));
            let chosen = &order[..width.clamp(1, arms)];
            let jobs: Vec<(usize, usize)> = (0..each.max(1))
                .flat_map(|_| chosen.iter().copied())
                .map(|arm| {
                    count[arm] += 1;
                    (arm, count[arm] - 1)
                })
                .collect();
            let left = self.budget.saturating_sub(spent);
            let cap = self.cap.min(left / jobs.len() as u64).max(1);
            let results: Vec<RunResult<T>> = jobs
                .par_iter()
                .map(|&(arm, index)| run(arm, index, cap))
                .collect::<Result<_, _>>()?;
            spent += results.iter().map(|r| r.evaluations).sum::<u64>();
            done.extend(jobs.iter().map(|j| j.0).zip(results));
            let left = self.budget.saturating_sub(spent);
            let (next_width, next_each) = self.waves[(w + 1).min(self.waves.len() - 1)];
            let next = (next_width.clamp(1, arms) * next_each.max(1)) as u64;
            if expired() || left / next < self.min_run.max(1) {
                break;
            }
        }
        Ok(done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimise::DifferentialEvolution;
    use argmin::core::{CostFunction, Error, Executor};

    /// Schwefel in 10 dimensions: the global minimum (0) sits near a corner, far from the
    /// next-best basins, the classic trap for a search that converges once.
    struct Schwefel;
    impl CostFunction for Schwefel {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
            Ok(418.982_887_272_433_8 * x.len() as f64
                - x.iter().map(|v| v * v.abs().sqrt().sin()).sum::<f64>())
        }
    }

    fn de_best<C>(cost: C, de: DifferentialEvolution, generations: u64) -> (f64, u64)
    where
        C: CostFunction<Param = Vec<f64>, Output = f64>,
    {
        let res = Executor::new(cost, de)
            .configure(|s| s.max_iters(generations))
            .timer(false)
            .run()
            .unwrap();
        let h = res.solver.history().last().copied().unwrap();
        (h.1, h.0)
    }

    /// The schedule's restarts (population 5 per dimension, stopped on stagnation) against
    /// one plain DE run (population 10 per dimension) on the same budget, over 10 seeds each.
    fn compare<C: CostFunction<Param = Vec<f64>, Output = f64> + Sync>(
        cost: impl Fn() -> C + Sync,
        bounds: (f64, f64),
        budget: u64,
    ) -> (Vec<f64>, Vec<f64>) {
        let dims = 10;
        let mut plain = Vec::new();
        let mut restarted = Vec::new();
        for seed in 0..10u64 {
            let de = DifferentialEvolution::new(vec![bounds; dims], seed).unwrap();
            let pop = de.population_size() as u64;
            plain.push(de_best(cost(), de, budget / pop - 1).0);
            let schedule = Schedule::new(budget);
            let done = schedule
                .run(
                    1,
                    || false,
                    |_, index, cap| {
                        let de = DifferentialEvolution::new(
                            vec![bounds; dims],
                            seed * 1000 + index as u64,
                        )
                        .unwrap()
                        .with_population_size(5 * dims)
                        .unwrap()
                        .with_stagnation(30, 1e-6)
                        .unwrap();
                        let (best, evaluations) =
                            de_best(cost(), de, (cap / 50).saturating_sub(1).max(1));
                        Ok::<_, ()>(RunResult {
                            best,
                            evaluations,
                            payload: (),
                        })
                    },
                )
                .unwrap();
            let spent: u64 = done.iter().map(|d| d.1.evaluations).sum();
            assert!(spent <= budget + budget / 16, "spent {spent} of {budget}");
            restarted.push(done.iter().map(|d| d.1.best).fold(f64::INFINITY, f64::min));
        }
        plain.sort_by(f64::total_cmp);
        restarted.sort_by(f64::total_cmp);
        (plain, restarted)
    }

    /// Two basins in 10 dimensions: a broad one of depth 1 centred in the box, and a narrow
    /// one of depth 0 in a corner region of the first two coordinates (the others shared),
    /// as the leg's best basins sit at the bounds of a few dimensions.
    struct Decoy;
    impl CostFunction for Decoy {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
            let rest: f64 = x[2..].iter().map(|v| (v - 0.3) * (v - 0.3)).sum();
            let broad = 1.0 + 0.5 * (x[0] * x[0] + x[1] * x[1]);
            let corner = ((x[0] - 0.9).powi(2) + (x[1] + 0.9).powi(2)) / 0.04;
            Ok(broad.min(corner) + rest)
        }
    }

    #[test]
    fn restarts_find_the_narrow_basin_that_one_long_run_misses() {
        // Plain DE settles in the broad basin (cost 1) on most seeds; the restarts reach the
        // narrow one (cost 0) on every seed.
        let (plain, restarted) = compare(|| Decoy, (-1.0, 1.0), 60_000);
        assert!(
            plain[5] > 0.99,
            "plain DE's median found the corner: {}",
            plain[5]
        );
        assert!(restarted[9] < 1e-3, "worst restarted {}", restarted[9]);
    }

    #[test]
    fn restarts_have_the_better_worst_case_on_schwefel() {
        // One long run finds the global minimum on most seeds but sits in a far basin (about
        // 118) on the worst; the restarts' worst is far lower. (On shifted Rastrigin, whose
        // basins line up, one large population wins: 13.6 against 22.7 median at 200,000
        // evaluations; docs/method.md gives both.)
        let (plain, restarted) = compare(|| Schwefel, (-500.0, 500.0), 200_000);
        assert!(
            restarted[9] < 0.5 * plain[9],
            "worst {} vs plain {}",
            restarted[9],
            plain[9]
        );
        assert!(restarted[9] < 10.0, "worst restarted {}", restarted[9]);
    }

    #[test]
    fn a_schedule_is_the_same_on_one_thread_or_two() {
        let go = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                Schedule::new(100_000)
                    .run(
                        4,
                        || false,
                        |arm, index, cap| {
                            let de = DifferentialEvolution::new(
                                vec![(-500.0, 500.0); 4],
                                (arm * 100 + index) as u64,
                            )
                            .unwrap()
                            .with_stagnation(20, 1e-6)
                            .unwrap();
                            let (best, evaluations) = de_best(Schwefel, de, cap / 40);
                            Ok::<_, ()>(RunResult {
                                best,
                                evaluations,
                                payload: index,
                            })
                        },
                    )
                    .unwrap()
                    .into_iter()
                    .map(|(arm, r)| (arm, r.payload, r.best.to_bits(), r.evaluations))
                    .collect::<Vec<_>>()
            })
        };
        assert_eq!(go(1), go(2));
    }
}
