//! Local refinement of a family's device: one sequential conic program over the shared
//! dimensions and every patient's phase offset and settings at once, each subproblem solved by
//! clarabel.
//!
//! Every patient contributes its path residuals and its linearised constraints (the same rows
//! as the single-patient refinement, from the same AD of the leg's chain), in the variables it
//! depends on: the shared dimensions, which all patients have in common, and its own block.
//! The objective follows the family's aggregate:
//! - worst case (and percentile, whose value is one patient's): minimise t subject to one
//!   second-order cone per patient, `|r_k + J_k d| <= sqrt(N_k) t`, that is each linearised
//!   path RMS at most t;
//! - mean: the Gauss-Newton model of `sum_k w_k rms_k`, each patient's squared residuals
//!   weighted by `w_k / rms_k` (the gradient of rms_k is that of its square over 2 rms_k).
//!
//! Linearised constraints are elastic, and a box trust region in units of each variable's span
//! bounds the step, as in [`super::refine`]. A step is kept only when the family's key by the
//! full metrics improves, so the refinement never ends worse than its start.

use super::cost::{Prepared, design_of};
use super::family::Scoring;
use super::linearise::patient_linearisation;
use super::qp::{self, Rows};
use super::search::Start;
use super::sqp::{INSIDE, box_rows, next_radius, spans_of};
use crate::fit::Rank;
use crate::problem::{Adjustment, Aggregate};
use clarabel::solver::{
    DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus, SupportedConeT,
};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// What a device refinement did.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DeviceRefinement {
    /// The refined vector (the layout of the adjustments it was given).
    pub x: Vec<f64>,
    /// The family's rank before.
    pub key_before: Rank,
    /// After.
    pub key_after: Rank,
    /// Subproblems solved.
    pub iterations: usize,
    /// Steps kept.
    pub accepted: usize,
}

/// Whether the device refinement moves each patient's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Settings {
    /// Settings are variables within their ranges.
    Free,
    /// Settings stay where the start puts them.
    Held,
}

/// One patient's linearisation: residuals, their Jacobian and the constraint rows, in the
/// patient's local variables, with where each local variable sits in the family's vector.
struct Local {
    r: Vec<f64>,
    jac: Vec<Vec<f64>>,
    rows: Vec<(f64, Vec<f64>)>,
    index: Vec<usize>,
}

/// Refines the family vector `x0` of one start's modes, laid out for `adjustments` (none: the
/// modules-only layout; else the family's): the shared dimensions, then per patient its phase
/// offset and settings. Patient k runs its crank in `directions[k]` (each patient's timing is
/// its own, as the full metrics choose it). `key_of` is the family's key by the full metrics
/// (the same rules that rank the candidates). With `hold` [`Settings::Held`], every
/// patient's settings stay where `x0` puts them (a device on positions: only the shared
/// dimensions and the phase offsets move).
#[allow(clippy::too_many_arguments)]
pub(crate) fn refine_device(
    s: &Scoring,
    adjustments: &[Adjustment],
    start: &Start,
    directions: &[i8],
    x0: &[f64],
    key_of: &(dyn Fn(&[f64]) -> Rank + Sync),
    max_iterations: usize,
    hold: Settings,
) -> DeviceRefinement {
    let problem = &s.family.problem;
    let nf = s.nfree;
    let m = adjustments.len();
    let n = x0.len();
    let c = problem.constraints();
    let patients = s.targets.len();
    let goal = if m == 0 { &s.narrow } else { &s.goal };
    let Prepared::Leg {
        at,
        weights,
        aggregate,
        ..
    } = goal
    else {
        return DeviceRefinement {
            x: x0.to_vec(),
            key_before: key_of(x0),
            key_after: key_of(x0),
            iterations: 0,
            accepted: 0,
        };
    };
    let block = |k: usize| goal.block(nf, k);
    // Spans (the variables' scale) and bounds, in the layout.
    let mut bounds: Vec<(f64, f64)> = problem.free_bounds();
    for k in 0..patients {
        bounds.push((f64::NEG_INFINITY, f64::INFINITY));
        let at = block(k) + 1;
        bounds.extend(adjustments.iter().enumerate().map(|(j, a)| match hold {
            Settings::Free => a.setting_range(),
            // a zero-width box: the step's bound rows hold the setting to 0
            Settings::Held => x0.get(at + j).map_or((0.0, 0.0), |&v| (v, v)),
        }));
    }
    let spans = spans_of(&bounds);
    let mut x = x0.to_vec();
    let mut key = key_of(&x);
    let key_before = key;
    let mut radius = 0.05;
    let (mut iterations, mut accepted) = (0, 0);
    if bounds.len() != n || directions.len() != patients {
        return DeviceRefinement {
            x,
            key_before,
            key_after: key,
            iterations,
            accepted,
        };
    }
    let worst = !matches!(aggregate, Aggregate::Mean);
    let total_weight: f64 = weights.iter().sum();
    let settings = qp::settings();
    while iterations < max_iterations {
        iterations += 1;
        let locals: Vec<Local> = (0..patients)
            .into_par_iter()
            .map(|k| {
                let at_k = block(k);
                let index: Vec<usize> = (0..nf).chain(at_k..at_k + 1 + m).collect();
                let local: Vec<f64> = index.iter().map(|&i| x[i]).collect();
                let mut mechanism = design_of(problem, goal, start, &x, k);
                mechanism.modes = start.modes.clone();
                let (r, jac, rows) = patient_linearisation(
                    problem,
                    &mechanism,
                    adjustments,
                    &s.targets[k],
                    &c,
                    *at,
                    &local,
                    f64::from(directions[k]),
                );
                let rows = rows.into_iter().map(|row| (row.value, row.grad)).collect();
                Local {
                    r,
                    jac,
                    rows,
                    index,
                }
            })
            .collect();
        // Variables: the scaled step u (n), then t (worst case only), then one elastic slack
        // per constraint row.
        let rows: usize = locals.iter().map(|l| l.rows.len()).sum();
        let t_at = n;
        let slack_at = n + usize::from(worst);
        let nx = slack_at + rows;
        // Only the step has a quadratic term: P is its n by n block (t and the slacks have
        // none), which keeps the program's memory linear in its constraint rows.
        let mut p = vec![vec![0.0; n]; n];
        let mut q = vec![0.0; nx];
        let gmax = if worst {
            q[t_at] = 1.0;
            1.0
        } else {
            for (k, l) in locals.iter().enumerate() {
                let samples = (l.r.len() / 2).max(1) as f64;
                let rms = (l.r.iter().map(|v| v * v).sum::<f64>() / samples)
                    .sqrt()
                    .max(1e-6);
                let coef = weights[k] / total_weight / (2.0 * rms * samples);
                for (ri, row) in l.r.iter().zip(&l.jac) {
                    for (a, &ia) in l.index.iter().enumerate() {
                        let ga = row[a] * spans[ia];
                        q[ia] += 2.0 * coef * ri * ga;
                        for (b, &ib) in l.index.iter().enumerate() {
                            p[ia][ib] += 2.0 * coef * ga * row[b] * spans[ib];
                        }
                    }
                }
            }
            q[..n].iter().fold(0.0f64, |a, v| a.max(v.abs()))
        };
        let trace = (0..n).map(|a| p[a][a]).sum::<f64>().max(1e-6);
        for (a, row) in p.iter_mut().enumerate().take(n) {
            row[a] += 1e-9 * trace;
        }
        let rho = 10.0 * (1.0 + gmax);
        for v in q.iter_mut().skip(slack_at) {
            *v = rho;
        }
        // Nonnegative rows first: constraints, slacks, bounds, trust region.
        let mut a = Rows::new(nx);
        // Each row over the step's n columns, then its own slack.
        let mut line = vec![0.0; n];
        let mut s = slack_at;
        for l in &locals {
            for (value, grad) in &l.rows {
                line.fill(0.0);
                for (g, &i) in grad.iter().zip(&l.index) {
                    line[i] += g * spans[i];
                }
                a.push_leading(&line, &[(s, -1.0)], -value - INSIDE);
                s += 1;
            }
        }
        for i in slack_at..nx {
            a.push(&[(i, -1.0)], 0.0);
        }
        box_rows(&bounds, &x, &spans, radius, &mut a);
        let mut cones: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(a.len())];
        if worst {
            // |r_k + J_k S u| <= sqrt(N_k) t, as s = b - A z in the second-order cone.
            for l in &locals {
                let samples = (l.r.len() / 2).max(1) as f64;
                a.push(&[(t_at, -samples.sqrt())], 0.0);
                for (ri, row) in l.r.iter().zip(&l.jac) {
                    line.fill(0.0);
                    for (g, &i) in row.iter().zip(&l.index) {
                        line[i] -= g * spans[i];
                    }
                    a.push_leading(&line, &[], *ri);
                }
                cones.push(SecondOrderConeT(1 + l.r.len()));
            }
        }
        let Some(settings) = settings.clone() else {
            break;
        };
        let p_csc = qp::upper_triangle(&p, nx);
        let a_csc = a.csc();
        let Ok(mut solver) = DefaultSolver::new(&p_csc, &q, &a_csc, &a.b, &cones, settings) else {
            break;
        };
        solver.solve();
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            radius *= 0.25;
            if radius < 1e-7 {
                break;
            }
            continue;
        }
        let u = &solver.solution.x[..n];
        let step_max = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut trial: Vec<f64> = x
            .iter()
            .zip(u)
            .zip(&spans)
            .map(|((xi, ui), s)| xi + ui * s)
            .collect();
        for k in 0..patients {
            let b = block(k);
            trial[b] = trial[b].rem_euclid(TAU);
            if hold == Settings::Held {
                // exactly on their positions, whatever the QP's tolerance left
                trial[b + 1..b + 1 + m].copy_from_slice(&x[b + 1..b + 1 + m]);
            }
        }
        let trial_key = key_of(&trial);
        let kept = trial_key < key;
        radius = next_radius(radius, kept, step_max);
        if kept {
            x = trial;
            key = trial_key;
            accepted += 1;
        } else if radius < 1e-7 {
            break;
        }
    }
    DeviceRefinement {
        x,
        key_before,
        key_after: key,
        iterations,
        accepted,
    }
}
