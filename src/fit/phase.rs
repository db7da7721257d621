//! The phase search: the crank angle of gait sample k is `offset + direction * 2 pi * phase_k`;
//! the offset is found continuously and the direction is the better of the two.
//!
//! A coarse pass scores offsets on a grid using the mechanism's path sampled densely over a
//! turn (linear interpolation between dense samples: no kinematics), and Brent's method then
//! polishes the best offset of each direction with exact evaluations of the mechanism at the
//! samples' own crank angles.

use crate::numeric::minimise_on;
use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;

/// The best timing of a mechanism against sampled target points.
///
/// ```
/// use exosynth::fit::PhaseFit;
/// let f = PhaseFit { offset_rad: 0.5, direction: -1, rms_mm: 3.0, max_mm: 4.0 };
/// assert_eq!(f.direction, -1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseFit {
    /// Crank angle of phase 0, radians in [0, 2 pi).
    pub offset_rad: f64,
    /// +1 when gait phase advances with the crank angle, -1 when against it.
    pub direction: i8,
    /// RMS distance between mechanism and target over the samples, mm.
    pub rms_mm: f64,
    /// Largest such distance, mm.
    pub max_mm: f64,
}

/// `(cos, sin)` of `2 pi phase` for each phase: computed once per target, so the phase search
/// needs one `sin_cos` per offset, not one per sample.
///
/// ```
/// use exosynth::fit::phase_units;
/// assert!((phase_units(&[0.25])[0].y - 1.0).abs() < 1e-15);
/// ```
pub fn phase_units(phases: &[f64]) -> Vec<Vector2<f64>> {
    phases
        .iter()
        .map(|&p| {
            let (s, c) = (TAU * p).sin_cos();
            Vector2::new(c, s)
        })
        .collect()
}

/// The crank angles `offset + direction * 2 pi * phase` of the samples, as `(cos, sin)`, from
/// the samples' [`phase_units`].
///
/// ```
/// use exosynth::fit::{crank_dirs, phase_units};
/// let mut out = Vec::new();
/// crank_dirs(&phase_units(&[0.0, 0.25]), 0.0, -1, &mut out);
/// assert!((out[1].y + 1.0).abs() < 1e-12); // a quarter cycle backwards is -90 deg
/// ```
pub fn crank_dirs(
    units: &[Vector2<f64>],
    offset_rad: f64,
    direction: i8,
    out: &mut Vec<Vector2<f64>>,
) {
    let (so, co) = offset_rad.sin_cos();
    let d = f64::from(direction);
    out.clear();
    out.extend(units.iter().map(|u| crank_dir(*u, so, co, d)));
}

/// `(cos, sin)` of `offset + d * 2 pi * phase`, from the phase's unit vector `u` and the
/// offset's sine and cosine: a rotation, no trigonometry.
#[inline(always)]
pub(crate) fn crank_dir(u: Vector2<f64>, so: f64, co: f64, d: f64) -> Vector2<f64> {
    let sp = d * u.y;
    Vector2::new(co * u.x - so * sp, so * u.x + co * sp)
}

/// `x.rem_euclid(turn)` bit for bit, without its `fmod` where `x` lies within one turn either
/// side (always, for an offset in [0, turn) plus a phase position in (-turn, turn)): there
/// `fmod` returns `x` exactly, and `x - turn` is exact for `turn <= x < 2 turn`.
#[inline(always)]
fn rem_turn(x: f64, turn: f64) -> f64 {
    if (0.0..turn).contains(&x) {
        x
    } else if x >= turn && x < 2.0 * turn {
        x - turn
    } else if x < 0.0 && x > -turn {
        x + turn
    } else {
        x.rem_euclid(turn)
    }
}

/// Finds the offset and direction that bring `path` closest, in RMS over the samples, to
/// `target` (one point per sample, at `phases`).
///
/// `dense` is the mechanism's path at `dense.len()` equally spaced crank angles from 0, used
/// for the coarse pass over `coarse_offsets` offsets; `exact(dirs, out)` evaluates the path
/// exactly at the crank angles `dirs` (given as `(cos, sin)`) into `out`.
///
/// ```
/// use exosynth::fit::best_phase;
/// use nalgebra::{Point2, Vector2};
/// // A "mechanism" tracing the unit circle against the same circle sampled 30 deg later.
/// let phases: Vec<f64> = (0..12).map(|k| k as f64 / 12.0).collect();
/// let target: Vec<Point2<f64>> = phases.iter()
///     .map(|p| { let a = std::f64::consts::TAU * p + std::f64::consts::PI / 6.0; Point2::new(a.cos(), a.sin()) }).collect();
/// let dense: Vec<Point2<f64>> = (0..360)
///     .map(|j| { let a = (j as f64).to_radians(); Point2::new(a.cos(), a.sin()) }).collect();
/// let fit = best_phase(&phases, &target, &dense, 72, |dirs, out| {
///     out.clear();
///     out.extend(dirs.iter().map(|d| Point2::new(d.x, d.y)));
/// });
/// assert!(fit.rms_mm < 1e-9 && fit.direction == 1);
/// assert!((fit.offset_rad.to_degrees() - 30.0).abs() < 1e-6);
/// ```
pub fn best_phase(
    phases: &[f64],
    target: &[Point2<f64>],
    dense: &[Point2<f64>],
    coarse_offsets: usize,
    mut exact: impl FnMut(&[Vector2<f64>], &mut Vec<Point2<f64>>),
) -> PhaseFit {
    let n = phases.len().min(target.len());
    let nd = dense.len();
    let nc = coarse_offsets.max(4);
    let step = TAU / nc as f64;
    // Coarse pass: every grid offset, both directions, from the dense path. A sample's
    // position on the dense path is (offset index + direction * phase * nd); its whole and
    // fractional parts are found once per sample, so each score is two loads and a lerp.
    let shift = nd as f64 / nc as f64;
    let mut coarse_best = [(f64::INFINITY, 0usize); 2];
    let mut at: Vec<(usize, f64)> = Vec::with_capacity(n);
    let mut along: Vec<f64> = Vec::with_capacity(n);
    let turn = nd as f64;
    for (slot, direction) in [(0, 1.0), (1, -1.0)] {
        along.clear();
        along.extend(phases[..n].iter().map(|p| direction * p * turn));
        for m in 0..nc {
            at.clear();
            at.extend(along.iter().map(|a| {
                let x = rem_turn(m as f64 * shift + a, turn);
                let i = x.floor();
                ((i as usize) % nd, x - i)
            }));
            let cost: f64 = at
                .iter()
                .zip(&target[..n])
                .map(|(&(i, w), t)| {
                    let (a, b) = (dense[i], dense[if i + 1 == nd { 0 } else { i + 1 }]);
                    (a + (b - a) * w - t).norm_squared()
                })
                .sum();
            if cost < coarse_best[slot].0 {
                coarse_best[slot] = (cost, m);
            }
        }
    }
    // Polish each direction's best offset with exact evaluations.
    let units = phase_units(&phases[..n]);
    let mut dirs = Vec::with_capacity(n);
    let mut pts = Vec::with_capacity(n);
    let mut cost_at = |offset: f64, direction: i8| -> f64 {
        crank_dirs(&units, offset, direction, &mut dirs);
        exact(&dirs, &mut pts);
        pts.iter()
            .zip(target)
            .map(|(p, t)| (p - t).norm_squared())
            .sum()
    };
    let mut best = (f64::INFINITY, 0.0, 1i8);
    for (slot, direction) in [(0, 1i8), (1, -1i8)] {
        let centre = coarse_best[slot].1 as f64 * step;
        // Near an exact fit the RMS grows linearly with the offset's error, so the offset is
        // found to 1e-9 rad (a path moving 300 mm/rad is then within 3e-7 mm).
        let found = minimise_on(centre - step, centre + step, 1e-9, |o| {
            cost_at(o, direction)
        });
        let at_centre = cost_at(centre, direction);
        let (cost, offset) = if found.value <= at_centre {
            (found.value, found.x)
        } else {
            (at_centre, centre)
        };
        if cost < best.0 {
            best = (cost, offset, direction);
        }
    }
    let (_, offset, direction) = best;
    crank_dirs(&units, offset, direction, &mut dirs);
    exact(&dirs, &mut pts);
    let d2: Vec<f64> = pts
        .iter()
        .zip(target)
        .map(|(p, t)| (p - t).norm_squared())
        .collect();
    PhaseFit {
        offset_rad: offset.rem_euclid(TAU),
        direction,
        rms_mm: (d2.iter().sum::<f64>() / n.max(1) as f64).sqrt(),
        max_mm: d2.iter().copied().fold(0.0, f64::max).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::rem_turn;

    /// The coarse pass's cheap wrap must be `rem_euclid` bit for bit, at the edges of each
    /// branch and far outside them.
    #[test]
    fn rem_turn_is_rem_euclid_bit_for_bit() {
        let turn = 360.0;
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut cases = vec![
            0.0,
            -0.0,
            turn,
            -turn,
            2.0 * turn,
            -1e-300,
            -1e-17,
            1e-17,
            turn - 1e-13,
            2.0 * turn - 1e-13,
            -turn + 1e-13,
            5e9,
            -5e9,
            f64::MAX,
            f64::MIN,
        ];
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            cases.push(((x >> 11) as f64 / (1u64 << 53) as f64 - 0.4) * 4.0 * turn);
        }
        for c in cases {
            assert_eq!(
                rem_turn(c, turn).to_bits(),
                c.rem_euclid(turn).to_bits(),
                "{c:e}"
            );
        }
    }
}
