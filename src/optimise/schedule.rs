//! A built design's crank schedule for one patient: the harmonics of the crank's correction
//! ([`CrankSchedule`]) and the phase offset that bring M round the ankle's path at the
//! patient's pace, the geometry held. The path residuals are smooth in the crank angle, and
//! the crank angle at each sample is linear in the coefficients, so each SQP iteration
//! ([`super::sqp`]) is an exact Gauss-Newton model: `dr/dc_j = dr/dtheta * direction * 2 pi *
//! basis_j(p)`, with `dr/dtheta` from one dual number through the chain. The speed ratio is
//! linear in the coefficients too: its bounds at [`SPEED_SAMPLES`] phases are exact rows of
//! the QP. The harmonics are added one at a time, each fit starting from the last
//! (continuation: the first harmonic carries most of the gain, and a good start for the next).

use super::cost::{Cost, design_of};
use super::family::Setting;
use super::linearise::{Chain, Dual, Row, gradient};
use super::search::{Searched, Start, prepare, refined};
use super::sqp::{Model, sqp};
use crate::Error;
use crate::fit::{Constraints, Rank, evaluate_aligned, rank_aligned};
use crate::gait::schedule::SPEED_SAMPLES;
use crate::gait::{CrankSchedule, CrankScheduleSpec, Target};
use crate::linkage::{Linkage, Mechanism, Program};
use crate::problem::{Goal, Problem};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;

/// SQP iterations per harmonic added.
const ITERATIONS_PER_TERM: usize = 25;

/// A schedule's weight in the rank's shortfall per unit of speed ratio outside its range
/// (the QP's rows are elastic; a schedule out of its range must lose to any within it).
const SPEED_WEIGHT: f64 = 100.0;

/// What a schedule fit found.
///
/// ```
/// use exosynth::optimise::ScheduleFit;
/// let f = ScheduleFit { schedule: exosynth::gait::CrankSchedule::zeros(1),
///     before: exosynth::fit::Rank::new(20.0, 0.0), after: exosynth::fit::Rank::new(12.0, 0.0) };
/// assert!(f.after < f.before);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleFit {
    /// The schedule (up to the spec's highest harmonic).
    pub schedule: CrankSchedule,
    /// The design's rank at constant speed.
    pub before: Rank,
    /// Its rank on the schedule.
    pub after: Rank,
}

struct ScheduleModel<'a> {
    chain: &'a Chain<'a>,
    target: &'a Target,
    spec: CrankScheduleSpec,
    harmonics: &'a [usize],
    direction: f64,
    constraints: Constraints,
}

impl ScheduleModel<'_> {
    fn schedule(&self, x: &[f64]) -> CrankSchedule {
        CrankSchedule::of_harmonics(self.harmonics, &x[1..])
    }
}

impl Model for ScheduleModel<'_> {
    fn linearise(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
        let (k, n) = (self.harmonics, x.len());
        let fwd = self.chain.forward.sign();
        let (mut r, mut jac) = (Vec::new(), Vec::new());
        for (&p, a) in self.target.phase.iter().zip(&self.target.ankle) {
            let (u_basis, _) = CrankSchedule::basis_of(k, p);
            let u = p + u_basis.iter().zip(&x[1..]).map(|(b, c)| b * c).sum::<f64>();
            let theta = Dual::from_re(x[0] + self.direction * TAU * u).derivative(0);
            let m = self.chain.dual_pose(theta).0[self.chain.at.ankle];
            let mx = m.x * fwd;
            for (e, d) in [
                (mx.re - a.x, gradient(&mx, 1)[0]),
                (m.y.re - a.y, gradient(&m.y, 1)[0]),
            ] {
                let mut row = vec![d; n];
                for (j, b) in u_basis.iter().enumerate() {
                    row[1 + j] = d * self.direction * TAU * b;
                }
                r.push(e);
                jac.push(row);
            }
        }
        let (lo, hi) = self.spec.speed_ratio;
        let mut rows = Vec::with_capacity(2 * SPEED_SAMPLES);
        for g in 0..SPEED_SAMPLES {
            let (_, s_basis) = CrankSchedule::basis_of(k, g as f64 / SPEED_SAMPLES as f64);
            let s = 1.0 + s_basis.iter().zip(&x[1..]).map(|(b, c)| b * c).sum::<f64>();
            let mut up = vec![0.0; n];
            up[1..].copy_from_slice(&s_basis);
            let down: Vec<f64> = up.iter().map(|v| -v).collect();
            rows.push(Row {
                value: s - hi,
                grad: up,
            });
            rows.push(Row {
                value: lo - s,
                grad: down,
            });
        }
        (r, jac, rows)
    }

    fn rank(&self, x: &[f64]) -> Rank {
        let schedule = self.schedule(x);
        let excess = self.spec.speed_excess(&schedule);
        let target = self.target.clone().with_schedule(schedule);
        let (rms, values) = rank_aligned(
            self.chain.linkage,
            self.chain.at,
            self.chain.forward,
            &target,
        );
        Rank::new(
            rms,
            self.constraints.violation(&values) + SPEED_WEIGHT * excess,
        )
    }
}

/// The crank schedule of `spec`'s harmonics within `spec.speed_ratio` that brings
/// `mechanism` (its geometry held, its crank direction the one its constant-speed fit
/// chose) closest to `target`'s ankle path, starting from constant speed. `None` where the
/// design does not build or is not a leg; with no terms, constant speed.
///
/// ```no_run
/// use exosynth::gait::CrankScheduleSpec;
/// let path = "results/stephenson-leg-synthesis/design-1.toml";
/// let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let target = match &d.goal { exosynth::problem::DesignGoal::Patient(p) => p.target().unwrap(), _ => unreachable!() };
/// let spec = CrankScheduleSpec { terms: 2, ..Default::default() };
/// let f = exosynth::optimise::fit_schedule(&d.mechanism, &target, &Default::default(), spec).unwrap();
/// assert!(f.after <= f.before);
/// ```
pub fn fit_schedule(
    mechanism: &Mechanism,
    target: &Target,
    constraints: &Constraints,
    spec: CrankScheduleSpec,
) -> Option<ScheduleFit> {
    let at = mechanism.topology.aligned()?;
    let linkage: Linkage = mechanism.linkage().ok()?;
    let constant = target.clone().with_schedule(CrankSchedule::constant());
    let m = evaluate_aligned(&linkage, at, mechanism.forward, &constant).metrics;
    let before = Rank::new(m.path_rms_mm, constraints.violation(&m.constraint_values()));
    let values: Vec<Dual> = mechanism.values.iter().map(|v| Dual::from_re(*v)).collect();
    let chain = Chain {
        linkage: &linkage,
        dual: Program::compile(&mechanism.topology.steps(&values, &mechanism.modes)),
        at,
        forward: mechanism.forward,
    };
    let mut coefficients: Vec<f64> = Vec::new();
    let mut offset = m.phase_offset_deg.to_radians().rem_euclid(TAU);
    let mut after = before;
    let harmonics = spec.harmonics();
    for terms in 1..=harmonics.len() {
        let free = &harmonics[..terms];
        // the last fit's harmonics, and the new one at zero
        let mut x = vec![offset];
        let half = coefficients.len() / 2;
        x.extend(&coefficients[..half]);
        x.push(0.0);
        x.extend(&coefficients[half..]);
        x.push(0.0);
        let mut bounds = vec![(f64::NEG_INFINITY, f64::INFINITY)];
        for _ in 0..2 {
            bounds.extend(free.iter().map(|&k| {
                let b = spec.coefficient_bound(k);
                (-b, b)
            }));
        }
        let model = ScheduleModel {
            chain: &chain,
            target,
            spec,
            harmonics: free,
            direction: f64::from(m.direction),
            constraints: *constraints,
        };
        let out = sqp(&model, &x, &bounds, ITERATIONS_PER_TERM);
        offset = out.x[0];
        coefficients = out.x[1..].to_vec();
        after = out.key_after;
    }
    let schedule = if harmonics.is_empty() {
        CrankSchedule::constant()
    } else {
        CrankSchedule::of_harmonics(&harmonics, &coefficients)
    };
    Some(ScheduleFit {
        schedule,
        before,
        after,
    })
}

/// A patient's setting with its crank schedule, where the problem asks for one
/// ([`crate::problem::Device::set_schedule`]): fitted to the set device's geometry and kept
/// only where it lowers the path RMS. The kinematic constraints do not depend on the
/// schedule; the shortfall stays as the setting's.
pub(super) fn scheduled_setting(
    mut setting: Setting,
    problem: &crate::problem::Problem,
    target: &Target,
) -> Setting {
    if !problem.schedule.is_scheduled() {
        return setting;
    }
    let constraints = problem.constraints();
    if let Some(fit) = fit_schedule(&setting.mechanism, target, &constraints, problem.schedule)
        && fit.after < fit.before
    {
        let mut mechanism = setting.mechanism.clone();
        mechanism.schedule = fit.schedule;
        if let Ok(f) = crate::fit::evaluate(&mechanism, target) {
            setting.metrics = f.metrics;
            setting.mechanism = mechanism;
        }
    }
    setting
}

/// A kept design of a search: its start's index, its vector, its rank.
type Kept = (usize, Vec<f64>, Rank);

/// The schedule stage of a scheduled problem's search: each kept design of `found` gets its
/// patient's schedule and its geometry refined on it ([`scheduled_design`], in parallel), and
/// the list is ranked again. Returns each kept design's target on its schedule, in the new
/// order.
pub(super) fn schedule_kept(
    problem: &Problem,
    target: &Target,
    found: &mut Searched,
    bounds: &[(f64, f64)],
) -> Result<Vec<Option<Target>>, Error> {
    let scheduled: Vec<(Vec<f64>, Rank, Target)> = found
        .kept
        .par_iter()
        .map(|(si, x, rank)| {
            scheduled_design(problem, target, &found.starts[*si], x, *rank, bounds)
        })
        .collect::<Result<_, Error>>()?;
    let mut kept: Vec<(Kept, Target)> = found
        .kept
        .drain(..)
        .zip(scheduled)
        .map(|((si, _, _), (x, rank, t))| ((si, x, rank), t))
        .collect();
    // stable: equal ranks keep the search's order
    kept.sort_by_key(|(k, _)| k.2);
    let (list, targets): (Vec<_>, Vec<_>) = kept.into_iter().map(|(k, t)| (k, Some(t))).unzip();
    found.kept = list;
    Ok(targets)
}

/// Rounds of the schedule stage: fit the crank schedule to the design, refine the design on it.
const SCHEDULE_ROUNDS: usize = 3;

/// One kept design of a scheduled problem: its crank schedule fitted
/// ([`super::fit_schedule`]), its geometry refined by the SQP with the target on that
/// schedule, and so on for [`SCHEDULE_ROUNDS`] while the rank improves. Returns the design's
/// vector, its rank on its schedule and the target on it.
fn scheduled_design(
    problem: &Problem,
    target: &Target,
    start: &Start,
    x: &[f64],
    rank: Rank,
    bounds: &[(f64, f64)],
) -> Result<(Vec<f64>, Rank, Target), Error> {
    let Goal::Leg { constraints, .. } = &problem.goal else {
        return Ok((x.to_vec(), rank, target.clone()));
    };
    let counter = AtomicU64::new(0);
    let (mut best_x, mut best_rank, mut best_target) = (x.to_vec(), rank, target.clone());
    for _ in 0..SCHEDULE_ROUNDS {
        let goal = prepare(problem, Some(&best_target))?.0;
        let mechanism = design_of(problem, &goal, start, &best_x, 0);
        let Some(fit) = super::fit_schedule(&mechanism, target, constraints, problem.schedule)
        else {
            break;
        };
        let on = target.clone().with_schedule(fit.schedule);
        let goal = prepare(problem, Some(&on))?.0;
        let (timed, x, _) = refined(problem, &goal, start, &best_x, bounds, &counter)?;
        let cost = Cost::new(problem, &goal, timed, bounds, true, &counter)?;
        let (fit_rank, refined_rank) = (cost.rank(&best_x), cost.rank(&x));
        let (x, r) = if refined_rank < fit_rank {
            (x, refined_rank)
        } else {
            (best_x.clone(), fit_rank)
        };
        if r < best_rank {
            (best_x, best_rank, best_target) = (x, r, on);
        } else {
            break;
        }
    }
    Ok((best_x, best_rank, best_target))
}
