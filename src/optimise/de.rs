//! Differential evolution, written against argmin's `Solver` trait (argmin has no DE).
//!
//! The variant is current-to-pbest/1 with binomial crossover (JADE's mutation, fixed
//! settings): each trial moves from its parent towards a random member of the best 10 % and
//! along the difference of two random members. It converges faster than rand/1 on smooth
//! problems and keeps enough diversity for the several basins of a linkage's dimensions.
//! A parameter marked periodic (the crank's phase offset) wraps around instead of being held
//! inside its bounds.

use argmin::core::{
    CostFunction, Error as ArgminError, IterState, KV, Problem, Solver, TerminationReason,
    TerminationStatus,
};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// The search state of one DE run.
///
/// ```
/// use exosynth::optimise::DifferentialEvolution;
/// let de = DifferentialEvolution::new(vec![(0.0, 1.0); 3], 7).unwrap();
/// assert_eq!(de.population_size(), 30);
/// ```
#[derive(Debug, Clone)]
pub struct DifferentialEvolution {
    bounds: Vec<(f64, f64)>,
    periodic: Vec<bool>,
    population_size: usize,
    crossover: f64,
    scale: (f64, f64),
    greedy_share: f64,
    rng: ChaCha8Rng,
    population: Vec<Vec<f64>>,
    costs: Vec<f64>,
    /// (evaluations, best cost) after each generation.
    history: Vec<(u64, f64)>,
    evaluations: u64,
    deadline: Option<std::time::Instant>,
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    member: Option<Vec<f64>>,
    stagnation: Option<(usize, f64)>,
}

/// Why a DE setting was refused.
///
/// ```
/// use exosynth::optimise::DifferentialEvolution;
/// assert!(DifferentialEvolution::new(vec![], 1).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeError {
    /// No dimensions, or a bound that is not finite or has lo > hi.
    #[error("differential evolution: bounds must be finite with lo <= hi, and at least one")]
    Bounds,
    /// A setting out of its range.
    #[error("differential evolution: {0}")]
    Setting(&'static str),
}

impl DifferentialEvolution {
    /// A run over `bounds`, seeded with `seed`; population 10 per dimension (at least 20).
    ///
    /// ```
    /// use exosynth::optimise::DifferentialEvolution;
    /// assert!(DifferentialEvolution::new(vec![(1.0, 0.0)], 1).is_err());
    /// ```
    pub fn new(bounds: Vec<(f64, f64)>, seed: u64) -> Result<Self, DeError> {
        if bounds.is_empty()
            || bounds
                .iter()
                .any(|(lo, hi)| !lo.is_finite() || !hi.is_finite() || lo > hi)
        {
            return Err(DeError::Bounds);
        }
        let n = bounds.len();
        Ok(DifferentialEvolution {
            periodic: vec![false; n],
            population_size: (10 * n).max(20),
            crossover: 0.9,
            scale: (0.5, 0.9),
            greedy_share: 0.1,
            rng: ChaCha8Rng::seed_from_u64(seed),
            population: Vec::new(),
            costs: Vec::new(),
            history: Vec::new(),
            evaluations: 0,
            deadline: None,
            stop: None,
            member: None,
            stagnation: None,
            bounds,
        })
    }

    /// Sets the population size (at least 5).
    ///
    /// ```
    /// use exosynth::optimise::DifferentialEvolution;
    /// let de = DifferentialEvolution::new(vec![(0.0, 1.0)], 1).unwrap();
    /// assert!(de.clone().with_population_size(3).is_err());
    /// assert_eq!(de.with_population_size(40).unwrap().population_size(), 40);
    /// ```
    pub fn with_population_size(mut self, size: usize) -> Result<Self, DeError> {
        if size < 5 {
            return Err(DeError::Setting("with_population_size: at least 5"));
        }
        self.population_size = size;
        Ok(self)
    }

    /// Marks dimension `i` as periodic over its bounds.
    ///
    /// ```
    /// use exosynth::optimise::DifferentialEvolution;
    /// let de = DifferentialEvolution::new(vec![(0.0, 1.0)], 1).unwrap();
    /// assert!(de.clone().with_periodic(3).is_err());
    /// assert!(de.with_periodic(0).is_ok());
    /// ```
    pub fn with_periodic(mut self, i: usize) -> Result<Self, DeError> {
        if i >= self.bounds.len() {
            return Err(DeError::Setting("with_periodic: no such dimension"));
        }
        self.periodic[i] = true;
        Ok(self)
    }

    /// Puts `x` (held inside the bounds) in the first population in place of its first
    /// member, so that the run ends no worse than `x`: a polish of a known point.
    ///
    /// ```
    /// use exosynth::optimise::DifferentialEvolution;
    /// let de = DifferentialEvolution::new(vec![(0.0, 1.0); 2], 1).unwrap();
    /// assert!(de.clone().with_member(vec![0.5]).is_err());
    /// assert!(de.with_member(vec![0.5, 2.0]).is_ok());
    /// ```
    pub fn with_member(mut self, x: Vec<f64>) -> Result<Self, DeError> {
        if x.len() != self.bounds.len() || x.iter().any(|v| !v.is_finite()) {
            return Err(DeError::Setting(
                "with_member: one finite value per dimension",
            ));
        }
        let held = x
            .iter()
            .zip(&self.bounds)
            .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
            .collect();
        self.member = Some(held);
        Ok(self)
    }

    /// Stops the run once the best cost has improved by at most `tolerance` (in cost units)
    /// over the last `generations` generations: the population sits in one basin and further
    /// generations only polish it, which a local refinement does far more cheaply.
    /// Deterministic, unlike a deadline.
    ///
    /// ```
    /// use exosynth::optimise::DifferentialEvolution;
    /// let de = DifferentialEvolution::new(vec![(0.0, 1.0)], 1).unwrap();
    /// assert!(de.clone().with_stagnation(0, 0.01).is_err());
    /// assert!(de.clone().with_stagnation(10, -1.0).is_err());
    /// assert!(de.with_stagnation(10, 0.01).is_ok());
    /// ```
    pub fn with_stagnation(mut self, generations: usize, tolerance: f64) -> Result<Self, DeError> {
        if generations == 0 || !(tolerance >= 0.0 && tolerance.is_finite()) {
            return Err(DeError::Setting(
                "with_stagnation: at least one generation and a finite tolerance >= 0",
            ));
        }
        self.stagnation = Some((generations, tolerance));
        Ok(self)
    }

    /// Stops the run at a wall-clock instant (checked after each generation). A run stopped
    /// this way depends on the machine's speed.
    ///
    /// ```
    /// # use exosynth::optimise::DifferentialEvolution;
    /// use argmin::core::{CostFunction, Error, Executor, TerminationReason, TerminationStatus};
    /// struct Square;
    /// impl CostFunction for Square {
    ///     type Param = Vec<f64>;
    ///     type Output = f64;
    ///     fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> { Ok(x[0] * x[0]) }
    /// }
    /// let de = DifferentialEvolution::new(vec![(-1.0, 1.0)], 1).unwrap();
    /// let past = de.with_deadline(std::time::Instant::now());
    /// let res = Executor::new(Square, past).configure(|s| s.max_iters(1000)).run().unwrap();
    /// assert_eq!(res.state().termination_status, TerminationStatus::Terminated(TerminationReason::Timeout));
    /// ```
    pub fn with_deadline(mut self, at: std::time::Instant) -> Self {
        self.deadline = Some(at);
        self
    }

    /// The same solver, stopped at the end of the generation in which `flag` is set, as by a
    /// deadline (argmin's `Timeout`).
    ///
    /// ```
    /// # use exosynth::optimise::DifferentialEvolution;
    /// use argmin::core::{CostFunction, Error, Executor, TerminationReason, TerminationStatus};
    /// struct Square;
    /// impl CostFunction for Square {
    ///     type Param = Vec<f64>;
    ///     type Output = f64;
    ///     fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> { Ok(x[0] * x[0]) }
    /// }
    /// let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    /// let de = DifferentialEvolution::new(vec![(-1.0, 1.0)], 1).unwrap().with_stop(flag);
    /// let res = Executor::new(Square, de).configure(|s| s.max_iters(1000)).run().unwrap();
    /// assert_eq!(res.state().termination_status, TerminationStatus::Terminated(TerminationReason::Timeout));
    /// ```
    pub fn with_stop(mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.stop = Some(flag);
        self
    }

    /// The population size.
    ///
    /// ```
    /// # use exosynth::optimise::DifferentialEvolution;
    /// assert_eq!(DifferentialEvolution::new(vec![(0.0, 1.0)], 1).unwrap().population_size(), 20);
    /// ```
    pub fn population_size(&self) -> usize {
        self.population_size
    }

    /// The current population with its costs, best first.
    ///
    /// ```
    /// # use exosynth::optimise::DifferentialEvolution;
    /// assert!(DifferentialEvolution::new(vec![(0.0, 1.0)], 1).unwrap().ranked_population().is_empty());
    /// ```
    pub fn ranked_population(&self) -> Vec<(f64, Vec<f64>)> {
        let mut out: Vec<(f64, Vec<f64>)> = self
            .costs
            .iter()
            .copied()
            .zip(self.population.iter().cloned())
            .collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    /// (evaluations, best cost) after each generation.
    ///
    /// ```
    /// # use exosynth::optimise::DifferentialEvolution;
    /// assert!(DifferentialEvolution::new(vec![(0.0, 1.0)], 1).unwrap().history().is_empty());
    /// ```
    pub fn history(&self) -> &[(u64, f64)] {
        &self.history
    }

    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn index(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n - 1)
    }

    fn best(&self) -> usize {
        (0..self.costs.len())
            .min_by(|&a, &b| self.costs[a].total_cmp(&self.costs[b]))
            .unwrap_or(0)
    }

    /// The state after a generation: the best member and its cost.
    fn report(&self, state: DeState) -> DeState {
        let best = self.best();
        state
            .param(self.population[best].clone())
            .cost(self.costs[best])
    }

    fn trial(&mut self, i: usize, pbest: &[usize]) -> Vec<f64> {
        let n = self.population_size;
        let p = pbest[self.index(pbest.len())];
        let mut r1 = self.index(n);
        while r1 == i {
            r1 = self.index(n);
        }
        let mut r2 = self.index(n);
        while r2 == i || r2 == r1 {
            r2 = self.index(n);
        }
        let f = self.scale.0 + (self.scale.1 - self.scale.0) * self.uniform();
        let dims = self.bounds.len();
        let forced = self.index(dims);
        let mut x = self.population[i].clone();
        for (j, xj) in x.iter_mut().enumerate() {
            if j != forced && self.uniform() >= self.crossover {
                continue;
            }
            let parent = self.population[i][j];
            let v = parent
                + f * (self.population[p][j] - parent)
                + f * (self.population[r1][j] - self.population[r2][j]);
            let (lo, hi) = self.bounds[j];
            *xj = if self.periodic[j] && hi > lo {
                lo + (v - lo).rem_euclid(hi - lo)
            } else if v < lo {
                0.5 * (lo + parent)
            } else if v > hi {
                0.5 * (hi + parent)
            } else {
                v
            };
        }
        x
    }
}

type DeState = IterState<Vec<f64>, (), (), (), (), f64>;

impl<O> Solver<O, DeState> for DifferentialEvolution
where
    O: CostFunction<Param = Vec<f64>, Output = f64>,
{
    fn name(&self) -> &str {
        "differential evolution (current-to-pbest/1/bin)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: DeState,
    ) -> Result<(DeState, Option<KV>), ArgminError> {
        // A solver handed back for more generations keeps its population.
        if !self.population.is_empty() {
            return Ok((self.report(state), None));
        }
        // Latin-hypercube-like start: each dimension's strata shuffled independently, so the
        // first population covers every bound evenly.
        let (n, dims) = (self.population_size, self.bounds.len());
        let mut population = vec![vec![0.0; dims]; n];
        let bounds = self.bounds.clone();
        for (j, (lo, hi)) in bounds.into_iter().enumerate() {
            let mut strata: Vec<usize> = (0..n).collect();
            for k in (1..n).rev() {
                let m = self.index(k + 1);
                strata.swap(k, m);
            }
            for (member, s) in population.iter_mut().zip(strata) {
                member[j] = lo + (hi - lo) * (s as f64 + self.uniform()) / n as f64;
            }
        }
        if let Some(x) = self.member.take() {
            population[0] = x;
        }
        self.costs = population
            .iter()
            .map(|x| problem.cost(x))
            .collect::<Result<_, _>>()?;
        self.population = population;
        self.evaluations += n as u64;
        self.history
            .push((self.evaluations, self.costs[self.best()]));
        Ok((self.report(state), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: DeState,
    ) -> Result<(DeState, Option<KV>), ArgminError> {
        let n = self.population_size;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.costs[a].total_cmp(&self.costs[b]));
        let top = ((self.greedy_share * n as f64).ceil() as usize).clamp(1, n);
        let pbest: Vec<usize> = order[..top].to_vec();
        // Trials are made from the generation's parents, then selected all at once.
        let trials: Vec<Vec<f64>> = (0..n).map(|i| self.trial(i, &pbest)).collect();
        for (i, x) in trials.into_iter().enumerate() {
            let c = problem.cost(&x)?;
            if c <= self.costs[i] {
                self.population[i] = x;
                self.costs[i] = c;
            }
        }
        self.evaluations += n as u64;
        self.history
            .push((self.evaluations, self.costs[self.best()]));
        Ok((self.report(state), None))
    }

    fn terminate(&mut self, _state: &DeState) -> TerminationStatus {
        let stopped = self
            .stop
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed));
        if stopped
            || self
                .deadline
                .is_some_and(|d| std::time::Instant::now() >= d)
        {
            return TerminationStatus::Terminated(TerminationReason::Timeout);
        }
        if let Some((g, tol)) = self.stagnation {
            let h = &self.history;
            if h.len() > g && h[h.len() - 1 - g].1 - h[h.len() - 1].1 <= tol {
                return TerminationStatus::Terminated(TerminationReason::SolverExit(
                    "stagnation".into(),
                ));
            }
        }
        // A population whose costs agree to 1e-12 has nothing left to recombine.
        let (lo, hi) = self
            .costs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &c| {
                (lo.min(c), hi.max(c))
            });
        if hi - lo <= 1e-12 * lo.abs().max(1.0) {
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use argmin::core::{Executor, State};

    struct Rosenbrock;
    impl CostFunction for Rosenbrock {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, x: &Vec<f64>) -> Result<f64, ArgminError> {
            Ok(x.windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum())
        }
    }

    /// A needle: cost 0 at one point only, 1 elsewhere. No search finds it by chance; a run
    /// given it as a member must end there, whatever else it tries.
    struct Needle(Vec<f64>);
    impl CostFunction for Needle {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, x: &Vec<f64>) -> Result<f64, ArgminError> {
            Ok(if *x == self.0 { 0.0 } else { 1.0 })
        }
    }

    #[test]
    fn a_given_member_is_never_lost() {
        let needle = vec![0.123_456_789, -0.987_654_321, 0.5];
        let run = |de: DifferentialEvolution| {
            Executor::new(Needle(needle.clone()), de)
                .configure(|s| s.max_iters(50))
                .run()
                .unwrap()
                .state()
                .get_best_cost()
        };
        let de = DifferentialEvolution::new(vec![(-1.0, 1.0); 3], 9).unwrap();
        assert_eq!(run(de.clone()), 1.0);
        assert_eq!(run(de.with_member(needle.clone()).unwrap()), 0.0);
    }

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let de = DifferentialEvolution::new(vec![(-5.0, 5.0); 4], 3).unwrap();
        let res = Executor::new(Rosenbrock, de)
            .configure(|s| s.max_iters(2000))
            .run()
            .unwrap();
        let x = res.state().get_best_param().unwrap().clone();
        for xi in x {
            assert!((xi - 1.0).abs() < 1e-4, "{xi}");
        }
    }

    #[test]
    fn same_seed_same_run() {
        let run = |seed| {
            let de = DifferentialEvolution::new(vec![(-5.0, 5.0); 3], seed).unwrap();
            let res = Executor::new(Rosenbrock, de)
                .configure(|s| s.max_iters(50))
                .run()
                .unwrap();
            res.state().get_best_cost()
        };
        assert_eq!(run(11).to_bits(), run(11).to_bits());
        assert_ne!(run(11).to_bits(), run(12).to_bits());
    }
}
