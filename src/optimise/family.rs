//! The search of one frame for many patients (see [`crate::problem::family`] for the file):
//! a global stage over the shared dimensions, each patient's modules set by rule and any
//! adjustments by an inner optimisation, then a gradient refinement of the whole device.

use super::device_fit::{Settled, fit_settings};
use super::global::global_stage;
use super::{Case, Layout, Start, polish_device, refine_device, settle};
use crate::Error;
use crate::fit::{Metrics, QuickFit, Rank, evaluate};
use crate::gait::Target;
use crate::linkage::leg::LegDesign;
use crate::problem::{Dimension, Family, PARAMETERS, ProblemError, SweepPatient};
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;

/// One patient's fit of the shared device.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The patient.
    pub patient: SweepPatient,
    /// The patient's weight.
    pub weight: f64,
    /// Each adjustment's setting: the offset from its slot's centre, mm (in the family's
    /// order of adjustments).
    pub offsets_mm: Vec<f64>,
    /// The patient's design: the shared dimensions with the modules and adjustments set.
    pub design: LegDesign,
    /// Its metrics.
    pub metrics: Metrics,
    /// Its constraint shortfall (0 when feasible).
    pub violation: f64,
}

impl Setting {
    /// The patient's rank: by the shortfall, then by path RMS.
    ///
    /// ```
    /// # use exosynth::{fit::evaluate, gait::*, linkage::leg::LegDesign};
    /// # use exosynth::{problem::SweepPatient, optimise::Setting};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// let metrics = evaluate(&LegDesign::paper(), &target).unwrap().metrics;
    /// let patient = SweepPatient { id: "h1750".into(), height_mm: Some(1750.0), thigh_mm: None, shank_mm: None, gait: None };
    /// let s = Setting { patient, weight: 1.0, offsets_mm: vec![], design: LegDesign::paper(), metrics, violation: 0.0 };
    /// assert_eq!(s.rank().objective, metrics.path_rms_mm);
    /// assert!(s.served(None) && !s.served(Some(metrics.path_rms_mm - 1.0)));
    /// let short = Setting { violation: 0.5, ..s.clone() };
    /// assert!(s.rank() < short.rank());
    /// ```
    pub fn rank(&self) -> Rank {
        Rank::new(self.metrics.path_rms_mm, self.violation)
    }

    /// Feasible, and within the threshold where one is set.
    pub fn served(&self, threshold_mm: Option<f64>) -> bool {
        self.violation <= 0.0 && threshold_mm.is_none_or(|t| self.metrics.path_rms_mm <= t)
    }
}

/// The device a family search found.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyOutcome {
    /// The device's dimensions in [`crate::problem::PARAMETERS`] order, with each adjustable
    /// pivot at its slot's centre.
    pub device: [f64; 11],
    /// The crank direction against gait phase the device was searched with (+1 or -1).
    pub direction: i8,
    /// Per patient, in order.
    pub settings: Vec<Setting>,
    /// The family's objective (the aggregate path RMS), or 1e6 + total shortfall.
    pub key: Rank,
    /// Global-stage evaluations.
    pub evaluations: u64,
    /// Evaluations of the inner optimisation of the settings (0 without adjustments).
    pub inner_evaluations: u64,
}

impl FamilyOutcome {
    /// Patients served: feasible, and within the threshold where one is set.
    ///
    /// ```
    /// # use exosynth::{fit::evaluate, gait::*, linkage::leg::LegDesign};
    /// # use exosynth::{problem::SweepPatient, optimise::{FamilyOutcome, Setting}};
    /// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
    /// # let metrics = evaluate(&LegDesign::paper(), &target).unwrap().metrics;
    /// # let patient = SweepPatient { id: "h1750".into(), height_mm: Some(1750.0), thigh_mm: None, shank_mm: None, gait: None };
    /// let fits = Setting { patient, weight: 3.0, offsets_mm: vec![], design: LegDesign::paper(), metrics, violation: 0.0 };
    /// let misses = Setting { weight: 1.0, violation: 2.0, ..fits.clone() };
    /// let out = FamilyOutcome { device: [0.0; 11], direction: 1, settings: vec![fits, misses], key: exosynth::fit::Rank::new(f64::INFINITY, 2.0), evaluations: 0, inner_evaluations: 0 };
    /// assert_eq!(out.served(None), 1);
    /// assert_eq!(out.served_share(None), 0.75); // weights 3 and 1
    /// ```
    pub fn served(&self, threshold_mm: Option<f64>) -> usize {
        self.settings
            .iter()
            .filter(|s| s.served(threshold_mm))
            .count()
    }

    /// The largest path RMS of any patient, mm (-inf with no patients).
    ///
    /// ```
    /// use exosynth::optimise::FamilyOutcome;
    /// let none = FamilyOutcome { device: [0.0; 11], direction: 1, settings: vec![], key: exosynth::fit::Rank::new(0.0, 0.0), evaluations: 0, inner_evaluations: 0 };
    /// assert_eq!(none.worst_mm(), f64::NEG_INFINITY);
    /// ```
    pub fn worst_mm(&self) -> f64 {
        self.settings
            .iter()
            .map(|s| s.metrics.path_rms_mm)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The weighted share of the patients served, 0 to 1 (see [`FamilyOutcome::served`]).
    pub fn served_share(&self, threshold_mm: Option<f64>) -> f64 {
        weighted_share(
            self.settings
                .iter()
                .map(|s| (s.weight, s.served(threshold_mm))),
        )
    }
}

/// The weighted share of patients served, from each one's (weight, served); 0 without
/// patients.
pub(super) fn weighted_share(patients: impl Iterator<Item = (f64, bool)> + Clone) -> f64 {
    // Folds from +0.0: an empty sum must not print as "-0 %".
    let total = patients.clone().fold(0.0, |t, (w, _)| t + w);
    let served = patients.filter(|(_, s)| *s).fold(0.0, |t, (w, _)| t + w);
    if total > 0.0 { served / total } else { 0.0 }
}

/// One patient of a device: the case the search scores, the target the full metrics fit, and
/// who it is.
#[derive(Clone, Copy)]
pub(crate) struct Patient<'a> {
    pub case: &'a Case,
    pub target: &'a Target,
    pub who: &'a SweepPatient,
}

/// Patient `k`'s fit of the device in `x` by the full metrics: its design (the shared
/// dimensions with its modules and settings), metrics and shortfall; `None` when the design
/// cannot be evaluated. The family's search and `exosynth fit` score a setting by this one rule.
pub(crate) fn setting_of(
    p: &crate::problem::SynthesisProblem,
    layout: Layout<'_>,
    start: &Start,
    x: &[f64],
    k: usize,
    on: Patient<'_>,
) -> Option<Setting> {
    let design = layout.design(p, x, k, on.case, start);
    let metrics = evaluate(&design, on.target).ok()?.metrics;
    let first = layout.block(k) + 1;
    Some(Setting {
        patient: on.who.clone(),
        weight: on.case.weight,
        offsets_mm: x[first..first + layout.adjustments.len()].to_vec(),
        design,
        violation: p.constraints.violation(&metrics.constraint_values()),
        metrics,
    })
}

/// Candidates of the global stage whose settings the inner optimisation polishes.
const POLISHED: usize = 4;
/// Block-coordinate rounds on the two best devices (with adjustments only).
const ROUNDS: u64 = 2;
/// Devices refined by the gradient (one per core), and the refinement's iterations at most.
const DEVICE_REFINED: usize = 2;
const DEVICE_ITERATIONS: usize = 30;

/// A candidate device with every patient's fit by the full metrics.
struct Scored {
    key: Rank,
    start: Start,
    x: Vec<f64>,
    settings: Vec<Setting>,
}

/// The family with every free angle offset fixed at the paper's reading (0), when 0 lies
/// within each one's bounds: a design space inside this family's, searched first so that the
/// larger space starts from its optimum.
fn paper_reading(family: &Family) -> Option<Family> {
    let mut sub = family.clone();
    let mut any = false;
    for name in ["offset_B_deg", "offset_C_deg", "offset_G_deg"] {
        let i = PARAMETERS.iter().position(|p| *p == name)?;
        if let Dimension::Free { lo, hi } = sub.problem.dimensions[i] {
            if !(lo <= 0.0 && 0.0 <= hi) {
                return None;
            }
            sub.problem.dimensions[i] = Dimension::Fixed(0.0);
            any = true;
        }
    }
    any.then_some(sub)
}

/// Searches the shared dimensions for the whole family and sets each patient's modules and
/// adjustments.
///
/// More freedom never gives a worse device, by construction: a family whose angle offsets are
/// free (with 0 inside their bounds) first runs the same family with the offsets fixed at 0,
/// the exact search that family would run on its own, seeds its own global stage with that
/// device and returns the better of the two; with adjustments, the global stage is the
/// modules-only search with the same budget and seed, and the inner steps keep only
/// improvements.
pub fn optimise_family(family: &Family, progress: &AtomicU64) -> Result<FamilyOutcome, Error> {
    optimise_family_with(family, progress, FamilyStages::default())
}

/// Which steps of a family search run (all by default).
///
/// ```
/// assert!(exosynth::optimise::FamilyStages::default().refine);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FamilyStages {
    /// The gradient refinement of the best devices.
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
    progress: &AtomicU64,
    run: FamilyStages,
) -> Result<FamilyOutcome, Error> {
    let Some(sub) = paper_reading(family) else {
        return search_family(family, progress, None, run);
    };
    let inner = search_family(&sub, progress, None, run)?;
    let mut outcome = search_family(family, progress, Some(&inner), run)?;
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

/// One family search; `from` is a device of a design space inside this one, whose blocks
/// seed the global stage.
fn search_family(
    family: &Family,
    progress: &AtomicU64,
    from: Option<&FamilyOutcome>,
    run: FamilyStages,
) -> Result<FamilyOutcome, Error> {
    let p = &family.problem;
    let mut targets: Vec<Target> = Vec::new();
    for (pat, size) in family.patients.iter().zip(&family.sizes) {
        let gait = match &pat.gait {
            Some(g) => g.clone(),
            None => p.patient.gait.clone(),
        };
        let table = gait.load()?;
        targets.push(Target::new(*size, &table, p.patient.reference)?);
    }
    let cases: Vec<Case> = targets
        .iter()
        .zip(&family.sizes)
        .zip(&family.weights)
        .map(|((t, s), w)| Case {
            quick: QuickFit::new(t, p.constraints.tightened(crate::optimise::SAMPLING_SLACK)),
            thigh_mm: s.thigh_mm,
            shank_mm: s.shank_mm,
            weight: *w,
        })
        .collect();
    let layout = Layout {
        nfree: p.free_count(),
        adjustments: &family.adjustments,
    };
    let n = cases.len();
    let m = family.adjustments.len();
    // The global stage searches the device with every setting at its slot's centre: the
    // modules-only search with the whole budget, so that the steps after it (which keep only
    // improvements) can never end worse than the family without adjustments. A joint search
    // of the settings too, followed by the same steps, lost to this: 134.2 mm against 94.8 mm
    // worst for family-1500-1900-adjustable. With adjustments, the block-coordinate rounds
    // spend a quarter of the budget more.
    let rounds_budget = if m > 0 { p.budget.evaluations / 4 } else { 0 };
    // The problem's seed designs, scaled to the middle patient, and the device of a smaller
    // design space this one contains.
    let middle = &family.sizes[n / 2];
    let mut seeds = crate::optimise::seed_candidates(p, middle.thigh_mm, middle.shank_mm, n);
    let from_seed: Vec<(Start, Vec<f64>)> = from
        .and_then(|o| {
            let first = o.settings.first()?;
            let start = Start {
                mode_b: first.design.mode_b,
                mode_g: first.design.mode_g,
                direction: first.metrics.direction,
                seed: 0,
            };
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
                    .map(|s| s.metrics.phase_offset_deg.to_radians()),
            );
            Some((start, x))
        })
        .into_iter()
        .collect();
    seeds.extend(from_seed);
    let (stages, pool) = global_stage(p, &cases, family.aggregate, progress, &seeds)?;
    // Widened to the adjustable layout: each setting at its slot's centre.
    let widen = |x: Vec<f64>| -> Vec<f64> {
        let mut y = x[..layout.nfree].to_vec();
        for k in 0..n {
            y.push(x[layout.nfree + k]);
            y.extend(std::iter::repeat_n(0.0, m));
        }
        y
    };
    // One patient's fit by the full metrics (None when its target cannot be evaluated).
    let fit = |start: &Start, x: &[f64], k: usize| -> Option<Setting> {
        let on = Patient {
            case: &cases[k],
            target: &targets[k],
            who: &family.patients[k],
        };
        setting_of(p, layout, start, x, k, on)
    };
    let key_of = |settings: &[Setting]| -> Rank {
        let total: f64 = settings.iter().map(|s| s.violation).sum();
        if settings.len() < n {
            Rank::UNEVALUATED
        } else if total > 0.0 {
            Rank::new(f64::INFINITY, total)
        } else {
            let rms: Vec<f64> = settings.iter().map(|s| s.metrics.path_rms_mm).collect();
            Rank::new(family.aggregate.of_weighted(&rms, &family.weights), 0.0)
        }
    };
    let score = |start: Start, x: Vec<f64>| -> Scored {
        let settings: Vec<Setting> = (0..n).filter_map(|k| fit(&start, &x, k)).collect();
        Scored {
            key: key_of(&settings),
            start,
            x,
            settings,
        }
    };
    // Every candidate with the full metrics for every patient; the best by the same rules.
    let mut scored: Vec<Scored> = pool
        .into_par_iter()
        .map(|(start, x)| score(start, widen(x)))
        .collect();
    scored.sort_by_key(|a| a.key);
    let seed = p.budget.seed.wrapping_mul(0xD1B5_4A32_D192_ED03);
    // The inner optimisation of one candidate: every patient's settings on their own, in
    // parallel; a patient's new settings are kept only when its full-metric key improves, so
    // no patient (and no aggregate) gets worse.
    let settle_all = |cand: &mut Scored, salt: u64| -> u64 {
        if cand.settings.len() < n {
            return 0;
        }
        let found: Vec<Option<(u64, Vec<f64>, Setting)>> = (0..n)
            .into_par_iter()
            .map(|k| {
                let (y, spent) = settle(
                    p,
                    layout,
                    &cases[k],
                    cand.start,
                    &cand.x,
                    k,
                    seed.wrapping_add(salt * n as u64 + k as u64),
                )
                .ok()?;
                let s = fit(&cand.start, &y, k)?;
                Some((spent, y, s))
            })
            .collect();
        let mut spent = 0;
        for (k, f) in found.into_iter().enumerate() {
            let Some((used, y, s)) = f else { continue };
            spent += used;
            if s.rank() < cand.settings[k].rank() {
                let at = layout.block(k);
                cand.x[at..at + 1 + m].copy_from_slice(&y[at..at + 1 + m]);
                cand.settings[k] = s;
            }
        }
        cand.key = key_of(&cand.settings);
        spent
    };
    // The gradient refinement of the best devices, all patients in one conic program; the
    // shared `refine` gives the modules-only steps (settings held at their slots' centres,
    // exactly what the family without adjustments runs) and, with adjustments, the last step
    // (settings as variables too). Each candidate is kept only when its key improves.
    let narrow = Layout {
        nfree: layout.nfree,
        adjustments: &[],
    };
    let narrow_of = |x: &[f64]| -> Vec<f64> {
        let mut y = x[..layout.nfree].to_vec();
        y.extend((0..n).map(|k| x[layout.block(k)]));
        y
    };
    let refine = |scored: &mut Vec<Scored>, adjustable: bool| {
        if !run.refine {
            return;
        }
        let picks = scored.len().min(DEVICE_REFINED);
        let better: Vec<Option<Scored>> = scored[..picks]
            .par_iter()
            .map(|cand| {
                if cand.settings.len() < n {
                    return None;
                }
                let key_at = |y: &[f64]| -> Rank {
                    let y = if adjustable {
                        y.to_vec()
                    } else {
                        widen(y.to_vec())
                    };
                    key_of(
                        &(0..n)
                            .filter_map(|k| fit(&cand.start, &y, k))
                            .collect::<Vec<_>>(),
                    )
                };
                // Each patient in the timing its full metrics chose.
                let mut x0 = cand.x.clone();
                for (k, s) in cand.settings.iter().enumerate() {
                    x0[layout.block(k)] = s.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
                }
                let directions: Vec<i8> =
                    cand.settings.iter().map(|s| s.metrics.direction).collect();
                let (lay, x0) = if adjustable {
                    (layout, x0)
                } else {
                    (narrow, narrow_of(&x0))
                };
                let r = refine_device(
                    p,
                    &targets,
                    &cases,
                    lay,
                    family.aggregate,
                    cand.start,
                    &directions,
                    &x0,
                    &key_at,
                    DEVICE_ITERATIONS,
                );
                let y = if adjustable { r.x } else { widen(r.x) };
                let next = score(cand.start, y);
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
    let mut inner_evaluations = 0;
    let mut polish_evaluations = 0;
    if m > 0 {
        let top = scored.len().min(POLISHED);
        for (c, cand) in scored[..top].iter_mut().enumerate() {
            inner_evaluations += settle_all(cand, c as u64);
        }
        scored.sort_by_key(|a| a.key);
        // Block-coordinate rounds on the best two devices, one on each core: the device with
        // the settings held, then the settings with the device held; a round's result is kept
        // only when the family's key improves.
        let picks = scored.len().min(2);
        let share = rounds_budget / ROUNDS / picks.max(1) as u64;
        for round in 0..ROUNDS {
            let next: Vec<Option<(u64, u64, Scored)>> = scored[..picks]
                .par_iter()
                .enumerate()
                .map(|(i, cand)| {
                    let salt = (top as u64 + round * picks as u64 + i as u64) * n as u64;
                    let (y, spent) = polish_device(
                        p,
                        &cases,
                        layout,
                        family.aggregate,
                        cand.start,
                        &cand.x,
                        share,
                        seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15),
                        progress,
                    )
                    .ok()?;
                    let mut next = score(cand.start, y);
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
        // where the joint step put them. Settling each patient again on the final device
        // (kept only where it improves, so neither the device nor the objective can get
        // worse) gave the shipped adjustable family's patients up to 12 mm better fits, the
        // settings `exosynth fit` finds for them on the same device (the same function, with
        // the same seeds).
        if let Some(best) = scored.first_mut().filter(|b| b.settings.len() == n) {
            let found: Vec<Option<Settled>> = (0..n)
                .into_par_iter()
                .map(|k| {
                    let on = Patient {
                        case: &cases[k],
                        target: &targets[k],
                        who: &family.patients[k],
                    };
                    fit_settings(p, layout, &best.start, &best.x, k, on, p.budget.seed)
                })
                .collect();
            for (k, f) in found.into_iter().enumerate() {
                let Some(f) = f else { continue };
                inner_evaluations += f.evaluations;
                if f.best.rank() < best.settings[k].rank() {
                    let at = layout.block(k);
                    best.x[at..at + 1 + m].copy_from_slice(&f.block);
                    best.settings[k] = f.best;
                }
            }
            best.key = key_of(&best.settings);
        }
        scored.sort_by_key(|a| a.key);
    }
    let evaluations = stages.iter().map(|s| s.evaluations).sum::<u64>() + polish_evaluations;
    // Every kept candidate is a valid linkage for every patient unless the problem's lengths
    // are; a partial table would silently drop patients, so refuse instead.
    match scored.into_iter().next() {
        Some(b) if b.settings.len() == n => Ok(FamilyOutcome {
            device: p.full_parameters(&b.x[..layout.nfree]),
            direction: b.start.direction,
            settings: b.settings,
            key: b.key,
            evaluations,
            inner_evaluations,
        }),
        _ => Err(ProblemError::new(
            &family.file,
            None,
            Some("patients"),
            "no device the search found is a valid leg for every patient",
        )
        .into()),
    }
}
