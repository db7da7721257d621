//! The optimiser for any topology file: the same global stage as the paper's leg (restarts of
//! differential evolution per start, shared out by a [`Schedule`], feasibility rules, a
//! restart started from each of the problem's seed designs), then the best distinct designs
//! re-ranked by their full scores, refined (a leg's: by the leg's SQP, see
//! [`super::mechanism_refine`]) and polished by Nelder-Mead on those scores (argmin). One code
//! path serves every topology, so that topologies compared under it are compared under the
//! same rules.
//!
//! A leg goal searches the free dimensions and the phase offset, with the modules set to the
//! patient; its full score is [`crate::fit::evaluate_aligned`] (continuous timing, extremes
//! refined between samples). A point goal searches the free dimensions and, for uniform
//! timing, the first point's crank angle; its score is exact at the points.
//!
//! The scores themselves (the prepared goal and the cost of one start) are in
//! [`super::mechanism_cost`]; a family of patients is searched by the same [`search`], see
//! [`super::mechanism_family`].

use super::cost::{Cost, Prepared, design_of, leg_case, leg_goal};
use super::global::{Restart, summarise};
use super::polish::{Held, polish};
use super::refine::{DesignModel, refine_design};
use super::{RunContext, RunResult, Termination, near, pick_distinct};
use crate::Error;
use crate::fit::{Metrics, Rank, evaluate_aligned};
use crate::gait::Target;
use crate::linkage::{AssemblyMode, Mechanism};
use crate::problem::{Aggregate, Dimension, Goal, Problem};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicU64, Ordering};

/// One start of a mechanism search: a mode per dyad choice and, for a leg, the crank
/// direction against gait phase.
///
/// ```
/// use exosynth::optimise::Start;
/// use exosynth::linkage::AssemblyMode::*;
/// let s = Start { modes: vec![Minus], direction: 1, seed: 0 };
/// assert_eq!(s.label(&["mode_F".to_string()]), "mode_F -1, direction +1");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Start {
    /// The modes, in the topology's order.
    pub modes: Vec<AssemblyMode>,
    /// Crank direction against gait phase (+1 for a point goal).
    pub direction: i8,
    /// The start's seed.
    pub seed: u64,
}

impl Start {
    /// A readable name, given the topology's mode names.
    pub fn label(&self, names: &[String]) -> String {
        let mut parts: Vec<String> = names
            .iter()
            .zip(&self.modes)
            .map(|(n, m)| format!("{n} {:+}", m.as_int()))
            .collect();
        parts.push(format!("direction {:+}", self.direction));
        parts.join(", ")
    }
}

/// How a mechanism design scores.
///
/// ```
/// let s = exosynth::optimise::Score::Points { sum_sq: 1e-3, crank_rad: vec![0.5, 1.0] };
/// assert!(matches!(s, exosynth::optimise::Score::Points { .. }));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Score {
    /// A leg's full metrics.
    Leg(Metrics),
    /// A point target's score, and the crank angle of each point (rad).
    Points {
        /// Sum of squared distances.
        sum_sq: f64,
        /// Crank angle of each point, rad, in the target's order.
        crank_rad: Vec<f64>,
    },
}

/// A design of a mechanism search, with its score (see [`RankedDesign::objective`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RankedDesign {
    /// The design.
    pub mechanism: Mechanism,
    /// Its score.
    pub score: Score,
    /// Total constraint shortfall (0 when feasible).
    pub violation: f64,
}

impl RankedDesign {
    /// The objective: path RMS (mm) for a leg, the sum of squares for points.
    ///
    /// ```
    /// # use exosynth::optimise::{RankedDesign, Score};
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar.toml", &text).unwrap();
    /// let mechanism = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// let d = RankedDesign { mechanism, score: Score::Points { sum_sq: 1e-6, crank_rad: vec![0.0] }, violation: 0.0 };
    /// assert_eq!(d.objective(), 1e-6);
    /// assert!(d.feasible() && d.rank().feasible());
    /// ```
    pub fn objective(&self) -> f64 {
        match &self.score {
            Score::Leg(m) => m.path_rms_mm,
            Score::Points { sum_sq, .. } => *sum_sq,
        }
    }

    /// Its rank: shortfall, then objective.
    pub fn rank(&self) -> Rank {
        Rank::new(self.objective(), self.violation)
    }

    /// True when every constraint holds.
    pub fn feasible(&self) -> bool {
        self.violation <= 0.0
    }
}

/// What one start of a mechanism search did.
///
/// ```
/// use exosynth::optimise::{StageReport, Start};
/// let s = StageReport { start: Start { modes: vec![], direction: 1, seed: 0 },
///     evaluations: 10, stopped: Default::default(), best: exosynth::fit::Rank::new(1.0, 0.0),
///     history: vec![(10, 1.0)] };
/// assert!(s.best.feasible());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StageReport {
    /// The start.
    pub start: Start,
    /// Objective evaluations it spent.
    pub evaluations: u64,
    /// How its restarts stopped.
    pub stopped: super::RestartStops,
    /// Its best rank by the stage's key.
    pub best: Rank,
    /// (evaluations, best [`Rank::key`] so far) over its restarts in turn.
    pub history: Vec<(u64, f64)>,
}

/// What the SQP did to one candidate of a leg search: its start, the design's rank by the full
/// score before and after, and after each iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinementReport {
    /// The start, timed as the candidate's full metrics chose.
    pub start: Start,
    /// QPs solved.
    pub iterations: usize,
    /// Steps kept.
    pub accepted: usize,
    /// The KKT residual at the last QP.
    pub kkt_residual: f64,
    /// Why it stopped.
    pub stopped: super::SqpStop,
    /// The rank before.
    pub key_before: Rank,
    /// After.
    pub key_after: Rank,
    /// After each iteration.
    pub history: Vec<Rank>,
    /// The refined design (its first patient's, for a family).
    pub design: Mechanism,
}

impl RefinementReport {
    /// What the SQP run `out` from `start` did, the design the cost's at the refined vector
    /// (in the start's modes); returns that vector and the report.
    pub(super) fn of(cost: &Cost, start: &Start, out: super::sqp::Sqp) -> (Vec<f64>, Self) {
        let mut design = cost.design_for(&out.x, 0);
        design.modes = start.modes.clone();
        let report = RefinementReport {
            design,
            start: start.clone(),
            iterations: out.iterations,
            accepted: out.accepted,
            kkt_residual: out.kkt_residual,
            stopped: out.stopped,
            key_before: out.key_before,
            key_after: out.key_after,
            history: out.history,
        };
        (out.x, report)
    }
}

/// Everything a mechanism search produced.
///
/// ```
/// use exosynth::optimise::{Outcome, Termination};
/// let none = Outcome { designs: vec![], stages: vec![], evaluations: 0, refinements: vec![], termination: Termination::Budget };
/// assert!(none.designs.first().is_none());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The distinct designs, best first, at most `budget.keep`.
    pub designs: Vec<RankedDesign>,
    /// One report per start.
    pub stages: Vec<StageReport>,
    /// Evaluations of the global stage, the refinement and the polish.
    pub evaluations: u64,
    /// The SQP refinements of a leg search's candidates, in the order they were chosen.
    pub refinements: Vec<RefinementReport>,
    /// How the global stage ended: only a spent budget is reproducible from the seed.
    pub termination: Termination,
}

/// The starts of a mechanism problem: every combination of its modes' candidates, and both
/// crank directions for a leg.
///
/// ```
/// use exosynth::optimise::starts_of;
/// # let path = "problems/four-bar-leg-synthesis.toml";
/// let p = exosynth::problem::parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// assert_eq!(starts_of(&p).len(), 4); // mode_F searched, two directions
/// ```
pub fn starts_of(problem: &Problem) -> Vec<Start> {
    let mut combos: Vec<Vec<AssemblyMode>> = vec![Vec::new()];
    for choice in &problem.modes {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                choice.candidates().into_iter().map(move |m| {
                    let mut c = c.clone();
                    c.push(m);
                    c
                })
            })
            .collect();
    }
    let directions: &[i8] = match problem.goal {
        Goal::Leg { .. } => &[1, -1],
        Goal::Points { .. } => &[1],
    };
    let mut out = Vec::new();
    for modes in combos {
        for &direction in directions {
            let seed = super::start_seed(problem.budget.seed, out.len());
            out.push(Start {
                modes: modes.clone(),
                direction,
                seed,
            });
        }
    }
    out
}

/// Runs the search of a mechanism problem. A leg goal needs its patient's `target`; a point
/// goal ignores it. `ctx` counts evaluations (for a progress bar) and may stop the search
/// early; neither changes an outcome that ends on its budget, which is the same on one thread
/// or many.
///
/// ```no_run
/// use exosynth::optimise::optimise;
/// let path = "problems/four-bar-leg-synthesis.toml";
/// let p = exosynth::problem::parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let target = match &p.goal { exosynth::problem::Goal::Leg { patient, .. } => patient.target().unwrap(), _ => unreachable!() };
/// let out = optimise(&p, Some(&target), &Default::default()).unwrap();
/// assert!(out.designs[0].feasible());
/// ```
pub fn optimise(
    problem: &Problem,
    target: Option<&Target>,
    ctx: &RunContext,
) -> Result<Outcome, Error> {
    optimise_with(problem, target, ctx, Stages::default())
}

/// Which steps of a search run (all by default); the quality benchmark compares them.
///
/// ```
/// assert!(exosynth::optimise::Stages::default().refine);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stages {
    /// Refine (SQP) and polish (Nelder-Mead) the global stage's best designs.
    pub refine: bool,
}

impl Default for Stages {
    fn default() -> Self {
        Stages { refine: true }
    }
}

/// [`optimise`] with a choice of steps: without `refine`, the global stage's designs ranked
/// by their full scores.
///
/// ```no_run
/// use exosynth::optimise::{optimise_with, Stages};
/// let path = "problems/leg-synthesis.toml";
/// let p = exosynth::problem::parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let target = p.patient_spec().unwrap().target().unwrap();
/// let out = optimise_with(&p, Some(&target), &Default::default(), Stages { refine: false }).unwrap();
/// assert!(out.refinements.is_empty());
/// ```
pub fn optimise_with(
    problem: &Problem,
    target: Option<&Target>,
    ctx: &RunContext,
    run: Stages,
) -> Result<Outcome, Error> {
    let nfree = problem.free_bounds().len();
    let (goal, bounds, periodic) = prepare(problem, target)?;
    let mut found = if problem.limits.is_empty() || !run.refine {
        search(problem, &goal, &bounds, &periodic, &[], ctx, run)?
    } else {
        super::limits::continued_under_limits(problem, target, ctx, run)?
    };
    // With a crank schedule, each kept design gets its patient's (the global stage keeps
    // constant speed).
    let schedules = match target {
        Some(target) if problem.schedule.is_scheduled() && run.refine => {
            super::schedule::schedule_kept(problem, target, &mut found, &bounds)?
        }
        _ => vec![None; found.kept.len()],
    };
    let designs = found
        .kept
        .into_iter()
        .zip(schedules)
        .map(|((si, x, rank), scheduled)| {
            let start = &found.starts[si];
            let goal = prepare(problem, scheduled.as_ref().or(target))?.0;
            let mut mechanism = design_of(problem, &goal, start, &x, 0);
            let score = match &goal {
                Prepared::Leg { cases, at, .. } => {
                    let linkage = mechanism
                        .linkage()
                        .map_err(|e| Error::Solver(format!("a kept design does not build: {e}")))?;
                    Score::Leg(
                        evaluate_aligned(&linkage, *at, mechanism.forward, cases[0].target).metrics,
                    )
                }
                Prepared::Points { target } => Score::Points {
                    sum_sq: rank.objective,
                    crank_rad: target.angles(&x[nfree..]),
                },
            };
            mechanism.modes = start.modes.clone();
            Ok(RankedDesign {
                mechanism,
                score,
                violation: rank.violation,
            })
        })
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(Outcome {
        designs,
        stages: found.stages,
        evaluations: found.evaluations,
        refinements: found.refinements,
        termination: found.termination,
    })
}

/// A goal prepared for scoring, the searched vector's bounds and which of them are angles.
pub(super) type PreparedGoal<'a> = (Prepared<'a>, Vec<(f64, f64)>, Vec<usize>);

/// A single-patient or point goal prepared for scoring, with the searched vector's bounds (the
/// free dimensions, then the phase offset or the first point's crank angle) and which of them
/// are angles.
pub(super) fn prepare<'a>(
    problem: &Problem,
    target: Option<&'a Target>,
) -> Result<PreparedGoal<'a>, Error> {
    let mut bounds = problem.free_bounds();
    let nfree = bounds.len();
    let (goal, periodic) = match (&problem.goal, target) {
        (Goal::Leg { patient, .. }, Some(target)) => {
            let sizes = patient.patient()?;
            bounds.push((0.0, TAU));
            let case = leg_case(problem, target, (sizes.thigh_mm, sizes.shank_mm));
            (
                leg_goal(problem, vec![case], vec![1.0], Aggregate::Worst, &[])?,
                vec![nfree],
            )
        }
        (Goal::Leg { .. }, None) => {
            return Err(Error::Solver(
                "a leg goal needs its patient's target".into(),
            ));
        }
        (Goal::Points { .. }, _) => {
            let target = super::points::point_target(problem)?;
            let (tail, periodic) = target.timing().bounds(target.len());
            bounds.extend(tail);
            let periodic = periodic.into_iter().map(|i| nfree + i).collect();
            (Prepared::Points { target }, periodic)
        }
    };
    Ok((goal, bounds, periodic))
}

/// Plain random search with the global stage's objective and feasibility rules, as a baseline
/// for the quality benchmark: `evaluations` vectors drawn uniformly within the bounds, every
/// start's modes and direction in turn. Returns (evaluations, best rank key) at every
/// improvement.
///
/// ```no_run
/// use exosynth::optimise::random_search;
/// let path = "problems/leg-synthesis.toml";
/// let p = exosynth::problem::parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let target = p.patient_spec().unwrap().target().unwrap();
/// let h = random_search(&p, Some(&target), 2000, 1).unwrap();
/// assert!(h.windows(2).all(|w| w[1].1 < w[0].1));
/// ```
pub fn random_search(
    problem: &Problem,
    target: Option<&Target>,
    evaluations: u64,
    seed: u64,
) -> Result<Vec<(u64, f64)>, Error> {
    use rand_chacha::ChaCha8Rng;
    use rand_core::{Rng, SeedableRng};
    let (goal, bounds, _) = prepare(problem, target)?;
    let starts = starts_of(problem);
    let counter = AtomicU64::new(0);
    let costs: Vec<Cost> = starts
        .iter()
        .map(|s| Cost::new(problem, &goal, s.clone(), &bounds, false, &counter))
        .collect::<Result<_, _>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = move || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let mut best = f64::INFINITY;
    let mut history = Vec::new();
    let mut x = vec![0.0; bounds.len()];
    for i in 0..evaluations {
        for (v, (lo, hi)) in x.iter_mut().zip(&bounds) {
            *v = lo + (hi - lo) * uniform();
        }
        let key = costs[(i % costs.len() as u64) as usize].rank(&x).key();
        if key < best {
            best = key;
            history.push((i + 1, key));
        }
    }
    Ok(history)
}

/// What [`search`] found: the starts, each one's report, and the distinct best designs as
/// (start, searched vector, full-score rank), best first.
pub(super) struct Searched {
    pub starts: Vec<Start>,
    pub stages: Vec<StageReport>,
    pub kept: Vec<(usize, Vec<f64>, Rank)>,
    pub evaluations: u64,
    pub refinements: Vec<RefinementReport>,
    pub termination: Termination,
}

/// What the global stage of [`search`] found: the starts, each one's report, every restart's
/// best members (start index, searched vector), best first by the stage's key, the problem's
/// seed designs as candidates, and the evaluations spent.
pub(super) struct Global {
    pub starts: Vec<Start>,
    pub stages: Vec<StageReport>,
    pub pool: Vec<(usize, Vec<f64>)>,
    pub seeds: Vec<(usize, Vec<f64>)>,
    pub evaluations: u64,
    pub termination: Termination,
}

/// The global stage of a prepared goal over `bounds` (the free dimensions, then the phase
/// offsets or the first point's crank angle; `periodic` lists the angles): restarts of
/// differential evolution per start, shared out by a [`super::Schedule`]. The problem's seed
/// designs and `extra` (candidates of a start, such as a smaller family's device) each anchor a
/// restart of their own where they meet the stage's constraints.
pub(super) fn global_stage(
    problem: &Problem,
    goal: &Prepared,
    bounds: &[(f64, f64)],
    periodic: &[usize],
    extra: &[(usize, Vec<f64>)],
    ctx: &RunContext,
) -> Result<Global, Error> {
    let starts = starts_of(problem);
    let settings = &problem.settings;
    let (population, schedule) = super::global::plan(bounds.len(), &problem.budget, settings);
    let clock = ctx.clock(&problem.budget);
    let progress = &ctx.progress;
    // A point goal's sums of squares are tiny: its restarts stop on a far smaller change.
    let tolerance = match goal {
        Prepared::Leg { .. } => settings.stagnation_tolerance,
        Prepared::Points { .. } => settings.point_stagnation_tolerance,
    };
    let mut seeds = seed_candidates(problem, goal, &starts, bounds);
    seeds.extend(extra.iter().cloned());
    // Only a seed that meets the stage's constraints joins a population: an infeasible one
    // (a force limit the unlimited seed exceeds, say) anchors its restart, which stagnates at
    // once, and the schedule then starves the seed's start. Every seed is refined below.
    let counter = AtomicU64::new(0);
    let mut joining = Vec::new();
    for (si, x) in &seeds {
        let cost = Cost::new(problem, goal, starts[*si].clone(), bounds, false, &counter)?;
        if cost.rank(x).feasible() {
            joining.push((*si, x.clone()));
        }
    }
    // A restart's index among its start's restarts gives its seed and its seed design, if the
    // start has that many.
    let run = |si: usize, index: usize, cap: u64| -> Result<RunResult<Restart>, Error> {
        let start = starts[si].clone();
        let seed = start
            .seed
            .wrapping_add((index as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9));
        let cost = Cost::new(problem, goal, start, bounds, false, progress)?;
        let mut mine = joining.iter().filter(|(s, _)| *s == si);
        Restart::spec(bounds, periodic, population, seed, &clock, settings)
            .with_tolerance(tolerance)
            .run(cost, mine.nth(index).map(|(_, x)| x.clone()), cap)
    };
    let done = schedule.run(starts.len(), || clock.expired(), run)?;
    let (summaries, pool) = summarise(&done, starts.len());
    let evaluations: u64 = summaries.iter().map(|s| s.evaluations).sum();
    let stages: Vec<StageReport> = starts
        .iter()
        .zip(summaries)
        .map(|(start, s)| StageReport {
            start: start.clone(),
            evaluations: s.evaluations,
            stopped: s.stopped,
            best: Rank::from_key(s.best),
            history: s.history,
        })
        .collect();
    let at_deadline = stages.iter().any(|s| s.stopped.at_deadline > 0);
    Ok(Global {
        starts,
        stages,
        pool: pool.into_iter().map(|(_, si, x)| (si, x)).collect(),
        seeds,
        evaluations,
        termination: Termination::of(ctx, at_deadline),
    })
}

/// The search of a prepared goal over `bounds` (the free dimensions, then the phase offsets
/// or the first point's crank angle; `periodic` lists the angles): the global stage, full
/// scores, refinement and polish, and the `budget.keep` distinct best designs. `extra` are
/// candidates of a start the global stage also anchors a restart with (a smaller family's
/// device), refined like the problem's seed designs.
pub(super) fn search(
    problem: &Problem,
    goal: &Prepared,
    bounds: &[(f64, f64)],
    periodic: &[usize],
    extra: &[(usize, Vec<f64>)],
    ctx: &RunContext,
    run: Stages,
) -> Result<Searched, Error> {
    let nfree = problem.free_bounds().len();
    let settings = &problem.settings;
    let progress = &ctx.progress;
    let Global {
        starts,
        stages,
        pool,
        seeds,
        evaluations,
        termination,
    } = global_stage(problem, goal, bounds, periodic, extra, ctx)?;
    let mut evaluations = evaluations;
    // Full scores of the pool, in parallel, order kept.
    let full = |(si, x): (usize, Vec<f64>)| -> Result<(usize, Vec<f64>, Rank), Error> {
        let cost = Cost::new(problem, goal, starts[si].clone(), bounds, true, progress)?;
        let rank = cost.rank(&x);
        Ok((si, x, rank))
    };
    let by_stage: Vec<(usize, Vec<f64>, Rank)> =
        pool.into_par_iter().map(full).collect::<Result<_, _>>()?;
    // The seeds themselves are refined too (clipped into the bounds, a seed may miss a
    // constraint that the refinement mends).
    let seeded: Vec<(usize, Vec<f64>, Rank)> =
        seeds.into_par_iter().map(full).collect::<Result<_, _>>()?;
    let mut ranked = by_stage.clone();
    ranked.sort_by_key(|a| a.2);
    let spans: Vec<f64> = bounds.iter().map(|(lo, hi)| (hi - lo).max(1e-12)).collect();
    let same = |a: &(usize, Vec<f64>, Rank), b: &(usize, Vec<f64>, Rank)| {
        starts[a.0].modes == starts[b.0].modes && near(&spans, &a.1, &b.1, settings.distinct)
    };
    let distinct = |kept: &[(usize, Vec<f64>, Rank)], cand: &(usize, Vec<f64>, Rank)| {
        !kept.iter().any(|k| same(k, cand))
    };
    let pick = |list: Vec<(usize, Vec<f64>, Rank)>, count: usize| pick_distinct(list, count, same);
    // Nelder-Mead on the full score from the best distinct designs by either score.
    let mut to_polish = Vec::new();
    if run.refine {
        for cand in pick(ranked.clone(), settings.polished)
            .into_iter()
            .chain(pick(by_stage, settings.polished))
            .chain(seeded)
        {
            if distinct(&to_polish, &cand) {
                to_polish.push(cand);
            }
        }
    }
    type Polished = (usize, Vec<f64>, Rank, u64, Option<RefinementReport>);
    let polished: Vec<Polished> = to_polish
        .par_iter()
        .map(|(si, x, _)| {
            let counter = AtomicU64::new(0);
            // A leg design is first refined by the SQP, in the timing its full metrics chose.
            let (start, x, report) = match goal {
                Prepared::Leg { .. } => refined(problem, goal, &starts[*si], x, bounds, &counter)?,
                Prepared::Points { target } => super::points::refined_points(
                    problem,
                    goal,
                    target,
                    &starts[*si],
                    x,
                    bounds,
                    &counter,
                )?,
            };
            let cost = Cost::new(problem, goal, start.clone(), bounds, true, &counter)?;
            // The full score times each patient itself, so a family's phase offsets are held
            // (they would be flat directions of the simplex); one patient's is polished with
            // the rest, as it always was.
            let held = match goal {
                Prepared::Leg { cases, .. } if cases.len() > 1 => nfree,
                _ => bounds.len(),
            };
            let x = polish(
                Held {
                    cost,
                    tail: x[held..].to_vec(),
                },
                &x[..held],
                &bounds[..held],
                settings.polish_iterations,
            )?;
            let cost = Cost::new(problem, goal, start, bounds, true, &counter)?;
            let rank = cost.rank(&x);
            Ok((*si, x, rank, counter.load(Ordering::Relaxed), report))
        })
        .collect::<Result<_, Error>>()?;
    let mut refinements = Vec::new();
    for (si, x, rank, spent, report) in polished {
        evaluations += spent;
        ranked.push((si, x, rank));
        refinements.extend(report);
    }
    ranked.sort_by_key(|a| a.2);
    // the walking limits, by simulation: the refined designs and the best of the rest
    let walked = problem.budget.keep + to_polish.len();
    let ranked = super::walk::walk_checked(problem, goal, &starts, ranked, walked, same);
    let kept = pick(ranked, problem.budget.keep);
    Ok(Searched {
        starts,
        stages,
        kept,
        evaluations,
        refinements,
        termination,
    })
}

/// A leg candidate refined by the SQP: timed first as its full metrics fit it (phase offsets
/// and crank direction), then refined in that timing; a family's patients in one SQP. Returns
/// the timed start, the refined vector and what the SQP did; a design that does not build
/// comes back as it was.
pub(super) fn refined(
    problem: &Problem,
    goal: &Prepared,
    start: &Start,
    x: &[f64],
    bounds: &[(f64, f64)],
    counter: &AtomicU64,
) -> Result<(Start, Vec<f64>, Option<RefinementReport>), Error> {
    let Prepared::Leg { cases, at, .. } = goal else {
        return Ok((start.clone(), x.to_vec(), None));
    };
    let Goal::Leg { constraints, .. } = &problem.goal else {
        return Ok((start.clone(), x.to_vec(), None));
    };
    let nfree = problem.free_bounds().len();
    // Each patient timed as its full metrics fit it; a family shares one crank direction,
    // its middle patient's, and a patient whose own fit turns the other way keeps its phase.
    let mut fitted = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let mechanism = design_of(problem, goal, start, x, k);
        let Ok(linkage) = mechanism.linkage() else {
            return Ok((start.clone(), x.to_vec(), None));
        };
        fitted.push(evaluate_aligned(&linkage, *at, mechanism.forward, case.target).metrics);
    }
    let direction = fitted[cases.len() / 2].direction;
    let timed = Start {
        direction,
        ..start.clone()
    };
    let mut x = x.to_vec();
    for (k, m) in fitted.iter().enumerate() {
        if m.direction == direction {
            x[nfree + k] = m.phase_offset_deg.to_radians().rem_euclid(TAU);
        }
    }
    let cost = Cost::new(problem, goal, timed.clone(), bounds, true, counter)?;
    let model = DesignModel {
        cost: &cost,
        targets: cases.iter().map(|c| c.target).collect(),
        constraints: *constraints,
        at: *at,
    };
    let out = refine_design(&model, &x, problem.settings.refine_iterations);
    let (x, report) = RefinementReport::of(&cost, &timed, out);
    Ok((timed, x, Some(report)))
}

/// The problem's seed designs for its patient, as searched vectors of the start whose modes
/// and direction they have (free dimensions clipped into their bounds, then the phase offset);
/// a seed whose modes no start searches is left out.
fn seed_candidates(
    problem: &Problem,
    goal: &Prepared,
    starts: &[Start],
    bounds: &[(f64, f64)],
) -> Vec<(usize, Vec<f64>)> {
    let (Some(seeds), Prepared::Leg { cases, .. }) = (&problem.seed_designs, goal) else {
        return Vec::new();
    };
    // A family's seeds are scaled to its middle patient, each patient in the seed's timing.
    let modules = goal.modules(cases.len() / 2);
    let topology = &problem.topology;
    seeds
        .designs
        .iter()
        .filter_map(|seed| {
            let si = starts
                .iter()
                .position(|s| s.modes == seed.modes && s.direction == seed.direction)?;
            let values = seed.scaled_to(topology, modules.0, modules.1);
            let mut x: Vec<f64> = values
                .iter()
                .zip(&problem.dimensions)
                .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
                .zip(bounds)
                .map(|((v, _), (lo, hi))| v.clamp(*lo, *hi))
                .collect();
            let phase = seed.phase_offset_deg.to_radians().rem_euclid(TAU);
            x.extend(std::iter::repeat_n(phase, cases.len()));
            // settings by rule (their slopes after the phases): the seed at the centres
            x.resize(x.len().max(bounds.len()), 0.0);
            Some((si, x))
        })
        .collect()
}
