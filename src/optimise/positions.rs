//! A patient's settings on a device built with discrete positions: the modules at lengths
//! from their lists, each adjustment at one of its positions. The continuous optimum says
//! where to look, not what to set: rounding each setting on its own can break a constraint
//! that two settings met together, so the search scores every corner of the positions around
//! the continuous settings, then walks one position at a time while any step improves the
//! patient's full-metric rank (a module only between the two lengths around the patient's
//! segment).

use super::family::{Scoring, Setting};
use super::search::Start;
use crate::problem::{Aggregate, Family, bracket};
use std::collections::BTreeMap;

/// The most single-position steps the walk takes after the corners (each scores up to two
/// settings per coordinate): far more than a patient between two corners needs.
const MAX_STEPS: usize = 64;

/// One coordinate of the search: a module or an adjustment, with its positions (a module's
/// lengths, an adjustment's offsets from its centre).
struct Coordinate<'a> {
    positions: &'a [f64],
    /// Where the continuous fit put it.
    near: f64,
    /// A module stays at a length either side of the patient's segment: further off, the
    /// device's knee or ankle would sit away from the wearer's.
    module: bool,
}

/// A setting on positions and its block; the best so far with its position indices.
type Scored = (Setting, Vec<f64>);
type Best = Option<(Vec<usize>, Setting, Vec<f64>)>;

/// What the walk found.
pub(crate) struct OnPositions {
    /// The patient's fit on positions.
    pub setting: Setting,
    /// Its block of the adjustable layout: the phase offset, then each setting.
    pub block: Vec<f64>,
    /// Settings scored.
    pub evaluations: u64,
}

/// Patient `k`'s best settings on positions for the device of `x` (the adjustable layout of
/// `s`, whose block `k` holds the continuous settings, which the search starts around).
/// A module or an adjustment without positions stays where `x` and the patient's segments
/// put it. `None` when no setting on positions builds a linkage. Deterministic: the order of
/// the corners and of the steps is fixed.
pub(crate) fn on_positions(s: &Scoring, start: &Start, x: &[f64], k: usize) -> Option<OnPositions> {
    let family = s.family;
    let size = family.sizes[k];
    let at = s.block(k);
    let m = family.adjustments.len();
    let segments = [size.thigh_mm, size.shank_mm];
    // the coordinates with positions, and what each one is: a module (0, 1) or adjustment j
    let mut coords: Vec<(Coordinate, usize)> = Vec::new();
    for (i, p) in family.module_positions.iter().enumerate() {
        if let Some(p) = p {
            coords.push((
                Coordinate {
                    positions: p,
                    near: segments[i],
                    module: true,
                },
                i,
            ));
        }
    }
    for (j, a) in family.adjustments.iter().enumerate() {
        if let Some(p) = &a.positions {
            coords.push((
                Coordinate {
                    positions: p,
                    near: x[at + 1 + j],
                    module: false,
                },
                2 + j,
            ));
        }
    }
    let targets = std::slice::from_ref(&s.targets[k]);
    let mut evaluations = 0u64;
    let mut score = |idx: &[usize]| -> Option<Scored> {
        evaluations += 1;
        let mut modules = segments;
        let mut block = x[at..at + 1 + m].to_vec();
        for ((c, what), &i) in coords.iter().zip(idx) {
            match *what {
                w @ (0 | 1) => modules[w] = c.positions[i],
                j => block[1 + j - 2] = c.positions[i],
            }
        }
        // The patient alone, its modules at the positions' lengths: the same rule as every
        // patient of the family (and its target, which the modules do not change).
        let mut one = Family {
            patients: vec![family.patients[k].clone()],
            sizes: vec![size],
            weights: vec![family.weights[k]],
            aggregate: Aggregate::Worst,
            ..family.clone()
        };
        one.sizes[0].thigh_mm = modules[0];
        one.sizes[0].shank_mm = modules[1];
        let alone = Scoring::new(&one, targets).ok()?;
        let mut y = x[..s.nfree].to_vec();
        y.extend_from_slice(&block);
        let mut setting = alone.setting(start, &y, 0)?;
        setting.weight = family.weights[k];
        Some((setting, block))
    };
    let mut seen: BTreeMap<Vec<usize>, bool> = BTreeMap::new();
    let mut best: Best = None;
    let mut consider = |idx: Vec<usize>,
                        best: &mut Best,
                        score: &mut dyn FnMut(&[usize]) -> Option<Scored>|
     -> bool {
        if seen.insert(idx.clone(), true).is_some() {
            return false;
        }
        let Some((st, block)) = score(&idx) else {
            return false;
        };
        let better = best.as_ref().is_none_or(|(_, b, _)| st.rank() < b.rank());
        if better {
            *best = Some((idx, st, block));
        }
        better
    };
    // every corner of the positions around the continuous settings
    let brackets: Vec<Vec<usize>> = coords
        .iter()
        .map(|(c, _)| bracket(c.positions, c.near))
        .collect();
    let corners: usize = brackets.iter().map(Vec::len).product();
    for n in 0..corners {
        let mut rest = n;
        let idx: Vec<usize> = brackets
            .iter()
            .map(|b| {
                let i = b[rest % b.len()];
                rest /= b.len();
                i
            })
            .collect();
        consider(idx, &mut best, &mut score);
    }
    // then one position at a time, while a step improves
    for _ in 0..MAX_STEPS {
        let Some((from, _, _)) = best.clone() else {
            break;
        };
        let mut moved = false;
        for c in 0..coords.len() {
            for step in [-1i64, 1] {
                let i = from[c] as i64 + step;
                if i < 0 || i as usize >= coords[c].0.positions.len() {
                    continue;
                }
                if coords[c].0.module && !brackets[c].contains(&(i as usize)) {
                    continue;
                }
                let mut idx = from.clone();
                idx[c] = i as usize;
                moved |= consider(idx, &mut best, &mut score);
            }
        }
        if !moved {
            break;
        }
    }
    let (_, setting, block) = best?;
    Some(OnPositions {
        setting,
        block,
        evaluations,
    })
}
