//! A new patient on a device that exists, of any topology: every shared dimension held, the
//! femur and tibia modules set to the patient's segments, and the device's adjustments set by
//! the family's own inner optimisation, scored by the family's own rule ([`super::family`]).
//! With several frames, each is fitted and the best kept.

use super::SAMPLING_SLACK;
use super::family::{Scoring, Setting, family_targets};
use super::inner::settle;
use super::positions::on_positions;
use super::refine_device::{Settings, refine_device};
use super::schedule::scheduled_setting;
use super::search::Start;
use crate::Error;
use crate::problem::{Device, DeviceFrame, PatientSpec, ProblemError, SweepPatient};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// The margins (deg or mm) by which the inner searches tighten the constraints, one search
/// each: the search scores the gait samples, the full metrics a 360-step turn, and a setting
/// the samples call feasible by the usual 0.03 can miss by more (the shipped adjustable
/// family's shortest patient: hip range 2.035 deg off against 2.0 allowed). A wider margin
/// finds settings that hold; the full metrics then choose.
pub const FIT_MARGINS: [f64; 4] = [SAMPLING_SLACK, 0.1, 0.3, 1.0];

/// One patient's fit of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceFit {
    /// The frame's label, for a device of several frames.
    pub frame: Option<String>,
    /// The settings and the fit they give.
    pub setting: Setting,
    /// The fit with every adjustment at its centre (the same as `setting` for a device
    /// without adjustments).
    pub centre: Setting,
    /// Evaluations of the inner optimisation.
    pub inner_evaluations: u64,
}

/// A frame that could not take the patient, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Unfit {
    /// The frame's label.
    pub frame: Option<String>,
    /// Why: its modules cannot reach the patient's segments, or no design assembles.
    pub reason: String,
}

/// Every frame's fit of the patient and the one chosen (the best by shortfall, then path RMS;
/// the first of equals).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameChoice {
    /// The frames that took the patient, in the device's order.
    pub fits: Vec<DeviceFit>,
    /// The frames that could not.
    pub unfit: Vec<Unfit>,
    /// Index into `fits` of the chosen frame.
    pub chosen: usize,
}

impl FrameChoice {
    /// The chosen frame's fit.
    ///
    /// ```no_run
    /// # use exosynth::problem::{read_devices, SweepPatient};
    /// # let frames = read_devices(std::path::Path::new("results/family-1500-1900-frames")).unwrap();
    /// # let spec = frames[0].device.patient_spec(Some(1760.0), None, None);
    /// # let who = SweepPatient { id: "h1760".into(), height_mm: Some(1760.0), thigh_mm: None, shank_mm: None, gait: None };
    /// let choice = exosynth::optimise::fit_frames(&frames, &who, &spec, 1).unwrap();
    /// assert_eq!(choice.best().frame.as_deref(), Some("M"));
    /// ```
    pub fn best(&self) -> &DeviceFit {
        &self.fits[self.chosen]
    }
}

/// Fits one patient to one device: the modules at the patient's thigh and shank (refused,
/// naming the device's range, when a module cannot reach them), then the adjustments by one
/// inner search per margin of [`FIT_MARGINS`] and crank direction; a setting is kept only when
/// its full-metric rank beats the centre's, so the answer is never worse than leaving every
/// adjustment at its centre. Deterministic for a seed, on any number of threads.
///
/// ```
/// use exosynth::problem::{parse_device, SweepPatient};
/// let file = std::path::Path::new("results/family-stephenson-1700-1800/device.toml");
/// let device = parse_device(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let who = SweepPatient { id: "h1750".into(), height_mm: Some(1750.0), thigh_mm: None, shank_mm: None, gait: None };
/// let fit = exosynth::optimise::fit_device(&device, &who, &device.patient_spec(Some(1750.0), None, None), 1).unwrap();
/// assert_eq!(fit.setting.mechanism.values[4], 0.245 * 1750.0); // AF, the thigh
/// assert!(fit.setting.offsets_mm.is_empty() && fit.setting == fit.centre);
/// ```
pub fn fit_device(
    device: &Device,
    who: &SweepPatient,
    spec: &PatientSpec,
    seed: u64,
) -> Result<DeviceFit, Error> {
    let family = device.family(who, spec.clone(), seed)?;
    let targets = family_targets(&family)?;
    let s = Scoring::new(&family, &targets)?;
    let start = Start {
        modes: device.modes.clone(),
        direction: device.direction,
        seed,
    };
    let x = vec![0.0; 1 + device.adjustments.len()];
    let found = fit_settings(&s, &start, &x, 0, seed).ok_or_else(|| {
        let sizes = &family.sizes[0];
        Error::from(ProblemError::new(
            &device.file,
            None,
            None,
            format!(
                "the device does not assemble for this patient (thigh {} mm, shank {} mm)",
                sizes.thigh_mm, sizes.shank_mm
            ),
        ))
    })?;
    // The gradient refinement of the settings from the best the inner searches found (the
    // device held: its shared dimensions are fixed), kept only where it improves: the
    // searches sample a landscape whose good settings lie on a narrow ridge (a Stephenson
    // leg's coupler length and frame pivots move together with the wearer's size).
    let (mut best, mut block) = (found.best, found.block);
    let mut evaluations = found.evaluations;
    if !device.adjustments.is_empty() {
        let key_at = |y: &[f64]| s.key_at(&start, y);
        let refined = |from: &[f64], direction: i8| -> Option<(Setting, Vec<f64>)> {
            let r = refine_device(
                &s,
                &device.adjustments,
                &start,
                &[direction],
                from,
                &key_at,
                family.problem.settings.device_iterations,
                Settings::Free,
            );
            s.setting(&start, &r.x, 0).map(|st| (st, r.x))
        };
        // from the best of the inner searches, and from the family's trend: the settings of
        // its smallest and largest patient, in proportion to this patient's size
        let mut froms = vec![(best.clone(), block.clone())];
        if let Some(from) = trend_block(device, &family.sizes[0]) {
            let mut y = from;
            if let Some(st) = s.setting(&start, &y, 0) {
                y[0] = st.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
                if let Ok((z, used)) = settle(&s, &start, &y, 0, SAMPLING_SLACK, seed ^ 0x7E4D) {
                    evaluations += used;
                    if let Some(sz) = s.setting(&start, &z, 0) {
                        froms.push((sz.clone(), z));
                    }
                }
                froms.push((st, y));
            }
        }
        for (st, from) in froms {
            for candidate in [
                Some((st.clone(), from.clone())),
                refined(&from, st.metrics.direction),
            ]
            .into_iter()
            .flatten()
            {
                if candidate.0.rank() < best.rank() {
                    (best, block) = candidate;
                }
            }
        }
    }
    if !family.discrete() {
        return Ok(DeviceFit {
            frame: None,
            setting: scheduled_setting(best, &family.problem, &targets[0]),
            centre: found.centre,
            inner_evaluations: evaluations,
        });
    }
    // A device with positions: the search over them, around the continuous settings.
    let mut y = x.clone();
    y.copy_from_slice(&block);
    let on = on_positions(&s, &start, &y, 0).ok_or_else(|| {
        Error::from(ProblemError::new(
            &device.file,
            None,
            None,
            "no setting on the device's positions assembles for this patient",
        ))
    })?;
    Ok(DeviceFit {
        frame: None,
        setting: scheduled_setting(on.setting, &family.problem, &targets[0]),
        centre: found.centre,
        inner_evaluations: evaluations + on.evaluations,
    })
}

/// What [`fit_settings`] found for one patient.
pub(crate) struct Settled {
    /// The best setting.
    pub best: Setting,
    /// Its block of the searched vector (phase offset, then the settings).
    pub block: Vec<f64>,
    /// Every adjustment at its centre.
    pub centre: Setting,
    /// Evaluations spent.
    pub evaluations: u64,
}

/// Patient `k`'s best settings on the device of `x` (whose block `k` is ignored): the centre
/// of every adjustment, then one inner search from it per margin of [`FIT_MARGINS`] and crank
/// direction (the phase from the centre's full metrics), the best by full-metric rank.
/// `exosynth fit` and the family's last step both use it, with the same seeds, so that fitting
/// a family's patient to its device.toml gives the family's own settings unless the family
/// found better.
pub(crate) fn fit_settings(
    s: &Scoring,
    start: &Start,
    x: &[f64],
    k: usize,
    seed: u64,
) -> Option<Settled> {
    let at = s.block(k);
    let m = s.family.adjustments.len();
    let width = 1 + m;
    let mut x = x.to_vec();
    x[at..at + width].fill(0.0);
    let centre = s.setting(start, &x, k)?;
    x[at] = centre.metrics.phase_offset_deg.to_radians().rem_euclid(TAU);
    let mut best = (centre.clone(), x[at..at + width].to_vec());
    let mut evaluations = 0;
    if m == 0 {
        return Some(Settled {
            best: best.0,
            block: best.1,
            centre,
            evaluations,
        });
    }
    // the same seed mixing as the family's inner searches
    let base = seed.wrapping_mul(0xD1B5_4A32_D192_ED03);
    // each search's evaluations, and its setting with its block
    type Found = (u64, Option<(Setting, Vec<f64>)>);
    // The search scores one crank direction; the device's recorded one is the family
    // search's start, which need not be the direction this patient's full metrics choose
    // (the shipped adjustable device of the paper's leg: +1, against -1 for every patient;
    // searching +1 alone left 1725 mm at the centre's 89.5 mm, -1 gives 84.5 mm). So both,
    // the centre's first.
    let d0 = centre.metrics.direction;
    let tries: Vec<Found> = (0..2 * FIT_MARGINS.len())
        .into_par_iter()
        .map(|t| {
            let margin = FIT_MARGINS[t % FIT_MARGINS.len()];
            let start = Start {
                direction: if t < FIT_MARGINS.len() { d0 } else { -d0 },
                ..start.clone()
            };
            match settle(s, &start, &x, k, margin, base ^ t as u64) {
                Ok((y, used)) => (
                    used,
                    s.setting(&start, &y, k)
                        .map(|st| (st, y[at..at + width].to_vec())),
                ),
                Err(_) => (0, None),
            }
        })
        .collect();
    for (used, found) in tries {
        evaluations += used;
        if let Some((st, block)) = found
            && st.rank() < best.0.rank()
        {
            best = (st, block);
        }
    }
    Some(Settled {
        best: best.0,
        block: best.1,
        centre,
        evaluations,
    })
}

/// Fits the patient to every frame of a device ([`fit_device`]) and chooses the best. A frame
/// whose modules cannot reach the patient is listed as unfit; when no frame can take the
/// patient, the first frame's refusal (which names its range) is the error.
pub fn fit_frames(
    frames: &[DeviceFrame],
    who: &SweepPatient,
    spec: &PatientSpec,
    seed: u64,
) -> Result<FrameChoice, Error> {
    let mut fits = Vec::new();
    let mut unfit = Vec::new();
    let mut first_error = None;
    for f in frames {
        match fit_device(&f.device, who, spec, seed) {
            Ok(fit) => fits.push(DeviceFit {
                frame: f.label.clone(),
                ..fit
            }),
            // bad input (a module out of range, a device that does not assemble) rules the
            // frame out; a read error of the gait is the same for every frame, so it stops
            Err(e) if e.exit_code() == 2 && frames.len() > 1 => {
                unfit.push(Unfit {
                    frame: f.label.clone(),
                    reason: e.to_string(),
                });
                first_error.get_or_insert(e);
            }
            Err(e) => return Err(e),
        }
    }
    let Some(chosen) = (0..fits.len()).min_by_key(|&i| (fits[i].setting.rank(), i)) else {
        return Err(first_error
            .unwrap_or_else(|| ProblemError::new("device", None, None, "no frame to fit").into()));
    };
    Ok(FrameChoice {
        fits,
        unfit,
        chosen,
    })
}

/// A patient's block (phase 0, then each setting) from the family's trend: each adjustment's
/// settings at the family's smallest and largest patient, in proportion to this patient's
/// thigh and shank together (clamped into the travel); `None` for a device without one.
fn trend_block(device: &Device, size: &crate::gait::Patient) -> Option<Vec<f64>> {
    let [s0, s1] = device.record.trend_size_mm?;
    let z = if s1 > s0 {
        (size.thigh_mm + size.shank_mm - s0) / (s1 - s0)
    } else {
        0.5
    };
    let mut block = vec![0.0];
    for a in &device.adjustments {
        let [lo, hi] = device.record.adjustments.get(&a.name)?.trend()?;
        let (min, max) = a.setting_range();
        block.push((lo + z * (hi - lo)).clamp(min, max));
    }
    Some(block)
}
