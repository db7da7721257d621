//! A device on positions refined as it will be built: the shared dimensions moved by the
//! device SQP with every patient's positions held, the positions searched again around it,
//! and the same from the continuous device refined with headroom for the positions' steps.

use super::Setting;
use super::scoring::{Scored, Scoring};
use crate::optimise::positions::{OnPositions, on_positions};
use crate::optimise::refine_device::{Settings, refine_device};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// How many rounds of the device refinement with the positions held, each followed by the
/// positions searched again, a device on positions gets at most.
pub(super) const POSITION_ROUNDS: usize = 3;

/// `cand` with every patient's settings searched on positions around its continuous ones,
/// with the settings scored; `None` when some patient has no setting on positions.
pub(super) fn put_on_positions(s: &Scoring, mut cand: Scored) -> Option<(Scored, u64)> {
    let (n, m) = (s.targets.len(), s.m());
    if cand.settings.len() < n {
        return None;
    }
    let found: Vec<Option<OnPositions>> = (0..n)
        .into_par_iter()
        .map(|k| on_positions(s, &cand.start, &cand.x, k))
        .collect();
    let mut all = Vec::with_capacity(n);
    let mut evaluations = 0;
    for (k, f) in found.into_iter().enumerate() {
        let f = f?;
        evaluations += f.evaluations;
        let at = s.block(k);
        cand.x[at..at + 1 + m].copy_from_slice(&f.block);
        all.push(f.setting);
    }
    cand.settings = all;
    cand.key = s.key_of(&cand.settings);
    Some((cand, evaluations))
}

/// A device on positions refined as built: the shared dimensions and the phase offsets by the
/// device SQP with every patient's settings held on their positions and the modules at the
/// lengths they were set to, then every patient's positions searched again around the new
/// device; up to `rounds` rounds, each kept only when the family's key improves.
///
/// The same is tried from `continuous` (the device before positions) refined first with room
/// for the positions' steps, every constraint [`HEADROOM`] stricter: a continuous optimum
/// with a constraint just met has no room for a setting's 5 mm step (the clinic's device,
/// seed 2: the tallest patient 14.96 mm on the continuous device, 32.71 mm on positions, its
/// transmission 0.10 deg short). The best is returned, never worse than `cand`, with the
/// settings scored by the search.
pub(super) fn refine_on_positions(
    s: &Scoring,
    cand: Scored,
    continuous: &Scored,
    rounds: usize,
) -> (Scored, u64) {
    let Some(roles) = s.family.problem.topology.roles else {
        return (cand, 0);
    };
    let modules_of = |c: &Scored| -> Vec<(f64, f64)> {
        c.settings
            .iter()
            .map(|st| {
                (
                    st.mechanism.values[roles.femur],
                    st.mechanism.values[roles.tibia],
                )
            })
            .collect()
    };
    let mut evaluations = 0;
    let mut starts = vec![(modules_of(&cand), cand.clone())];
    for (on, spent) in HEADROOM
        .iter()
        .filter_map(|&by| with_headroom(s, continuous, by))
        .filter_map(|strict| put_on_positions(s, strict))
    {
        evaluations += spent;
        starts.push((modules_of(&on), on));
    }
    let mut best = cand;
    for (modules, from) in starts {
        let (found, spent) = held_rounds(s, from, modules, rounds);
        evaluations += spent;
        if found.key < best.key {
            best = found;
        }
    }
    (best, evaluations)
}

/// How much stricter (deg or mm) than the family's constraints the continuous device is
/// refined before it is put on positions, each level tried: a 5 mm step of a setting moves the
/// clinic's tallest patient's transmission by tenths of a degree to a degree. Seed 2 of the
/// clinic's device, worst patient: 19.80 mm with 0.5 alone, 17.35 with 1.0 too, 16.07 with
/// 1.5 too (ROM tolerance 2 deg, less the family's margin 0.5, leaves no room beyond 1.5).
const HEADROOM: [f64; 3] = [0.5, 1.0, 1.5];

/// The continuous device `cand` refined by the device SQP (settings free) under constraints
/// `by` stricter than the family's; `None` when that does not improve its key there.
fn with_headroom(s: &Scoring, cand: &Scored, by: f64) -> Option<Scored> {
    let family = s.family;
    let n = s.targets.len();
    let mut strict = family.clone();
    let c = strict.problem.constraints_mut()?;
    *c = c.tightened(by);
    let tight = Scoring::new(&strict, s.targets).ok()?;
    let start = &cand.start;
    let settings: Vec<Setting> = (0..n)
        .filter_map(|k| tight.setting(start, &cand.x, k))
        .collect();
    if settings.len() < n {
        return None;
    }
    let mut x0 = cand.x.clone();
    for (k, st) in settings.iter().enumerate() {
        x0[s.block(k)] = st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
    }
    let directions: Vec<i8> = settings.iter().map(|st| st.metrics.direction).collect();
    let key_at = |y: &[f64]| tight.key_at(start, y);
    let r = refine_device(
        &tight,
        &family.adjustments,
        start,
        &directions,
        &x0,
        &key_at,
        family.problem.settings.device_iterations,
        Settings::Free,
    );
    if r.key_after >= r.key_before {
        return None;
    }
    // scored by the family's own constraints
    Some(s.score(start.clone(), r.x))
}

/// The rounds of [`refine_on_positions`] from `from`, each patient's modules at `modules`
/// (femur, tibia) in the first round; `from`'s settings are scored again there, so a start
/// whose key is stale is judged by what it is.
fn held_rounds(
    s: &Scoring,
    from: Scored,
    mut modules: Vec<(f64, f64)>,
    rounds: usize,
) -> (Scored, u64) {
    let family = s.family;
    let p = &family.problem;
    let n = s.targets.len();
    let mut evaluations = 0;
    let Some(roles) = p.topology.roles else {
        return (from, 0);
    };
    let mut best: Option<Scored> = None;
    let mut x0 = from.x.clone();
    let start = from.start.clone();
    for _ in 0..rounds {
        let mut sized = family.clone();
        for (size, &(thigh, shank)) in sized.sizes.iter_mut().zip(&modules) {
            size.thigh_mm = thigh;
            size.shank_mm = shank;
        }
        let Ok(held) = Scoring::new(&sized, s.targets) else {
            break;
        };
        let settings: Vec<Setting> = (0..n)
            .filter_map(|k| held.setting(&start, &x0, k))
            .collect();
        if settings.len() < n {
            break;
        }
        for (k, st) in settings.iter().enumerate() {
            x0[s.block(k)] = st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
        }
        let directions: Vec<i8> = settings.iter().map(|st| st.metrics.direction).collect();
        let key_at = |y: &[f64]| held.key_at(&start, y);
        let r = refine_device(
            &held,
            &family.adjustments,
            &start,
            &directions,
            &x0,
            &key_at,
            p.settings.device_iterations,
            Settings::Held,
        );
        // the positions searched again around the refined device: each patient's walk starts
        // on the positions it holds, so none ends worse, and none is left where one step of
        // one setting would do better
        let moved = Scored {
            x: r.x,
            ..from.clone()
        };
        let Some((next, spent)) = put_on_positions(s, moved) else {
            break;
        };
        evaluations += spent;
        if best.as_ref().is_some_and(|b| next.key >= b.key) {
            break;
        }
        modules = next
            .settings
            .iter()
            .map(|st| {
                (
                    st.mechanism.values[roles.femur],
                    st.mechanism.values[roles.tibia],
                )
            })
            .collect();
        x0 = next.x.clone();
        best = Some(next);
    }
    (best.unwrap_or(from), evaluations)
}
