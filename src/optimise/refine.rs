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
use super::linearise::{Chain, Row, chain_residuals, chain_rows};
use super::qp::Rows;
use super::sqp::{Model, sqp};
use crate::fit::{Constraints, Rank, evaluate};
use crate::gait::Target;
use crate::linkage::leg::LegDesign;
use crate::linkage::leg::{LegNumbers, leg_steps};
use crate::linkage::{Aligned, Linkage, Program};
use crate::problem::{Adjustment, Dimension, PARAMETERS, SynthesisProblem};

use num_dual::DualSVec64;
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

/// The leg's chain at `x`: its `f64` linkage and, over dual numbers, the same steps in the
/// variables [`numbers`] lays out.
fn leg_chain<'a>(linkage: &'a Linkage, design: &LegDesign, n: &LegNumbers<Dual>) -> Chain<'a> {
    Chain {
        linkage,
        dual: Program::compile(&leg_steps(n, design.mode_b, design.mode_g)),
        at: Aligned::LEG,
        forward: design.forward,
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

/// The leg's local model at `x` (laid out as [`numbers`] says): the residuals of M against the
/// target at the samples and their Jacobian (rows: x then y of each sample), with the crank
/// running `direction` against gait phase, and the constraint rows. One linkage and one dual
/// chain serve both.
#[allow(clippy::too_many_arguments)]
pub(super) fn leg_linearisation(
    problem: &SynthesisProblem,
    c: &Constraints,
    target: &Target,
    design: &LegDesign,
    x: &[f64],
    thigh: f64,
    shank: f64,
    direction: f64,
    adjustments: &[Adjustment],
) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
    let Ok(linkage) = design.linkage() else {
        return (Vec::new(), Vec::new(), Vec::new());
    };
    let numbers = numbers(problem, x, thigh, shank, adjustments);
    let phase = problem.free_count();
    let chain = leg_chain(&linkage, design, &numbers);
    let (r, jac) = chain_residuals(&chain, target, phase, x[phase], direction, x.len());
    let roms = (target.hip_rom_deg(), target.knee_rom_deg());
    let rows = chain_rows(&chain, c, roms, x.len());
    (r, jac, rows)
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
    let mut bounds = problem.free_bounds();
    bounds.push((f64::NEG_INFINITY, f64::INFINITY));
    let model = LegModel {
        problem,
        target,
        start,
        thigh,
        shank,
    };
    let out = sqp(&model, x0, &bounds, max_iterations);
    Refinement {
        design: model.design(&out.x),
        x: out.x,
        iterations: out.iterations,
        accepted: out.accepted,
        kkt_residual: out.kkt_residual,
        stopped: out.stopped,
        key_before: out.key_before,
        key_after: out.key_after,
        history: out.history,
    }
}

/// The paper's leg as a refinement's [`Model`]: one patient, one start's modes and direction.
struct LegModel<'a> {
    problem: &'a SynthesisProblem,
    target: &'a Target,
    start: Start,
    thigh: f64,
    shank: f64,
}

impl LegModel<'_> {
    fn design(&self, x: &[f64]) -> LegDesign {
        let all = self.problem.full_parameters(&x[..x.len() - 1]);
        let s = self.start;
        self.problem
            .design(&all, self.thigh, self.shank, s.mode_b, s.mode_g)
    }
}

impl Model for LegModel<'_> {
    fn linearise(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
        let (p, c) = (self.problem, &self.problem.constraints);
        let direction = f64::from(self.start.direction);
        let design = self.design(x);
        let (t, s) = (self.thigh, self.shank);
        leg_linearisation(p, c, self.target, &design, x, t, s, direction, &[])
    }

    fn rank(&self, x: &[f64]) -> Rank {
        key_of(&self.problem.constraints, &self.design(x), self.target)
    }
}
