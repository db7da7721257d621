//! A seed design as a family's device, every patient set by continuation: one patient first
//! (the middle one, with the seed scaled to it, or the one nearest the seed's own size, with
//! the seed as it is), then outwards one patient at a time, each starting from its
//! neighbour's settings. A good single-patient design often serves the whole family once
//! set, but only along a narrow ridge of settings (a Stephenson leg's coupler length and
//! frame pivots move together with the wearer's size): at the centres the other patients are
//! hundreds of mm off, where no global stage looks, and the neighbour's settings are the
//! start from which the inner search and the gradient refinement reach the ridge.

use super::device_fit::FIT_MARGINS;
use super::family::{Scoring, Setting};
use super::inner::settle;
use super::refine_device::{Settings, refine_device};
use super::search::Start;
use crate::problem::{Aggregate, Dimension, Family};
use std::f64::consts::TAU;

/// Each patient's block (phase offset, then settings) for the device whose every value is
/// `values` (the topology's order), by continuation from patient `anchor` (clamped to the
/// last); `None` when a patient's design does not build. `seed` seeds the inner searches.
pub(crate) fn continued_blocks(
    s: &Scoring,
    start: &Start,
    values: &[f64],
    anchor: usize,
    seed: u64,
) -> Option<Vec<Vec<f64>>> {
    let family = s.family;
    let n = family.patients.len();
    let m = family.adjustments.len();
    // the device held: every dimension fixed at its value
    let mut held = family.clone();
    for (d, v) in held.problem.dimensions.iter_mut().zip(values) {
        if matches!(d, Dimension::Free { .. }) {
            *d = Dimension::Fixed(*v);
        }
    }
    let mid = anchor.min(n.saturating_sub(1));
    let mut order: Vec<usize> = vec![mid];
    for step in 1..n {
        if mid + step < n {
            order.push(mid + step);
        }
        if step <= mid {
            order.push(mid - step);
        }
    }
    let mut blocks: Vec<Option<Vec<f64>>> = vec![None; n];
    for &k in &order {
        let one = Family {
            patients: vec![family.patients[k].clone()],
            sizes: vec![family.sizes[k]],
            weights: vec![1.0],
            aggregate: Aggregate::Worst,
            ..held.clone()
        };
        let targets = std::slice::from_ref(&s.targets[k]);
        let alone = Scoring::new(&one, targets).ok()?;
        // the neighbour towards the anchor, already set
        let from = if k > mid { k - 1 } else { k + 1 };
        let mut block = match blocks.get(from).cloned().flatten() {
            Some(b) if k != mid => b,
            _ => vec![0.0; 1 + m],
        };
        let first = alone.setting(start, &block, 0)?;
        block[0] = first.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
        let mut best: (Setting, Vec<f64>) = (first, block.clone());
        for (t, margin) in FIT_MARGINS.iter().enumerate() {
            let salt = seed ^ ((k * FIT_MARGINS.len() + t) as u64).wrapping_mul(0x9E37_79B9);
            if let Ok((y, _)) = settle(&alone, start, &block, 0, *margin, salt)
                && let Some(st) = alone.setting(start, &y, 0)
                && st.rank() < best.0.rank()
            {
                best = (st, y);
            }
        }
        let key_at = |y: &[f64]| alone.key_at(start, y);
        let r = refine_device(
            &alone,
            &family.adjustments,
            start,
            &[best.0.metrics.direction],
            &best.1,
            &key_at,
            family.problem.settings.device_iterations,
            Settings::Free,
        );
        if let Some(st) = alone.setting(start, &r.x, 0)
            && st.rank() < best.0.rank()
        {
            best = (st, r.x);
        }
        blocks[k] = Some(best.1);
    }
    blocks.into_iter().collect()
}
