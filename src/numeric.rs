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

/// Every sampled local minimum of a quantity over a turn that could lie within `window` of the
/// lowest, refined: the one place where exosynth looks for extremes over the crank turn (the
/// full-turn checks, the flexion extremes of the fit, and the SQP's constraint rows). The
/// quantity is sampled at `angles` (sorted, spanning less than a turn, periodic): `sampled(i)`
/// is its value at sample `i` and `eval(theta)` anywhere.
///
/// A sample no higher than its two neighbours is refined (Brent to `tol` rad on the bracket of
/// its neighbours) when it lies within `window` plus twice its larger neighbouring step of the
/// lowest sample: a smooth function cannot dip further than that between samples. `visit(i,
/// found)` gets each one's sample, with its refinement where that is lower than the sample
/// (or the sample is not a number).
///
/// ```
/// use exosynth::numeric::periodic_minima;
/// use std::f64::consts::TAU;
/// // cos(3 t) + 0.1 cos(t): three minima, the lowest at pi
/// let angles: Vec<f64> = (0..120).map(|i| TAU * i as f64 / 120.0 + 0.01).collect();
/// let f = |t: f64| (3.0 * t).cos() + 0.1 * t.cos();
/// let mut lows = Vec::new();
/// periodic_minima(&angles, |i| f(angles[i]), f, 1e-9, f64::INFINITY, |i, m| {
///     lows.push(m.map_or(f(angles[i]), |m| m.value))
/// });
/// assert_eq!(lows.len(), 3);
/// let mut near = 0;
/// periodic_minima(&angles, |i| f(angles[i]), f, 1e-9, 0.0, |_, _| near += 1);
/// assert_eq!(near, 1); // the others are 0.15 higher: more than twice a step away
/// ```
pub fn periodic_minima(
    angles: &[f64],
    sampled: impl Fn(usize) -> f64,
    mut eval: impl FnMut(f64) -> f64,
    tol: f64,
    window: f64,
    mut visit: impl FnMut(usize, Option<Minimum>),
) {
    let n = angles.len();
    if n < 3 {
        return;
    }
    let level = (0..n).map(&sampled).fold(f64::INFINITY, f64::min);
    for i in 0..n {
        let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
        let (vp, vi, vn) = (sampled(prev), sampled(i), sampled(next));
        if vi > vp || vi > vn {
            continue;
        }
        let step = (vp - vi).max(vn - vi);
        if vi - level > window + 2.0 * step {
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
        let found = minimise_on(lo, hi, tol, &mut eval);
        // a sample that is not a number is never the lower one
        visit(i, (found.value < vi || vi.is_nan()).then_some(found));
    }
}

/// The minimum over a turn of a quantity sampled at `angles` (sorted, spanning less than a
/// turn, periodic), refined between samples ([`periodic_minima`], to 1e-7 rad: the refined
/// minimum's value is then within ~1e-12 of the true one). `sampled(i)` gives the value at
/// sample `i` with a tag (which dyad, say); `eval(theta)` evaluates both anywhere. Returns the
/// angle (in [0, 2 pi) where it was refined) and the value with its tag.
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
pub fn periodic_minimum<T: Copy>(
    angles: &[f64],
    sampled: impl Fn(usize) -> (f64, T),
    mut eval: impl FnMut(f64) -> (f64, T),
) -> (f64, (f64, T)) {
    let n = angles.len();
    let mut best = (angles[0], sampled(0));
    for (i, &angle) in angles.iter().enumerate().skip(1) {
        let v = sampled(i);
        if v.0 < best.1.0 {
            best = (angle, v);
        }
    }
    // the lowest refinement below the lowest sample, by where Brent found it
    let mut refined: Option<Minimum> = None;
    periodic_minima(
        angles,
        |i| sampled(i).0,
        |t| eval(t).0,
        1e-7,
        0.0,
        |_, found| {
            if let Some(m) = found
                && m.value < refined.map_or(best.1.0, |r| r.value)
            {
                refined = Some(m);
            }
        },
    );
    if n >= 3
        && let Some(m) = refined
    {
        best = (m.x.rem_euclid(TAU), eval(m.x));
    }
    best
}
