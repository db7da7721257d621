//! The SQP loop of every refinement: sequential quadratic programming on the path residuals
//! (Gauss-Newton Hessian), each QP solved by clarabel.
//!
//! At each iterate the QP holds
//! - the Gauss-Newton model of half the squared path residuals over the gait samples, with the
//!   phase offset as a variable;
//! - every constraint linearised at its active crank angles: each dyad's assembly margin at its
//!   local minima and its apex cosine at its local extremes over the turn (refined between
//!   samples), and the hip and knee extremes, which give the wearable bands and the ranges;
//! - the bounds, and a box trust region in units of each bound's span.
//!
//! The linearised constraints are elastic (each may be missed at a steep price), so a QP always
//! has a solution and an infeasible start is pulled towards feasibility. Derivatives come from
//! forward-mode automatic differentiation of the topology's chain (num-dual). A step is kept when it
//! improves the full metrics by the feasibility rules; the trust region grows after a step
//! that reached it and shrinks after a refused one. The KKT residual reported is the
//! stationarity of the Lagrangian of the original problem, with the QP's multipliers, scaled by
//! the objective's gradient: `|S (grad f + sum_i lambda_i grad c_i)|_inf / (1 + |S grad f|_inf)`.
//!
//! A [`Model`] gives the path residuals, their Jacobian and the linearised constraints at a
//! point, and ranks a point by the full metrics.

use super::linearise::Row;
use super::qp::{self, Rows};
use crate::fit::Rank;
use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use std::f64::consts::TAU;

/// What a refinement needs of a design space. The variables without bounds are phase offsets
/// (rad), which wrap round the turn: the last one, or a family's one per patient.
pub(super) trait Model {
    /// The path residuals, their Jacobian (a row per residual) and the linearised
    /// constraints at `x`.
    fn linearise(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>);
    /// The rank of `x` by the full metrics.
    fn rank(&self, x: &[f64]) -> Rank;
}

/// Why an SQP refinement stopped.
///
/// ```
/// use exosynth::optimise::SqpStop;
/// assert_eq!(SqpStop::IterationLimit(40).to_string(), "iteration limit (40)");
/// assert_eq!(SqpStop::Converged { kkt: 3e-7 }.to_string(), "KKT residual 3.0e-7 below 1e-6");
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SqpStop {
    /// It ran its iterations.
    IterationLimit(usize),
    /// Feasible with a KKT residual below 1e-6.
    Converged {
        /// The residual.
        kkt: f64,
    },
    /// The trust region shrank below 1e-7 of the bounds' span.
    TrustRegion,
    /// clarabel refused the QP (or its settings).
    QpRefused,
    /// The last QP was not solved: clarabel's status.
    QpNotSolved(String),
}

impl std::fmt::Display for SqpStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SqpStop::IterationLimit(n) => write!(f, "iteration limit ({n})"),
            SqpStop::Converged { kkt } => write!(f, "KKT residual {kkt:.1e} below 1e-6"),
            SqpStop::TrustRegion => write!(f, "trust region below 1e-7 of the bounds' span"),
            SqpStop::QpRefused => write!(f, "QP refused by clarabel"),
            SqpStop::QpNotSolved(status) => write!(f, "QP not solved ({status})"),
        }
    }
}

/// What one SQP run did.
pub(super) struct Sqp {
    pub x: Vec<f64>,
    pub iterations: usize,
    pub accepted: usize,
    pub kkt_residual: f64,
    pub stopped: SqpStop,
    pub key_before: Rank,
    pub key_after: Rank,
    pub history: Vec<Rank>,
}

/// Runs at most `max_iterations` QPs from `x0` within `bounds` (a phase offset's are infinite
/// both ways).
pub(super) fn sqp(
    model: &impl Model,
    x0: &[f64],
    bounds: &[(f64, f64)],
    max_iterations: usize,
) -> Sqp {
    let n = x0.len();
    let spans = spans_of(bounds);
    let mut x = x0.to_vec();
    let mut key = model.rank(&x);
    let key_before = key;
    let mut radius = 0.05;
    let (mut iterations, mut accepted, mut kkt) = (0, 0, f64::INFINITY);
    let mut history = Vec::new();
    let mut stopped = SqpStop::IterationLimit(max_iterations);
    let settings = qp::settings();
    if settings.is_none() {
        return Sqp {
            x,
            iterations,
            accepted,
            kkt_residual: kkt,
            stopped: SqpStop::QpRefused,
            key_before,
            key_after: key,
            history,
        };
    }
    while iterations < max_iterations {
        iterations += 1;
        let (r, jac, rows) = model.linearise(&x);
        // Scaled variables u = dx / span.
        let grad_f: Vec<f64> = (0..n)
            .map(|j| r.iter().zip(&jac).map(|(ri, row)| ri * row[j]).sum::<f64>() * spans[j])
            .collect();
        let mut h = vec![vec![0.0; n]; n];
        for row in &jac {
            for a in 0..n {
                for b in 0..n {
                    h[a][b] += row[a] * spans[a] * row[b] * spans[b];
                }
            }
        }
        let trace = (0..n).map(|a| h[a][a]).sum::<f64>().max(1.0);
        for (a, row) in h.iter_mut().enumerate() {
            row[a] += 1e-9 * trace;
        }
        let m = rows.len();
        let nx = n + m; // steps and one elastic slack per constraint
        let rho = 10.0 * (1.0 + grad_f.iter().fold(0.0f64, |a, v| a.max(v.abs())));
        let mut q = grad_f.clone();
        q.extend(std::iter::repeat_n(rho, m));
        let mut a = Rows::new(nx);
        let mut line = vec![0.0; nx];
        for (i, row) in rows.iter().enumerate() {
            line.fill(0.0);
            for j in 0..n {
                line[j] = row.grad[j] * spans[j];
            }
            line[n + i] = -1.0;
            // Aim a hair inside each constraint, so that the step's second-order error does
            // not carry an active constraint just past its bound.
            a.push_dense(&line, -row.value - INSIDE);
        }
        for i in 0..m {
            a.push(&[(n + i, -1.0)], 0.0);
        }
        let bound_rows = box_rows(bounds, &x, &spans, radius, &mut a);
        let p_csc = qp::upper_triangle(&h, nx);
        let a_csc = a.csc();
        let cones = [NonnegativeConeT(a.len())];
        let Some(settings) = settings.clone() else {
            break;
        };
        let Ok(mut solver) = DefaultSolver::new(&p_csc, &q, &a_csc, &a.b, &cones, settings) else {
            stopped = SqpStop::QpRefused;
            break;
        };
        solver.solve();
        let status = solver.solution.status;
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            stopped = SqpStop::QpNotSolved(format!("{status:?}"));
            radius *= 0.25;
            if radius < 1e-7 {
                break;
            }
            continue;
        }
        let u: Vec<f64> = solver.solution.x[..n].to_vec();
        let z = &solver.solution.z;
        // Stationarity of the original Lagrangian with the QP's multipliers (trust-region rows
        // excluded: at convergence the region is not binding).
        let mut lag = grad_f.clone();
        for (i, row) in rows.iter().enumerate() {
            for j in 0..n {
                lag[j] += z[i] * row.grad[j] * spans[j];
            }
        }
        for &i in &bound_rows {
            for (j, v) in a.row(i).filter(|(j, _)| *j < n) {
                lag[j] += z[i] * v;
            }
        }
        let gmax = grad_f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        kkt = lag.iter().fold(0.0f64, |a, v| a.max(v.abs())) / (1.0 + gmax);
        let step_max = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut trial: Vec<f64> = x
            .iter()
            .zip(&u)
            .zip(&spans)
            .map(|((xi, ui), s)| xi + ui * s)
            .collect();
        // the phase offsets (one, or a family's one per patient) wrap round the turn
        for (t, (lo, hi)) in trial.iter_mut().zip(bounds) {
            if !lo.is_finite() && !hi.is_finite() {
                *t = t.rem_euclid(TAU);
            }
        }
        let trial_key = model.rank(&trial);
        let kept = trial_key < key;
        radius = next_radius(radius, kept, step_max);
        if kept {
            x = trial;
            key = trial_key;
            accepted += 1;
        }
        history.push(key);
        if key.feasible() && kkt < 1e-6 {
            stopped = SqpStop::Converged { kkt };
            break;
        }
        if radius < 1e-7 {
            stopped = SqpStop::TrustRegion;
            break;
        }
    }
    Sqp {
        x,
        iterations,
        accepted,
        kkt_residual: kkt,
        stopped,
        key_before,
        key_after: key,
        history,
    }
}

/// The box trust region's next radius (in units of the spans): doubled, up to 0.2, after a kept
/// step that reached it; a quarter after a refused step.
pub(super) fn next_radius(radius: f64, kept: bool, step_max: f64) -> f64 {
    if !kept {
        radius * 0.25
    } else if step_max >= 0.99 * radius {
        (radius * 2.0).min(0.2)
    } else {
        radius
    }
}

/// The scale of each variable: its bounds' span, or a turn for an unbounded phase offset.
pub(super) fn spans_of(bounds: &[(f64, f64)]) -> Vec<f64> {
    bounds
        .iter()
        .map(|(lo, hi)| {
            if lo.is_finite() {
                (hi - lo).max(1e-9)
            } else {
                TAU
            }
        })
        .collect()
}

/// Appends the rows `A u <= b` of the bounds and of the box trust region of `radius`, for the
/// first `bounds.len()` of `nx` variables, each scaled by its span (`u = dx / span`): per
/// variable its bounds, then its two trust-region rows. Returns the indices of the bound rows
/// (their multipliers belong to the original problem; the trust region's do not).
pub(super) fn box_rows(
    bounds: &[(f64, f64)],
    x: &[f64],
    spans: &[f64],
    radius: f64,
    a: &mut Rows,
) -> Vec<usize> {
    let mut bound_rows = Vec::new();
    for (j, &(lo, hi)) in bounds.iter().enumerate() {
        if hi.is_finite() {
            bound_rows.push(a.push(&[(j, 1.0)], ((hi - x[j]) / spans[j]).max(0.0)));
        }
        if lo.is_finite() {
            bound_rows.push(a.push(&[(j, -1.0)], ((x[j] - lo) / spans[j]).max(0.0)));
        }
        for sign in [1.0, -1.0] {
            a.push(&[(j, sign)], radius);
        }
    }
    bound_rows
}

/// How far inside its bound (deg, mm, or cosine) each linearised constraint is aimed.
pub(super) const INSIDE: f64 = 1e-3;
