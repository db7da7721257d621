//! The point goals' own part of the search: the target as the scorer takes it (its timing and
//! the Grashof and crank-rotation checks the problem names) and the SQP refinement of a point
//! candidate ([`super::refine::PointModel`]). The rest of a point goal's search is the leg's:
//! the same global stage, polish and ranking in [`super::search`].

use super::cost::{Cost, Prepared};
use super::refine::{PointModel, refine_points};
use super::search::{RefinementReport, Start};
use crate::Error;
use crate::fit::{PointTarget, Rotation};
use crate::problem::{Goal, Problem, Timing};
use std::sync::atomic::AtomicU64;

/// A point goal's target as the scorer takes it: its timing, and the Grashof and crank
/// rotation checks it asks for. A crank that must turn fully is checked in closed form where
/// the Grashof links include the crank (a four-bar: the crank is the shortest), else over the
/// turn.
pub(super) fn point_target(problem: &Problem) -> Result<PointTarget, Error> {
    let Goal::Points {
        points,
        timing,
        grashof,
        crank_rotates,
        ..
    } = &problem.goal
    else {
        return Err(Error::Solver("not a point goal".into()));
    };
    let t = match timing {
        Timing::Prescribed(a) => PointTarget::prescribed(points.clone(), a.clone()),
        Timing::Uniform { step_rad } => PointTarget::uniform(points.clone(), *step_rad),
        Timing::Free { closes } => PointTarget::free(points.clone(), *closes),
    };
    let t = match grashof {
        Some(g) => t.with_grashof(*g),
        None => t,
    };
    if !crank_rotates {
        return Ok(t);
    }
    let crank = problem.topology.steps.iter().find_map(|s| match s {
        crate::linkage::StepSpec::Crank { length, .. } => length.as_dim(),
        _ => None,
    });
    let rotation = match (grashof, crank) {
        (Some(g), Some(c)) if g.contains(&c) => {
            let mut others = [0; 3];
            for (o, i) in others.iter_mut().zip(g.iter().filter(|&&i| i != c)) {
                *o = *i;
            }
            Rotation::Shortest { crank: c, others }
        }
        _ => Rotation::Turn,
    };
    Ok(t.with_rotation(rotation))
}

/// A point candidate refined by the SQP in its own start; returns the start, the refined
/// vector and what the SQP did.
pub(super) fn refined_points(
    problem: &Problem,
    goal: &Prepared,
    target: &PointTarget,
    start: &Start,
    x: &[f64],
    bounds: &[(f64, f64)],
    counter: &AtomicU64,
) -> Result<(Start, Vec<f64>, Option<RefinementReport>), Error> {
    let cost = Cost::new(problem, goal, start.clone(), bounds, true, counter)?;
    let model = PointModel {
        cost: &cost,
        target,
    };
    let out = refine_points(&model, x, problem.settings.refine_iterations);
    let (x, report) = RefinementReport::of(&cost, start, out);
    Ok((start.clone(), x, Some(report)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimise::linearise::point_linearisation;
    use crate::optimise::search::prepare;
    use crate::problem::Dimension;

    /// The point model the SQP solves, on the shipped best ellipse design: its residuals are
    /// the scorer's (their squares sum to the f64 score), and its Jacobian and constraint
    /// gradients, the crank angles' included, match central differences of its own values.
    #[test]
    fn the_point_model_s_derivatives_match_central_differences() {
        let path = "problems/fourbar-ellipse-10.toml";
        let p =
            crate::problem::parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
        let (goal, bounds, _) = prepare(&p, None).unwrap();
        let Prepared::Points { target } = &goal else {
            panic!("a point goal")
        };
        // the shipped design as a searched vector: free dimensions, first angle, increments
        let file = "results/fourbar-ellipse-10/design-1.toml";
        let d =
            crate::problem::parse_design(file, &std::fs::read_to_string(file).unwrap()).unwrap();
        let crate::problem::DesignGoal::Points { crank_rad, .. } = &d.goal else {
            panic!("a point design")
        };
        let mut x: Vec<f64> = (p.dimensions.iter().zip(&d.mechanism.values))
            .filter(|(dim, _)| matches!(dim, Dimension::Free { .. }))
            .map(|(_, v)| *v)
            .collect();
        // the values are in the file's units (theta0 in degrees), as the search holds them
        x.push(crank_rad[0]);
        x.extend(
            crank_rad
                .windows(2)
                .take(crank_rad.len() - 2)
                .map(|w| w[1] - w[0]),
        );
        assert_eq!(x.len(), bounds.len());
        let start = Start {
            modes: d.mechanism.modes.clone(),
            direction: 1,
            seed: 0,
        };
        let counter = AtomicU64::new(0);
        let cost = Cost::new(&p, &goal, start, &bounds, true, &counter).unwrap();
        let model = |x: &[f64]| point_linearisation(&p, &cost.design_for(x, 0), target, x);
        let (r, jac, rows) = model(&x);
        let sum: f64 = r.iter().map(|v| v * v).sum();
        let score = cost.rank(&x).objective;
        assert!((sum - score).abs() <= 1e-12 * score, "{sum} vs {score}");
        let mut checked = 0;
        for j in 0..x.len() {
            let h = 1e-6 * (bounds[j].1 - bounds[j].0);
            let (mut lo, mut hi) = (x.clone(), x.clone());
            lo[j] -= h;
            hi[j] += h;
            let ((r_lo, _, rows_lo), (r_hi, _, rows_hi)) = (model(&lo), model(&hi));
            assert_eq!((rows_lo.len(), rows_hi.len()), (rows.len(), rows.len()));
            let pairs = (r_lo.iter().zip(&r_hi).zip(jac.iter().map(|row| row[j]))).chain(
                (rows_lo.iter().zip(&rows_hi))
                    .map(|(a, b)| (&a.value, &b.value))
                    .zip(rows.iter().map(|row| row.grad[j])),
            );
            for ((a, b), exact) in pairs {
                let fd = (b - a) / (2.0 * h);
                assert!(
                    (fd - exact).abs() <= 1e-5 * (1.0 + exact.abs()),
                    "variable {j}: central difference {fd}, dual {exact}"
                );
                checked += 1;
            }
        }
        assert!(checked > 18 * 20, "{checked}");
    }
}
