//! One frame for many patients: every dimension but the femur and tibia modules is shared by
//! the whole device; for each patient only the modules are set, by rule, to the patient's thigh
//! and shank. The search's objective is the worst, the mean or a percentile of the patients'
//! path RMS, under every patient's constraints.
//!
//! ```toml
//! name = "family-1500-1900"
//! problem = "leg-synthesis.toml"   # the topology, bounds, modules' ranges and constraints
//! aggregate = "worst"              # or "mean", or "percentile" with percentile = 90
//! path_rms_threshold_mm = 70.0     # a patient is served when feasible and under this
//! evaluations = 2000000
//!
//! [patients]
//! heights_mm = { from = 1500.0, to = 1900.0, step = 50.0 }
//! ```

use super::{RawPatients, SweepPatient, patients_of};
use crate::Error;
use crate::fit::{Metrics, QuickFit, evaluate};
use crate::gait::{Patient, Target};
use crate::linkage::leg::LegDesign;
use crate::optimise::{Aggregate, Case, global_stage_for};
use crate::problem::{
    GaitSource, ProblemError, SynthesisProblem, line_of, parse_synthesis_problem, read_text,
    toml_error,
};
use rayon::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;
use toml::Spanned;

/// A validated family problem.
#[derive(Debug, Clone)]
pub struct Family {
    /// Name; results go to results/<name>/.
    pub name: String,
    /// The synthesis problem it shares (its own patient is not used).
    pub problem: SynthesisProblem,
    /// The problem file.
    pub problem_file: PathBuf,
    /// The patients.
    pub patients: Vec<SweepPatient>,
    /// Each patient's sizes, in order.
    pub sizes: Vec<Patient>,
    /// The objective over patients.
    pub aggregate: Aggregate,
    /// A patient is served when feasible and at or under this path RMS, mm.
    pub threshold_mm: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFamily {
    name: Option<Spanned<String>>,
    description: Option<String>,
    problem: Spanned<String>,
    aggregate: Option<Spanned<String>>,
    percentile: Option<f64>,
    path_rms_threshold_mm: Option<f64>,
    evaluations: Option<u64>,
    patients: RawPatients,
}

/// Parses a family file and everything it names; refuses a module range that cannot reach a
/// patient's segment, naming the patient.
pub fn parse_family(file: &Path, text: &str) -> Result<Family, ProblemError> {
    let raw: RawFamily = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let _ = raw.description;
    let dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let problem_file = dir.join(raw.problem.get_ref());
    let ptext = read_text(&problem_file).map_err(|e| ProblemError {
        line: at(raw.problem.span()),
        ..e
    })?;
    let mut problem = parse_synthesis_problem(&problem_file, &ptext)?;
    if let Some(e) = raw.evaluations {
        if e == 0 {
            return Err(ProblemError::new(
                file,
                None,
                Some("evaluations"),
                "must be > 0",
            ));
        }
        problem.budget.evaluations = e;
    }
    let aggregate = match raw
        .aggregate
        .as_ref()
        .map(|a| (a.get_ref().as_str(), a.span()))
    {
        None | Some(("worst", _)) => Aggregate::Worst,
        Some(("mean", _)) => Aggregate::Mean,
        Some(("percentile", span)) => match raw.percentile {
            Some(p) if (0.0..=100.0).contains(&p) && p > 0.0 => Aggregate::Percentile(p),
            _ => {
                return Err(ProblemError::new(
                    file,
                    at(span),
                    Some("percentile"),
                    "give percentile = a number in (0, 100]",
                ));
            }
        },
        Some((other, span)) => {
            return Err(ProblemError::new(
                file,
                at(span),
                Some("aggregate"),
                format!("\"worst\", \"mean\" or \"percentile\", got {other:?}"),
            ));
        }
    };
    let mut inputs = Vec::new();
    let patients = patients_of(file, text, &raw.patients, &dir, &mut inputs)?;
    if patients.len() > crate::optimise::MAX_CASES {
        return Err(ProblemError::new(
            file,
            None,
            Some("patients"),
            format!(
                "a family serves at most {} patients",
                crate::optimise::MAX_CASES
            ),
        ));
    }
    let mut sizes = Vec::new();
    for p in &patients {
        let s = Patient::new(file, p.height_mm, p.thigh_mm, p.shank_mm)?;
        let (f, t) = (problem.femur_range_mm, problem.tibia_range_mm);
        if !(f.0..=f.1).contains(&s.thigh_mm) || !(t.0..=t.1).contains(&s.shank_mm) {
            return Err(ProblemError::new(
                &problem_file,
                None,
                Some("modules"),
                format!(
                    "the adjustment ranges AF {f:?} and FM {t:?} mm cannot reach patient {}'s thigh {:.2} and shank {:.2} mm",
                    p.id, s.thigh_mm, s.shank_mm
                ),
            ));
        }
        sizes.push(s);
    }
    let name = crate::problem::folder_name(file, text, raw.name, "family")?;
    Ok(Family {
        name,
        problem,
        problem_file,
        patients,
        sizes,
        aggregate,
        threshold_mm: raw.path_rms_threshold_mm,
    })
}

/// One patient's fit of the shared device.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The patient.
    pub patient: SweepPatient,
    /// The patient's design: the shared dimensions with the modules set.
    pub design: LegDesign,
    /// Its metrics.
    pub metrics: Metrics,
    /// Its constraint shortfall (0 when feasible).
    pub violation: f64,
}

/// The device a family search found.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyOutcome {
    /// Per patient, in order.
    pub settings: Vec<Setting>,
    /// The family's objective (the aggregate path RMS), or 1e6 + total shortfall.
    pub key: f64,
    /// Global-stage evaluations.
    pub evaluations: u64,
}

impl FamilyOutcome {
    /// Patients served: feasible, and within the threshold where one is set.
    pub fn served(&self, threshold_mm: Option<f64>) -> usize {
        self.settings
            .iter()
            .filter(|s| {
                s.violation <= 0.0 && threshold_mm.is_none_or(|t| s.metrics.path_rms_mm <= t)
            })
            .count()
    }
}

/// Searches the shared dimensions for the whole family and sets each patient's modules.
pub fn optimise_family(family: &Family, progress: &AtomicU64) -> Result<FamilyOutcome, Error> {
    let p = &family.problem;
    let mut targets: Vec<Target> = Vec::new();
    for (pat, size) in family.patients.iter().zip(&family.sizes) {
        let gait = match &pat.gait {
            Some(g) => GaitSource::File(g.clone()),
            None => p.patient.gait.clone(),
        };
        let table = gait.load()?;
        targets.push(Target::new(*size, &table, p.patient.reference)?);
    }
    let cases: Vec<Case> = targets
        .iter()
        .zip(&family.sizes)
        .map(|(t, s)| Case {
            quick: QuickFit::new(t, p.constraints.tightened(crate::optimise::SAMPLING_SLACK)),
            thigh_mm: s.thigh_mm,
            shank_mm: s.shank_mm,
        })
        .collect();
    let (stages, pool) = global_stage_for(p, &cases, family.aggregate, progress)?;
    let n = cases.len();
    // Every candidate with the full metrics for every patient; the best by the same rules.
    let scored: Vec<(f64, Vec<Setting>)> = pool
        .into_par_iter()
        .map(|(start, x)| {
            let nfree = x.len() - n;
            let all = p.full_parameters(&x[..nfree]);
            let settings: Vec<Setting> = family
                .patients
                .iter()
                .zip(&family.sizes)
                .zip(&targets)
                .filter_map(|((pat, size), target)| {
                    let design = p.design(
                        &all,
                        size.thigh_mm,
                        size.shank_mm,
                        start.mode_b,
                        start.mode_g,
                    );
                    let m = evaluate(&design, target).ok()?.metrics;
                    let violation = p.constraints.violation(&m.constraint_values());
                    Some(Setting {
                        patient: pat.clone(),
                        design,
                        metrics: m,
                        violation,
                    })
                })
                .collect();
            let total: f64 = settings.iter().map(|s| s.violation).sum();
            let rms: Vec<f64> = settings.iter().map(|s| s.metrics.path_rms_mm).collect();
            let key = if settings.len() < n {
                f64::INFINITY
            } else if total > 0.0 {
                1e6 + total
            } else {
                family.aggregate.of(&rms)
            };
            (key, settings)
        })
        .collect();
    let (key, settings) = scored
        .into_iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((f64::INFINITY, Vec::new()));
    Ok(FamilyOutcome {
        settings,
        key,
        evaluations: stages.iter().map(|s| s.evaluations).sum(),
    })
}
