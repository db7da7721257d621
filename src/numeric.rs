//! One-dimensional minimisation, shared by the full-turn checks and the phase search: argmin's
//! Brent solver (golden section with parabolic steps) behind a plain closure.

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::brent::BrentOpt;
use std::cell::{Cell, RefCell};

/// The minimum of a function on an interval.
///
/// ```
/// use exosynth::numeric::minimise_on;
/// let m = minimise_on(0.0, 3.0, |x| (x - 1.25) * (x - 1.25) + 2.0);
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

/// Minimises `f` on `[a, b]` with Brent's method to about 1e-9 in `x`, and returns the best
/// point seen (the interval's ends are not evaluated). A function that is unimodal on the
/// interval yields its minimum; otherwise a local one.
///
/// ```
/// use exosynth::numeric::minimise_on;
/// let m = minimise_on(2.0, 4.5, f64::cos); // cos has its minimum at pi
/// assert!((m.x - std::f64::consts::PI).abs() < 1e-7);
/// assert!(m.evaluations < 20);
/// ```
pub fn minimise_on(a: f64, b: f64, f: impl FnMut(f64) -> f64) -> Minimum {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let cell = RefCell::new(f);
    let evaluations = Cell::new(0);
    let cost = Closure {
        f: &cell,
        evaluations: &evaluations,
    };
    let solver = BrentOpt::new(lo, hi).set_tolerance(1.5e-8, 1e-9);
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
