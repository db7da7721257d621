//! The optimiser: from a synthesis problem and its patient's target to a ranked list of
//! distinct leg designs.
//!
//! Global stage: many short, independent differential-evolution restarts per start, a start
//! being an assembly mode of each dyad and a crank direction (the phase offset is a searched
//! variable), shared out by a deterministic [`Schedule`] that gives most restarts to the
//! starts with the best results so far; the problem's seed designs, scaled to the patient,
//! start restarts of their own. Each restart has its own seed, derived from the problem's, its
//! start and its index, so rayon spreads a wave of them over the cores and the outcome is the
//! same on one thread or many. Constraints are handled by feasibility rules (Deb): a feasible
//! design beats any infeasible one, feasible designs compare by path RMS, infeasible ones by
//! their total shortfall. No penalty weights to tune, and a search always returns its
//! least-bad design.
//!
//! The global stage checks constraints at the gait samples only, a little stricter than the
//! problem states them (`SAMPLING_SLACK`, 0.03 deg or mm), because extremes between samples
//! can only widen.
//!
//! Ranking: the best members of every restart's final population are re-evaluated with the
//! full metrics of [`crate::fit::evaluate`] (continuous timing, checks refined between
//! samples) and ranked by the same rules; designs closer than 5 % of the bounds' span to a
//! better one in the same modes are dropped as duplicates. The best by the full metrics, the
//! best by the stage's own key and the seeds are refined by SQP.

pub mod compare;
mod de;
mod device_fit;
pub mod family;
pub mod frames;
mod global;
mod inner;
mod linearise;
mod mechanism;
mod mechanism_cost;
mod mechanism_family;
mod mechanism_refine;
mod pareto;
mod qp;
mod refine;
mod refine_device;
mod restarts;
mod sqp;

pub use crate::problem::Aggregate;
pub use compare::{CompareRun, compare};
pub use de::{DeError, DifferentialEvolution};
pub use device_fit::{DeviceFit, FIT_MARGINS, FrameChoice, Unfit, fit_device, fit_frames};
pub use family::{FamilyOutcome, FamilyStages, Setting, optimise_family, optimise_family_with};
pub(crate) use inner::{polish_device, settle};
pub use mechanism::{
    FORCE_SAMPLES, FORCE_SEARCH_SAMPLES, MechanismOutcome, MechanismScore, MechanismStage,
    MechanismStart, RankedMechanism, RefinementReport, mechanism_starts, optimise_mechanism,
};
pub use mechanism_family::{
    MechanismFamilyOutcome, MechanismSetting, fit_mechanism_device, optimise_mechanism_family,
};
pub use pareto::{DEFAULT_LEVELS, ParetoPoint, design_forces, pareto};
pub use refine::{Refinement, refine};
pub(crate) use refine_device::refine_device;
pub use restarts::{RunResult, Schedule};

use crate::Error;
use crate::fit::{Metrics, QuickFit, QuickScore, Rank, evaluate};
use crate::gait::Target;
use crate::linkage::leg::LegDesign;
use crate::linkage::{AssemblyMode, Linkage};
use crate::problem::{Adjustment, SynthesisProblem};
use argmin::core::{CostFunction, Error as ArgminError};
use rayon::prelude::*;
use std::cell::RefCell;
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicU64, Ordering};

/// One global-search start: the modes and the crank direction it searches.
///
/// ```
/// use exosynth::optimise::Start;
/// use exosynth::linkage::AssemblyMode::*;
/// let s = Start { mode_b: Minus, mode_g: Plus, direction: -1, seed: 3 };
/// assert_eq!(s.label(), "mode_B -1, mode_G +1, direction -1");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Start {
    /// Mode of the dyad that gives B.
    pub mode_b: AssemblyMode,
    /// Mode of the dyad that gives G.
    pub mode_g: AssemblyMode,
    /// Crank direction against gait phase.
    pub direction: i8,
    /// The run's seed.
    pub seed: u64,
}

impl Start {
    /// A readable name.
    ///
    /// ```
    /// # use exosynth::optimise::Start;
    /// # use exosynth::linkage::AssemblyMode::*;
    /// assert!(Start { mode_b: Plus, mode_g: Plus, direction: 1, seed: 0 }.label().starts_with("mode_B +1"));
    /// ```
    pub fn label(&self) -> String {
        format!(
            "mode_B {:+}, mode_G {:+}, direction {:+}",
            self.mode_b.as_int(),
            self.mode_g.as_int(),
            self.direction
        )
    }
}

/// What one start did.
#[derive(Debug, Clone, PartialEq)]
pub struct StageReport {
    /// The start.
    pub start: Start,
    /// Objective evaluations it spent.
    pub evaluations: u64,
    /// Why it stopped.
    pub stopped: String,
    /// Its best rank (read back from the search's float key, [`Rank::key`]).
    pub best: Rank,
    /// (evaluations, best [`Rank::key`]) after each generation: the search's own float.
    pub history: Vec<(u64, f64)>,
}

/// A design in the ranked output.
#[derive(Debug, Clone, PartialEq)]
pub struct RankedDesign {
    /// The leg.
    pub design: LegDesign,
    /// Its full metrics.
    pub metrics: Metrics,
    /// Total constraint shortfall by the full metrics (0 when feasible).
    pub violation: f64,
}

impl RankedDesign {
    /// True when every constraint holds by the full metrics.
    ///
    /// ```
    /// # use exosynth::{fit::evaluate, gait::*, linkage::leg::LegDesign, optimise::*};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let metrics = evaluate(&LegDesign::paper(), &target).unwrap().metrics;
    /// let ok = RankedDesign { design: LegDesign::paper(), metrics, violation: 0.0 };
    /// let missing = RankedDesign { violation: 0.5, ..ok.clone() };
    /// assert!(ok.feasible() && !missing.feasible());
    /// ```
    pub fn feasible(&self) -> bool {
        self.violation <= 0.0
    }

    /// Its rank: by the shortfall, then by path RMS.
    ///
    /// ```
    /// # use exosynth::{fit::evaluate, gait::*, linkage::leg::LegDesign, optimise::*};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let metrics = evaluate(&LegDesign::paper(), &target).unwrap().metrics;
    /// let ok = RankedDesign { design: LegDesign::paper(), metrics, violation: 0.0 };
    /// assert_eq!(ok.rank().objective, metrics.path_rms_mm);
    /// let missing = RankedDesign { violation: 0.5, ..ok.clone() };
    /// assert!(ok.rank() < missing.rank() && missing.rank().violation == 0.5);
    /// ```
    pub fn rank(&self) -> Rank {
        Rank::new(self.metrics.path_rms_mm, self.violation)
    }
}

/// Everything a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The distinct designs, best first, at most `budget.keep`.
    pub designs: Vec<RankedDesign>,
    /// One report per start, in start order.
    pub stages: Vec<StageReport>,
    /// Total objective evaluations of the global stage.
    pub evaluations: u64,
    /// The local refinement of the best distinct designs of the global stage, with their
    /// starts.
    pub refinements: Vec<(Start, Refinement)>,
}

/// The global stage's objective for one start: the searched dimensions plus the phase offset
/// in, the feasibility-rule key out.
struct GlobalCost<'a> {
    problem: &'a SynthesisProblem,
    cases: &'a [Case],
    layout: Layout<'a>,
    aggregate: Aggregate,
    start: Start,
    linkage: RefCell<Linkage>,
    counter: &'a AtomicU64,
}

/// One patient of a search: the prepared target and the module lengths the patient sets.
#[derive(Debug, Clone)]
pub struct Case {
    /// The patient's target, prepared for the global stage.
    pub quick: QuickFit,
    /// The femur module AF, set to the patient's thigh, mm.
    pub thigh_mm: f64,
    /// The tibia module FM, set to the patient's shank, mm.
    pub shank_mm: f64,
    /// How much the patient counts in a mean or a percentile (> 0; 1 for a lone patient).
    pub weight: f64,
}

/// Where each patient's variables sit in a searched vector: first the shared dimensions, then
/// one block per patient of its phase offset and its settings of the device's adjustments.
/// Without adjustments the blocks are the phase offsets alone.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout<'a> {
    /// Searched shared dimensions.
    pub nfree: usize,
    /// The device's adjustments, in block order.
    pub adjustments: &'a [Adjustment],
}

impl Layout<'_> {
    fn width(&self) -> usize {
        1 + self.adjustments.len()
    }

    /// Index of patient `k`'s phase offset; its settings follow.
    pub fn block(&self, k: usize) -> usize {
        self.nfree + k * self.width()
    }

    /// Patient `k`'s phase offset.
    pub fn phase(&self, x: &[f64], k: usize) -> f64 {
        x[self.block(k)]
    }

    /// Patient `k`'s full parameter vector: the shared dimensions with its settings applied.
    pub fn parameters(&self, problem: &SynthesisProblem, x: &[f64], k: usize) -> [f64; 11] {
        let mut all = problem.full_parameters(&x[..self.nfree]);
        let first = self.block(k) + 1;
        for (a, s) in self.adjustments.iter().zip(&x[first..]) {
            a.apply(&mut all, *s);
        }
        all
    }

    /// Patient `k`'s leg for a start's modes.
    pub fn design(
        &self,
        problem: &SynthesisProblem,
        x: &[f64],
        k: usize,
        case: &Case,
        start: &Start,
    ) -> LegDesign {
        problem.design(
            &self.parameters(problem, x, k),
            case.thigh_mm,
            case.shank_mm,
            start.mode_b,
            start.mode_g,
        )
    }

    /// Bounds of one patient's block: the phase over a turn, then each setting's range.
    pub fn block_bounds(&self) -> Vec<(f64, f64)> {
        std::iter::once((0.0, TAU))
            .chain(self.adjustments.iter().map(Adjustment::setting_range))
            .collect()
    }
}

impl<'a> GlobalCost<'a> {
    /// The objective of one start, over a fresh linkage of the problem's topology (any valid
    /// leg serves as the template; its numbers are rewritten per design).
    fn new(
        problem: &'a SynthesisProblem,
        cases: &'a [Case],
        layout: Layout<'a>,
        aggregate: Aggregate,
        start: Start,
        counter: &'a AtomicU64,
    ) -> Result<Self, Error> {
        let linkage = template_design(problem, cases[0].thigh_mm, cases[0].shank_mm)
            .linkage()
            .map_err(|e| Error::Solver(format!("the template design does not assemble: {e}")))?;
        Ok(GlobalCost {
            problem,
            cases,
            layout,
            aggregate,
            start,
            linkage: RefCell::new(linkage),
            counter,
        })
    }
}

impl CostFunction for GlobalCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, ArgminError> {
        let mut linkage = self.linkage.borrow_mut();
        let mut rms = [0.0; MAX_CASES];
        let mut weights = [0.0; MAX_CASES];
        let mut violation = 0.0;
        for (k, case) in self.cases.iter().enumerate() {
            let design = self.layout.design(self.problem, x, k, case, &self.start);
            design.retune(&mut linkage);
            let score = case.quick.score(
                &linkage,
                design.forward,
                self.layout.phase(x, k),
                self.start.direction,
            );
            rms[k] = score.path_rms_mm;
            weights[k] = case.weight;
            violation += score.violation;
        }
        self.counter.fetch_add(1, Ordering::Relaxed);
        // The feasibility rules over all patients: any shortfall of any patient ranks below
        // every design that serves them all.
        let n = self.cases.len();
        let key = QuickScore {
            path_rms_mm: self.aggregate.of_weighted(&rms[..n], &weights[..n]),
            violation,
        };
        Ok(key.rank().key())
    }
}

/// The most patients one search serves: the family file's limit.
pub const MAX_CASES: usize = crate::problem::MAX_PATIENTS;

/// A valid leg of the problem's topology with the patient's modules: the linkage every
/// candidate's numbers are written into (lengths a search may start at zero are lifted to 1 mm,
/// since only the topology matters here).
fn template_design(problem: &SynthesisProblem, thigh_mm: f64, shank_mm: f64) -> LegDesign {
    let mut t = problem.design(
        &problem.full_parameters(&[]),
        thigh_mm,
        shank_mm,
        AssemblyMode::Plus,
        AssemblyMode::Plus,
    );
    for l in [&mut t.de, &mut t.ab, &mut t.be, &mut t.fg, &mut t.cg] {
        *l = l.max(1.0);
    }
    t
}

/// The starts of a problem: every candidate mode pair, both crank directions.
///
/// ```
/// use exosynth::optimise::starts;
/// use exosynth::problem::parse_synthesis_problem;
/// let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
/// assert_eq!(starts(&p).len(), 8);
/// ```
pub fn starts(problem: &SynthesisProblem) -> Vec<Start> {
    let mut out = Vec::new();
    for mode_b in problem.mode_b.candidates() {
        for mode_g in problem.mode_g.candidates() {
            for direction in [1i8, -1] {
                let seed = start_seed(problem.budget.seed, out.len());
                out.push(Start {
                    mode_b,
                    mode_g,
                    direction,
                    seed,
                });
            }
        }
    }
    out
}

/// The seed of start `index` of a problem seeded `seed`: spread by a large odd multiplier so
/// that neighbouring problem seeds do not share streams (unit test below).
pub(crate) fn start_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(index as u64)
}

/// How much stricter (deg, mm) the global stage's sampled constraints are than the problem's.
pub(crate) const SAMPLING_SLACK: f64 = 0.03;
/// Distinct designs refined locally: the best by the full metrics, and the best by the global
/// stage's sampled key (which may miss a constraint by a hair between samples, a miss the
/// refinement mends for a few hundred evaluations' cost).
const REFINED: usize = 4;
/// Distinct designs refined locally, chosen by the global stage's key.
const REFINED_BY_STAGE: usize = 8;
/// SQP iterations per refinement at most.
const REFINE_ITERATIONS: usize = 40;
/// Designs closer than this (in the unit box of the bounds) are the same design.
const DISTINCT: f64 = 0.05;

/// Whether two searched vectors are one design: closer than [`DISTINCT`] in the unit box of
/// the bounds (`spans` their widths; unit test below).
pub(crate) fn near(spans: &[f64], a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .zip(spans)
        .map(|((a, b), span)| ((a - b) / span).powi(2))
        .sum::<f64>()
        .sqrt()
        < DISTINCT
}

/// The first `count` of `list` (best first) that are not `same` as one kept before them.
pub(crate) fn pick_distinct<T>(
    list: impl IntoIterator<Item = T>,
    count: usize,
    same: impl Fn(&T, &T) -> bool,
) -> Vec<T> {
    let mut kept: Vec<T> = Vec::new();
    for cand in list {
        if !kept.iter().any(|k| same(k, &cand)) {
            kept.push(cand);
        }
        if kept.len() == count {
            break;
        }
    }
    kept
}

/// Runs the optimiser. `progress` counts objective evaluations as they happen (for a progress
/// bar); it does not influence the outcome.
///
/// ```no_run
/// use exosynth::optimise::optimise;
/// use exosynth::problem::parse_synthesis_problem;
/// let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
/// let target = p.patient.target().unwrap();
/// let out = optimise(&p, &target, &Default::default()).unwrap();
/// assert!(out.designs[0].feasible());
/// ```
pub fn optimise(
    problem: &SynthesisProblem,
    target: &Target,
    progress: &AtomicU64,
) -> Result<Outcome, Error> {
    optimise_with(problem, target, progress, Stages::default())
}

/// Which stages run (both by default); the quality benchmark compares them.
///
/// ```
/// assert!(exosynth::optimise::Stages::default().refine);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stages {
    /// Run the local refinement after the global stage.
    pub refine: bool,
}

impl Default for Stages {
    fn default() -> Self {
        Stages { refine: true }
    }
}

/// [`optimise`] with a choice of stages.
///
/// ```no_run
/// use exosynth::optimise::{optimise_with, Stages};
/// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// # let p = exosynth::problem::parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
/// # let target = p.patient.target().unwrap();
/// let global_only = optimise_with(&p, &target, &Default::default(), Stages { refine: false }).unwrap();
/// assert!(global_only.refinements.is_empty());
/// ```
pub fn optimise_with(
    problem: &SynthesisProblem,
    target: &Target,
    progress: &AtomicU64,
    run: Stages,
) -> Result<Outcome, Error> {
    let sizes = problem.patient.patient()?;
    let cases = [Case {
        quick: QuickFit::new(target, problem.constraints.tightened(SAMPLING_SLACK)),
        thigh_mm: sizes.thigh_mm,
        shank_mm: sizes.shank_mm,
        weight: 1.0,
    }];
    let seeds = seed_candidates(problem, sizes.thigh_mm, sizes.shank_mm, 1);
    let (stages, pool) = global::global_stage(problem, &cases, Aggregate::Mean, progress, &seeds)?;
    // Full metrics for every candidate, in parallel, order kept.
    // Full metrics of a searched vector of a start.
    let full = |(start, x): (Start, Vec<f64>)| -> Option<(Start, Vec<f64>, RankedDesign)> {
        let nfree = x.len() - 1;
        let all = problem.full_parameters(&x[..nfree]);
        let design = problem.design(
            &all,
            sizes.thigh_mm,
            sizes.shank_mm,
            start.mode_b,
            start.mode_g,
        );
        let fit = evaluate(&design, target).ok()?;
        let violation = problem
            .constraints
            .violation(&fit.metrics.constraint_values());
        Some((
            start,
            x,
            RankedDesign {
                design,
                metrics: fit.metrics,
                violation,
            },
        ))
    };
    let ranked: Vec<(Start, Vec<f64>, RankedDesign)> =
        pool.into_par_iter().filter_map(full).collect();
    // The seeds themselves are refined too: a seed scaled out of the bounds and clipped back
    // may miss a constraint that the refinement mends by moving the other dimensions.
    let seeded: Vec<(Start, Vec<f64>, RankedDesign)> =
        seeds.clone().into_par_iter().filter_map(full).collect();
    // The pool comes best first by the global stage's key.
    let by_stage = ranked.clone();
    let mut ranked = ranked;
    // Stable sort by key, ties by start order then position: deterministic.
    ranked.sort_by_key(|a| a.2.rank());
    let spans: Vec<f64> = problem
        .free_bounds()
        .iter()
        .map(|(lo, hi)| (hi - lo).max(1e-12))
        .collect();
    let same = |a: &(Start, Vec<f64>, RankedDesign), b: &(Start, Vec<f64>, RankedDesign)| {
        (a.0.mode_b, a.0.mode_g) == (b.0.mode_b, b.0.mode_g) && near(&spans, &a.1, &b.1)
    };
    let distinct = |kept: &[(Start, Vec<f64>, RankedDesign)],
                    cand: &(Start, Vec<f64>, RankedDesign)| {
        !kept.iter().any(|k| same(k, cand))
    };
    let pick = |ranked: Vec<(Start, Vec<f64>, RankedDesign)>, count: usize| {
        pick_distinct(ranked, count, same)
    };
    // Local refinement of the best distinct designs, in parallel, each independent.
    let mut to_refine = Vec::new();
    if run.refine {
        for cand in pick(ranked.clone(), REFINED)
            .into_iter()
            .chain(pick(by_stage, REFINED_BY_STAGE))
            .chain(seeded.iter().cloned())
        {
            if distinct(&to_refine, &cand) {
                to_refine.push(cand);
            }
        }
    }
    let refined: Vec<(Start, Refinement)> = to_refine
        .par_iter()
        .map(|(start, x, ranked)| {
            // The full metrics choose the timing (phase and direction) afresh, and may find
            // the design better run the other way round: refine it in that timing.
            let (start, x) = timed_as_fitted(*start, x, &ranked.metrics);
            (
                start,
                refine(
                    problem,
                    target,
                    start,
                    &x,
                    sizes.thigh_mm,
                    sizes.shank_mm,
                    REFINE_ITERATIONS,
                ),
            )
        })
        .collect();
    for (start, r) in &refined {
        if let Ok(fit) = evaluate(&r.design, target) {
            let violation = problem
                .constraints
                .violation(&fit.metrics.constraint_values());
            ranked.push((
                *start,
                r.x.clone(),
                RankedDesign {
                    design: r.design,
                    metrics: fit.metrics,
                    violation,
                },
            ));
        }
    }
    ranked.sort_by_key(|a| a.2.rank());
    let kept = pick(ranked, problem.budget.keep);
    Ok(Outcome {
        designs: kept.into_iter().map(|(_, _, d)| d).collect(),
        refinements: refined,
        evaluations: stages.iter().map(|s| s.evaluations).sum(),
        stages,
    })
}

/// The problem's seed designs for a patient of this thigh and shank, as searched vectors of a
/// start: the dimensions, then the phase offset repeated for each of `patients`.
///
/// ```
/// # use exosynth::problem::parse_synthesis_problem;
/// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
/// let seeds = exosynth::optimise::seed_candidates(&p, 400.0, 400.0, 3);
/// assert!(seeds.iter().all(|(_, x)| x.len() == p.free_count() + 3));
/// ```
pub fn seed_candidates(
    problem: &SynthesisProblem,
    thigh_mm: f64,
    shank_mm: f64,
    patients: usize,
) -> Vec<Candidate> {
    problem
        .seeds_for(thigh_mm, shank_mm)
        .into_iter()
        .map(|s| {
            let mut x = s.free;
            x.extend(std::iter::repeat_n(s.phase_rad, patients));
            (
                Start {
                    mode_b: s.mode_b,
                    mode_g: s.mode_g,
                    direction: s.direction,
                    seed: 0,
                },
                x,
            )
        })
        .collect()
}

/// A candidate in the timing its full metrics found: the phase offset (the last entry of `x`)
/// and the crank direction the metrics chose.
fn timed_as_fitted(start: Start, x: &[f64], metrics: &Metrics) -> (Start, Vec<f64>) {
    (
        Start {
            direction: metrics.direction,
            ..start
        },
        phased_as_fitted(x, metrics),
    )
}

/// A searched vector with its phase offset (the last entry, rad) as its full metrics fit it;
/// the crank direction to go with it is `metrics.direction`.
fn phased_as_fitted(x: &[f64], metrics: &Metrics) -> Vec<f64> {
    let mut x = x.to_vec();
    if let Some(phase) = x.last_mut() {
        *phase = metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
    }
    x
}

/// A global-stage candidate: its start and its searched vector (dimensions, then one phase
/// offset per patient).
pub type Candidate = (Start, Vec<f64>);

/// Plain random search with the global stage's objective and feasibility rules, as a baseline:
/// `evaluations` designs drawn uniformly within the bounds, every start's modes and direction
/// in turn, the phase offset uniform over the turn. Returns (evaluations, best rank key) at
/// every improvement.
///
/// ```
/// use exosynth::optimise::random_search;
/// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// # let p = exosynth::problem::parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
/// # let target = p.patient.target().unwrap();
/// let h = random_search(&p, &target, 2000, 1).unwrap();
/// assert!(h.windows(2).all(|w| w[1].1 < w[0].1));
/// ```
pub fn random_search(
    problem: &SynthesisProblem,
    target: &Target,
    evaluations: u64,
    seed: u64,
) -> Result<Vec<(u64, f64)>, Error> {
    use rand_chacha::ChaCha8Rng;
    use rand_core::{Rng, SeedableRng};
    let sizes = problem.patient.patient()?;
    let quick = QuickFit::new(target, problem.constraints.tightened(SAMPLING_SLACK));
    let starts = starts(problem);
    let bounds = problem.free_bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = move || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let template = template_design(problem, sizes.thigh_mm, sizes.shank_mm);
    let mut linkage = template
        .linkage()
        .map_err(|e| Error::Solver(format!("the template design does not assemble: {e}")))?;
    let mut best = f64::INFINITY;
    let mut history = Vec::new();
    for i in 0..evaluations {
        let start = starts[(i % starts.len() as u64) as usize];
        let x: Vec<f64> = bounds
            .iter()
            .map(|(lo, hi)| lo + (hi - lo) * uniform())
            .collect();
        let design = problem.design(
            &problem.full_parameters(&x),
            sizes.thigh_mm,
            sizes.shank_mm,
            start.mode_b,
            start.mode_g,
        );
        design.retune(&mut linkage);
        let key = quick
            .score(&linkage, design.forward, TAU * uniform(), start.direction)
            .rank()
            .key();
        if key < best {
            best = key;
            history.push((i + 1, key));
        }
    }
    Ok(history)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_is_a_distance_in_the_unit_box_and_picking_keeps_the_first_of_each() {
        // 0.4 of a span of 10 is 0.04 < 0.05; 1.0 is 0.1
        assert!(near(&[10.0], &[1.0], &[1.4]) && !near(&[10.0], &[1.0], &[2.0]));
        let list = [1.0, 1.2, 3.0, 3.1, 9.0];
        let kept = pick_distinct(list, 10, |a: &f64, b: &f64| near(&[10.0], &[*a], &[*b]));
        assert_eq!(kept, [1.0, 3.0, 9.0]);
        assert_eq!(
            pick_distinct(list, 2, |a: &f64, b: &f64| a == b),
            [1.0, 1.2]
        );
    }

    #[test]
    fn start_seeds_of_neighbouring_problem_seeds_do_not_collide() {
        let mut all: Vec<u64> = (0..50u64)
            .flat_map(|s| (0..16).map(move |i| start_seed(s, i)))
            .collect();
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
        assert_eq!(start_seed(1, 3), 0x9E37_79B9_7F4A_7C15 + 3);
    }
}
