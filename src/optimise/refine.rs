//! Constrained local refinement: sequential quadratic programming on the path residuals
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
//! forward-mode automatic differentiation of the leg's chain (num-dual). A step is kept when it
//! improves the full metrics by the feasibility rules; the trust region grows after a step
//! that reached it and shrinks after a refused one. The KKT residual reported is the
//! stationarity of the Lagrangian of the original problem, with the QP's multipliers, scaled by
//! the objective's gradient: `|S (grad f + sum_i lambda_i grad c_i)|_inf / (1 + |S grad f|_inf)`.

use super::Start;
use super::qp::{self, Rows};
use crate::fit::{Constraints, Rank, evaluate};
use crate::gait::Target;
use crate::linkage::leg::LegDesign;
use crate::linkage::leg::{LegNumbers, flexion_deg, leg_steps};
use crate::linkage::{DyadSolution, Program};
use crate::numeric::minimise_on;
use crate::problem::{Adjustment, Dimension, PARAMETERS, SynthesisProblem};
use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{Point2, Vector2};

use num_dual::{DualNum as _, DualSVec64};
use std::f64::consts::TAU;

/// Derivatives are carried for up to this many variables: 11 dimensions and the offset, or a
/// family patient's shared dimensions, its offset and up to three settings.
pub(super) const NV: usize = 14;
pub(super) type Dual = DualSVec64<NV>;

/// What a refinement did.
#[derive(Debug, Clone, PartialEq)]
pub struct Refinement {
    /// The refined design.
    pub design: LegDesign,
    /// The refined searched vector (dimensions, then the phase offset).
    pub x: Vec<f64>,
    /// SQP iterations (QPs solved).
    pub iterations: usize,
    /// Steps kept.
    pub accepted: usize,
    /// The KKT residual at the last QP (see the module notes).
    pub kkt_residual: f64,
    /// Why it stopped.
    pub stopped: String,
    /// The design's rank by the full metrics before.
    pub key_before: Rank,
    /// After.
    pub key_after: Rank,
    /// The rank after each iteration.
    pub history: Vec<Rank>,
}

pub(super) fn dual(v: f64) -> Dual {
    Dual::from_re(v)
}

pub(super) fn gradient(d: &Dual, n: usize) -> Vec<f64> {
    let eps = d.eps.unwrap_generic(nalgebra::Const::<NV>, nalgebra::U1);
    (0..n).map(|i| eps[i]).collect()
}

/// The leg's numbers with the searched ones as AD variables. `x` is the searched dimensions
/// (variables 0..nf), the phase offset (variable nf), then one setting per adjustment
/// (variables nf+1..), each moving the dimensions it adjusts.
fn numbers(
    problem: &SynthesisProblem,
    x: &[f64],
    thigh: f64,
    shank: f64,
    adjustments: &[Adjustment],
) -> LegNumbers<Dual> {
    let mut vals = [dual(0.0); 11];
    let mut k = 0;
    for (slot, dim) in vals.iter_mut().zip(&problem.dimensions) {
        *slot = match dim {
            Dimension::Fixed(v) => dual(*v),
            Dimension::Free { .. } => {
                let v = Dual::from_re(x[k]).derivative(k);
                k += 1;
                v
            }
        };
    }
    // An adjustment moves its dimensions linearly with its setting.
    for (i, a) in adjustments.iter().enumerate() {
        let j = k + 1 + i;
        let s = Dual::from_re(x[j]).derivative(j);
        let mut unit = [0.0; 11];
        a.apply(&mut unit, 1.0);
        for (slot, u) in vals.iter_mut().zip(unit) {
            if u != 0.0 {
                *slot += s * u;
            }
        }
    }
    let rad = std::f64::consts::PI / 180.0;
    let _ = PARAMETERS; // the order of `vals` is PARAMETERS'
    LegNumbers {
        de: vals[0],
        ab: vals[1],
        af: dual(thigh),
        be: vals[2],
        ce: vals[3],
        fg: vals[4],
        cg: vals[5],
        fm: dual(shank),
        dx: vals[6],
        dy: vals[7],
        offset_b: vals[8] * rad,
        offset_c: vals[9] * rad,
        offset_g: vals[10] * rad,
    }
}

/// The leg solved in dual numbers: the program the search runs in `f64`, compiled over the
/// numbers with derivatives.
struct DualLeg {
    program: Program<Dual>,
}

/// One pose in dual numbers: the joints and the two dyads.
struct DualPose {
    joints: [Point2<Dual>; 8],
    dyads: [DyadSolution<Dual>; 2],
}

impl DualLeg {
    fn new(n: &LegNumbers<Dual>, design: &LegDesign) -> Self {
        DualLeg {
            program: Program::compile(&leg_steps(n, design.mode_b, design.mode_g)),
        }
    }

    fn pose(&self, theta: Dual) -> DualPose {
        let zero = dual(0.0);
        let origin = Point2::new(zero, zero);
        let mut p = DualPose {
            joints: [origin; 8],
            dyads: [DyadSolution {
                apex: origin,
                margin: zero,
                cos_apex: zero,
            }; 2],
        };
        let (s, c) = theta.sin_cos();
        self.program
            .pose(Vector2::new(c, s), &mut p.joints, &mut p.dyads);
        p
    }
}

/// A linearised constraint: c(x) + grad . dx <= 0.
pub(super) struct Row {
    pub value: f64,
    pub grad: Vec<f64>,
}

/// Sampled local extrema (minima of `f`) over a uniform turn, each refined by Brent.
fn local_minima(n: usize, f: &dyn Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let h = TAU / n as f64;
    let v: Vec<f64> = (0..n).map(|i| f(i as f64 * h)).collect();
    let mut out = Vec::new();
    for i in 0..n {
        let (p, q) = (v[(i + n - 1) % n], v[(i + 1) % n]);
        if v[i] <= p && v[i] < q {
            let m = minimise_on((i as f64 - 1.0) * h, (i as f64 + 1.0) * h, 1e-9, f);
            let (t, val) = if m.value < v[i] {
                (m.x, m.value)
            } else {
                (i as f64 * h, v[i])
            };
            out.push((t.rem_euclid(TAU), val));
        }
    }
    out
}

/// Builds the QP's constraint rows at `x` (laid out as [`numbers`] says).
#[allow(clippy::too_many_arguments)]
pub(super) fn constraint_rows(
    problem: &SynthesisProblem,
    c: &Constraints,
    target_roms: (f64, f64),
    design: &LegDesign,
    x: &[f64],
    thigh: f64,
    shank: f64,
    adjustments: &[Adjustment],
) -> Vec<Row> {
    let n = x.len();
    let Ok(linkage) = design.linkage() else {
        return Vec::new();
    };
    let fwd = design.forward.sign();
    let pose = |t: f64| {
        let p = linkage.pose_at_angle(t);
        (p.joints, p.dyads)
    };
    let flex = |t: f64| {
        let (j, _) = pose(t);
        let h = crate::linkage::leg::hip_flexion_deg(j[0], j[5], design.forward);
        let k = crate::linkage::leg::knee_flexion_deg(j[0], j[5], j[7], design.forward);
        (h, k)
    };
    let leg = DualLeg::new(&numbers(problem, x, thigh, shank, adjustments), design);
    let at = |t: f64| leg.pose(dual(t));
    let mut rows = Vec::new();
    let near = 15.0; // only extremes within this many mm or deg of their bound are rows
    for k in 0..2 {
        for (t, m) in local_minima(TURN, &|t| pose(t).1[k].margin) {
            if m - c.min_assembly_margin_mm < near {
                let p = at(t);
                rows.push(Row {
                    value: c.min_assembly_margin_mm - m,
                    grad: gradient(&-p.dyads[k].margin, n),
                });
            }
        }
        let cos_lim = c.min_transmission_deg.to_radians().cos();
        for sign in [1.0, -1.0] {
            for (t, neg) in local_minima(TURN, &|t| -sign * pose(t).1[k].cos_apex) {
                let value = -neg;
                // transmission within `near` deg of its bound, expressed on the cosine
                if value > (c.min_transmission_deg + near).to_radians().cos() {
                    let p = at(t);
                    rows.push(Row {
                        value: value - cos_lim,
                        grad: gradient(&(p.dyads[k].cos_apex * sign), n),
                    });
                }
            }
        }
    }
    // Hip and knee extremes over the turn: every local extreme within 1 deg of the global one
    // can become it after a step, so each gives its rows.
    let extremes = |which: usize, max: bool| -> Vec<(f64, f64)> {
        let s = if max { -1.0 } else { 1.0 };
        let all: Vec<(f64, f64)> = local_minima(TURN, &|t| {
            let (h, kn) = flex(t);
            s * if which == 0 { h } else { kn }
        })
        .into_iter()
        .map(|(t, v)| (t, s * v))
        .collect();
        let best = all.iter().map(|p| s * p.1).fold(f64::INFINITY, f64::min);
        all.into_iter().filter(|p| s * p.1 <= best + 1.0).collect()
    };
    let grad_at = |which: usize, t: f64| {
        let p = at(t);
        let [a, _, _, _, _, f, _, m] = p.joints;
        let (h, k) = flexion_deg(a, f, m, fwd);
        gradient(if which == 0 { &h } else { &k }, n)
    };
    let neg = |g: &[f64]| g.iter().map(|v| -v).collect::<Vec<_>>();
    for (which, band, rom_target) in [
        (0usize, c.hip_flexion_deg, target_roms.0),
        (1usize, c.knee_flexion_deg, target_roms.1),
    ] {
        let lows: Vec<(f64, f64, Vec<f64>)> = extremes(which, false)
            .into_iter()
            .map(|(t, v)| (t, v, grad_at(which, t)))
            .collect();
        let highs: Vec<(f64, f64, Vec<f64>)> = extremes(which, true)
            .into_iter()
            .map(|(t, v)| (t, v, grad_at(which, t)))
            .collect();
        for (_, v, g) in &lows {
            rows.push(Row {
                value: band.0 - v,
                grad: neg(g),
            });
        }
        for (_, v, g) in &highs {
            rows.push(Row {
                value: v - band.1,
                grad: g.clone(),
            });
        }
        for (_, vl, gl) in &lows {
            for (_, vh, gh) in &highs {
                let diff: Vec<f64> = gh.iter().zip(gl).map(|(a, b)| a - b).collect();
                let rom = vh - vl;
                rows.push(Row {
                    value: rom - rom_target - c.rom_tolerance_deg,
                    grad: diff.clone(),
                });
                rows.push(Row {
                    value: rom_target - c.rom_tolerance_deg - rom,
                    grad: neg(&diff),
                });
            }
        }
    }
    // A row that is not finite (a singular pose) would poison the QP.
    rows.retain(|r| r.value.is_finite() && r.grad.iter().all(|g| g.is_finite()));
    rows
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

/// Crank angles per turn when looking for constraints' active angles.
const TURN: usize = 180;

/// Residuals of M against the target at the samples, and their Jacobian (rows: x then y of
/// each sample).
#[allow(clippy::too_many_arguments)]
pub(super) fn residuals(
    problem: &SynthesisProblem,
    target: &Target,
    design: &LegDesign,
    x: &[f64],
    thigh: f64,
    shank: f64,
    direction: f64,
    adjustments: &[Adjustment],
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = x.len();
    let leg = DualLeg::new(&numbers(problem, x, thigh, shank, adjustments), design);
    let phase = problem.free_count();
    let psi = Dual::from_re(x[phase]).derivative(phase);
    let fwd = design.forward.sign();
    let (mut r, mut jac) = (Vec::new(), Vec::new());
    for (p, a) in target.phase.iter().zip(&target.ankle) {
        let m = leg.pose(psi + direction * TAU * p).joints[7];
        let (mx, my) = (m.x, m.y);
        let ex = mx * fwd - a.x;
        let ey = my - a.y;
        r.push(ex.re);
        jac.push(gradient(&ex, n));
        r.push(ey.re);
        jac.push(gradient(&ey, n));
    }
    (r, jac)
}

/// The rank of a design by the full metrics.
fn key_of(c: &Constraints, design: &LegDesign, target: &Target) -> Rank {
    match evaluate(design, target) {
        Ok(fit) => Rank::new(
            fit.metrics.path_rms_mm,
            c.violation(&fit.metrics.constraint_values()),
        ),
        Err(_) => Rank::UNEVALUATED,
    }
}

/// Refines the searched vector `x0` (dimensions, then phase offset) of one start's design.
pub fn refine(
    problem: &SynthesisProblem,
    target: &Target,
    start: Start,
    x0: &[f64],
    thigh: f64,
    shank: f64,
    max_iterations: usize,
) -> Refinement {
    let n = x0.len();
    let c = problem.constraints;
    let mut bounds = problem.free_bounds();
    bounds.push((f64::NEG_INFINITY, f64::INFINITY));
    let spans = spans_of(&bounds);
    let design_of = |x: &[f64]| {
        let all = problem.full_parameters(&x[..n - 1]);
        problem.design(&all, thigh, shank, start.mode_b, start.mode_g)
    };
    let roms = (target.hip_rom_deg(), target.knee_rom_deg());
    let mut x = x0.to_vec();
    let mut design = design_of(&x);
    let mut key = key_of(&c, &design, target);
    let key_before = key;
    let mut radius = 0.05;
    let (mut iterations, mut accepted, mut kkt) = (0, 0, f64::INFINITY);
    let mut history = Vec::new();
    let mut stopped = format!("iteration limit ({max_iterations})");
    let settings = qp::settings();
    if n > NV || settings.is_none() {
        return Refinement {
            design,
            x,
            iterations,
            accepted,
            kkt_residual: kkt,
            stopped: if n > NV {
                "too many variables".into()
            } else {
                "clarabel settings refused".into()
            },
            key_before,
            key_after: key,
            history,
        };
    }
    while iterations < max_iterations {
        iterations += 1;
        let (r, jac) = residuals(
            problem,
            target,
            &design,
            &x,
            thigh,
            shank,
            f64::from(start.direction),
            &[],
        );
        let rows = constraint_rows(problem, &c, roms, &design, &x, thigh, shank, &[]);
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
        let bound_rows = box_rows(&bounds, &x, &spans, radius, &mut a);
        let p_csc = qp::upper_triangle(&h, nx);
        let a_csc = a.csc();
        let cones = [NonnegativeConeT(a.len())];
        let Some(settings) = settings.clone() else {
            break;
        };
        let Ok(mut solver) = DefaultSolver::new(&p_csc, &q, &a_csc, &a.b, &cones, settings) else {
            stopped = "QP refused by clarabel".into();
            break;
        };
        solver.solve();
        let status = solver.solution.status;
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            stopped = format!("QP not solved ({status:?})");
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
        let trial: Vec<f64> = x
            .iter()
            .zip(&u)
            .zip(&spans)
            .map(|((xi, ui), s)| xi + ui * s)
            .collect();
        let mut trial = trial;
        trial[n - 1] = trial[n - 1].rem_euclid(TAU);
        let trial_design = design_of(&trial);
        let trial_key = key_of(&c, &trial_design, target);
        let kept = trial_key < key;
        radius = next_radius(radius, kept, step_max);
        if kept {
            x = trial;
            design = trial_design;
            key = trial_key;
            accepted += 1;
        }
        history.push(key);
        if key.feasible() && kkt < 1e-6 {
            stopped = format!("KKT residual {kkt:.1e} below 1e-6");
            break;
        }
        if radius < 1e-7 {
            stopped = "trust region below 1e-7 of the bounds' span".into();
            break;
        }
    }
    Refinement {
        design,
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
