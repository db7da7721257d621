//! One-dimensional minimisation, shared by the full-turn checks and the phase search: argmin's
//! Brent solver (golden section with parabolic steps) behind a plain closure.

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::brent::BrentOpt;
use std::cell::{Cell, RefCell};
use std::f64::consts::TAU;

/// The minimum of a function on an interval.
///
/// ```
/// use exosynth::numeric::minimise_on;
/// let m = minimise_on(0.0, 3.0, 1e-9, |x| (x - 1.25) * (x - 1.25) + 2.0);
/// assert!((m.x - 1.25).abs() < 1e-6 && (m.value - 2.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    /// Where it is.
    pub x: f64,
    /// Its value.
    pub value: f64,
    /// How many times the function was evaluated.
    pub evaluations: u64,
}

/// The closure as an argmin cost function, counting its evaluations (argmin's own counting
/// keeps a map of strings, which an inner loop should not pay for).
struct Closure<'a, F> {
    f: &'a RefCell<F>,
    evaluations: &'a Cell<u64>,
}

impl<F: FnMut(f64) -> f64> CostFunction for Closure<'_, F> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, x: &f64) -> Result<f64, ArgminError> {
        self.evaluations.set(self.evaluations.get() + 1);
        Ok((self.f.borrow_mut())(*x))
    }
}

/// Minimises `f` on `[a, b]` with Brent's method until the bracket is about `tol` wide (plus
/// 1.5e-8 of |x|), and returns the best point seen (the interval's ends are not evaluated).
/// A function that is unimodal on the interval yields its minimum; otherwise a local one.
/// Near a smooth minimum the value's error is of order `tol^2`, so a loose `tol` is cheap and
/// still exact in the value.
///
/// ```
/// use exosynth::numeric::minimise_on;
/// let m = minimise_on(2.0, 4.5, 1e-9, f64::cos); // cos has its minimum at pi
/// assert!((m.x - std::f64::consts::PI).abs() < 1e-7);
/// assert!(m.evaluations < 20);
/// ```
pub fn minimise_on(a: f64, b: f64, tol: f64, f: impl FnMut(f64) -> f64) -> Minimum {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let cell = RefCell::new(f);
    let evaluations = Cell::new(0);
    let cost = Closure {
        f: &cell,
        evaluations: &evaluations,
    };
    let solver = BrentOpt::new(lo, hi).set_tolerance(1.5e-8, tol);
    let run = Executor::new(cost, solver)
        .configure(|s| s.max_iters(200))
        .timer(false)
        .run();
    match run {
        Ok(res) => {
            let state = res.state();
            Minimum {
                x: state.best_param.unwrap_or(0.5 * (lo + hi)),
                value: state.get_best_cost(),
                evaluations: evaluations.get(),
            }
        }
        // The closure cannot fail, so neither can the solver; keep a value all the same.
        Err(_) => {
            let x = 0.5 * (lo + hi);
            Minimum {
                x,
                value: (cell.borrow_mut())(x),
                evaluations: 1,
            }
        }
    }
}

/// The minimum over a turn of a quantity sampled at `angles` (sorted, spanning less than a
/// turn, periodic), refined between samples. `sampled(i)` gives the value at sample `i` with a
/// tag (which dyad, say); `eval(theta)` evaluates both anywhere. Returns the angle (in
/// [0, 2 pi) where it was refined) and the value with its tag.
///
/// A sampled local minimum is refined (Brent on the bracket of its two neighbours) when it
/// lies within twice its larger neighbouring step of the lowest sample: a smooth function
/// cannot dip further than that between samples.
///
/// ```
/// use exosynth::numeric::periodic_minimum;
/// use std::f64::consts::TAU;
/// // cos(3 t) has minima of -1 at t = pi/3, pi, 5 pi/3; none is on this grid of 8 angles.
/// let angles: Vec<f64> = (0..8).map(|i| TAU * i as f64 / 8.0 + 0.1).collect();
/// let f = |t: f64| ((3.0 * t).cos(), 0usize);
/// let (_, (value, _)) = periodic_minimum(&angles, |i| f(angles[i]), f);
/// assert!((value + 1.0).abs() < 1e-12);
/// ```
pub fn periodic_minimum(
    angles: &[f64],
    sampled: impl Fn(usize) -> (f64, usize),
    mut eval: impl FnMut(f64) -> (f64, usize),
) -> (f64, (f64, usize)) {
    let n = angles.len();
    let mut best = (angles[0], sampled(0));
    for (i, &angle) in angles.iter().enumerate().skip(1) {
        let v = sampled(i);
        if v.0 < best.1.0 {
            best = (angle, v);
        }
    }
    if n < 3 {
        return best;
    }
    let level = best.1.0;
    for i in 0..n {
        let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
        let (vp, vi, vn) = (sampled(prev), sampled(i), sampled(next));
        if vi.0 > vp.0 || vi.0 > vn.0 {
            continue;
        }
        let step = (vp.0 - vi.0).max(vn.0 - vi.0);
        if vi.0 - level > 2.0 * step {
            continue;
        }
        // Unwrap the bracket across the seam of the turn.
        let mut lo = angles[prev];
        let mut hi = angles[next];
        if lo > angles[i] {
            lo -= TAU;
        }
        if hi < angles[i] {
            hi += TAU;
        }
        // 1e-7 rad: the refined minimum's value is then within ~1e-12 of the true one.
        let found = minimise_on(lo, hi, 1e-7, |t| eval(t).0);
        if found.value < best.1.0 {
            best = (found.x.rem_euclid(TAU), eval(found.x));
        }
    }
    best
}
