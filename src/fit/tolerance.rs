//! Manufacturing tolerance: a design as built, with every dimension off by a workshop's
//! error. Monte Carlo over uniform errors of +-T mm on every length and pivot coordinate and
//! +-A deg on every angle (the modules and settings included: they are made too), each sample
//! fitted to the patient like the design itself. A device that works only when built exactly
//! is not a device.
//!
//! Each sample draws its errors from its own generator, seeded from the study's seed and the
//! sample's index, so the study is the same on any number of threads.

use super::{Constraints, Metrics, evaluate_aligned};
use crate::gait::Target;
use crate::linkage::{Aligned, DimensionKind, Mechanism};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use rayon::prelude::*;

/// What one built sample gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuiltSample {
    /// Its path RMS, mm (infinite where it does not assemble over the turn).
    pub path_rms_mm: f64,
    /// Whether it builds and assembles over the whole turn.
    pub assembles: bool,
    /// Whether it also meets every constraint.
    pub feasible: bool,
}

/// A tolerance study of one design.
#[derive(Debug, Clone, PartialEq)]
pub struct ToleranceStudy {
    /// The error bound on lengths and coordinates, mm.
    pub tolerance_mm: f64,
    /// On angles, deg.
    pub tolerance_deg: f64,
    /// The seed.
    pub seed: u64,
    /// The design as drawn.
    pub nominal: Metrics,
    /// Every sample, in order.
    pub samples: Vec<BuiltSample>,
}

impl ToleranceStudy {
    /// The share of the samples that assemble over the whole turn, 0 to 1.
    pub fn assembled_share(&self) -> f64 {
        share(&self.samples, |s| s.assembles)
    }

    /// The share that assemble and meet every constraint, 0 to 1.
    pub fn feasible_share(&self) -> f64 {
        share(&self.samples, |s| s.feasible)
    }

    /// The nearest-rank quantile `q` (0 to 1) of the path RMS of the samples that assemble,
    /// mm (`None` if none does).
    ///
    /// ```
    /// # use exosynth::fit::{BuiltSample, Constraints, tolerance_study};
    /// # let d = exosynth::problem::parse_design("results/leg-synthesis/design-1.toml",
    /// #     &std::fs::read_to_string("results/leg-synthesis/design-1.toml").unwrap()).unwrap();
    /// # let a = exosynth::analysis::analyse(d, 360, &Default::default()).unwrap();
    /// # let at = a.design.mechanism.topology.aligned().unwrap();
    /// # let target = &a.patient.as_ref().unwrap().target;
    /// let mut t = tolerance_study(&a.design.mechanism, target, at, &Constraints::default(), 0.0, 0.0, 1, 1).unwrap();
    /// let s = |r| BuiltSample { path_rms_mm: r, assembles: true, feasible: true };
    /// t.samples = vec![s(3.0), s(1.0), s(2.0), s(4.0)];
    /// assert_eq!(t.quantile_mm(0.5), Some(2.0));
    /// assert_eq!(t.quantile_mm(1.0), Some(4.0));
    /// ```
    pub fn quantile_mm(&self, q: f64) -> Option<f64> {
        let mut v: Vec<f64> = self
            .samples
            .iter()
            .filter(|s| s.assembles)
            .map(|s| s.path_rms_mm)
            .collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let rank = ((q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize).clamp(1, v.len());
        Some(v[rank - 1])
    }
}

fn share(v: &[BuiltSample], f: impl Fn(&BuiltSample) -> bool) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().filter(|s| f(s)).count() as f64 / v.len() as f64
    }
}

/// A uniform number in [-1, 1] from the generator (53 random bits).
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    2.0 * u - 1.0
}

/// The design `mechanism` built `samples` times with uniform errors of +-`tolerance_mm` on
/// every length and point coordinate and +-`tolerance_deg` on every angle, each fitted to
/// `target` (its roles `at`) and checked against `constraints`; `None` when the design as
/// drawn does not build. Deterministic for a seed.
///
/// ```
/// use exosynth::fit::{Constraints, tolerance_study};
/// let d = exosynth::problem::parse_design("results/leg-synthesis/design-1.toml",
///     &std::fs::read_to_string("results/leg-synthesis/design-1.toml").unwrap()).unwrap();
/// let a = exosynth::analysis::analyse(d, 360, &Default::default()).unwrap();
/// let p = a.patient.as_ref().unwrap();
/// let at = a.design.mechanism.topology.aligned().unwrap();
/// let exact = tolerance_study(&a.design.mechanism, &p.target, at, &Constraints::default(), 0.0, 0.0, 4, 1).unwrap();
/// // built exactly, every sample is the design itself
/// assert!(exact.samples.iter().all(|s| s.path_rms_mm == exact.nominal.path_rms_mm));
/// ```
#[allow(clippy::too_many_arguments)]
pub fn tolerance_study(
    mechanism: &Mechanism,
    target: &Target,
    at: Aligned,
    constraints: &Constraints,
    tolerance_mm: f64,
    tolerance_deg: f64,
    samples: usize,
    seed: u64,
) -> Option<ToleranceStudy> {
    let fit = |m: &Mechanism| -> Option<Metrics> {
        let linkage = m.linkage().ok()?;
        Some(evaluate_aligned(&linkage, at, m.forward, &target.scheduled(&m.schedule)).metrics)
    };
    let nominal = fit(mechanism)?;
    let kinds: Vec<DimensionKind> = mechanism.topology.dimensions.iter().map(|d| d.1).collect();
    let samples: Vec<BuiltSample> = (0..samples)
        .into_par_iter()
        .map(|i| {
            // one generator per sample: the same errors on any number of threads
            let mut rng = ChaCha8Rng::seed_from_u64(
                seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (i as u64).wrapping_add(1),
            );
            let mut built = mechanism.clone();
            for (v, kind) in built.values.iter_mut().zip(&kinds) {
                let bound = match kind {
                    DimensionKind::AngleDeg => tolerance_deg,
                    _ => tolerance_mm,
                };
                *v += bound * unit(&mut rng);
            }
            match fit(&built) {
                Some(m) if m.assembly_margin_mm >= 0.0 && m.path_rms_mm.is_finite() => {
                    BuiltSample {
                        path_rms_mm: m.path_rms_mm,
                        assembles: true,
                        feasible: constraints.violation(&m.constraint_values()) <= 0.0,
                    }
                }
                _ => BuiltSample {
                    path_rms_mm: f64::INFINITY,
                    assembles: false,
                    feasible: false,
                },
            }
        })
        .collect();
    Some(ToleranceStudy {
        tolerance_mm,
        tolerance_deg,
        seed,
        nominal,
        samples,
    })
}
