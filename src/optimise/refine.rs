//! The SQP refinement of a leg design, or of a point design, of any topology ([`super::sqp`], [`super::linearise`]).
//! The variables are the problem's free dimensions, then one phase offset per patient (rad);
//! each patient's model comes from [`patient_linearisation`] in its own variables and is
//! scattered into the shared vector, and a step is kept only when the full score of
//! [`super::mechanism`] (metrics, constraints and any force limits) improves.

use super::cost::Cost;
use super::linearise::{Row, patient_linearisation, point_linearisation};
use super::sqp::{Model, Sqp, sqp};
use crate::fit::{Constraints, PointTarget, Rank};
use crate::gait::Target;
use crate::linkage::Aligned;

/// A leg goal's design space as a refinement's [`Model`]: the full score of one start (its
/// modes and, timed as its full metrics found, its crank direction) gives the designs and
/// ranks them. A family's patients (`targets`, in order) share the dimensions and each has
/// its phase offset: their residuals and constraint rows are stacked, and a step is kept only
/// when the family's rank improves.
pub(super) struct DesignModel<'a> {
    pub cost: &'a Cost<'a>,
    pub targets: Vec<&'a Target>,
    pub constraints: Constraints,
    pub at: Aligned,
}

impl Model for DesignModel<'_> {
    fn linearise(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
        let n = x.len();
        let nfree = n - self.targets.len();
        let direction = f64::from(self.cost.direction());
        let problem = self.cost.problem();
        let (mut r, mut jac, mut rows) = (Vec::new(), Vec::new(), Vec::new());
        // each patient's local columns are the shared dimensions and its own phase offset
        let scatter = |local: Vec<f64>, k: usize| -> Vec<f64> {
            let mut g = vec![0.0; n];
            g[..nfree].copy_from_slice(&local[..nfree]);
            g[nfree + k] = local[nfree];
            g
        };
        for (k, t) in self.targets.iter().enumerate() {
            let mechanism = self.cost.design_for(x, k);
            let mut local = x[..nfree].to_vec();
            local.push(x[nfree + k]);
            let (rk, jk, rows_k) = patient_linearisation(
                problem,
                &mechanism,
                &[],
                t,
                &self.constraints,
                self.at,
                &local,
                direction,
            );
            if rk.is_empty() {
                return (Vec::new(), Vec::new(), Vec::new());
            }
            r.extend(rk);
            jac.extend(jk.into_iter().map(|row| scatter(row, k)));
            rows.extend(rows_k.into_iter().map(|row| Row {
                value: row.value,
                grad: scatter(row.grad, k),
            }));
            rows.extend(self.limit_rows(x, k, nfree));
        }
        (r, jac, rows)
    }

    fn rank(&self, x: &[f64]) -> Rank {
        self.cost.rank(x)
    }
}

/// How near its bound (a share of the limit) a sampled limit figure is taken into the QP.
const LIMIT_ACTIVE: f64 = 0.15;

impl DesignModel<'_> {
    /// Patient `k`'s force and walking limits as linearised rows over the free dimensions:
    /// every crank sample whose shaft torque is within [`LIMIT_ACTIVE`] of the limit, and the
    /// hip excursion, each with its gradient by central differences (the figures come from
    /// the second-order duals of the crank angle, not of the dimensions). Empty without
    /// limits, or where a neighbour does not build.
    fn limit_rows(&self, x: &[f64], k: usize, nfree: usize) -> Vec<Row> {
        let problem = self.cost.problem();
        let limits = &problem.limits;
        if limits.is_empty() {
            return Vec::new();
        }
        let samples = problem.settings.force_samples;
        let spans = problem.free_bounds();
        let values = |y: &[f64]| -> Option<Vec<f64>> {
            let m = self.cost.design_for(y, k);
            let linkage = m.linkage().ok()?;
            let drive = crate::dynamics::Drive {
                forward: m.forward,
                omega_rad_s: m.omega_rad_s,
                direction: self.cost.direction(),
            };
            // a dead point's figures are not finite: no row from them
            crate::dynamics::limit_values(
                &linkage,
                self.at,
                drive,
                &problem.dynamics,
                limits,
                samples,
            )
            .filter(|c| c.iter().all(|v| v.is_finite()))
        };
        let Some(base) = values(x) else {
            return Vec::new();
        };
        // each figure's bound, to judge nearness: the torque's per sample, the hip's last
        let bound = |i: usize| -> f64 {
            match (
                limits.max_peak_torque_nm,
                limits.max_hip_vertical_excursion_mm,
            ) {
                (Some(t), _) if i < samples => t,
                (_, Some(h)) => h,
                (Some(t), None) => t,
                (None, None) => 1.0,
            }
        };
        let active: Vec<usize> = (0..base.len())
            .filter(|&i| base[i] > -LIMIT_ACTIVE * bound(i))
            .collect();
        if active.is_empty() {
            return Vec::new();
        }
        let n = x.len();
        let mut grads = vec![vec![0.0; n]; active.len()];
        for j in 0..nfree {
            let h = 1e-6 * (spans[j].1 - spans[j].0).max(1.0);
            let mut y = x.to_vec();
            y[j] = x[j] + h;
            let Some(up) = values(&y) else {
                return Vec::new();
            };
            y[j] = x[j] - h;
            let Some(down) = values(&y) else {
                return Vec::new();
            };
            if up.len() != base.len() || down.len() != base.len() {
                return Vec::new();
            }
            for (g, &i) in grads.iter_mut().zip(&active) {
                g[j] = (up[i] - down[i]) / (2.0 * h);
            }
        }
        active
            .iter()
            .zip(grads)
            .map(|(&i, grad)| Row {
                value: base[i],
                grad,
            })
            .collect()
    }
}

/// Refines `x0` (free dimensions, then a phase offset per patient) by at most
/// `max_iterations` QPs.
pub(super) fn refine_design(model: &DesignModel, x0: &[f64], max_iterations: usize) -> Sqp {
    let mut bounds = model.cost.problem().free_bounds();
    let phase = (f64::NEG_INFINITY, f64::INFINITY);
    bounds.extend(std::iter::repeat_n(phase, model.targets.len()));
    sqp(model, x0, &bounds, max_iterations)
}

/// A point goal's design space as a refinement's [`Model`]: the free dimensions, then the
/// target's timing tail; the full score of one start ranks the designs.
pub(super) struct PointModel<'a> {
    pub cost: &'a Cost<'a>,
    pub target: &'a PointTarget,
}

impl Model for PointModel<'_> {
    fn linearise(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
        let mechanism = self.cost.design_for(x, 0);
        point_linearisation(self.cost.problem(), &mechanism, self.target, x)
    }

    fn rank(&self, x: &[f64]) -> Rank {
        self.cost.rank(x)
    }
}

/// Refines a point design `x0` by at most `max_iterations` QPs. The first point's angle
/// wraps round the turn (no bounds); a free timing's increments keep theirs.
pub(super) fn refine_points(model: &PointModel, x0: &[f64], max_iterations: usize) -> Sqp {
    let mut bounds = model.cost.problem().free_bounds();
    let (mut tail, periodic) = model.target.timing().bounds(model.target.len());
    for i in periodic {
        tail[i] = (f64::NEG_INFINITY, f64::INFINITY);
    }
    bounds.extend(tail);
    sqp(model, x0, &bounds, max_iterations)
}
