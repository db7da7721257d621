//! Two legs on one crank shaft, half a turn apart (the paper's drive), walking on level
//! ground. An ankle is on the ground while it is within a tolerance of the lower ankle's
//! height (so stance is not forced to half the cycle); the hip rides at the lower ankle's
//! height above the floor and moves forward as the lower ankle slides back relative to it
//! (no slip).

use nalgebra::Point2;
use std::f64::consts::TAU;

/// How a design walks (the forces issue's walking figures).
///
/// ```
/// use exosynth::dynamics::walk;
/// use nalgebra::Point2;
/// // an ankle on a flat-bottomed loop: 200 mm back along the floor, then a lifted return
/// let n = 100;
/// let ankle: Vec<Point2<f64>> = (0..n).map(|i| {
///     let s = i as f64 / n as f64;
///     if s < 0.6 { Point2::new(100.0 - 200.0 * s / 0.6, -800.0) }
///     else { let u = (s - 0.6) / 0.4; Point2::new(-100.0 + 200.0 * u, -800.0 + 200.0 * (std::f64::consts::PI * u).sin()) }
/// }).collect();
/// let w = walk(&ankle, 10.0, std::f64::consts::TAU).unwrap();
/// assert!((w.stance_share - 0.6).abs() < 0.05);
/// assert!((w.stride_length_mm - 200.0 / 0.6).abs() < 1.0); // the hip rides the stance foot's slide
/// assert!((w.swing_clearance_mm - 200.0 * std::f64::consts::FRAC_PI_4.sin()).abs() < 5.0);
/// assert!(w.hip_vertical_excursion_mm.abs() < 1e-9); // the lower ankle is always at -800
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Walking {
    /// Share of the cycle one ankle is on the ground (human: about 0.60).
    pub stance_share: f64,
    /// Share of the cycle both ankles are on the ground.
    pub double_support_share: f64,
    /// Highest minus lowest hip height over the floor, mm (human: about 46 mm).
    pub hip_vertical_excursion_mm: f64,
    /// Hip travel over one crank turn (one stride), mm; negative walks backwards.
    pub stride_length_mm: f64,
    /// Half the stride: one step of each foot, mm.
    pub step_length_mm: f64,
    /// Stride length times strides per second, m/s.
    pub walking_speed_m_s: f64,
    /// Lowest height of the swinging ankle over the floor in the middle half of its swing, mm
    /// (0 where the ankle never leaves the ground).
    pub swing_clearance_mm: f64,
    /// Where the first ankle's longest stance begins (foot strike), as a sample index.
    #[serde(skip)]
    pub foot_strike: usize,
    /// Per sample: the hip over the floor (x along the walk, y height), mm.
    #[serde(skip)]
    pub hip: Vec<Point2<f64>>,
    /// Per sample: whether each ankle is on the ground.
    #[serde(skip)]
    pub contact: Vec<[bool; 2]>,
}

/// The walking figures from one ankle's path relative to the hip in the human frame (+x
/// forward, +y up), on an even uniform grid of one crank turn; the other ankle is the same
/// path half a turn later. `None` for an odd or empty grid.
pub fn walk(ankle: &[Point2<f64>], contact_tol_mm: f64, omega_rad_s: f64) -> Option<Walking> {
    let n = ankle.len();
    if n < 2 || n % 2 == 1 {
        return None;
    }
    let other = |i: usize| ankle[(i + n / 2) % n];
    let mut hip = Vec::with_capacity(n);
    let mut contact = Vec::with_capacity(n);
    let mut x = 0.0;
    for i in 0..n {
        let (a, b) = (ankle[i], other(i));
        let low = a.y.min(b.y);
        contact.push([a.y - low <= contact_tol_mm, b.y - low <= contact_tol_mm]);
        hip.push(Point2::new(x, -low));
        // the ankle lower over the step to the next sample is pinned to the floor: the hip
        // moves by its backward slide (ties go to the first ankle)
        let j = (i + 1) % n;
        let slide = if a.y + ankle[j].y <= b.y + other(j).y {
            ankle[j].x - a.x
        } else {
            other(j).x - b.x
        };
        x -= slide;
    }
    let stride_length_mm = x;
    let share =
        |f: &dyn Fn(&[bool; 2]) -> bool| contact.iter().filter(|c| f(c)).count() as f64 / n as f64;
    let heights = hip.iter().map(|h| h.y);
    let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
        (lo.min(h), hi.max(h))
    });
    let (foot_strike, swing_clearance_mm) = swing(&contact, ankle, &hip);
    Some(Walking {
        stance_share: share(&|c| c[0]),
        double_support_share: share(&|c| c[0] && c[1]),
        hip_vertical_excursion_mm: hi - lo,
        stride_length_mm,
        step_length_mm: stride_length_mm / 2.0,
        walking_speed_m_s: stride_length_mm * 1e-3 * omega_rad_s / TAU,
        swing_clearance_mm,
        foot_strike,
        hip,
        contact,
    })
}

/// The first ankle's longest swing (cyclic run of samples off the ground): where the stance
/// after it begins, and the lowest height over the floor in its middle half.
fn swing(contact: &[[bool; 2]], ankle: &[Point2<f64>], hip: &[Point2<f64>]) -> (usize, f64) {
    let n = contact.len();
    let Some(start_on) = (0..n).find(|&i| contact[i][0]) else {
        return (0, 0.0);
    };
    // walk the cycle once from a stance sample, collecting runs off the ground
    let (mut best, mut run) = ((0usize, 0usize), None::<(usize, usize)>);
    for k in 1..=n {
        let i = (start_on + k) % n;
        match (contact[i][0], run) {
            (false, None) => run = Some((i, 1)),
            (false, Some((s, len))) => run = Some((s, len + 1)),
            (true, Some((s, len))) => {
                if len > best.1 {
                    best = (s, len);
                }
                run = None;
            }
            (true, None) => {}
        }
    }
    let (s, len) = best;
    if len == 0 {
        return (start_on, 0.0);
    }
    let clearance = (len / 4..len - len / 4)
        .map(|k| (s + k) % n)
        // the floor is at the hip height below the hip
        .map(|i| ankle[i].y + hip[i].y)
        .fold(f64::INFINITY, f64::min);
    ((s + len) % n, clearance)
}
