//! The family search of a topology file (see [`crate::problem::mechanism_family`]): the
//! mechanism search of [`super::mechanism`] over the shared dimensions and one phase offset per
//! patient, each patient's modules set to its thigh and shank, ranked by the family's aggregate
//! of the patients' path RMS under the sum of their shortfalls. One patient's family is the
//! mechanism search itself.

use super::mechanism::{MechanismStage, search};
use super::mechanism_cost::{LegCase, MechanismCost, Prepared, design_of, leg_case, leg_goal};
use crate::Error;
use crate::fit::{Metrics, Rank, evaluate_aligned};
use crate::gait::Target;
use crate::linkage::Mechanism;
use crate::problem::{Aggregate, MechanismFamily, ProblemError, SweepPatient};
use std::f64::consts::TAU;
use std::sync::atomic::AtomicU64;

/// One patient's fit of a topology family's device.
#[derive(Debug, Clone, PartialEq)]
pub struct MechanismSetting {
    /// The patient.
    pub patient: SweepPatient,
    /// The patient's weight.
    pub weight: f64,
    /// The patient's design: the device with its modules set to the patient.
    pub mechanism: Mechanism,
    /// Its metrics.
    pub metrics: Metrics,
    /// Its constraint shortfall, force limits included (0 when feasible).
    pub violation: f64,
}

impl MechanismSetting {
    /// The patient's rank: by the shortfall, then by path RMS.
    pub fn rank(&self) -> Rank {
        Rank::new(self.metrics.path_rms_mm, self.violation)
    }

    /// Feasible, and within the threshold where one is set.
    pub fn served(&self, threshold_mm: Option<f64>) -> bool {
        self.violation <= 0.0 && threshold_mm.is_none_or(|t| self.metrics.path_rms_mm <= t)
    }
}

/// The device a topology family's search found.
#[derive(Debug, Clone, PartialEq)]
pub struct MechanismFamilyOutcome {
    /// The crank direction the device was searched with (each patient's metrics fit their
    /// own, see [`Metrics::direction`]).
    pub direction: i8,
    /// Per patient, in order.
    pub settings: Vec<MechanismSetting>,
    /// The family's rank: the aggregate path RMS under the patients' total shortfall.
    pub key: Rank,
    /// One report per start of the global stage.
    pub stages: Vec<MechanismStage>,
    /// Evaluations of the global stage and the polish (each one scores every patient).
    pub evaluations: u64,
}

impl MechanismFamilyOutcome {
    /// Patients served: feasible, and within the threshold where one is set.
    pub fn served(&self, threshold_mm: Option<f64>) -> usize {
        self.settings
            .iter()
            .filter(|s| s.served(threshold_mm))
            .count()
    }

    /// The weighted share of the patients served, 0 to 1.
    pub fn served_share(&self, threshold_mm: Option<f64>) -> f64 {
        super::family::weighted_share(
            self.settings
                .iter()
                .map(|s| (s.weight, s.served(threshold_mm))),
        )
    }
}

/// Searches one device of a topology for every patient of the family: the dimensions the
/// problem searches are shared, the modules set per patient. `progress` counts evaluations and
/// does not change the outcome, which is the same on one thread or many.
///
/// ```no_run
/// use exosynth::{optimise::optimise_mechanism_family, problem::parse_mechanism_family};
/// let file = std::path::Path::new("problems/family-stephenson-1700-1800.toml");
/// let family = parse_mechanism_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let out = optimise_mechanism_family(&family, &Default::default()).unwrap();
/// assert_eq!(out.settings.len(), family.patients.len());
/// ```
pub fn optimise_mechanism_family(
    family: &MechanismFamily,
    progress: &AtomicU64,
) -> Result<MechanismFamilyOutcome, Error> {
    let p = &family.problem;
    let targets = family_targets(family)?;
    let n = targets.len();
    let goal = family_goal(family, &targets)?;
    let mut bounds = p.free_bounds();
    let nfree = bounds.len();
    bounds.extend(std::iter::repeat_n((0.0, TAU), n));
    let periodic: Vec<usize> = (nfree..nfree + n).collect();
    let found = search(p, &goal, &bounds, &periodic, progress)?;
    let refuse = || -> Error {
        ProblemError::new(
            &family.file,
            None,
            Some("patients"),
            "no device the search found is a valid leg for every patient",
        )
        .into()
    };
    let (si, x, key) = found.kept.first().cloned().ok_or_else(refuse)?;
    let start = &found.starts[si];
    let settings = (0..n)
        .map(|k| setting(family, &goal, start, &x, &bounds, k))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(refuse)?;
    Ok(MechanismFamilyOutcome {
        direction: start.direction,
        settings,
        key,
        stages: found.stages,
        evaluations: found.evaluations,
    })
}

/// Each patient's target, on the family's gait.
fn family_targets(family: &MechanismFamily) -> Result<Vec<Target>, Error> {
    let crate::problem::Goal::Leg { patient, .. } = &family.problem.goal else {
        return Err(Error::Solver("a family needs a leg goal".into()));
    };
    let table = patient.gait.load()?;
    Ok(family
        .sizes
        .iter()
        .map(|s| Target::new(*s, &table, patient.reference))
        .collect::<Result<_, _>>()?)
}

/// The family's goal: each patient's case, its modules set to its thigh and shank.
fn family_goal<'a>(family: &MechanismFamily, targets: &'a [Target]) -> Result<Prepared<'a>, Error> {
    let p = &family.problem;
    let cases: Vec<LegCase> = targets
        .iter()
        .zip(&family.sizes)
        .map(|(t, s)| leg_case(p, t, (s.thigh_mm, s.shank_mm)))
        .collect();
    leg_goal(p, cases, family.weights.clone(), family.aggregate)
}

/// A new patient on a topology family's device: its modules set to the patient's thigh and
/// shank, every other value, the modes and the crank direction the device's, scored by the
/// same full metrics and shortfall as each patient of the family (so a family's own patient
/// gets its settings.csv row back). `family` is [`crate::problem::MechanismDevice::family`].
///
/// ```
/// use exosynth::problem::{parse_mechanism_device, SweepPatient};
/// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
/// let d = parse_mechanism_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let who = SweepPatient { id: "h1750".into(), height_mm: Some(1750.0), thigh_mm: None, shank_mm: None, gait: None };
/// let family = d.family(&who, d.patient_spec(Some(1750.0), None, None)).unwrap();
/// let s = exosynth::optimise::fit_mechanism_device(&d, &family).unwrap();
/// assert!(s.violation == 0.0 && (s.metrics.path_rms_mm - 17.737).abs() < 1e-3);
/// ```
pub fn fit_mechanism_device(
    device: &crate::problem::MechanismDevice,
    family: &MechanismFamily,
) -> Result<MechanismSetting, Error> {
    let targets = family_targets(family)?;
    let goal = family_goal(family, &targets)?;
    let start = super::MechanismStart {
        modes: device.modes.clone(),
        direction: device.direction,
        seed: 0,
    };
    setting(family, &goal, &start, &[0.0], &[(0.0, TAU)], 0).ok_or_else(|| {
        ProblemError::new(
            &device.file,
            None,
            None,
            format!(
                "{} does not assemble as a linkage with patient {}'s modules",
                device.name, family.patients[0].id
            ),
        )
        .into()
    })
}

/// Patient `k`'s fit of the device `x` by the full score the search ranked it by; `None` when
/// the patient's design does not build.
fn setting(
    family: &MechanismFamily,
    goal: &Prepared,
    start: &super::MechanismStart,
    x: &[f64],
    bounds: &[(f64, f64)],
    k: usize,
) -> Option<MechanismSetting> {
    let Prepared::Leg { cases, at, .. } = goal else {
        return None;
    };
    let p = &family.problem;
    let nfree = p.free_bounds().len();
    let mut mechanism = design_of(p, goal, start, x, k);
    mechanism.modes = start.modes.clone();
    let linkage = mechanism.linkage().ok()?;
    let metrics = evaluate_aligned(&linkage, *at, mechanism.forward, cases[k].target).metrics;
    // The patient alone, as a family of one: its shortfall by the same rule (and limits).
    let case = leg_case(p, cases[k].target, cases[k].modules);
    let alone = leg_goal(p, vec![case], vec![1.0], Aggregate::Worst).ok()?;
    let mut own: Vec<(f64, f64)> = bounds[..nfree].to_vec();
    own.push((0.0, TAU));
    let counter = AtomicU64::new(0);
    let cost = MechanismCost::new(p, &alone, start.clone(), &own, true, &counter).ok()?;
    let mut xk = x[..nfree].to_vec();
    xk.push(x[nfree + k]);
    let rank = cost.rank(&xk);
    Some(MechanismSetting {
        patient: family.patients[k].clone(),
        weight: family.weights[k],
        mechanism,
        metrics,
        violation: rank.violation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimise::MechanismStart;
    use crate::problem::parse_mechanism_family;
    use std::path::Path;

    /// A family's rank is the aggregate of its patients' ranks, each scored alone (the
    /// single-patient path of the same cost): the worst or the weighted mean of the path
    /// RMS, the sum of the shortfalls, in the global stage's score and in the full one.
    #[test]
    fn a_familys_rank_is_the_aggregate_of_its_patients_ranks() {
        let file = Path::new("problems/family-stephenson-1700-1800.toml");
        let family = parse_mechanism_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
        let p = &family.problem;
        let crate::problem::Goal::Leg { patient, .. } = &p.goal else {
            unreachable!()
        };
        let table = patient.gait.load().unwrap();
        let targets: Vec<Target> = family
            .sizes
            .iter()
            .map(|s| Target::new(*s, &table, patient.reference).unwrap())
            .collect();
        let modules: Vec<(f64, f64)> = family
            .sizes
            .iter()
            .map(|s| (s.thigh_mm, s.shank_mm))
            .collect();
        // the problem's own seed design (feasible for its patient, not for every size)
        let seed = &p.seed_designs.as_ref().unwrap().designs[0];
        let values = seed.scaled_to(&p.topology, modules[1].0, modules[1].1);
        let mut x: Vec<f64> = values
            .iter()
            .zip(&p.dimensions)
            .filter(|(_, d)| matches!(d, crate::problem::Dimension::Free { .. }))
            .map(|(v, _)| *v)
            .collect();
        let nfree = x.len();
        x.extend([0.1, 0.2, 0.3].map(|d| seed.phase_offset_deg.to_radians() + d));
        let mut bounds = p.free_bounds();
        bounds.extend([(0.0, TAU); 3]);
        let start = MechanismStart {
            modes: seed.modes.clone(),
            direction: seed.direction,
            seed: 0,
        };
        let weights = vec![1.0, 3.0, 0.5];
        let counter = AtomicU64::new(0);
        for full in [false, true] {
            let alone: Vec<Rank> = (0..3)
                .map(|k| {
                    let goal = leg_goal(
                        p,
                        vec![leg_case(p, &targets[k], modules[k])],
                        vec![1.0],
                        Aggregate::Worst,
                    )
                    .unwrap();
                    let mut own = bounds[..nfree].to_vec();
                    own.push((0.0, TAU));
                    let cost =
                        MechanismCost::new(p, &goal, start.clone(), &own, full, &counter).unwrap();
                    let mut xk = x[..nfree].to_vec();
                    xk.push(x[nfree + k]);
                    cost.rank(&xk)
                })
                .collect();
            let total: f64 = alone.iter().map(|r| r.violation).sum();
            let rms: Vec<f64> = alone.iter().map(|r| r.objective).collect();
            let worst = rms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mean = (rms[0] + 3.0 * rms[1] + 0.5 * rms[2]) / 4.5;
            for (aggregate, expected) in [(Aggregate::Worst, worst), (Aggregate::Mean, mean)] {
                let cases = (0..3)
                    .map(|k| leg_case(p, &targets[k], modules[k]))
                    .collect();
                let goal = leg_goal(p, cases, weights.clone(), aggregate).unwrap();
                let cost =
                    MechanismCost::new(p, &goal, start.clone(), &bounds, full, &counter).unwrap();
                let rank = cost.rank(&x);
                assert!(
                    (rank.objective - expected).abs() <= 1e-12 * expected,
                    "{full}"
                );
                assert!(
                    (rank.violation - total).abs() <= 1e-12 * (1.0 + total),
                    "{full}"
                );
            }
            // the patients differ, or the test would not tell a sum from a copy
            assert!(rms[0] != rms[2], "{rms:?}");
        }
    }
}
