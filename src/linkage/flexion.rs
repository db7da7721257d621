//! Hip and knee flexion extremes over the crank turn: the one function the analysis, the fit
//! and the SQP's constraint rows all find them with (sampled, then refined between samples).

use super::human::{Forward, flexion_curves, hip_flexion_deg, knee_flexion_deg};
use super::{Aligned, CrankGrid, Cycle, Linkage};
use crate::numeric::periodic_minima;
use std::f64::consts::TAU;

/// Hip and knee flexion, (lowest, highest) each, over the whole turn of a simulated cycle
/// (`cycle` on `grid`), in degrees: [`flexion_extremes`] with no window, refined to 1e-7 rad.
///
/// ```
/// use exosynth::linkage::{turn_flexion_extremes, Aligned, CrankGrid};
/// let d = exosynth::problem::paper_leg();
/// let linkage = d.linkage().unwrap();
/// let (coarse, fine) = (CrankGrid::uniform(36), CrankGrid::uniform(3600));
/// let a = turn_flexion_extremes(&linkage, exosynth::problem::paper_leg().topology.aligned().unwrap(), d.forward, &coarse, &linkage.simulate(&coarse));
/// let b = turn_flexion_extremes(&linkage, exosynth::problem::paper_leg().topology.aligned().unwrap(), d.forward, &fine, &linkage.simulate(&fine));
/// // 36 samples refined find what 3600 samples do
/// for (x, y) in a.iter().zip(&b) {
///     assert!((x.0 - y.0).abs() < 1e-3 && (x.1 - y.1).abs() < 1e-3, "{a:?} {b:?}");
/// }
/// ```
pub fn turn_flexion_extremes(
    linkage: &Linkage,
    at: Aligned,
    forward: Forward,
    grid: &CrankGrid,
    cycle: &Cycle,
) -> [(f64, f64); 2] {
    let (hip_curve, knee_curve) = flexion_curves(cycle, at, forward);
    let theta_pose = |t: f64| linkage.pose_at_angle(t).joints;
    let hip = turn_extremes(grid, &hip_curve, |t| {
        let p = theta_pose(t);
        hip_flexion_deg(p[at.hip], p[at.knee], forward)
    });
    let knee = turn_extremes(grid, &knee_curve, |t| {
        let p = theta_pose(t);
        knee_flexion_deg(p[at.hip], p[at.knee], p[at.ankle], forward)
    });
    [hip, knee]
}

/// The extremes of a flexion curve over the whole turn: sampled, then refined around every
/// sampled extreme that could be within `window` deg of the lowest or the highest (see
/// [`periodic_minima`], Brent to `tol` rad). `at(theta)` gives the flexion anywhere; `sampled`
/// is the curve at `angles`, unwrapped. Returns the lows and the highs within `window` of the
/// lowest and the highest, each as (crank angle, flexion in deg). The fit takes the lowest and
/// the highest (window 0); the SQP bounds each extreme that a step could make the global one.
///
/// ```
/// use std::f64::consts::TAU;
/// let angles: Vec<f64> = (0..36).map(|i| TAU * i as f64 / 36.0).collect();
/// // two swings: 40 deg at t = 0, 39.5 deg at t = pi (the lows -40 and -39.5 between)
/// let f = |t: f64| 40.0 * (2.0 * t).cos() - 0.25 * (1.0 - t.cos());
/// let sampled: Vec<f64> = angles.iter().map(|&t| f(t)).collect();
/// let [lows, highs] = exosynth::linkage::flexion_extremes(&angles, &sampled, f, 1e-9, 1.0);
/// assert_eq!((lows.len(), highs.len()), (2, 2));
/// let [_, top] = exosynth::linkage::flexion_extremes(&angles, &sampled, f, 1e-9, 0.0);
/// assert_eq!(top.len(), 1);
/// assert!(top[0].0.abs() < 1e-6 && (top[0].1 - 40.0).abs() < 1e-9);
/// ```
pub fn flexion_extremes(
    angles: &[f64],
    sampled: &[f64],
    at: impl Fn(f64) -> f64,
    tol: f64,
    window: f64,
) -> [Vec<(f64, f64)>; 2] {
    let n = sampled.len();
    // Unwrap a freshly computed angle onto the branch of the nearest sample.
    let near = |theta: f64| {
        let i = ((theta.rem_euclid(TAU) / TAU) * n as f64).round() as usize % n;
        let v = at(theta);
        v + 360.0 * ((sampled[i] - v) / 360.0).round()
    };
    // the lows of s * flexion: s = 1 the lows, s = -1 the highs
    let side = |s: f64| -> Vec<(f64, f64)> {
        let mut all = Vec::new();
        periodic_minima(
            angles,
            |i| s * sampled[i],
            |t| s * near(t),
            tol,
            window,
            |i, found| {
                all.push(match found {
                    Some(m) => (m.x.rem_euclid(TAU), s * m.value),
                    None => (angles[i], sampled[i]),
                })
            },
        );
        let best = all.iter().map(|p| s * p.1).fold(f64::INFINITY, f64::min);
        all.retain(|p| s * p.1 <= best + window);
        all
    };
    [side(1.0), side(-1.0)]
}

/// The lowest and highest flexion over the turn ([`flexion_extremes`], window 0).
fn turn_extremes(grid: &CrankGrid, sampled: &[f64], at: impl Fn(f64) -> f64) -> (f64, f64) {
    let [lows, highs] = flexion_extremes(grid.angles(), sampled, at, 1e-7, 0.0);
    // From the first sample, the lowest by strict comparison: a curve that starts undefined
    // (a singular pose) stays undefined rather than hiding it.
    let lowest = |s: f64| {
        let first = sampled.first().map_or(f64::NAN, |v| s * v);
        let all = sampled.iter().skip(1).map(|v| s * v);
        let refined = if s > 0.0 { &lows } else { &highs };
        all.chain(refined.iter().map(|p| s * p.1))
            .fold(first, |b, v| if v < b { v } else { b })
    };
    (lowest(1.0), -lowest(-1.0))
}
