//! The search of one frame for many patients, on any topology (see [`crate::problem::family`]
//! for the file): the search of one patient with every patient stacked (the global stage over
//! the shared dimensions, every adjustment at its centre and each patient's modules set by
//! rule; the SQP of its best designs and of the seed designs on the family's rank; the
//! polish), then the block-sparse refinement of the whole device, a Nelder-Mead polish, and,
//! with adjustments, each patient's settings by an inner optimisation in rounds with the
//! device.
//!
//! More freedom never gives a worse device, by construction: a family whose free angles hold
//! 0 within their bounds first runs the same family with those angles fixed at 0 (for the
//! paper's leg, its own reading: B on AF, G on FM), seeds its own global stage with that
//! device and returns the better of the two; with adjustments, the global stage is the
//! modules-only search with the same budget and seed, and every later step keeps only
//! improvements.

use super::continuation::continued_blocks;
use super::cost::Cost;
use super::device_fit::{Settled, fit_settings};
use super::inner::{polish_device, settle};
use super::polish::{Held, polish};
use super::refine_device::{Settings, refine_device};
use super::run::RunContext;
use super::search::{Stages, Start, search};
use crate::Error;
use crate::fit::Rank;
use crate::linkage::DimensionKind;
use crate::problem::{Dimension, Family, ProblemError};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;

/// How many seed designs a family with adjustments sets by continuation: those nearest the
/// middle patient's size.
const CONTINUED_SEEDS: usize = 2;

mod built;
mod scoring;

use scoring::Scored;
pub use scoring::{FamilyOutcome, Setting, weighted_share};
pub(crate) use scoring::{Scoring, family_targets};

/// The family with every free angle fixed at 0, when 0 lies within each one's bounds: a
/// design space inside this family's (for the paper's leg, its own reading), searched first
/// so that the larger space starts from its optimum.
fn at_zero_angles(family: &Family) -> Option<Family> {
    let mut sub = family.clone();
    let mut any = false;
    for (d, (_, kind)) in sub
        .problem
        .dimensions
        .iter_mut()
        .zip(&family.problem.topology.dimensions)
    {
        if *kind != DimensionKind::AngleDeg {
            continue;
        }
        if let Dimension::Free { lo, hi } = *d {
            if !(lo <= 0.0 && 0.0 <= hi) {
                return None;
            }
            *d = Dimension::Fixed(0.0);
            any = true;
        }
    }
    any.then_some(sub)
}

/// Searches the shared dimensions for the whole family and sets each patient's modules and
/// adjustments. `ctx` counts evaluations and may stop the search early; neither changes an
/// outcome that ends on its budget, which is the same on one thread or many.
///
/// ```no_run
/// use exosynth::{optimise::optimise_family, problem::parse_family};
/// let file = std::path::Path::new("problems/family-stephenson-1700-1800.toml");
/// let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let out = optimise_family(&family, &Default::default()).unwrap();
/// assert_eq!(out.settings.len(), family.patients.len());
/// ```
pub fn optimise_family(family: &Family, ctx: &RunContext) -> Result<FamilyOutcome, Error> {
    let mut outcome = optimise_family_with(family, ctx, FamilyStages::default())?;
    if let Some(t) = family.tolerance {
        outcome.tolerance = tolerance_of(family, &outcome, &t)?;
    }
    Ok(outcome)
}

/// Each patient's design of `outcome` built with the workshop tolerance `t`, seeded by the
/// family's seed and the patient's place.
fn tolerance_of(
    family: &Family,
    outcome: &FamilyOutcome,
    t: &crate::problem::WorkshopTolerance,
) -> Result<Vec<crate::fit::ToleranceStudy>, Error> {
    let targets = family_targets(family)?;
    let at = family
        .problem
        .topology
        .aligned()
        .ok_or_else(|| Error::Solver("a family needs a leg".into()))?;
    let constraints = family.built_constraints;
    Ok(outcome
        .settings
        .iter()
        .zip(&targets)
        .enumerate()
        .filter_map(|(k, (s, target))| {
            let seed = family.problem.budget.seed.wrapping_add(k as u64);
            crate::fit::tolerance_study(
                &s.mechanism,
                target,
                at,
                &constraints,
                t.mm,
                t.deg,
                t.samples,
                seed,
            )
        })
        .collect())
}

/// Which steps of a family search run (all by default).
///
/// ```
/// assert!(exosynth::optimise::FamilyStages::default().refine);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FamilyStages {
    /// The gradient refinement and the polish of the best devices.
    pub refine: bool,
}

impl Default for FamilyStages {
    fn default() -> Self {
        FamilyStages { refine: true }
    }
}

/// [`optimise_family`] with a choice of steps.
pub fn optimise_family_with(
    family: &Family,
    ctx: &RunContext,
    run: FamilyStages,
) -> Result<FamilyOutcome, Error> {
    search_nested(family, ctx, run, None)
}

/// [`optimise_family`] that also takes `carried`, the device of a family whose adjustments
/// (`adjustments`) are among this one's, with every patient's settings (a new adjustment at
/// its centre): the search ends no worse than it, as scored by this family. `family --plan`
/// carries each step's device into the next.
///
/// ```no_run
/// # use exosynth::{optimise::{optimise_family, optimise_family_from}, problem::parse_family};
/// # let file = std::path::Path::new("problems/clinic-1500-1900.toml");
/// # let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let first = optimise_family(&family, &Default::default()).unwrap();
/// let again = optimise_family_from(&family, &Default::default(), &first, &family.adjustments).unwrap();
/// assert!(again.key <= first.key);
/// ```
pub fn optimise_family_from(
    family: &Family,
    ctx: &RunContext,
    carried: &FamilyOutcome,
    adjustments: &[crate::problem::Adjustment],
) -> Result<FamilyOutcome, Error> {
    let mut outcome = search_nested(
        family,
        ctx,
        FamilyStages::default(),
        Some((carried, adjustments)),
    )?;
    if let Some(t) = family.tolerance {
        outcome.tolerance = tolerance_of(family, &outcome, &t)?;
    }
    Ok(outcome)
}

/// A device and the adjustments its settings are for.
type Carried<'a> = Option<(&'a FamilyOutcome, &'a [crate::problem::Adjustment])>;

/// The family, after the same family with its free angles at 0 where that is a design space
/// inside it; `carried` joins the family's own candidates.
fn search_nested(
    family: &Family,
    ctx: &RunContext,
    run: FamilyStages,
    carried: Carried,
) -> Result<FamilyOutcome, Error> {
    let Some(sub) = at_zero_angles(family) else {
        return search_family(family, ctx, None, carried, run);
    };
    let inner = search_family(&sub, ctx, None, None, run)?;
    let mut outcome = search_family(family, ctx, Some(&inner), carried, run)?;
    outcome.evaluations += inner.evaluations;
    outcome.inner_evaluations += inner.inner_evaluations;
    if inner.key <= outcome.key {
        let (evaluations, inner_evaluations) = (outcome.evaluations, outcome.inner_evaluations);
        outcome = FamilyOutcome {
            evaluations,
            inner_evaluations,
            ..inner
        };
    }
    Ok(outcome)
}

/// Nelder-Mead on the family's full rank over the shared dimensions of a modules-only vector,
/// the phase offsets held; its first simplex 5 % of each span around `x`. Returns the best
/// vertex clamped into the bounds, with the offsets after it.
fn polish_narrow(s: &Scoring, start: &Start, x: &[f64]) -> Result<Vec<f64>, Error> {
    let nfree = s.nfree;
    if nfree == 0 {
        return Ok(x.to_vec());
    }
    let counter = AtomicU64::new(0);
    let p = &s.family.problem;
    let cost = Cost::new(
        p,
        &s.narrow,
        start.clone(),
        &s.narrow_bounds,
        true,
        &counter,
    )?;
    let held = Held {
        cost,
        tail: x[nfree..].to_vec(),
    };
    polish(
        held,
        &x[..nfree],
        &s.narrow_bounds[..nfree],
        p.settings.polish_iterations,
    )
}

/// One family search; `from` is a device of a design space inside this one, which seeds the
/// global stage.
fn search_family(
    family: &Family,
    ctx: &RunContext,
    from: Option<&FamilyOutcome>,
    carried: Carried,
    run: FamilyStages,
) -> Result<FamilyOutcome, Error> {
    let p = &family.problem;
    let progress = &ctx.progress;
    let targets = family_targets(family)?;
    let s = Scoring::new(family, &targets)?;
    let (n, m, nfree) = (targets.len(), s.m(), s.nfree);
    // With adjustments, the block-coordinate rounds spend a quarter of the budget more.
    let rounds_budget = if m > 0 { p.budget.evaluations / 4 } else { 0 };
    let periodic: Vec<usize> = (nfree..nfree + n).collect();
    // The device of a smaller design space this one contains, in each patient's timing.
    let starts = super::starts_of(p);
    let extra: Vec<(usize, Vec<f64>)> = from
        .and_then(|o| {
            let first = o.settings.first()?;
            let si = starts.iter().position(|st| {
                st.modes == first.mechanism.modes && st.direction == first.metrics.direction
            })?;
            let mut x: Vec<f64> = p
                .dimensions
                .iter()
                .zip(&o.device)
                .filter(|(d, _)| matches!(d, Dimension::Free { .. }))
                .map(|(_, v)| *v)
                .collect();
            x.extend(
                o.settings
                    .iter()
                    .map(|st| st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU)),
            );
            Some((si, x))
        })
        .into_iter()
        .collect();
    // The search of one patient with every patient stacked: the global stage, the SQP of each
    // best candidate and of the seed designs on the family's rank, and the polish. A seed's
    // basin is often reached only by refining the seed itself (a Stephenson family: 38.9 mm
    // from its 1750 mm seed, 54 mm from the best the restarts found).
    let found = search(
        p,
        &s.narrow,
        &s.narrow_bounds,
        &periodic,
        &extra,
        ctx,
        Stages { refine: run.refine },
    )?;
    let mut polish_evaluations = 0;
    // Every kept design with the full metrics for every patient; the best by the same rules.
    let mut scored: Vec<Scored> = found
        .kept
        .into_par_iter()
        .map(|(si, x, _)| s.score(found.starts[si].clone(), s.widen(&x)))
        .collect();
    // With adjustments, a second global stage with each setting following the patients' sizes
    // (one slope per adjustment): the modules-only stage cannot see a device that is good only
    // once set, and a family over a wide range of heights needs its settings to scale with the
    // wearer (a Stephenson leg over 1500-1900 mm: 110 mm worst from the modules-only stage
    // alone), on a quarter of the budget. Its designs join the others, each patient's
    // settings from the rule.
    let mut ruled_evaluations = 0;
    if let Some((goal, bounds)) = &s.ruled {
        let extra: Vec<(usize, Vec<f64>)> = extra
            .iter()
            .map(|(si, x)| {
                let mut y = x.clone();
                y.resize(bounds.len(), 0.0);
                (*si, y)
            })
            .collect();
        // a quarter of the budget: the stage adds candidates, it does not replace the other
        let mut quarter = p.clone();
        quarter.budget.evaluations = (p.budget.evaluations / 4).max(1);
        let ruled = search(
            &quarter,
            goal,
            bounds,
            &periodic,
            &extra,
            ctx,
            Stages { refine: false },
        )?;
        ruled_evaluations = ruled.evaluations;
        let more: Vec<Scored> = ruled
            .kept
            .into_par_iter()
            .map(|(si, x, _)| s.score(ruled.starts[si].clone(), s.widen_ruled(goal, &x)))
            .collect();
        scored.extend(more);
    }
    // A carried device as it is: its shared dimensions, and every patient's timing and
    // settings (an adjustment it lacks at its centre). Kept aside as well: on positions it is
    // a candidate again after the continuous steps.
    let mut carried_as_is: Option<Scored> = None;
    if let Some((o, theirs)) = carried
        && o.settings.len() == n
        && let Some(first) = o.settings.first()
        && let Some(si) = found.starts.iter().position(|st| {
            st.modes == first.mechanism.modes && st.direction == first.metrics.direction
        })
    {
        let mut x: Vec<f64> = p
            .dimensions
            .iter()
            .zip(&o.device)
            .filter(|(d, _)| matches!(d, Dimension::Free { .. }))
            .map(|(_, v)| *v)
            .collect();
        for st in &o.settings {
            x.push(st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU));
            for a in &family.adjustments {
                let j = theirs.iter().position(|b| b.name == a.name);
                x.push(j.and_then(|j| st.offsets_mm.get(j).copied()).unwrap_or(0.0));
            }
        }
        if x.len() == s.bounds.len() {
            let c = s.score(found.starts[si].clone(), x);
            carried_as_is = Some(c.clone());
            scored.push(c);
        }
    }
    // Each seed design as the device, every patient set by continuation.
    if m > 0
        && let Some(seeds) = &p.seed_designs
    {
        let mid = family.sizes[n / 2];
        // The two seeds nearest the middle patient's size (thigh and shank together): a seed
        // is scaled to that patient, and the nearer its own size, the less the scaling moves
        // it off its basin. One seed per task: each continuation is sequential over the
        // patients.
        // a seed's own size: its femur and tibia together
        let size = |d: &crate::problem::Seed| {
            p.topology
                .roles
                .map_or(0.0, |r| d.values[r.femur] + d.values[r.tibia])
        };
        let nearest: Vec<usize> = {
            let goal = mid.thigh_mm + mid.shank_mm;
            let mut by: Vec<usize> = (0..seeds.designs.len()).collect();
            by.sort_by(|&a, &b| {
                let off = |i: usize| (size(&seeds.designs[i]) / goal - 1.0).abs();
                off(a).total_cmp(&off(b)).then(a.cmp(&b))
            });
            by.truncate(CONTINUED_SEEDS);
            by.sort_unstable();
            by
        };
        // Each seed twice: scaled to the middle patient, and as it is from the patient nearest
        // its own size, since scaling can move a seed off its basin (a long-link Stephenson
        // design found at 1750 mm, in a family whose middle patient is 1700 mm: worst patient
        // 58.3 mm scaled only, 38.5 mm with it as it is too).
        let tasks: Vec<(usize, bool)> = nearest
            .iter()
            .flat_map(|&i| [(i, false), (i, true)])
            .collect();
        let continued: Vec<Option<Scored>> = tasks
            .par_iter()
            .map(|&(i, as_is)| {
                let design = &seeds.designs[i];
                let si = found
                    .starts
                    .iter()
                    .position(|st| st.modes == design.modes && st.direction == design.direction)?;
                let (anchor, values) = if as_is {
                    let own = size(design);
                    let anchor = (0..n)
                        .min_by(|&a, &b| {
                            let off = |k: usize| {
                                (family.sizes[k].thigh_mm + family.sizes[k].shank_mm - own).abs()
                            };
                            off(a).total_cmp(&off(b)).then(a.cmp(&b))
                        })
                        .unwrap_or(n / 2);
                    (anchor, design.values.clone())
                } else {
                    (
                        n / 2,
                        design.scaled_to(&p.topology, mid.thigh_mm, mid.shank_mm),
                    )
                };
                let at = family.sizes[anchor];
                let mut x: Vec<f64> = values
                    .iter()
                    .zip(&p.dimensions)
                    .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
                    .zip(&s.bounds[..nfree])
                    .map(|((v, _), (lo, hi))| v.clamp(*lo, *hi))
                    .collect();
                let mut values = vec![0.0; p.dimensions.len()];
                p.write_values(&x, (at.thigh_mm, at.shank_mm), &mut values);
                let start = &found.starts[si];
                let salt = p.budget.seed.wrapping_mul(0xA24B_AED4_963E_E407)
                    ^ i as u64
                    ^ (u64::from(as_is) << 32);
                let blocks = continued_blocks(&s, start, &values, anchor, salt)?;
                x.extend(blocks.into_iter().flatten());
                Some(s.score(start.clone(), x))
            })
            .collect();
        scored.extend(continued.into_iter().flatten());
    }
    scored.sort_by_key(|a| a.key);
    let seed = p.budget.seed.wrapping_mul(0xD1B5_4A32_D192_ED03);
    // The inner optimisation of one candidate: every patient's settings on their own, in
    // parallel; a patient's new settings are kept only when its full-metric rank improves, so
    // no patient (and no aggregate) gets worse.
    let settle_all = |cand: &mut Scored, salt: u64| -> u64 {
        if cand.settings.len() < n {
            return 0;
        }
        let found: Vec<Option<(u64, Vec<f64>, Setting)>> = (0..n)
            .into_par_iter()
            .map(|k| {
                let (y, spent) = settle(
                    &s,
                    &cand.start,
                    &cand.x,
                    k,
                    p.settings.sampling_slack,
                    seed.wrapping_add(salt * n as u64 + k as u64),
                )
                .ok()?;
                let st = s.setting(&cand.start, &y, k)?;
                Some((spent, y, st))
            })
            .collect();
        let mut spent = 0;
        for (k, f) in found.into_iter().enumerate() {
            let Some((used, y, st)) = f else { continue };
            spent += used;
            if st.rank() < cand.settings[k].rank() {
                let at = s.block(k);
                cand.x[at..at + 1 + m].copy_from_slice(&y[at..at + 1 + m]);
                cand.settings[k] = st;
            }
        }
        cand.key = s.key_of(&cand.settings);
        spent
    };
    // The gradient refinement of the best devices, all patients in one conic program: the
    // modules-only steps (settings held at their centres) and, with adjustments, the last step
    // (settings as variables too). Each candidate is kept only when its key improves.
    let refine = |scored: &mut Vec<Scored>, adjustable: bool| {
        if !run.refine {
            return;
        }
        let picks = scored.len().min(p.settings.device_refined);
        let better: Vec<Option<Scored>> = scored[..picks]
            .par_iter()
            .map(|cand| {
                if cand.settings.len() < n {
                    return None;
                }
                // Each patient in the timing its full metrics chose.
                let mut x0 = cand.x.clone();
                for (k, st) in cand.settings.iter().enumerate() {
                    x0[s.block(k)] = st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
                }
                let directions: Vec<i8> = cand
                    .settings
                    .iter()
                    .map(|st| st.metrics.direction)
                    .collect();
                let key_at = |y: &[f64]| -> Rank {
                    let y = if adjustable { y.to_vec() } else { s.widen(y) };
                    s.key_at(&cand.start, &y)
                };
                let adjustments: &[crate::problem::Adjustment] =
                    if adjustable { &family.adjustments } else { &[] };
                let x0 = if adjustable { x0 } else { s.narrow_of(&x0) };
                let r = refine_device(
                    &s,
                    adjustments,
                    &cand.start,
                    &directions,
                    &x0,
                    &key_at,
                    p.settings.device_iterations,
                    Settings::Free,
                );
                let y = if adjustable { r.x } else { s.widen(&r.x) };
                let next = s.score(cand.start.clone(), y);
                (next.key < cand.key).then_some(next)
            })
            .collect();
        for (i, b) in better.into_iter().enumerate() {
            if let Some(b) = b {
                scored[i] = b;
            }
        }
        scored.sort_by_key(|a| a.key);
    };
    refine(&mut scored, false);
    // The device's polish on the full rank, the phase offsets held: kept where it improves.
    let picks = if run.refine {
        scored.len().min(p.settings.device_refined)
    } else {
        0
    };
    let polished: Vec<Option<Scored>> = scored[..picks]
        .par_iter()
        .map(|cand| {
            if cand.settings.len() < n {
                return None;
            }
            let mut x0 = s.narrow_of(&cand.x);
            for (k, st) in cand.settings.iter().enumerate() {
                x0[nfree + k] = st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
            }
            let y = polish_narrow(&s, &cand.start, &x0).ok()?;
            let mut next = s.score(cand.start.clone(), s.widen(&y));
            // the settings the candidate had stay where they were
            for k in 0..n {
                let (a, b) = (s.block(k) + 1, s.block(k) + 1 + m);
                next.x[a..b].copy_from_slice(&cand.x[a..b]);
            }
            let next = s.score(next.start, next.x);
            (next.key < cand.key).then_some(next)
        })
        .collect();
    for (i, b) in polished.into_iter().enumerate() {
        if let Some(b) = b {
            scored[i] = b;
        }
    }
    scored.sort_by_key(|a| a.key);
    let mut inner_evaluations = 0;
    if m > 0 {
        let top = scored.len().min(p.settings.polished);
        for (c, cand) in scored[..top].iter_mut().enumerate() {
            inner_evaluations += settle_all(cand, c as u64);
        }
        scored.sort_by_key(|a| a.key);
        // Block-coordinate rounds on the best two devices, one on each core: the device with
        // the settings held, then the settings with the device held; a round's result is kept
        // only when the family's key improves.
        let picks = scored.len().min(2);
        let rounds = p.settings.family_rounds.max(1);
        let share = rounds_budget / rounds / picks.max(1) as u64;
        for round in 0..rounds {
            let next: Vec<Option<(u64, u64, Scored)>> = scored[..picks]
                .par_iter()
                .enumerate()
                .map(|(i, cand)| {
                    let salt = (top as u64 + round * picks as u64 + i as u64) * n as u64;
                    let (y, spent) = polish_device(
                        &s,
                        &cand.start,
                        &cand.x,
                        share,
                        seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15),
                        progress,
                    )
                    .ok()?;
                    let mut next = s.score(cand.start.clone(), y);
                    let inner = settle_all(&mut next, salt);
                    Some((spent, inner, next))
                })
                .collect();
            for (i, found) in next.into_iter().enumerate() {
                let Some((spent, inner, cand)) = found else {
                    continue;
                };
                polish_evaluations += spent;
                inner_evaluations += inner;
                if cand.key < scored[i].key {
                    scored[i] = cand;
                }
            }
            scored.sort_by_key(|a| a.key);
        }
        refine(&mut scored, true);
        // The refinement moves the settings for the family's objective, and under "worst"
        // that is the worst patient's alone: every other patient's settings are then left
        // where the joint step put them. Settling each patient again on the final device by
        // the function `exosynth fit` uses (the same seeds), kept only where it improves,
        // gives most patients fit's own settings; a patient whose joint-step setting is
        // better keeps it (always giving fit's lost feasibility: a 3-patient adjustable family
        // ended infeasible, 0.048 of shortfall, where the joint step had met every constraint).
        if let Some(best) = scored.first_mut().filter(|b| b.settings.len() == n) {
            let found: Vec<Option<Settled>> = (0..n)
                .into_par_iter()
                .map(|k| fit_settings(&s, &best.start, &best.x, k, p.budget.seed))
                .collect();
            for (k, f) in found.into_iter().enumerate() {
                let Some(f) = f else { continue };
                inner_evaluations += f.evaluations;
                if f.best.rank() < best.settings[k].rank() {
                    let at = s.block(k);
                    best.x[at..at + 1 + m].copy_from_slice(&f.block);
                    best.settings[k] = f.best;
                }
            }
            best.key = s.key_of(&best.settings);
        }
        scored.sort_by_key(|a| a.key);
    }
    // A device built with positions: each patient's settings by the search over them,
    // around the continuous ones (which may be better, but cannot be made). The best devices
    // and a carried one are each put on positions and the best of them kept: the continuous
    // order need not survive the positions, and a carried device (already on positions) must
    // not end worse (a plan's taller frame, started from a one-frame device that served one of
    // its patients, served none when only the continuous best was put on positions).
    if family.discrete() && !scored.is_empty() {
        let picks = scored.len().min(p.settings.device_refined.max(1));
        let mut pool: Vec<Scored> = scored.drain(..picks).collect();
        pool.extend(carried_as_is);
        let mut kept: Option<Scored> = None;
        for continuous in pool {
            let Some((mut cand, spent)) = built::put_on_positions(&s, continuous.clone()) else {
                continue;
            };
            inner_evaluations += spent;
            // then the device itself, with every patient's positions held: the continuous
            // device leaves no headroom for the positions' steps
            if run.refine {
                let (held, spent) =
                    built::refine_on_positions(&s, cand, &continuous, built::POSITION_ROUNDS);
                cand = held;
                inner_evaluations += spent;
            }
            if kept.as_ref().is_none_or(|b| cand.key < b.key) {
                kept = Some(cand);
            }
        }
        // none builds on positions: refused below
        scored = kept.into_iter().collect();
    }
    let evaluations = found.evaluations + ruled_evaluations + polish_evaluations;
    // Every kept candidate is a valid linkage for every patient unless the problem's lengths
    // are; a partial table would silently drop patients, so refuse instead.
    match scored.into_iter().next() {
        Some(b) if b.settings.len() == n => {
            let mut device = vec![0.0; p.dimensions.len()];
            p.write_values(&b.x[..nfree], (0.0, 0.0), &mut device);
            // each patient's crank schedule, where the family asks for one: a setting like
            // the modules, fitted on the device as found (the device search keeps constant
            // speed)
            let (settings, key) = if p.schedule.is_scheduled() {
                let settings: Vec<Setting> = b
                    .settings
                    .into_par_iter()
                    .zip(&targets)
                    .map(|(st, t)| super::schedule::scheduled_setting(st, p, t))
                    .collect();
                let key = s.key_of(&settings);
                (settings, key)
            } else {
                (b.settings, b.key)
            };
            Ok(FamilyOutcome {
                device,
                direction: b.start.direction,
                settings,
                key,
                stages: found.stages,
                evaluations,
                inner_evaluations,
                termination: found.termination,
                tolerance: Vec::new(),
            })
        }
        _ => Err(ProblemError::new(
            &family.file,
            None,
            Some("patients"),
            "no device the search found is a valid leg for every patient",
        )
        .into()),
    }
}
