//! The fewest frame sizes for a family: split the patients, in order of height, into
//! consecutive ranges, each served by one device (every patient feasible and within the
//! family's path RMS threshold).
//!
//! Greedy: starting from the shortest patient, a frame grows one patient at a time while a
//! family search over it still serves everyone; the next frame starts where it stopped. When
//! any sub-range of a servable range is servable, growing each frame as far as it goes gives
//! the fewest frames (the classic interval-cover argument: no split can end its first frame
//! later, and so on by induction). A stochastic search can miss a servable range, so the count
//! is an upper bound found by a reproducible procedure; every try is reported.

use super::RunContext;
use super::{FamilyOutcome, optimise_family};
use crate::Error;
use crate::problem::Family;
use crate::problem::ProblemError;

/// One family search over a range of patients.
///
/// ```
/// use exosynth::optimise::frames::Try;
/// let t = Try { first: 0, last: 3, worst_mm: 68.5, served: 4 };
/// assert!(t.serves_all());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Try {
    /// Index of the range's first patient (in height order).
    pub first: usize,
    /// Index of its last patient.
    pub last: usize,
    /// The largest path RMS among its patients, mm.
    pub worst_mm: f64,
    /// How many of its patients the device serves.
    pub served: usize,
}

impl Try {
    /// True when the device serves every patient of the range.
    ///
    /// ```
    /// use exosynth::optimise::frames::Try;
    /// assert!(!Try { first: 2, last: 4, worst_mm: 75.0, served: 2 }.serves_all());
    /// ```
    pub fn serves_all(&self) -> bool {
        self.served == self.last - self.first + 1
    }
}

/// One frame size: its patients as a family, and the device found for them (see
/// [`fewest_frames`]).
#[derive(Debug, Clone)]
pub struct Frame {
    /// "S", "M", "L" and so on.
    pub label: String,
    /// The frame's patients as a family of their own (named `<family>-<label>`).
    pub family: Family,
    /// Its device.
    pub outcome: FamilyOutcome,
}

/// Size labels for `count` frames, shortest first.
///
/// ```
/// use exosynth::optimise::frames::labels;
/// assert_eq!(labels(3), ["S", "M", "L"]);
/// assert_eq!(labels(7)[6], "frame-7");
/// ```
pub fn labels(count: usize) -> Vec<String> {
    let named: &[&str] = match count {
        1 => &["one-size"],
        2 => &["S", "L"],
        3 => &["S", "M", "L"],
        4 => &["S", "M", "L", "XL"],
        5 => &["XS", "S", "M", "L", "XL"],
        _ => &[],
    };
    if named.is_empty() {
        (1..=count).map(|k| format!("frame-{k}")).collect()
    } else {
        named.iter().map(|s| s.to_string()).collect()
    }
}

/// The family restricted to patients `first..=last`.
pub(crate) fn sub_family(family: &Family, first: usize, last: usize) -> Family {
    let r = first..last + 1;
    Family {
        name: family.name.clone(),
        patients: family.patients[r.clone()].to_vec(),
        sizes: family.sizes[r.clone()].to_vec(),
        weights: family.weights[r].to_vec(),
        ..family.clone()
    }
}

/// Finds the fewest frames by the greedy rule above ([`greedy_split`] with a family search as
/// the test of a range). `ctx` counts objective evaluations and may stop each search early;
/// `on_try` hears of every search as it ends. A patient no frame can serve, even alone, gets a
/// frame of its own (reported as not served) and the split goes on. Refuses a family without a
/// threshold or with a patient of unknown height, or with patients out of height order.
///
/// ```no_run
/// use exosynth::{optimise::frames::fewest_frames, problem::parse_family};
/// let file = std::path::Path::new("problems/family-1500-1900-adjustable.toml");
/// let family = parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let (frames, tries) = fewest_frames(&family, &Default::default(), |_| {}).unwrap();
/// assert!(frames.len() <= tries.len());
/// ```
pub fn fewest_frames(
    family: &Family,
    ctx: &RunContext,
    mut on_try: impl FnMut(&Try),
) -> Result<(Vec<Frame>, Vec<Try>), Error> {
    let refuse = |key: &str, reason: String| -> Error {
        ProblemError::new(&family.file, None, Some(key), reason).into()
    };
    if family.threshold_mm.is_none() {
        return Err(refuse(
            "path_rms_threshold_mm",
            "finding frame sizes needs a threshold to serve patients within".into(),
        ));
    }
    let mut heights = Vec::with_capacity(family.patients.len());
    for p in &family.patients {
        heights.push(p.height_mm.ok_or_else(|| {
            refuse(
                "patients",
                format!("patient {} has no height to order the frames by", p.id),
            )
        })?);
    }
    if heights.windows(2).any(|w| w[1] < w[0]) {
        return Err(refuse(
            "patients",
            "finding frame sizes needs the patients in order of height".into(),
        ));
    }
    let mut tries = Vec::new();
    let found = greedy_split(family.patients.len(), |first, last| {
        let sub = sub_family(family, first, last);
        let outcome = optimise_family(&sub, ctx)?;
        let t = Try {
            first,
            last,
            worst_mm: outcome.worst_mm(),
            served: outcome.served(family.threshold_mm),
        };
        on_try(&t);
        tries.push(t);
        Ok::<_, Error>((t.serves_all(), (sub, outcome)))
    })?;
    let names = labels(found.len());
    let frames = found
        .into_iter()
        .zip(names)
        .map(|((_, _, (mut sub, outcome)), label)| {
            sub.name = format!("{}-{label}", family.name);
            Frame {
                label,
                family: sub,
                outcome,
            }
        })
        .collect();
    Ok((frames, tries))
}

/// The greedy split of `n` items in order into consecutive ranges: each range grows from its
/// first item while `search(first, last)` says it serves them all, and ends at the last range
/// that did (or at its first item alone, served or not). Returns each range's first and last
/// index and the search's result for it; `search` sees every try, in order.
///
/// ```
/// use exosynth::optimise::frames::greedy_split;
/// // items 0..6 with sizes; a range serves when its sizes differ by at most 2
/// let sizes = [1, 2, 3, 6, 7, 20];
/// let split = greedy_split(6, |a, b| Ok::<_, exosynth::Error>((sizes[b] - sizes[a] <= 2, ()))).unwrap();
/// let ranges: Vec<(usize, usize)> = split.iter().map(|r| (r.0, r.1)).collect();
/// assert_eq!(ranges, [(0, 2), (3, 4), (5, 5)]);
/// ```
pub fn greedy_split<T, E>(
    n: usize,
    mut search: impl FnMut(usize, usize) -> Result<(bool, T), E>,
) -> Result<Vec<(usize, usize, T)>, E> {
    let mut out = Vec::new();
    let mut first = 0;
    while first < n {
        let mut kept = None;
        for last in first..n {
            let (serves, result) = search(first, last)?;
            // A lone item that cannot be served still gets its range.
            if serves || last == first {
                kept = Some((last, result));
            }
            if !serves {
                break;
            }
        }
        // The first try of a range is always kept, so there is one.
        let Some((last, result)) = kept else { break };
        out.push((first, last, result));
        first = last + 1;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The fewest ranges by dynamic programming over every split, for a predicate where a
    /// lone item may also fail (it then takes a range alone).
    fn fewest(n: usize, serves: &dyn Fn(usize, usize) -> bool) -> usize {
        let mut best = vec![usize::MAX; n + 1];
        best[0] = 0;
        for end in 1..=n {
            for start in 0..end {
                if (serves(start, end - 1) || start == end - 1) && best[start] != usize::MAX {
                    best[end] = best[end].min(best[start] + 1);
                }
            }
        }
        best[n]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 300,
            rng_seed: proptest::test_runner::RngSeed::Fixed(11),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]
        /// With a hereditary predicate (a sub-range of a served range is served), the greedy
        /// split needs no more ranges than the best split, covers every item once, in order,
        /// and asks about each range at most once.
        #[test]
        fn the_greedy_split_is_the_fewest(
            sizes in proptest::collection::vec(0.0..100.0f64, 1..14),
            bad in proptest::collection::vec(proptest::bool::weighted(0.1), 14),
            width in 0.0..60.0f64,
        ) {
            let n = sizes.len();
            let serves = |a: usize, b: usize| {
                let (lo, hi) = sizes[a..=b].iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
                hi - lo <= width && !bad[a..=b].iter().any(|&x| x)
            };
            let mut asked = Vec::new();
            let split = greedy_split(n, |a, b| {
                asked.push((a, b));
                Ok::<_, ()>((serves(a, b), ()))
            }).unwrap();
            prop_assert_eq!(split.len(), fewest(n, &serves));
            prop_assert_eq!(split[0].0, 0);
            prop_assert_eq!(split.last().unwrap().1, n - 1);
            for w in split.windows(2) {
                prop_assert_eq!(w[1].0, w[0].1 + 1);
            }
            let mut unique = asked.clone();
            unique.sort_unstable();
            unique.dedup();
            prop_assert_eq!(unique.len(), asked.len());
            prop_assert!(asked.len() <= n + split.len());
        }
    }
}
