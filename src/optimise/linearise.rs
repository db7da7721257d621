//! The local model the SQP refinements solve, for any one-crank leg: the path residuals of the
//! ankle and their Jacobian, and every constraint linearised at its active crank angles. One
//! implementation serves a single design and a family's patients: [`patient_linearisation`]
//! builds a [`Chain`], its `f64` linkage (to find the active angles) and the same chain over
//! dual numbers (for exact derivatives at them). The duals carry [`NV`] derivatives; a design
//! space of more variables is linearised in passes of `NV` columns each, so that no refinement
//! is capped by its variable count.

use crate::fit::{Constraints, PointTarget, PointTiming};
use crate::gait::Target;
use crate::linkage::Mechanism;
use crate::linkage::human::{Forward, flexion_deg, hip_flexion_deg, knee_flexion_deg};
use crate::linkage::{Aligned, DyadSolution, Linkage, Program, flexion_extremes};
use crate::numeric::periodic_minima;
use crate::problem::{Adjustment, Dimension, Problem};
use nalgebra::{Point2, Vector2};
use num_dual::DualNum as _;
use num_dual::DualSVec64;
use std::f64::consts::TAU;

/// Crank angles per turn when looking for constraints' active angles.
const TURN: usize = 180;

/// Derivatives one pass of the dual numbers carries (see the module notes).
pub(super) const NV: usize = 14;
/// The dual number of one pass.
pub(super) type Dual = DualSVec64<NV>;

/// The first `n` derivatives of a dual number.
pub(super) fn gradient(d: &Dual, n: usize) -> Vec<f64> {
    let eps = d.eps.unwrap_generic(nalgebra::Const::<NV>, nalgebra::U1);
    (0..n.min(NV)).map(|i| eps[i]).collect()
}

/// A linearised constraint: c(x) + grad . dx <= 0.
pub(super) struct Row {
    pub value: f64,
    pub grad: Vec<f64>,
}

/// A design's chain twice: in `f64`, and over dual numbers whose variables are the searched
/// ones, with the joints that are the wearer's hip, knee and ankle.
pub(super) struct Chain<'a> {
    pub linkage: &'a Linkage,
    pub dual: Program<Dual>,
    pub at: Aligned,
    pub forward: Forward,
}

impl Chain<'_> {
    /// One pose in dual numbers: the joints and the dyads.
    pub(super) fn dual_pose(&self, theta: Dual) -> (Vec<Point2<Dual>>, Vec<DyadSolution<Dual>>) {
        let zero = Dual::from_re(0.0);
        let origin = Point2::new(zero, zero);
        let mut joints = vec![origin; self.linkage.joint_count()];
        let unsolved = DyadSolution {
            apex: origin,
            margin: zero,
            cos_apex: zero,
        };
        let mut dyads = vec![unsolved; self.linkage.dyad_apexes().len()];
        let (s, c) = theta.sin_cos();
        self.dual.pose(Vector2::new(c, s), &mut joints, &mut dyads);
        (joints, dyads)
    }

    /// Hip and knee flexion (deg) of the `f64` pose at crank angle `t`.
    fn flexion(&self, t: f64) -> (f64, f64) {
        let j = self.linkage.pose_at_angle(t).joints;
        let (a, f, m) = (j[self.at.hip], j[self.at.knee], j[self.at.ankle]);
        (
            hip_flexion_deg(a, f, self.forward),
            knee_flexion_deg(a, f, m, self.forward),
        )
    }

    /// The gradients of hip (`which` 0) or knee flexion at crank angle `t`.
    fn flexion_gradient(&self, which: usize, t: f64, n: usize) -> Vec<f64> {
        let (j, _) = self.dual_pose(Dual::from_re(t));
        let (a, f, m) = (j[self.at.hip], j[self.at.knee], j[self.at.ankle]);
        let (h, k) = flexion_deg(a, f, m, self.forward.sign());
        gradient(if which == 0 { &h } else { &k }, n)
    }
}

/// The turn's uniform samples, `n` of them.
fn turn_angles(n: usize) -> Vec<f64> {
    let h = TAU / n as f64;
    (0..n).map(|i| i as f64 * h).collect()
}

/// Every sampled local minimum of `f` over a uniform turn, each refined by Brent
/// ([`periodic_minima`], no window: each may bind after a step).
fn local_minima(n: usize, f: &dyn Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let angles = turn_angles(n);
    let v: Vec<f64> = angles.iter().map(|&t| f(t)).collect();
    let mut out = Vec::new();
    periodic_minima(
        &angles,
        |i| v[i],
        f,
        1e-9,
        f64::INFINITY,
        |i, found| {
            out.push(match found {
                Some(m) if m.value < v[i] => (m.x.rem_euclid(TAU), m.value),
                _ => (angles[i], v[i]),
            })
        },
    );
    out
}

/// More pairs of flexion extremes than this and only those with a global extreme become range
/// rows (see [`chain_rows`]); a leg's curve has one to three extremes of each kind.
const MAX_RANGE_PAIRS: usize = 64;

/// The constraint rows of a chain in `n` variables:
/// - each dyad's assembly margin at its local minima: at least the minimum, or for a dyad the
///   knee band bounds, at least zero (it must assemble, nothing more);
/// - each counted dyad's apex cosine at its local extremes (the transmission minimum);
/// - the hip and knee flexion extremes: the wearable bands and the ranges of motion against
///   `target_roms` (deg).
///
/// Only extremes within 15 mm or deg of their bound become rows.
pub(super) fn chain_rows(
    chain: &Chain,
    c: &Constraints,
    target_roms: (f64, f64),
    n: usize,
) -> Vec<Row> {
    let pose = |t: f64| chain.linkage.pose_at_angle(t).dyads;
    let at = |t: f64| chain.dual_pose(Dual::from_re(t));
    let mut rows = Vec::new();
    let near = 15.0; // only extremes within this many mm or deg of their bound are rows
    for k in 0..chain.linkage.dyad_apexes().len() {
        let knee_band = chain.at.is_knee_band(k);
        let least = if knee_band {
            0.0
        } else {
            c.min_assembly_margin_mm
        };
        for (t, m) in local_minima(TURN, &|t| pose(t)[k].margin) {
            if m - least < near {
                let (_, d) = at(t);
                rows.push(Row {
                    value: least - m,
                    grad: gradient(&-d[k].margin, n),
                });
            }
        }
        if knee_band {
            continue;
        }
        let cos_lim = c.min_transmission_deg.to_radians().cos();
        for sign in [1.0, -1.0] {
            for (t, neg) in local_minima(TURN, &|t| -sign * pose(t)[k].cos_apex) {
                let value = -neg;
                // transmission within `near` deg of its bound, expressed on the cosine
                if value > (c.min_transmission_deg + near).to_radians().cos() {
                    let (_, d) = at(t);
                    rows.push(Row {
                        value: value - cos_lim,
                        grad: gradient(&(d[k].cos_apex * sign), n),
                    });
                }
            }
        }
    }
    // Hip and knee extremes over the turn: every local extreme within 1 deg of the global one
    // can become it after a step, so each gives its rows.
    // (the fit's function for them, with a window of 1 deg)
    let angles = turn_angles(TURN);
    let extremes = |which: usize| -> [Vec<(f64, f64)>; 2] {
        let one = |t: f64| {
            let (h, kn) = chain.flexion(t);
            if which == 0 { h } else { kn }
        };
        let sampled: Vec<f64> = angles.iter().map(|&t| one(t)).collect();
        flexion_extremes(&angles, &sampled, one, 1e-9, 1.0)
    };
    let neg = |g: &[f64]| g.iter().map(|v| -v).collect::<Vec<_>>();
    for (which, band, rom_target) in [
        (0usize, c.hip_flexion_deg, target_roms.0),
        (1usize, c.knee_flexion_deg, target_roms.1),
    ] {
        let with_gradient = |(t, v): (f64, f64)| (t, v, chain.flexion_gradient(which, t, n));
        let [lows, highs] = extremes(which).map(|side| {
            side.into_iter()
                .map(with_gradient)
                .collect::<Vec<(f64, f64, Vec<f64>)>>()
        });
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
        // Every pair of a low and a high can become the range after a step; but a nearly flat
        // flexion curve has hundreds of extremes within the window, and all their pairs would
        // be tens of thousands of rows. Past a few dozen pairs, only the pairs with a global
        // extreme are kept: the range's first-order model where one end stays put.
        let global = |side: &[(f64, f64, Vec<f64>)], low: bool| -> usize {
            (0..side.len())
                .reduce(|a, b| {
                    let better = if low {
                        side[b].1 < side[a].1
                    } else {
                        side[b].1 > side[a].1
                    };
                    if better { b } else { a }
                })
                .unwrap_or(0)
        };
        let (gl_at, gh_at) = (global(&lows, true), global(&highs, false));
        let all_pairs = lows.len() * highs.len() <= MAX_RANGE_PAIRS;
        for (il, (_, vl, gl)) in lows.iter().enumerate() {
            for (ih, (_, vh, gh)) in highs.iter().enumerate() {
                if !all_pairs && il != gl_at && ih != gh_at {
                    continue;
                }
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
    // A row that is not finite (a singular pose) would poison the QP: its value is dropped
    // here, its gradient once every pass has given its columns.
    rows.retain(|r| r.value.is_finite());
    rows
}

/// Residuals of the ankle against the target at the samples, and their Jacobian in `n`
/// variables (rows: x then y of each sample). The crank runs `direction` (+1 or -1) against
/// gait phase from the phase offset at `x_phase` rad, which is variable `phase` of this pass
/// (none when the pass does not carry it).
pub(super) fn chain_residuals(
    chain: &Chain,
    target: &Target,
    phase: Option<usize>,
    x_phase: f64,
    direction: f64,
    n: usize,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let psi = match phase {
        Some(p) => Dual::from_re(x_phase).derivative(p),
        None => Dual::from_re(x_phase),
    };
    let fwd = chain.forward.sign();
    let (mut r, mut jac) = (Vec::new(), Vec::new());
    for (p, a) in target.timing.iter().zip(&target.ankle) {
        let m = chain.dual_pose(psi + direction * TAU * p).0[chain.at.ankle];
        let ex = m.x * fwd - a.x;
        let ey = m.y - a.y;
        r.push(ex.re);
        jac.push(gradient(&ex, n));
        r.push(ey.re);
        jac.push(gradient(&ey, n));
    }
    (r, jac)
}

/// One patient's local model: residuals, their Jacobian and the constraint rows, in its local
/// variables `x` -- the problem's free dimensions (in order), its phase offset, then one setting
/// per adjustment (offsets from the centres, mm), each moving its dimensions linearly.
/// `mechanism` is the patient's design at `x` (modules and settings applied). The crank runs
/// `direction` against gait phase. An empty model where the design does not build.
#[allow(clippy::too_many_arguments)]
pub(super) fn patient_linearisation(
    problem: &Problem,
    mechanism: &Mechanism,
    adjustments: &[Adjustment],
    target: &Target,
    constraints: &Constraints,
    at: Aligned,
    x: &[f64],
    direction: f64,
) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
    let Ok(linkage) = mechanism.linkage() else {
        return (Vec::new(), Vec::new(), Vec::new());
    };
    let n = x.len();
    let nfree = problem.free_bounds().len();
    let roms = (target.hip_rom_deg(), target.knee_rom_deg());
    let (mut r, mut jac, mut rows) = (Vec::new(), Vec::<Vec<f64>>::new(), Vec::<Row>::new());
    // one pass per NV variables: the same f64 chain, the duals seeded for that pass's columns
    for first in (0..n.max(1)).step_by(NV) {
        let width = NV.min(n - first);
        let seed = |var: usize, v: Dual| -> Dual {
            if (first..first + width).contains(&var) {
                v + Dual::from_re(0.0).derivative(var - first)
            } else {
                v
            }
        };
        let mut k = 0;
        let mut values: Vec<Dual> = Vec::with_capacity(mechanism.values.len());
        for (v, d) in mechanism.values.iter().zip(&problem.dimensions) {
            let base = Dual::from_re(*v);
            values.push(match d {
                Dimension::Free { .. } => {
                    k += 1;
                    seed(k - 1, base)
                }
                Dimension::Fixed(_) => base,
            });
        }
        for (j, a) in adjustments.iter().enumerate() {
            let var = nfree + 1 + j;
            if (first..first + width).contains(&var) {
                let s = Dual::from_re(0.0).derivative(var - first);
                for &(i, per) in &a.moves {
                    values[i] += s * per;
                }
            }
        }
        let chain = Chain {
            linkage: &linkage,
            dual: Program::compile(&problem.topology.steps(&values, &mechanism.modes)),
            at,
            forward: mechanism.forward,
        };
        let phase = (first..first + width)
            .contains(&nfree)
            .then(|| nfree - first);
        let (rp, jp) = chain_residuals(&chain, target, phase, x[nfree], direction, width);
        let rows_p = chain_rows(&chain, constraints, roms, width);
        if first == 0 {
            r = rp;
            jac = jp;
            rows = rows_p;
        } else if jp.len() == jac.len() && rows_p.len() == rows.len() {
            for (row, more) in jac.iter_mut().zip(jp) {
                row.extend(more);
            }
            for (row, more) in rows.iter_mut().zip(rows_p) {
                row.grad.extend(more.grad);
            }
        } else {
            // the passes saw different active angles: no model rather than a wrong one
            return (Vec::new(), Vec::new(), Vec::new());
        }
    }
    rows.retain(|row| row.grad.iter().all(|g| g.is_finite()));
    (r, jac, rows)
}

/// A point goal's local model at `x` (the free dimensions, then the target's timing tail):
/// the traced point's residuals against each target point and their Jacobian, and the rows of
/// its constraints -- each dyad's assembly margin at each point, and with a crank that must
/// turn, at its local minima over the turn; Grashof's condition and the crank shortest, at the
/// current order of the lengths; the free timing's increments within a turn. The crank angles
/// come from the tail by the target's own rule ([`PointTarget`]), so that their derivatives
/// do too. An empty model where the design does not build.
pub(super) fn point_linearisation(
    problem: &Problem,
    mechanism: &Mechanism,
    target: &PointTarget,
    x: &[f64],
) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
    let Ok(linkage) = mechanism.linkage() else {
        return (Vec::new(), Vec::new(), Vec::new());
    };
    let n = x.len();
    let nfree = problem.free_bounds().len();
    let trace = problem.topology.trace;
    let n_dyads = linkage.dyad_apexes().len();
    // the turn's local minima of each dyad's margin, found once in f64
    let turn_minima: Vec<(usize, f64)> = if target.checks_turn() {
        (0..n_dyads)
            .flat_map(|d| {
                local_minima(TURN, &|t| linkage.pose_at_angle(t).dyads[d].margin)
                    .into_iter()
                    .map(move |(t, _)| (d, t))
            })
            .collect()
    } else {
        Vec::new()
    };
    // the free dimensions' positions among the values, for the length rows
    let free_dims: Vec<usize> = (problem.dimensions.iter().enumerate())
        .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
        .map(|(i, _)| i)
        .collect();
    let (grashof, shortest) = target.length_checks(&mechanism.values);
    let (mut r, mut jac, mut rows) = (Vec::new(), Vec::<Vec<f64>>::new(), Vec::<Row>::new());
    for first in (0..n.max(1)).step_by(NV) {
        let width = NV.min(n - first);
        let seed = |var: usize, v: f64| -> Dual {
            let base = Dual::from_re(v);
            if (first..first + width).contains(&var) {
                base + Dual::from_re(0.0).derivative(var - first)
            } else {
                base
            }
        };
        let mut values: Vec<Dual> = mechanism.values.iter().map(|v| Dual::from_re(*v)).collect();
        for (k, &i) in free_dims.iter().enumerate() {
            values[i] = seed(k, mechanism.values[i]);
        }
        let tail: Vec<Dual> = (nfree..n).map(|j| seed(j, x[j])).collect();
        let chain = Chain {
            linkage: &linkage,
            dual: Program::compile(&problem.topology.steps(&values, &mechanism.modes)),
            // a point goal has no wearer: only the dual pose is used
            at: Aligned {
                hip: trace,
                knee: trace,
                ankle: trace,
                knee_band: 0,
            },
            forward: mechanism.forward,
        };
        let (mut rp, mut jp, mut rows_p) = (Vec::new(), Vec::new(), Vec::new());
        let push_row = |c: Dual, rows_p: &mut Vec<Row>| {
            rows_p.push(Row {
                value: c.re,
                grad: gradient(&c, width),
            })
        };
        target.each_angle(&tail, Dual::from_re(0.0), |i, theta| {
            let (j, d) = chain.dual_pose(theta);
            let e = j[trace] - target.points()[i].map(Dual::from_re);
            for c in [e.x, e.y] {
                rp.push(c.re);
                jp.push(gradient(&c, width));
            }
            for m in &d[..n_dyads] {
                push_row(-m.margin, &mut rows_p);
            }
        });
        for &(d, t) in &turn_minima {
            let (_, dy) = chain.dual_pose(Dual::from_re(t));
            push_row(-dy[d].margin, &mut rows_p);
        }
        if let Some([s, l, p, q]) = grashof {
            push_row(values[s] + values[l] - values[p] - values[q], &mut rows_p);
        }
        if let Some((crank, others)) = shortest {
            for o in others {
                push_row(values[crank] - values[o], &mut rows_p);
            }
        }
        if matches!(target.timing(), PointTiming::Free { .. }) {
            let sum = tail.iter().skip(1).fold(Dual::from_re(-TAU), |a, d| a + *d);
            push_row(sum, &mut rows_p);
        }
        if first == 0 {
            (r, jac, rows) = (rp, jp, rows_p);
        } else {
            for (row, more) in jac.iter_mut().zip(jp) {
                row.extend(more);
            }
            for (row, more) in rows.iter_mut().zip(rows_p) {
                row.grad.extend(more.grad);
            }
        }
    }
    // a singular pose would poison the QP
    rows.retain(|row| row.value.is_finite() && row.grad.iter().all(|g| g.is_finite()));
    if r.iter().chain(jac.iter().flatten()).any(|v| !v.is_finite()) {
        return (Vec::new(), Vec::new(), Vec::new());
    }
    (r, jac, rows)
}
