//! The objective of a mechanism search ([`super::mechanism`]): a goal prepared for scoring (a
//! leg's patients, one for `optimise` and several for `family`, or a point target), and the
//! cost of one start, which writes a searched vector into the topology's linkage and ranks it
//! by the global stage's quick score or by the full one, force limits included.

use super::search::Start;
use crate::Error;
use crate::dynamics::{Drive, limit_violation};
use crate::fit::{ConstraintValues, PointTarget, QuickFit, Rank, rank_aligned};
use crate::gait::Target;
use crate::linkage::{Aligned, Linkage, Mechanism};
use crate::problem::{Adjustment, Aggregate, Goal, MAX_PATIENTS, Problem};
use argmin::core::{CostFunction, Error as ArgminError};
use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};

/// One patient of a leg goal: the quick fit the global stage scores, the target the full
/// metrics fit, and the patient's thigh and shank, which the modules are set to.
pub(super) struct LegCase<'a> {
    pub quick: QuickFit,
    pub target: &'a Target,
    pub modules: (f64, f64),
}

/// The goal, prepared: a leg's patients (one for `optimise`, a family's for `family`), or the
/// point target.
pub(super) enum Prepared<'a> {
    /// The searched vector is the free dimensions, then one phase offset per patient; a
    /// design's rank is the aggregate of its patients' path RMS under the sum of their
    /// shortfalls (one patient's rank itself).
    /// With `adjustments`, each patient's block is its phase offset, then one setting per
    /// adjustment (offsets from the centres, mm): block k starts at `nfree + k (1 + m)`.
    Leg {
        cases: Vec<LegCase<'a>>,
        weights: Vec<f64>,
        aggregate: Aggregate,
        at: Aligned,
        adjustments: Vec<Adjustment>,
        /// Settings by rule instead of per patient: patient k's setting of adjustment j is
        /// `slope_j * rule[k]` (clamped into its travel), the slopes after the phase offsets
        /// (`nfree + n + j`), each block the phase offset alone. `rule[k]` is the patient's
        /// size against the family's mean, less 1: a device scales its settings with the
        /// wearer, as the modules do.
        rule: Option<Vec<f64>>,
    },
    /// The points; the searched vector's numbers after the free dimensions are the target's
    /// timing tail ([`crate::fit::PointTiming`]).
    Points { target: PointTarget },
}

impl Prepared<'_> {
    /// Patient `k`'s modules (none for a point goal).
    pub(super) fn modules(&self, k: usize) -> (f64, f64) {
        match self {
            Prepared::Leg { cases, .. } => cases.get(k).map_or((0.0, 0.0), |c| c.modules),
            Prepared::Points { .. } => (0.0, 0.0),
        }
    }

    /// The adjustments each patient sets (none for a point goal).
    pub(super) fn adjustments(&self) -> &[Adjustment] {
        match self {
            Prepared::Leg { adjustments, .. } => adjustments,
            Prepared::Points { .. } => &[],
        }
    }

    /// Where patient `k`'s block (its phase offset, then its settings) starts in a searched
    /// vector of `nfree` shared dimensions.
    pub(super) fn block(&self, nfree: usize, k: usize) -> usize {
        match self {
            Prepared::Leg { rule: Some(_), .. } => nfree + k,
            _ => nfree + k * (1 + self.adjustments().len()),
        }
    }

    /// Patient `k`'s setting of adjustment `j` in a searched vector of `nfree` shared
    /// dimensions: its own (in its block), or by the rule from the slope.
    pub(super) fn setting(&self, x: &[f64], nfree: usize, k: usize, j: usize) -> f64 {
        match self {
            Prepared::Leg {
                rule: Some(rule),
                adjustments,
                cases,
                ..
            } => {
                let slope = x.get(nfree + cases.len() + j).copied().unwrap_or(0.0);
                let (lo, hi) = adjustments[j].setting_range();
                (slope * rule[k]).clamp(lo, hi)
            }
            _ => x.get(self.block(nfree, k) + 1 + j).copied().unwrap_or(0.0),
        }
    }
}

/// The objective of one start: a searched vector in, a rank key out, by the stage's score
/// (`full` false) or by the full one.
pub(super) struct Cost<'a> {
    problem: &'a Problem,
    goal: &'a Prepared<'a>,
    start: Start,
    bounds: &'a [(f64, f64)],
    /// The linkage every candidate is written into, its design, and the clamped vector.
    linkage: RefCell<(Linkage, Mechanism, Vec<f64>)>,
    full: bool,
    counter: &'a AtomicU64,
}

impl<'a> Cost<'a> {
    pub(super) fn new(
        problem: &'a Problem,
        goal: &'a Prepared<'a>,
        start: Start,
        bounds: &'a [(f64, f64)],
        full: bool,
        counter: &'a AtomicU64,
    ) -> Result<Self, Error> {
        // A valid linkage of the topology to write every candidate into: the bounds'
        // midpoints (only the topology's structure matters here).
        let mid: Vec<f64> = bounds.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect();
        let mechanism = design_of(problem, goal, &start, &mid, 0);
        let linkage = mechanism.linkage().map_err(|e| {
            Error::Solver(format!(
                "{} does not build at the middle of the bounds: {e}",
                problem.topology.name
            ))
        })?;
        Ok(Cost {
            problem,
            goal,
            start,
            bounds,
            linkage: RefCell::new((linkage, mechanism, Vec::with_capacity(bounds.len()))),
            full,
            counter,
        })
    }

    /// The design of a searched vector (free dimensions, then the phase offsets) for patient
    /// `k`.
    pub(super) fn design_for(&self, x: &[f64], k: usize) -> Mechanism {
        design_of(self.problem, self.goal, &self.start, x, k)
    }

    /// The problem it scores.
    pub(super) fn problem(&self) -> &Problem {
        self.problem
    }

    /// The crank direction it scores with.
    pub(super) fn direction(&self) -> i8 {
        self.start.direction
    }

    /// The rank of a searched vector (clamped into the bounds, as Nelder-Mead may step out).
    pub(super) fn rank(&self, x: &[f64]) -> Rank {
        let mut cell = self.linkage.borrow_mut();
        let (linkage, mechanism, clamped) = &mut *cell;
        let nfree = self.problem.free_count();
        // into a buffer the cost keeps: the global stage scores millions of designs
        clamped.clear();
        clamped.extend(
            x.iter()
                .zip(self.bounds)
                .map(|(v, (lo, hi))| v.clamp(*lo, *hi)),
        );
        let clamped: &[f64] = clamped;
        self.counter.fetch_add(1, Ordering::Relaxed);
        match self.goal {
            Prepared::Leg {
                cases,
                weights,
                aggregate,
                at,
                adjustments,
                ..
            } => {
                // One patient's rank: its modules and settings written into the shared
                // design, then the stage's score at its phase offset, or the full one.
                let mut patient = |k: usize, case: &LegCase| -> Rank {
                    self.problem.write_values(
                        &clamped[..nfree],
                        case.modules,
                        &mut mechanism.values,
                    );
                    let b = self.goal.block(nfree, k);
                    for (j, a) in adjustments.iter().enumerate() {
                        a.apply(
                            &mut mechanism.values,
                            self.goal.setting(clamped, nfree, k, j),
                        );
                    }
                    mechanism.retune(linkage);
                    let rank = if self.full {
                        let (path_rms_mm, values) =
                            rank_aligned(linkage, *at, mechanism.forward, case.target);
                        Rank::new(path_rms_mm, leg_violation(self.problem, &values))
                    } else {
                        let phase = clamped.get(b).copied().unwrap_or(0.0);
                        let (forward, direction) = (mechanism.forward, self.start.direction);
                        case.quick
                            .score_aligned(linkage, *at, forward, phase, direction)
                            .rank()
                    };
                    self.within_limits(rank, linkage, *at, mechanism)
                };
                if let [case] = cases.as_slice() {
                    return patient(0, case);
                }
                // A family's ranks on the stack: the search calls this for every design.
                let mut objectives = [0.0; MAX_PATIENTS];
                let mut violation = 0.0;
                for (k, case) in cases.iter().enumerate() {
                    let rank = patient(k, case);
                    objectives[k] = rank.objective;
                    violation += rank.violation;
                }
                let n = cases.len();
                Rank::new(aggregate.of_weighted(&objectives[..n], weights), violation)
            }
            Prepared::Points { target } => {
                self.problem
                    .write_values(&clamped[..nfree], (0.0, 0.0), &mut mechanism.values);
                mechanism.retune(linkage);
                target
                    .score(
                        linkage,
                        self.problem.topology.trace,
                        &mechanism.values,
                        &clamped[nfree..],
                    )
                    .rank()
            }
        }
    }
}

impl Cost<'_> {
    /// A rank with the force and walking limits' shortfall added: computed only where limits
    /// are declared and the kinematics already meet every constraint (a design that locks
    /// has no meaningful torque), on the settings' `force_search_samples` crank angles in the search
    /// and `force_samples` in the full score.
    fn within_limits(&self, rank: Rank, linkage: &Linkage, at: Aligned, m: &Mechanism) -> Rank {
        let limits = &self.problem.limits;
        if limits.is_empty() || !rank.feasible() {
            return rank;
        }
        let settings = &self.problem.settings;
        let samples = if self.full {
            settings.force_samples
        } else {
            settings.force_search_samples
        };
        let drive = Drive {
            forward: m.forward,
            omega_rad_s: m.omega_rad_s,
            direction: self.start.direction,
        };
        let v = limit_violation(linkage, at, drive, &self.problem.dynamics, limits, samples);
        // a non-finite figure (a dead point) counts as far out of bounds, never as NaN
        Rank::new(rank.objective, if v.is_finite() { v } else { 1e6 })
    }
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        Ok(self.rank(x).key())
    }
}

/// A leg design's shortfall by its full constraint values and the problem's constraints.
fn leg_violation(problem: &Problem, values: &ConstraintValues) -> f64 {
    match &problem.goal {
        Goal::Leg { constraints, .. } => constraints.violation(values),
        Goal::Points { .. } => 0.0,
    }
}

/// The design of a searched vector in a start, for patient `k` of a leg goal.
pub(super) fn design_of(
    problem: &Problem,
    goal: &Prepared,
    start: &Start,
    x: &[f64],
    k: usize,
) -> Mechanism {
    let nfree = problem.free_bounds().len();
    let mut values = vec![0.0; problem.dimensions.len()];
    problem.write_values(&x[..nfree.min(x.len())], goal.modules(k), &mut values);
    for (j, a) in goal.adjustments().iter().enumerate() {
        a.apply(&mut values, goal.setting(x, nfree, k, j));
    }
    Mechanism {
        topology: problem.topology.clone(),
        values,
        modes: start.modes.clone(),
        forward: problem.forward,
        omega_rad_s: problem.omega_rad_s,
        // the crank on the schedule its patient's target is timed by
        schedule: match goal {
            Prepared::Leg { cases, .. } => cases
                .get(k)
                .map(|c| c.target.schedule.clone())
                .unwrap_or_default(),
            Prepared::Points { .. } => Default::default(),
        },
    }
}

/// A patient of a leg goal: the stage's quick fit under the problem's constraints tightened
/// by the sampling slack.
pub(super) fn leg_case<'a>(
    problem: &Problem,
    target: &'a Target,
    modules: (f64, f64),
) -> LegCase<'a> {
    let constraints = match &problem.goal {
        Goal::Leg { constraints, .. } => *constraints,
        Goal::Points { .. } => crate::fit::Constraints::default(),
    };
    LegCase {
        quick: QuickFit::new(
            target,
            constraints.tightened(problem.settings.sampling_slack),
        ),
        target,
        modules,
    }
}

/// A leg goal of some patients; the topology must say which joints are the hip, knee and
/// ankle.
pub(super) fn leg_goal<'a>(
    problem: &Problem,
    cases: Vec<LegCase<'a>>,
    weights: Vec<f64>,
    aggregate: Aggregate,
    adjustments: &[Adjustment],
) -> Result<Prepared<'a>, Error> {
    let at = problem
        .topology
        .aligned()
        .ok_or_else(|| Error::Solver(format!("{} has no [roles]", problem.topology.name)))?;
    Ok(Prepared::Leg {
        cases,
        weights,
        aggregate,
        at,
        adjustments: adjustments.to_vec(),
        rule: None,
    })
}
