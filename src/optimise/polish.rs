//! Nelder-Mead on a design's full score, the last step of a search: one design's and a
//! family's alike.

use super::cost::Cost;
use crate::Error;
use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;

/// A cost over the leading part of a searched vector, the rest held (a family's phase
/// offsets, whose directions its full score makes flat).
pub(super) struct Held<'a> {
    /// The cost of the whole vector.
    pub(super) cost: Cost<'a>,
    /// The held part, after the searched one.
    pub(super) tail: Vec<f64>,
}

impl CostFunction for Held<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        if self.tail.is_empty() {
            return self.cost.cost(x);
        }
        let whole: Vec<f64> = x.iter().chain(&self.tail).copied().collect();
        self.cost.cost(&whole)
    }
}

/// Nelder-Mead from `x` on `cost`, its first simplex 5 % of each span around `x`; returns the
/// best vertex, clamped into the bounds, with the held part after it.
pub(super) fn polish(
    cost: Held,
    x: &[f64],
    bounds: &[(f64, f64)],
    iterations: u64,
) -> Result<Vec<f64>, Error> {
    let tail = cost.tail.clone();
    let mut simplex = vec![x.to_vec()];
    for (i, (lo, hi)) in bounds.iter().enumerate() {
        let mut v = x.to_vec();
        let step = 0.05 * (hi - lo);
        // step inwards so that the vertex stays in the box
        v[i] = if v[i] + step <= *hi {
            v[i] + step
        } else {
            v[i] - step
        };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-14)
        .map_err(|e| Error::Solver(e.to_string()))?;
    let res = Executor::new(cost, solver)
        .configure(|s| s.max_iters(iterations))
        .timer(false)
        .run()
        .map_err(|e| Error::Solver(e.to_string()))?;
    let best = res.state().best_param.clone().unwrap_or_else(|| x.to_vec());
    Ok(best
        .iter()
        .zip(bounds)
        .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
        .chain(tail)
        .collect())
}
