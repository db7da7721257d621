//! The timing-free shape metric: the symmetric mean closest-point distance between two closed
//! curves, each given as a densely sampled closed polyline.
//!
//! Why this one: it is in millimetres, zero only when the curves coincide, and blind to how a
//! curve is traversed (start point, direction, speed), which is what "timing-free" asks. The
//! elliptic Fourier descriptors of the `efd` crate were the other candidate; normalised, they
//! discard position, size and orientation, which are the very things an ankle path relative to
//! the hip must keep; unnormalised, their coefficients depend on the start point and the
//! direction, i.e. on timing. (A test shows the chosen metric is zero for a retimed curve
//! and equal to the gap between two concentric circles.)

use nalgebra::Point2;

/// Squared distance from `q` to the segment `a`-`b`.
#[inline]
fn segment_distance2(q: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((q - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q - (a + ab * t)).norm_squared()
}

/// Segments of a closed polyline grouped in runs, each with a bounding circle, so most runs
/// can be skipped when looking for the closest point.
struct Runs<'a> {
    pts: &'a [Point2<f64>],
    runs: Vec<(Point2<f64>, f64, usize, usize)>,
}

const RUN: usize = 8;

impl<'a> Runs<'a> {
    fn new(pts: &'a [Point2<f64>]) -> Self {
        let n = pts.len();
        let runs = (0..n.div_ceil(RUN))
            .map(|r| {
                let (start, end) = (r * RUN, ((r + 1) * RUN).min(n)); // segments start..end
                let vertices = (start..=end).map(|i| pts[i % n]);
                let (mut lo, mut hi) = (pts[start], pts[start]);
                for p in vertices.clone() {
                    lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
                    hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
                }
                let c = nalgebra::center(&lo, &hi);
                let radius = vertices.map(|p| (p - c).norm()).fold(0.0, f64::max);
                (c, radius, start, end)
            })
            .collect();
        Runs { pts, runs }
    }

    /// Distance from `q` to the closed polyline: exact, visiting only runs whose bounding
    /// circle could hold something closer than the best found so far. `start` is the run to
    /// try first (the previous query's, since queries walk along a curve); returns the run
    /// that held the closest point too.
    fn distance(&self, q: Point2<f64>, start: usize) -> (f64, usize) {
        let n = self.pts.len();
        let seg = |i: usize| segment_distance2(q, self.pts[i], self.pts[(i + 1) % n]);
        let run_min = |&(_, _, s, e): &(Point2<f64>, f64, usize, usize)| {
            (s..e).map(seg).fold(f64::INFINITY, f64::min)
        };
        let first = start.min(self.runs.len() - 1);
        let mut best2 = run_min(&self.runs[first]);
        let mut best_run = first;
        let mut best = best2.sqrt();
        for (i, run) in self.runs.iter().enumerate() {
            // The run can only hold a closer point if its circle reaches within `best`:
            // |q - c| < r + best, compared squared so most runs cost no square root.
            let reach = run.1 + best;
            if i == first || (q - run.0).norm_squared() >= reach * reach {
                continue;
            }
            let d2 = run_min(run);
            if d2 < best2 {
                best2 = d2;
                best_run = i;
                best = best2.sqrt();
            }
        }
        (best, best_run)
    }
}

/// Mean, over the points of `a`, of the distance to the closed polyline through `b`.
///
/// ```
/// use exosynth::fit::mean_closest_distance;
/// use nalgebra::Point2;
/// let square = [Point2::new(0.0, 0.0), Point2::new(2.0, 0.0), Point2::new(2.0, 2.0), Point2::new(0.0, 2.0)];
/// let inside = [Point2::new(1.0, 1.0), Point2::new(1.0, 0.5)];
/// assert!((mean_closest_distance(&inside, &square) - 0.75).abs() < 1e-12);
/// ```
pub fn mean_closest_distance(a: &[Point2<f64>], b: &[Point2<f64>]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    let runs = Runs::new(b);
    let mut start = 0;
    let mut sum = 0.0;
    for &q in a {
        let (d, run) = runs.distance(q, start);
        sum += d;
        start = run;
    }
    sum / a.len() as f64
}

/// The symmetric mean closest-point distance between two closed curves, mm.
///
/// ```
/// use exosynth::fit::shape_distance;
/// use nalgebra::Point2;
/// let circle = |r: f64| -> Vec<Point2<f64>> {
///     (0..720).map(|i| { let t = i as f64 / 720.0 * std::f64::consts::TAU; Point2::new(r * t.cos(), r * t.sin()) }).collect()
/// };
/// // concentric circles 10 mm apart (less the polygons' sagitta, 1e-3 mm here)
/// assert!((shape_distance(&circle(100.0), &circle(110.0)) - 10.0).abs() < 2e-3);
/// ```
pub fn shape_distance(a: &[Point2<f64>], b: &[Point2<f64>]) -> f64 {
    0.5 * (mean_closest_distance(a, b) + mean_closest_distance(b, a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn brute(q: Point2<f64>, pts: &[Point2<f64>]) -> f64 {
        let n = pts.len();
        (0..n)
            .map(|i| segment_distance2(q, pts[i], pts[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }

    #[test]
    fn pruned_search_equals_brute_force() {
        // a lumpy closed curve, and query points all around it
        let curve: Vec<Point2<f64>> = (0..173)
            .map(|i| {
                let t = TAU * i as f64 / 173.0;
                let r = 300.0 + 60.0 * (3.0 * t).sin() + 20.0 * (7.0 * t).cos();
                Point2::new(r * t.cos(), 0.4 * r * t.sin())
            })
            .collect();
        let runs = Runs::new(&curve);
        for k in 0..500 {
            let t = k as f64 * 0.731;
            let q = Point2::new(
                500.0 * t.cos() * (k as f64 * 0.01).sin(),
                300.0 * (1.3 * t).sin(),
            );
            assert!((runs.distance(q, k % 22).0 - brute(q, &curve)).abs() < 1e-12);
        }
    }

    #[test]
    fn a_retimed_curve_has_zero_shape_distance() {
        let curve = |u: f64| Point2::new(380.0 * (TAU * u).cos(), 75.0 * (TAU * u).sin() - 800.0);
        let a: Vec<Point2<f64>> = (0..360).map(|i| curve(i as f64 / 360.0)).collect();
        // the same curve traversed backwards and unevenly, from another start point
        let b: Vec<Point2<f64>> = (0..360)
            .map(|i| {
                let u = i as f64 / 360.0;
                curve(0.3 - u - 0.05 * (TAU * u).sin())
            })
            .collect();
        // vertices of one lie on the other's chords only up to the sagitta (< 0.05 mm here)
        assert!(shape_distance(&a, &b) < 0.05);
        assert!(shape_distance(&a, &a) == 0.0);
    }
}
