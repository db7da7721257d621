//! `exosynth pareto`: the trade-off between a leg's path RMS and the peak torque its motor
//! must give, by the epsilon-constraint method: the problem is searched without a torque
//! limit, then again under a series of ever lower limits on the shaft's peak torque
//! (`max_peak_torque_nm`), and the non-dominated designs form the front.
//!
//! Why epsilon-constraint and not a multi-objective search: each point of the front is then
//! exactly the design the ordinary search finds under a stated motor limit -- the question a
//! designer asks ("what is the best path a 3 N m motor can give?") -- with the search's own
//! reliability, and the front's points are reproducible one by one as plain `optimise` runs.

use super::RunContext;
use super::{RankedDesign, Score, optimise};
use crate::Error;
use crate::dynamics::{Drive, Forces, analyse_forces};
use crate::gait::Target;
use crate::problem::Problem;

/// The default limits, as shares of the unconstrained optimum's peak shaft torque.
pub const DEFAULT_LEVELS: [f64; 6] = [0.9, 0.8, 0.7, 0.6, 0.5, 0.4];

/// One search of the series.
///
/// ```
/// let p = exosynth::optimise::ParetoPoint { limit_nm: None, best: None, peak_torque_nm: 0.0, path_rms_mm: 0.0, on_front: false, seed: 1 };
/// assert!(p.best.is_none()); // nothing feasible under that limit
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ParetoPoint {
    /// The torque limit searched under (`None`: the unconstrained search).
    pub limit_nm: Option<f64>,
    /// Its best feasible design, if it found one.
    pub best: Option<RankedDesign>,
    /// That design's peak shaft torque at the file's crank speed, N m.
    pub peak_torque_nm: f64,
    /// Its path RMS, mm.
    pub path_rms_mm: f64,
    /// Whether no other point is at least as good in both and better in one.
    pub on_front: bool,
    /// The seed whose search found `best` (the first of the seeds when none did).
    pub seed: u64,
}

/// The forces of a kept leg design, by the problem's mass model, at the settings' `force_samples` crank
/// angles, the crank turning as its fit's gait phase runs.
///
/// ```
/// use exosynth::{optimise::{design_forces, optimise}, problem::*};
/// let path = "problems/four-bar-leg-synthesis.toml";
/// let mut problem = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// problem.budget.evaluations = 3000;
/// let Goal::Leg { patient, .. } = &problem.goal else { unreachable!() };
/// let target = patient.target().unwrap();
/// let out = optimise(&problem, Some(&target), &Default::default()).unwrap();
/// let f = design_forces(&problem, &out.designs[0]).unwrap();
/// assert!(f.at_file_speed.shaft.peak_crank_torque_nm > 0.0 && f.walking.is_some());
/// ```
pub fn design_forces(problem: &Problem, d: &RankedDesign) -> Option<Forces> {
    let linkage = d.mechanism.linkage().ok()?;
    let direction = match &d.score {
        Score::Leg(m) => m.direction,
        Score::Points { .. } => 1,
    };
    analyse_forces(
        &linkage,
        d.mechanism.topology.aligned(),
        Drive {
            forward: d.mechanism.forward,
            omega_rad_s: d.mechanism.omega_rad_s,
            direction,
        },
        &problem.dynamics,
        None,
        problem.settings.force_samples,
    )
}

/// Which of the (path RMS, peak torque) pairs are non-dominated (smaller is better in
/// both); of equal pairs the first is kept; a missing pair (no design) is never on the front.
fn front(keys: &[Option<(f64, f64)>]) -> Vec<bool> {
    keys.iter()
        .enumerate()
        .map(|(i, k)| match k {
            None => false,
            Some((r, t)) => !keys.iter().enumerate().any(|(j, other)| {
                j != i
                    && other.is_some_and(|(r2, t2)| {
                        r2 <= *r && t2 <= *t && (r2 < *r || t2 < *t || j < i)
                    })
            }),
        })
        .collect()
}

fn mark_front(points: &mut [ParetoPoint]) {
    let keys: Vec<Option<(f64, f64)>> = points
        .iter()
        .map(|p| p.best.as_ref().map(|_| (p.path_rms_mm, p.peak_torque_nm)))
        .collect();
    for (p, on) in points.iter_mut().zip(front(&keys)) {
        p.on_front = on;
    }
}

/// The series: unconstrained first, then each limit in turn (`levels_nm`, or
/// [`DEFAULT_LEVELS`] times the unconstrained optimum's peak). Each point is searched with
/// every one of `seeds` and keeps the best feasible design (a limit makes the search far less
/// reliable than the unconstrained one, so one seed gives only an upper bound). `done` hears
/// of each point as it ends. Fails only where a search itself fails.
///
/// ```no_run
/// use exosynth::{optimise::pareto, problem::*};
/// let path = "problems/paper-second-synthesis.toml";
/// let problem = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let Goal::Leg { patient, .. } = &problem.goal else { unreachable!() };
/// let target = patient.target().unwrap();
/// let points = pareto(&problem, &target, None, &[1, 2, 3], &Default::default(), |_| {}).unwrap();
/// assert!(points.iter().any(|p| p.on_front));
/// ```
pub fn pareto(
    problem: &Problem,
    target: &Target,
    levels_nm: Option<&[f64]>,
    seeds: &[u64],
    ctx: &RunContext,
    mut done: impl FnMut(&ParetoPoint),
) -> Result<Vec<ParetoPoint>, Error> {
    let seeds: Vec<u64> = if seeds.is_empty() {
        vec![problem.budget.seed]
    } else {
        seeds.to_vec()
    };
    let run = |limit: Option<f64>| -> Result<ParetoPoint, Error> {
        let mut p = problem.clone();
        p.limits.max_peak_torque_nm = limit;
        // the best feasible design over the seeds (the earlier seed on a tie)
        let mut best: Option<(u64, RankedDesign)> = None;
        for &seed in &seeds {
            p.budget.seed = seed;
            let outcome = optimise(&p, Some(target), ctx)?;
            if let Some(d) = outcome.designs.into_iter().next().filter(|d| d.feasible())
                && best.as_ref().is_none_or(|(_, b)| d.rank() < b.rank())
            {
                best = Some((seed, d));
            }
        }
        let seed = best.as_ref().map_or(seeds[0], |(s, _)| *s);
        let best = best.map(|(_, d)| d);
        p.budget.seed = seed;
        let (peak, rms) = match &best {
            Some(d) => (
                design_forces(&p, d).map_or(f64::INFINITY, |f| {
                    f.at_file_speed.shaft.peak_crank_torque_nm
                }),
                d.objective(),
            ),
            None => (f64::INFINITY, f64::INFINITY),
        };
        Ok(ParetoPoint {
            limit_nm: limit,
            best,
            peak_torque_nm: peak,
            path_rms_mm: rms,
            on_front: false,
            seed,
        })
    };
    let first = run(None)?;
    done(&first);
    let levels: Vec<f64> = match levels_nm {
        Some(l) => l.to_vec(),
        None if first.peak_torque_nm.is_finite() => DEFAULT_LEVELS
            .iter()
            .map(|s| s * first.peak_torque_nm)
            .collect(),
        None => Vec::new(),
    };
    let mut points = vec![first];
    for limit in levels {
        let p = run(Some(limit))?;
        done(&p);
        points.push(p);
    }
    mark_front(&mut points);
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_keeps_the_non_dominated_and_one_of_equals() {
        let keys = [
            Some((10.0, 5.0)),
            Some((12.0, 4.0)),
            Some((11.0, 6.0)), // dominated by (10, 5)
            Some((20.0, 1.0)),
            Some((12.0, 4.0)), // repeats the second
            None,              // nothing found
            Some((9.0, 7.0)),
        ];
        assert_eq!(front(&keys), [true, true, false, true, false, false, true]);
    }
}
