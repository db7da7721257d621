//! How a family scores: each patient's setting and the device's outcome, the rank of a
//! device by the family's aggregate (the share served first, for `served`), and the family
//! prepared for the search (its targets' cases, the goal with and without adjustments and
//! their bounds). The search pipeline that uses it is the parent module.

use crate::Error;
use crate::fit::{Metrics, Rank, evaluate_aligned};
use crate::gait::Target;
use crate::linkage::Mechanism;
use crate::optimise::cost::{Cost, LegCase, Prepared, design_of, leg_case, leg_goal};
use crate::optimise::run::Termination;
use crate::optimise::search::{StageReport, Start};
use crate::problem::{Aggregate, Family, SweepPatient};
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;

/// One patient's fit of the shared device.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The patient.
    pub patient: SweepPatient,
    /// The patient's weight.
    pub weight: f64,
    /// Each adjustment's setting: the offset from its centre, mm (in the family's order).
    pub offsets_mm: Vec<f64>,
    /// The patient's design: the shared dimensions with the modules and settings applied.
    pub mechanism: Mechanism,
    /// Its metrics.
    pub metrics: Metrics,
    /// Its constraint shortfall, force limits included (0 when feasible).
    pub violation: f64,
}

impl Setting {
    /// The patient's rank: by the shortfall, then by path RMS.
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
    /// Every value of the device in the topology's order, each adjustable part at its centre
    /// (the modules are each patient's).
    pub device: Vec<f64>,
    /// The crank direction against gait phase the device was searched with (each patient's
    /// metrics fit their own, see [`Metrics::direction`]).
    pub direction: i8,
    /// Per patient, in order.
    pub settings: Vec<Setting>,
    /// The family's rank: the aggregate path RMS under the patients' total shortfall.
    pub key: Rank,
    /// One report per start of the global stage.
    pub stages: Vec<StageReport>,
    /// Global-stage and polish evaluations (each scores every patient).
    pub evaluations: u64,
    /// Evaluations of the inner optimisation of the settings (0 without adjustments).
    pub inner_evaluations: u64,
    /// How the global stage ended.
    pub termination: Termination,
    /// Each patient's design built with the family's workshop tolerance (`[tolerance]`), in
    /// the patients' order; empty without one.
    pub tolerance: Vec<crate::fit::ToleranceStudy>,
}

impl FamilyOutcome {
    /// Patients served: feasible, and within the threshold where one is set.
    pub fn served(&self, threshold_mm: Option<f64>) -> usize {
        self.settings
            .iter()
            .filter(|s| s.served(threshold_mm))
            .count()
    }

    /// Whether every patient's settings meet every constraint (the served aggregate ranks a
    /// device by the patients served, so its key does not say).
    ///
    /// ```no_run
    /// # use exosynth::{optimise::optimise_family, problem::parse_family};
    /// # let file = std::path::Path::new("problems/clinic-1500-1900.toml");
    /// # let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let o = optimise_family(&family, &Default::default()).unwrap();
    /// assert_eq!(o.feasible(), o.settings.iter().all(|s| s.violation <= 0.0));
    /// ```
    pub fn feasible(&self) -> bool {
        self.settings.iter().all(|s| s.violation <= 0.0)
    }

    /// The largest path RMS of any patient, mm (-inf with no patients).
    pub fn worst_mm(&self) -> f64 {
        self.settings
            .iter()
            .map(|s| s.metrics.path_rms_mm)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The weighted share of the patients served, 0 to 1 (see [`FamilyOutcome::served`]).
    ///
    /// ```
    /// assert_eq!(exosynth::optimise::weighted_share([(3.0, true), (1.0, false)].into_iter()), 0.75);
    /// ```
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
///
/// ```
/// assert_eq!(exosynth::optimise::weighted_share(std::iter::empty()), 0.0);
/// ```
pub fn weighted_share(patients: impl Iterator<Item = (f64, bool)> + Clone) -> f64 {
    // Folds from +0.0: an empty sum must not print as "-0 %".
    let total = patients.clone().fold(0.0, |t, (w, _)| t + w);
    let served = patients.filter(|(_, s)| *s).fold(0.0, |t, (w, _)| t + w);
    if total > 0.0 { served / total } else { 0.0 }
}

/// Each patient's target: its own gait, or the family's.
pub(crate) fn family_targets(family: &Family) -> Result<Vec<Target>, Error> {
    let crate::problem::Goal::Leg { patient, .. } = &family.problem.goal else {
        return Err(Error::Solver("a family needs a leg goal".into()));
    };
    let shared = patient.gait.load()?;
    let mut out = Vec::with_capacity(family.sizes.len());
    for (who, size) in family.patients.iter().zip(&family.sizes) {
        let own;
        let table = match &who.gait {
            Some(g) => {
                own = g.load()?;
                &own
            }
            None => &shared,
        };
        out.push(Target::new(*size, table, patient.reference)?);
    }
    Ok(out)
}

/// A family prepared for scoring: its targets' cases, the goal with and without its
/// adjustments, and the layouts' bounds.
pub(crate) struct Scoring<'a> {
    pub family: &'a Family,
    pub targets: &'a [Target],
    /// Every setting a variable: the shared dimensions, then per patient its phase offset and
    /// settings.
    pub goal: Prepared<'a>,
    /// The modules-only goal of the global stage: per patient its phase offset alone.
    pub narrow: Prepared<'a>,
    pub bounds: Vec<(f64, f64)>,
    pub narrow_bounds: Vec<(f64, f64)>,
    /// With adjustments, the goal whose settings follow the patients' sizes by one slope per
    /// adjustment (after the phase offsets), and its bounds.
    pub ruled: Option<(Prepared<'a>, Vec<(f64, f64)>)>,
    pub nfree: usize,
}

impl<'a> Scoring<'a> {
    /// The scoring of `family` on its patients' `targets`.
    pub(crate) fn new(family: &'a Family, targets: &'a [Target]) -> Result<Self, Error> {
        let p = &family.problem;
        let cases = || -> Vec<LegCase<'a>> {
            targets
                .iter()
                .zip(&family.sizes)
                .map(|(t, s)| leg_case(p, t, (s.thigh_mm, s.shank_mm)))
                .collect()
        };
        let w = family.weights.clone();
        let goal = leg_goal(p, cases(), w.clone(), family.aggregate, &family.adjustments)?;
        let narrow = leg_goal(p, cases(), w.clone(), family.aggregate, &[])?;
        // each patient's size against the family's mean (thigh and shank together), less 1
        let size: Vec<f64> = family
            .sizes
            .iter()
            .map(|s| s.thigh_mm + s.shank_mm)
            .collect();
        let mean = size.iter().sum::<f64>() / size.len().max(1) as f64;
        let rule: Vec<f64> = size.iter().map(|s| s / mean - 1.0).collect();
        let reach = rule.iter().fold(0.0f64, |r, z| r.max(z.abs()));
        let free = p.free_bounds();
        let nfree = free.len();
        let mut bounds = free.clone();
        let mut narrow_bounds = free;
        for _ in targets {
            bounds.push((0.0, TAU));
            narrow_bounds.push((0.0, TAU));
            bounds.extend(family.adjustments.iter().map(|a| a.setting_range()));
        }
        // a slope that takes the patient furthest from the mean to either end of the travel
        let ruled = if family.adjustments.is_empty() || reach <= 0.0 {
            None
        } else {
            let mut g = leg_goal(p, cases(), w, family.aggregate, &family.adjustments)?;
            if let Prepared::Leg { rule: r, .. } = &mut g {
                *r = Some(rule);
            }
            let mut b = narrow_bounds.clone();
            b.extend(family.adjustments.iter().map(|a| {
                let (lo, hi) = a.setting_range();
                (lo / reach, hi / reach)
            }));
            Some((g, b))
        };
        Ok(Scoring {
            family,
            targets,
            goal,
            narrow,
            bounds,
            narrow_bounds,
            ruled,
            nfree,
        })
    }

    pub(super) fn m(&self) -> usize {
        self.family.adjustments.len()
    }

    /// Where patient `k`'s block starts in the adjustable layout.
    pub(crate) fn block(&self, k: usize) -> usize {
        self.goal.block(self.nfree, k)
    }

    /// A modules-only vector widened to the adjustable layout: each setting at its centre.
    pub(super) fn widen(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x[..self.nfree].to_vec();
        for k in 0..self.targets.len() {
            y.push(x[self.nfree + k]);
            y.extend(std::iter::repeat_n(0.0, self.m()));
        }
        y
    }

    /// A vector of the ruled goal (shared dimensions, phase offsets, slopes) in the adjustable
    /// layout: each patient's settings from the rule.
    pub(super) fn widen_ruled(&self, goal: &Prepared, x: &[f64]) -> Vec<f64> {
        let mut y = x[..self.nfree].to_vec();
        for k in 0..self.targets.len() {
            y.push(x[self.nfree + k]);
            y.extend((0..self.m()).map(|j| goal.setting(x, self.nfree, k, j)));
        }
        y
    }

    /// An adjustable vector narrowed to the modules-only layout.
    pub(super) fn narrow_of(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x[..self.nfree].to_vec();
        y.extend((0..self.targets.len()).map(|k| x[self.block(k)]));
        y
    }

    /// Patient `k`'s fit of the device in `x` (adjustable layout) by the full metrics: its
    /// design, metrics and shortfall (force limits included, the rule each patient of a family
    /// and `exosynth fit` are scored by); `None` when the design does not build.
    pub(crate) fn setting(&self, start: &Start, x: &[f64], k: usize) -> Option<Setting> {
        let p = &self.family.problem;
        let Prepared::Leg { cases, at, .. } = &self.goal else {
            return None;
        };
        let mut mechanism = design_of(p, &self.goal, start, x, k);
        mechanism.modes = start.modes.clone();
        let linkage = mechanism.linkage().ok()?;
        let metrics = evaluate_aligned(&linkage, *at, mechanism.forward, cases[k].target).metrics;
        let b = self.block(k);
        let width = 1 + self.m();
        // Without force limits the shortfall is the constraints' on these metrics, the rule
        // the full score applies; the full score itself would fit the patient a second time.
        if p.limits.is_empty() {
            return Some(Setting {
                patient: self.family.patients[k].clone(),
                weight: self.family.weights[k],
                offsets_mm: x[b + 1..b + width].to_vec(),
                violation: p.constraints().violation(&metrics.constraint_values()),
                mechanism,
                metrics,
            });
        }
        // the patient alone, as a family of one: its shortfall by the same rule (and limits)
        let case = leg_case(p, cases[k].target, cases[k].modules);
        let adjustments = &self.family.adjustments;
        let alone = leg_goal(p, vec![case], vec![1.0], Aggregate::Worst, adjustments).ok()?;
        let mut own: Vec<(f64, f64)> = self.bounds[..self.nfree].to_vec();
        own.extend_from_slice(&self.bounds[b..b + width]);
        let counter = AtomicU64::new(0);
        let cost = Cost::new(p, &alone, start.clone(), &own, true, &counter).ok()?;
        let mut xk = x[..self.nfree].to_vec();
        xk.extend_from_slice(&x[b..b + width]);
        let rank = cost.rank(&xk);
        Some(Setting {
            patient: self.family.patients[k].clone(),
            weight: self.family.weights[k],
            offsets_mm: x[b + 1..b + width].to_vec(),
            mechanism,
            metrics,
            violation: rank.violation,
        })
    }

    /// The family's rank of its patients' settings: the aggregate path RMS, or the total
    /// shortfall when any patient misses a constraint. The served aggregate counts a patient
    /// who misses a constraint as not served, and ranks by the share served first (see
    /// [`served_key`]).
    pub(crate) fn key_of(&self, settings: &[Setting]) -> Rank {
        let total: f64 = settings.iter().map(|s| s.violation).sum();
        if settings.len() < self.targets.len() {
            Rank::UNEVALUATED
        } else if let Aggregate::Served { threshold_mm } = self.family.aggregate {
            served_key(settings, threshold_mm)
        } else if total > 0.0 {
            Rank::new(f64::INFINITY, total)
        } else {
            let rms: Vec<f64> = settings.iter().map(|s| s.metrics.path_rms_mm).collect();
            Rank::new(
                self.family
                    .aggregate
                    .of_weighted(&rms, &self.family.weights),
                0.0,
            )
        }
    }

    /// The family's key of the device and settings in `x` (adjustable layout): every
    /// patient's [`Scoring::setting`] ranked by [`Scoring::key_of`].
    pub(crate) fn key_at(&self, start: &Start, x: &[f64]) -> Rank {
        self.key_of(
            &(0..self.targets.len())
                .filter_map(|k| self.setting(start, x, k))
                .collect::<Vec<_>>(),
        )
    }

    pub(super) fn score(&self, start: Start, x: Vec<f64>) -> Scored {
        let settings: Vec<Setting> = (0..self.targets.len())
            .filter_map(|k| self.setting(&start, &x, k))
            .collect();
        Scored {
            key: self.key_of(&settings),
            start,
            x,
            settings,
        }
    }
}

/// The served aggregate's rank of a device: the weighted share of patients not served (a
/// patient who misses a constraint is not served) times [`Aggregate::SERVED_SCALE`], then,
/// at the same share, a device whose every patient meets the constraints by its worst path
/// RMS, before one that has a patient missing them, by its total shortfall. The rank itself
/// is never infeasible: a clinic would rather serve 7 of 9 patients with a device two of them
/// cannot wear than none with one all of them can (a long-link Stephenson device on 5 mm
/// positions: 5 of 9 served, each missing one only by fractions of a degree, where
/// feasibility first chose a device that served none).
fn served_key(settings: &[Setting], threshold_mm: f64) -> Rank {
    served_rank(
        settings
            .iter()
            .map(|s| (s.weight, s.metrics.path_rms_mm, s.violation)),
        threshold_mm,
    )
}

/// [`served_key`] of each patient's (weight, path RMS, shortfall).
fn served_rank(patients: impl Iterator<Item = (f64, f64, f64)>, threshold_mm: f64) -> Rank {
    let half = Aggregate::SERVED_SCALE / 2.0;
    let (mut over, mut weight, mut shortfall, mut worst) = (0.0, 0.0, 0.0, f64::NEG_INFINITY);
    for (w, rms, violation) in patients {
        if violation > 0.0 || rms > threshold_mm {
            over += w;
        }
        weight += w;
        shortfall += violation.max(0.0);
        worst = f64::max(worst, rms);
    }
    let tie = if shortfall > 0.0 {
        half + shortfall.min(half * (1.0 - f64::EPSILON))
    } else {
        worst.min(half)
    };
    Rank::new(Aggregate::SERVED_SCALE * over / weight + tie, 0.0)
}

#[cfg(test)]
mod served_tests {
    use super::*;

    #[test]
    fn the_share_served_comes_before_feasibility() {
        let scale = Aggregate::SERVED_SCALE;
        // 2 of 3 served, the third misses a constraint by 0.5: a third of the scale, then the
        // shortfall after half the scale
        let some = served_rank(
            [(1.0, 12.0, 0.0), (1.0, 15.0, 0.0), (1.0, 11.0, 0.5)].into_iter(),
            20.0,
        );
        assert_eq!(some.objective, scale / 3.0 + scale / 2.0 + 0.5);
        assert!(some.feasible());
        // none served, every patient feasible at 90 mm or less: the whole scale plus 90
        let none = served_rank(
            [(1.0, 90.0, 0.0), (1.0, 80.0, 0.0), (1.0, 85.0, 0.0)].into_iter(),
            20.0,
        );
        assert_eq!(none.objective, scale + 90.0);
        assert!(some < none);
        // at the same share, a device whose patients are all feasible comes first
        let over = served_rank(
            [(1.0, 12.0, 0.0), (1.0, 15.0, 0.0), (1.0, 400.0, 0.0)].into_iter(),
            20.0,
        );
        assert_eq!(over.objective, scale / 3.0 + 400.0);
        assert!(over < some);
        // weights: the unserved patient holds a quarter of the weight
        let weighted = served_rank([(3.0, 12.0, 0.0), (1.0, 30.0, 0.0)].into_iter(), 20.0);
        assert_eq!(weighted.objective, 0.25 * scale + 30.0);
    }
}

/// A candidate device with every patient's fit by the full metrics.
#[derive(Clone)]
pub(super) struct Scored {
    pub key: Rank,
    pub start: Start,
    pub x: Vec<f64>,
    pub settings: Vec<Setting>,
}
