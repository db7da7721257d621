//! `exosynth compare`: every listed topology's problem for every patient height and seed, by
//! the one mechanism search, so that the topologies meet the same rules.

use super::RunContext;
use super::{RankedDesign, optimise};
use crate::Error;
use crate::problem::{Compare, Goal};
use std::time::Instant;

/// One run of a comparison.
///
/// ```
/// let run = exosynth::optimise::CompareRun { problem: 0, topology: "four-bar-leg".into(),
///     links_joints: (3, 4), height_mm: 1700.0, seed: 1, best: None, evaluations: 0, seconds: 0.0 };
/// assert!(run.best.is_none()); // a search that kept no design
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CompareRun {
    /// Index of the problem in the compare file.
    pub problem: usize,
    /// The topology's name.
    pub topology: String,
    /// Its moving links and revolute joints.
    pub links_joints: (usize, usize),
    /// The patient's height, mm.
    pub height_mm: f64,
    /// The seed.
    pub seed: u64,
    /// The best design, if the search kept any.
    pub best: Option<RankedDesign>,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Wall time, s (machine-dependent: only the manifest records it).
    pub seconds: f64,
}

/// Runs a comparison: for each height, each problem, each seed, in that order; `done` hears
/// of each run as it ends. The outcome does not depend on the thread count.
///
/// ```no_run
/// use exosynth::{optimise::compare, problem::parse_compare};
/// let path = "problems/compare-topologies.toml";
/// let c = parse_compare(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let runs = compare(&c, &Default::default(), |_| {}).unwrap();
/// assert_eq!(runs.len(), c.problems.len() * c.heights_mm.len() * c.seeds.len());
/// ```
pub fn compare(
    c: &Compare,
    ctx: &RunContext,
    mut done: impl FnMut(&CompareRun),
) -> Result<Vec<CompareRun>, Error> {
    let mut runs = Vec::new();
    for &h in &c.heights_mm {
        for i in 0..c.problems.len() {
            for &seed in &c.seeds {
                let p = c.problem(i, h, seed);
                let target = match &p.goal {
                    Goal::Leg { patient, .. } => patient.target()?,
                    Goal::Points { .. } => {
                        return Err(Error::Solver(format!("{} is not a leg problem", p.name)));
                    }
                };
                let started = Instant::now();
                let out = optimise(&p, Some(&target), ctx)?;
                let run = CompareRun {
                    problem: i,
                    topology: p.topology.name.clone(),
                    links_joints: p.topology.counts().unwrap_or((0, 0)),
                    height_mm: h,
                    seed,
                    best: out.designs.into_iter().next(),
                    evaluations: out.evaluations,
                    seconds: started.elapsed().as_secs_f64(),
                };
                done(&run);
                runs.push(run);
            }
        }
    }
    Ok(runs)
}
