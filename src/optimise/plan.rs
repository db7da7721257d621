//! Which parts of a device should be adjustable: forward selection over the candidates a
//! family file lists (`[plan]`). Each step tries every candidate not yet chosen, added to the
//! chosen ones, by a full family search, and keeps the one whose device ranks best (every
//! patient feasible first, then the family's aggregate). The frontier it leaves is the
//! number of adjustments against what the device then gives.
//!
//! Each search starts also from the last step's device as it is, the new adjustment at its
//! centre, so the frontier never rises. Forward selection is greedy: a pair that helps only
//! together is found only if one of the two helps alone. Each step costs one family search
//! per remaining candidate.
//!
//! [`two_frames`] then runs each frontier point's set on two frames, the patients split at the
//! middle of their height order.

use super::family::{FamilyOutcome, optimise_family, optimise_family_from};
use super::frames::{Frame, Try, labels, sub_family};
use super::run::RunContext;
use crate::Error;
use crate::fit::Rank;
use crate::problem::{Adjustment, Family};

/// One family search of the plan: the adjustments it had (the file's, then the chosen ones,
/// then the candidate tried) and what it found.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanTry {
    /// How many adjustments the plan had chosen before this try (0: the file's own alone).
    pub step: usize,
    /// The candidate tried (none for the starting family).
    pub candidate: Option<String>,
    /// The names of every adjustment of the family searched, in the topology's order.
    pub adjustments: Vec<String>,
    /// What the search found.
    pub outcome: FamilyOutcome,
}

/// One point of the frontier: the best family with this many adjustments chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanStep {
    /// How many candidates were chosen.
    pub chosen: usize,
    /// Index into the plan's tries of the family kept.
    pub best: usize,
}

/// The plan: every try, and the frontier.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Every family search, in the order they ran.
    pub tries: Vec<PlanTry>,
    /// The best family for 0, 1, ... chosen adjustments.
    pub frontier: Vec<PlanStep>,
}

impl Plan {
    /// The family search kept for one frontier point.
    ///
    /// ```no_run
    /// use exosynth::problem::parse_family;
    /// let file = std::path::Path::new("problems/clinic-1500-1900-plan.toml");
    /// let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let plan = exosynth::optimise::plan(&family, 1, &Default::default(), |_| {}).unwrap();
    /// for step in &plan.frontier {
    ///     println!("{}: {:.1} mm", step.chosen, plan.kept(step).outcome.worst_mm());
    /// }
    /// ```
    pub fn kept(&self, step: &PlanStep) -> &PlanTry {
        &self.tries[step.best]
    }
}

/// The family with `extra` adjustments added to its own, in the topology's order.
pub fn with_adjustments(family: &Family, extra: &[Adjustment]) -> Family {
    let mut f = family.clone();
    f.adjustments.extend(extra.iter().cloned());
    f.adjustments
        .sort_by_key(|a| a.moves.first().map_or(usize::MAX, |m| m.0));
    f.plan_candidates.clear();
    f
}

/// Chooses up to `k` of the family's plan candidates by forward selection. `on_try` hears of
/// every family search as it ends. Stops early when `ctx` is stopped (the frontier then
/// holds the steps done). Deterministic: each search is, and ties go to the candidate first
/// in the topology's order.
///
/// ```no_run
/// use exosynth::{optimise::plan, problem::parse_family};
/// let file = std::path::Path::new("problems/clinic-1500-1900.toml");
/// let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let p = plan(&family, 2, &Default::default(), |_| {}).unwrap();
/// assert!(p.frontier.len() <= 3);
/// ```
pub fn plan(
    family: &Family,
    k: usize,
    ctx: &RunContext,
    mut on_try: impl FnMut(&PlanTry),
) -> Result<Plan, Error> {
    let mut tries: Vec<PlanTry> = Vec::new();
    let names = |f: &Family| f.adjustments.iter().map(|a| a.name.clone()).collect();
    let start = with_adjustments(family, &[]);
    let outcome = optimise_family(&start, ctx)?;
    tries.push(PlanTry {
        step: 0,
        candidate: None,
        adjustments: names(&start),
        outcome,
    });
    on_try(&tries[0]);
    let mut frontier = vec![PlanStep { chosen: 0, best: 0 }];
    let mut chosen: Vec<Adjustment> = Vec::new();
    for step in 0..k {
        let left: Vec<&Adjustment> = family
            .plan_candidates
            .iter()
            .filter(|c| !chosen.iter().any(|a| a.name == c.name))
            .collect();
        let mut best: Option<(Rank, usize, &Adjustment)> = None;
        for c in left {
            if ctx.stop_requested() {
                break;
            }
            let mut extra = chosen.clone();
            extra.push(c.clone());
            let f = with_adjustments(family, &extra);
            // the last step's device carried in, the new part at its centre: a step never
            // ends worse than the one before
            let last = &tries[frontier.last().map_or(0, |s| s.best)];
            let before = with_adjustments(family, &chosen);
            let outcome = optimise_family_from(&f, ctx, &last.outcome, &before.adjustments)?;
            let key = outcome.key;
            tries.push(PlanTry {
                step,
                candidate: Some(c.name.clone()),
                adjustments: names(&f),
                outcome,
            });
            on_try(tries.last().expect("just pushed"));
            if best.as_ref().is_none_or(|(b, _, _)| key < *b) {
                best = Some((key, tries.len() - 1, c));
            }
        }
        let Some((_, at, c)) = best else { break };
        if ctx.stop_requested() {
            break; // a step cut short is not a step of the frontier
        }
        chosen.push(c.clone());
        frontier.push(PlanStep {
            chosen: step + 1,
            best: at,
        });
    }
    Ok(Plan { tries, frontier })
}

/// One frontier point's adjustments on two frames: its patients split at the middle of their
/// height order (the shorter frame takes the odd one), each frame's device searched from the
/// one-frame device with its settings for those patients, so that no frame ends worse than
/// the one frame did on its patients. The frames and their two tries, shorter first.
pub type TwoFrames = ([Frame; 2], [Try; 2]);

/// Each frontier point of `plan` on two frames (see [`TwoFrames`]), in the frontier's order.
/// `on_frame` hears of each frame's search as it ends. A point is `None` when the family
/// cannot be split: fewer than two patients, a patient without a height, or patients out of
/// height order; and every point after a stop (`ctx`).
///
/// ```no_run
/// use exosynth::{optimise::{plan, two_frames}, problem::parse_family};
/// let file = std::path::Path::new("problems/clinic-1500-1900-plan.toml");
/// let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let p = plan(&family, 1, &Default::default(), |_| {}).unwrap();
/// let two = two_frames(&family, &p, &Default::default(), |_, _| {}).unwrap();
/// for (step, frames) in p.frontier.iter().zip(&two) {
///     if let Some(([short, tall], _)) = frames {
///         let worst = short.outcome.worst_mm().max(tall.outcome.worst_mm());
///         assert!(worst <= p.kept(step).outcome.worst_mm() + 1e-9);
///     }
/// }
/// ```
pub fn two_frames(
    family: &Family,
    plan: &Plan,
    ctx: &RunContext,
    mut on_frame: impl FnMut(usize, &Frame),
) -> Result<Vec<Option<TwoFrames>>, Error> {
    let n = family.patients.len();
    let heights: Option<Vec<f64>> = family.patients.iter().map(|p| p.height_mm).collect();
    let ordered = heights.is_some_and(|h| h.windows(2).all(|w| w[0] <= w[1]));
    let mut out = Vec::with_capacity(plan.frontier.len());
    for step in &plan.frontier {
        if n < 2 || !ordered || ctx.stop_requested() {
            out.push(None);
            continue;
        }
        let kept = plan.kept(step);
        let chosen: Vec<Adjustment> = family
            .plan_candidates
            .iter()
            .filter(|c| kept.adjustments.contains(&c.name))
            .cloned()
            .collect();
        let f = with_adjustments(family, &chosen);
        let split = n.div_ceil(2);
        let names = labels(2);
        let mut frames = Vec::with_capacity(2);
        let mut tries = Vec::with_capacity(2);
        for ((first, last), label) in [(0, split - 1), (split, n - 1)].into_iter().zip(names) {
            let mut sub = sub_family(&f, first, last);
            let carried = FamilyOutcome {
                settings: kept.outcome.settings[first..=last].to_vec(),
                tolerance: Vec::new(),
                ..kept.outcome.clone()
            };
            let outcome = optimise_family_from(&sub, ctx, &carried, &f.adjustments)?;
            sub.name = format!("{}-{label}", family.name);
            tries.push(Try {
                first,
                last,
                worst_mm: outcome.worst_mm(),
                served: outcome.served(family.threshold_mm),
            });
            let frame = Frame {
                label,
                family: sub,
                outcome,
            };
            on_frame(step.chosen, &frame);
            frames.push(frame);
        }
        if ctx.stop_requested() {
            out.push(None); // a frame cut short is not a result
            continue;
        }
        let (Ok(frames), Ok(tries)) = (<[Frame; 2]>::try_from(frames), <[Try; 2]>::try_from(tries))
        else {
            out.push(None);
            continue;
        };
        out.push(Some((frames, tries)));
    }
    Ok(out)
}
