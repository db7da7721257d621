//! The periodic cubic spline: gait curves are periodic, so resampling must be smooth through
//! the seam between 100 % and 0 %, never linear across it.

/// A periodic cubic interpolating spline of period 1 through `(x_i, y_i)`.
///
/// Value, slope and curvature are continuous everywhere, the seam included.
///
/// ```
/// use exosynth::gait::PeriodicSpline;
/// let x: Vec<f64> = (0..8).map(|i| i as f64 / 8.0).collect();
/// let y: Vec<f64> = x.iter().map(|t| (std::f64::consts::TAU * t).sin()).collect();
/// let s = PeriodicSpline::new(&x, &y).unwrap();
/// assert!((s.eval(0.375) - y[3]).abs() < 1e-12);      // interpolates
/// assert!((s.eval(1.375) - y[3]).abs() < 1e-12);      // periodic
/// assert!((s.eval(0.3) - (std::f64::consts::TAU * 0.3).sin()).abs() < 2e-3);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl PeriodicSpline {
    /// Builds the spline. Needs at least 3 knots, strictly increasing within [0, 1), and
    /// finite values; otherwise `None`.
    ///
    /// ```
    /// use exosynth::gait::PeriodicSpline;
    /// assert!(PeriodicSpline::new(&[0.0, 0.5], &[1.0, 2.0]).is_none());
    /// assert!(PeriodicSpline::new(&[0.0, 0.5, 0.4], &[1.0, 2.0, 3.0]).is_none());
    /// ```
    pub fn new(x: &[f64], y: &[f64]) -> Option<Self> {
        let n = x.len();
        let ordered = x.windows(2).all(|w| w[0] < w[1]);
        let in_period = x.first().is_some_and(|&a| a >= 0.0) && x.last().is_some_and(|&b| b < 1.0);
        if n < 3 || y.len() != n || !ordered || !in_period || !y.iter().all(|v| v.is_finite()) {
            return None;
        }
        let h: Vec<f64> = (0..n)
            .map(|i| {
                if i + 1 < n {
                    x[i + 1] - x[i]
                } else {
                    x[0] + 1.0 - x[n - 1]
                }
            })
            .collect();
        // Cyclic tridiagonal system: h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = r[i].
        let prev = |i: usize| (i + n - 1) % n;
        let next = |i: usize| (i + 1) % n;
        let sub: Vec<f64> = (0..n).map(|i| h[prev(i)]).collect();
        let diag: Vec<f64> = (0..n).map(|i| 2.0 * (h[prev(i)] + h[i])).collect();
        let sup: Vec<f64> = h.clone();
        let rhs: Vec<f64> = (0..n)
            .map(|i| 6.0 * ((y[next(i)] - y[i]) / h[i] - (y[i] - y[prev(i)]) / h[prev(i)]))
            .collect();
        let m = solve_cyclic_tridiagonal(&sub, &diag, &sup, &rhs)?;
        Some(PeriodicSpline {
            x: x.to_vec(),
            y: y.to_vec(),
            m,
        })
    }

    /// The spline at `t` (any real; taken modulo 1).
    ///
    /// ```
    /// use exosynth::gait::PeriodicSpline;
    /// let s = PeriodicSpline::new(&[0.0, 0.25, 0.5, 0.75], &[0.0, 1.0, 0.0, -1.0]).unwrap();
    /// assert!((s.eval(-0.75) - 1.0).abs() < 1e-12);
    /// ```
    pub fn eval(&self, t: f64) -> f64 {
        let n = self.x.len();
        let t = t.rem_euclid(1.0);
        // interval i runs from x[i] to x[i+1] (or to x[0] + 1 for the last)
        let i = match self.x.partition_point(|&xi| xi <= t) {
            0 => n - 1,
            k => k - 1,
        };
        let (x0, x1) = if i + 1 < n {
            (self.x[i], self.x[i + 1])
        } else {
            (self.x[n - 1], self.x[0] + 1.0)
        };
        // t before x[0] belongs to the wrapped last interval
        let t = if t < x0 { t + 1.0 } else { t };
        let j = (i + 1) % n;
        let h = x1 - x0;
        let (a, b) = ((x1 - t) / h, (t - x0) / h);
        a * self.y[i]
            + b * self.y[j]
            + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[j]) * h * h / 6.0
    }

    /// The spline at many points.
    ///
    /// ```
    /// use exosynth::gait::PeriodicSpline;
    /// let s = PeriodicSpline::new(&[0.0, 0.25, 0.5, 0.75], &[0.0, 1.0, 0.0, -1.0]).unwrap();
    /// assert_eq!(s.resample(&[0.0, 0.25]), vec![0.0, 1.0]);
    /// ```
    pub fn resample(&self, at: &[f64]) -> Vec<f64> {
        at.iter().map(|&t| self.eval(t)).collect()
    }
}

/// Solves a cyclic tridiagonal system by the Sherman-Morrison correction of the Thomas
/// algorithm. `sub[i]` multiplies x[i-1] (x[n-1] for i = 0), `sup[i]` multiplies x[i+1]
/// (x[0] for i = n-1).
fn solve_cyclic_tridiagonal(
    sub: &[f64],
    diag: &[f64],
    sup: &[f64],
    rhs: &[f64],
) -> Option<Vec<f64>> {
    let n = diag.len();
    let alpha = sup[n - 1]; // corner: row n-1, column 0
    let beta = sub[0]; // corner: row 0, column n-1
    let gamma = -diag[0];
    let mut d = diag.to_vec();
    d[0] -= gamma;
    d[n - 1] -= alpha * beta / gamma;
    let x = thomas(sub, &d, sup, rhs)?;
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = alpha;
    let z = thomas(sub, &d, sup, &u)?;
    let fact = (x[0] + beta * x[n - 1] / gamma) / (1.0 + z[0] + beta * z[n - 1] / gamma);
    let out: Vec<f64> = x.iter().zip(&z).map(|(xi, zi)| xi - fact * zi).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// The Thomas algorithm for a plain tridiagonal system (corners ignored).
fn thomas(sub: &[f64], diag: &[f64], sup: &[f64], rhs: &[f64]) -> Option<Vec<f64>> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut denom = diag[0];
    if denom == 0.0 {
        return None;
    }
    c[0] = sup[0] / denom;
    d[0] = rhs[0] / denom;
    for i in 1..n {
        denom = diag[i] - sub[i] * c[i - 1];
        if denom == 0.0 {
            return None;
        }
        c[i] = sup[i] / denom;
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / denom;
    }
    for i in (0..n - 1).rev() {
        d[i] -= c[i] * d[i + 1];
    }
    Some(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn cyclic_solver_matches_a_dense_solve() {
        let n = 7;
        let sub: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
        let sup: Vec<f64> = (0..n).map(|i| 0.5 - 0.05 * i as f64).collect();
        let diag: Vec<f64> = (0..n).map(|i| 3.0 + 0.2 * i as f64).collect();
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let x = solve_cyclic_tridiagonal(&sub, &diag, &sup, &rhs).unwrap();
        let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            a[(i, i)] = diag[i];
            a[(i, (i + n - 1) % n)] = sub[i];
            a[(i, (i + 1) % n)] = sup[i];
        }
        let dense = a.lu().solve(&nalgebra::DVector::from_vec(rhs)).unwrap();
        for i in 0..n {
            assert!((x[i] - dense[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn smooth_through_the_seam() {
        // Non-uniform knots; slope and value match on both sides of the seam at 0 = 1.
        let x = [0.0, 0.1, 0.3, 0.45, 0.7, 0.9];
        let y: Vec<f64> = x
            .iter()
            .map(|t| (TAU * t).cos() + 0.2 * (2.0 * TAU * t).sin())
            .collect();
        let s = PeriodicSpline::new(&x, &y).unwrap();
        let e = 1e-6;
        let slope_before = (s.eval(1.0 - e) - s.eval(1.0 - 2.0 * e)) / e;
        let slope_after = (s.eval(2.0 * e) - s.eval(e)) / e;
        assert!((s.eval(1.0 - 1e-12) - s.eval(0.0)).abs() < 1e-9);
        assert!((slope_before - slope_after).abs() < 1e-3);
        // A linear interpolation through the seam would have slope (y0 - y5) / 0.1 there.
        let linear = (y[0] - y[5]) / 0.1;
        assert!((slope_after - linear).abs() > 0.5);
    }

    #[test]
    fn cubic_error_shrinks_with_the_fourth_power_of_spacing() {
        let f = |t: f64| (TAU * t).sin() + 0.5 * (3.0 * TAU * t).cos();
        let err = |n: usize| {
            let x: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
            let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
            let s = PeriodicSpline::new(&x, &y).unwrap();
            (0..1000)
                .map(|k| (s.eval(k as f64 / 1000.0 + 1e-4) - f(k as f64 / 1000.0 + 1e-4)).abs())
                .fold(0.0, f64::max)
        };
        let (e25, e50) = (err(25), err(50));
        assert!(e25 / e50 > 12.0 && e25 / e50 < 20.0, "{e25} {e50}");
    }
}
