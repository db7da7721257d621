//! A search under force or walking limits, by continuation from the unlimited search: its
//! designs are carried onto the limits by the SQP (whose limit rows let a design slide along
//! a limit) and refined by the limited search.

use super::RunContext;
use super::cost::{Prepared, design_of};
use super::search::{Searched, Stages, Start, prepare, refined, search};
use crate::Error;
use crate::gait::Target;
use crate::problem::Problem;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// A search under force or walking limits by continuation: half the budget searches without
/// the limits, and the other half with them, its refinement also started from the unlimited
/// search's kept designs, which the SQP's linearised limit rows then carry onto the limits.
/// The limits' shortfall ranks a design only once it meets the kinematic constraints, so a
/// global stage under a tight limit finds its basin by luck (paper-second at 1750 mm under
/// 3.0 N m, seeds 1-5: 34.3-67.3 mm alone); a design good without the limit, slid along it,
/// is far better (19.36 mm from the 3.26 N m point of the shipped front).
pub(super) fn continued_under_limits(
    problem: &Problem,
    target: Option<&Target>,
    ctx: &RunContext,
    run: Stages,
) -> Result<Searched, Error> {
    let half = (problem.budget.evaluations / 2).max(1);
    let mut loose = problem.clone();
    loose.limits = Default::default();
    loose.budget.evaluations = half;
    let (goal, bounds, periodic) = prepare(&loose, target)?;
    let free = search(&loose, &goal, &bounds, &periodic, &[], ctx, run)?;
    let mut limited = problem.clone();
    limited.budget.evaluations = problem.budget.evaluations - half;
    let (goal, bounds, periodic) = prepare(&limited, target)?;
    // each kept design carried to the limits by the SQP alone, through LIMIT_STEPS levels
    // from its own figures
    let counter = AtomicU64::new(0);
    let carried: Vec<Option<(usize, Vec<f64>)>> = free
        .kept
        .par_iter()
        .map(|(si, x, _)| {
            let mut start = free.starts[*si].clone();
            let mut x = x.clone();
            let own = own_figures(&limited, &goal, &start, &x)?;
            for l in 1..=LIMIT_STEPS {
                let share = l as f64 / LIMIT_STEPS as f64;
                let mut step = limited.clone();
                // aimed 1 % inside the limit: the refinement under the limit itself follows
                let at = |own: f64, limit: Option<f64>| {
                    limit.map(|l| {
                        let l = l * (1.0 - LIMIT_INSIDE);
                        if own > l { own + (l - own) * share } else { l }
                    })
                };
                step.limits.max_peak_torque_nm = at(own.0, limited.limits.max_peak_torque_nm);
                step.limits.max_hip_vertical_excursion_mm =
                    at(own.1, limited.limits.max_hip_vertical_excursion_mm);
                let (g, b, _) = prepare(&step, target).ok()?;
                let (timed, y, _) = refined(&step, &g, &start, &x, &b, &counter).ok()?;
                start = timed;
                x = y;
            }
            let si = free
                .starts
                .iter()
                .position(|s| s.modes == start.modes && s.direction == start.direction)?;
            Some((si, x))
        })
        .collect();
    // the carried designs only: the search keeps one of each near pair, and the unlimited
    // design it came from would take the carried one's place
    let extra: Vec<(usize, Vec<f64>)> = free
        .kept
        .iter()
        .zip(carried)
        .map(|((si, x, _), c)| c.unwrap_or((*si, x.clone())))
        .collect();
    let mut found = search(&limited, &goal, &bounds, &periodic, &extra, ctx, run)?;
    found.evaluations += free.evaluations + counter.load(Ordering::Relaxed);
    Ok(found)
}

/// How many ever tighter limits carry an unlimited design onto the problem's.
const LIMIT_STEPS: usize = 4;

/// How far inside the problem's limits (a share of each) the carried designs are aimed.
const LIMIT_INSIDE: f64 = 0.01;

/// A design's own peak shaft torque and hip excursion (each 0 where not limited).
fn own_figures(problem: &Problem, goal: &Prepared, start: &Start, x: &[f64]) -> Option<(f64, f64)> {
    let Prepared::Leg { at, .. } = goal else {
        return None;
    };
    let m = design_of(problem, goal, start, x, 0);
    let linkage = m.linkage().ok()?;
    let drive = crate::dynamics::Drive {
        forward: m.forward,
        omega_rad_s: m.omega_rad_s,
        direction: start.direction,
    };
    let limits = &problem.limits;
    let c = crate::dynamics::limit_values(
        &linkage,
        *at,
        drive,
        &problem.dynamics,
        limits,
        problem.settings.force_samples,
    )?;
    let n = problem.settings.force_samples;
    let peak = limits.max_peak_torque_nm.map_or(0.0, |l| {
        c[..n.min(c.len())]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            + l
    });
    let hip = limits
        .max_hip_vertical_excursion_mm
        .map_or(0.0, |l| c.last().copied().unwrap_or(0.0) + l);
    (peak.is_finite() && hip.is_finite()).then_some((peak, hip))
}
