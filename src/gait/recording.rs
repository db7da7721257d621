//! Raw gait recordings (a time series of hip and knee flexion over many strides, as a
//! goniometer system exports it) averaged into a mean cycle with an SD band.
//!
//! Cycles are cut where the hip, smoothed over an eighth of a stride, rises through its mean
//! flexion (mid-swing). That event is sharp (the hip moves fastest there), needs no foot
//! sensor, and the fit's free phase offset makes the choice of origin immaterial. The stride
//! time is first estimated from the autocorrelation of the hip signal, which sets the
//! smoothing and the hysteresis that keeps noise from cutting extra cycles.

use super::GaitTable;
use crate::input::ProblemError;
use std::path::{Path, PathBuf};

/// A recording: one row per instant; missing values are NaN.
///
/// ```
/// use exosynth::gait::recording::Recording;
/// let r = Recording::parse("r.csv", "time_s,hip_deg,knee_deg\n0,1,2\n0.01,,3\n").unwrap();
/// assert!(r.hip_deg[1].is_nan());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Where it came from.
    pub source: PathBuf,
    /// Time of each row, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Hip flexion, deg (NaN where missing).
    pub hip_deg: Vec<f64>,
    /// Knee flexion, deg (NaN where missing).
    pub knee_deg: Vec<f64>,
    /// Anterior pelvic tilt, deg, where the source has it (NaN where missing).
    pub pelvic_tilt_deg: Option<Vec<f64>>,
    /// What the source calls each channel, for messages.
    pub names: ChannelNames,
}

/// What a recording's source calls its channels (a CSV's columns, a C3D file's point labels,
/// an OpenSim file's coordinates), so that a message names the angle as the file does.
///
/// ```
/// use exosynth::gait::recording::ChannelNames;
/// assert_eq!(ChannelNames::default().knee, "knee_deg");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelNames {
    /// The hip flexion's name.
    pub hip: String,
    /// The knee flexion's.
    pub knee: String,
    /// The pelvic tilt's.
    pub pelvis: String,
}

impl Default for ChannelNames {
    fn default() -> Self {
        ChannelNames {
            hip: "hip_deg".into(),
            knee: "knee_deg".into(),
            pelvis: "pelvic_tilt_deg".into(),
        }
    }
}

/// The stride durations accepted as a gait cycle, s: from 0.5 s (a cadence of 240 steps a
/// minute, beyond race walking's some 200) to 5 s (12 strides a minute, slower than the
/// slowest pathological gait the literature reports, some 20-30 steps a minute). A cut
/// outside it is not a stride of walking: two events missed, or a pause.
pub const STRIDE_RANGE_S: (f64, f64) = (0.5, 5.0);

/// The longest gap in an angle that a stride may hold, as a share of the stride: a gap is
/// bridged linearly, whose error is at most g^2/8 times the angle's second derivative; the
/// knee's sharpest bend in the normative cycle is about 6,500 deg per stride^2, so a gap of
/// 5 % errs by at most 2 deg. A stride with a longer gap is dropped, not filled.
pub const MAX_GAP_FRACTION: f64 = 0.05;

/// Where a mean cycle's phase 0 is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CycleOrigin {
    /// Where the hip, smoothed, rises through its mean flexion (mid-swing): a recording
    /// without gait events.
    HipRise,
    /// The side's foot strike, from a gait lab's events.
    FootStrike,
}

impl CycleOrigin {
    /// A sentence for the table's comment.
    ///
    /// ```
    /// use exosynth::gait::recording::CycleOrigin;
    /// assert!(CycleOrigin::FootStrike.describe().contains("foot strike"));
    /// ```
    pub fn describe(self) -> &'static str {
        match self {
            CycleOrigin::HipRise => {
                "phase 0 % is where the hip rises through its mean flexion (mid-swing)"
            }
            CycleOrigin::FootStrike => "phase 0 % is the foot strike (the gait lab's events)",
        }
    }
}

/// A stride found but left out of the mean, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Dropped {
    /// When it starts, s.
    pub start_s: f64,
    /// How long it lasts, s.
    pub duration_s: f64,
    /// Why it was left out.
    pub reason: String,
}

impl Recording {
    /// Reads a recording file.
    ///
    /// ```
    /// use exosynth::gait::recording::Recording;
    /// assert!(Recording::from_path("no/such.csv").is_err());
    /// ```
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        Self::parse(path, &crate::input::read_text(path)?)
    }

    /// Parses a recording: columns `time_s` (or `time`, `t_s`), `hip_deg` (or
    /// `hip_flexion_deg`, `hip`) and `knee_deg` (or `knee_flexion_deg`, `knee`). Blank and
    /// `NaN` cells are missing samples; time must be present and strictly increasing.
    ///
    /// ```
    /// use exosynth::gait::recording::Recording;
    /// let e = Recording::parse("r.csv", "time_s,hip_deg,knee_deg\n0,1,2\n0,1,2\n").unwrap_err();
    /// assert!(e.to_string().contains("r.csv:3: `time_s`: not sorted in time"));
    /// let e = Recording::parse("r.csv", "time_s,hip_deg\n0,1\n").unwrap_err();
    /// assert!(e.to_string().contains("knee"));
    /// ```
    pub fn parse(source: impl AsRef<Path>, text: &str) -> Result<Self, ProblemError> {
        let source = source.as_ref();
        let err = |line: Option<usize>, key: Option<&str>, reason: String| {
            ProblemError::new(source, line, key, reason)
        };
        let (mut reader, headers) = super::csv_with_headers(source, text, true)?;
        let col = |role: &str, names: &[&str]| {
            headers
                .iter()
                .position(|h| names.contains(&h.as_str()))
                .ok_or_else(|| {
                    err(
                        None,
                        Some(role),
                        format!("no {role} column: name it {}", names.join(" or ")),
                    )
                })
        };
        let t_col = col("time_s", &["time_s", "time", "t_s"])?;
        let h_col = col("hip_deg", &["hip_deg", "hip_flexion_deg", "hip"])?;
        let k_col = col("knee_deg", &["knee_deg", "knee_flexion_deg", "knee"])?;
        let (mut time_s, mut hip_deg, mut knee_deg) = (Vec::new(), Vec::new(), Vec::new());
        for record in reader.records() {
            let record = record.map_err(|e| {
                err(
                    e.position().map(|p| p.line() as usize),
                    None,
                    format!("malformed row: {e}"),
                )
            })?;
            let line = record.position().map(|p| p.line() as usize);
            let cell = |c: usize| record.get(c).unwrap_or("");
            let value = |c: usize, key: &str, missing_ok: bool| -> Result<f64, ProblemError> {
                let s = cell(c);
                if missing_ok && (s.is_empty() || s.eq_ignore_ascii_case("nan")) {
                    return Ok(f64::NAN);
                }
                match s.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(err(line, Some(key), format!("not a number: {s:?}"))),
                }
            };
            let t = value(t_col, &headers[t_col], false)?;
            if time_s.last().is_some_and(|&p| t <= p) {
                return Err(err(
                    line,
                    Some(&headers[t_col]),
                    format!(
                        "not sorted in time: {t} s follows {} s",
                        time_s.last().copied().unwrap_or(t)
                    ),
                ));
            }
            time_s.push(t);
            hip_deg.push(value(h_col, &headers[h_col], true)?);
            knee_deg.push(value(k_col, &headers[k_col], true)?);
        }
        Ok(Recording {
            source: source.to_path_buf(),
            time_s,
            hip_deg,
            knee_deg,
            pelvic_tilt_deg: None,
            names: ChannelNames {
                hip: headers[h_col].clone(),
                knee: headers[k_col].clone(),
                pelvis: "pelvic_tilt_deg".into(),
            },
        })
    }
}

/// One stride cut from a recording, resampled at the output phases.
#[derive(Debug, Clone, PartialEq)]
pub struct Stride {
    /// When it starts, s.
    pub start_s: f64,
    /// How long it lasts, s.
    pub duration_s: f64,
    /// Hip flexion at each output phase, deg.
    pub hip_deg: Vec<f64>,
    /// Knee flexion at each output phase, deg.
    pub knee_deg: Vec<f64>,
    /// Anterior pelvic tilt at each output phase, deg, where the recording has it.
    pub pelvic_tilt_deg: Option<Vec<f64>>,
}

/// The mean cycle of a recording and the strides it came from.
///
/// ```
/// use exosynth::gait::recording::{average, Recording};
/// // five strides of 1 s of a pure sine
/// let mut text = String::from("time_s,hip_deg,knee_deg\n");
/// for i in 0..500 {
///     let t = i as f64 * 0.01;
///     let w = std::f64::consts::TAU * t;
///     text += &format!("{t},{},{}\n", 20.0 * w.sin(), 30.0 + 30.0 * w.cos());
/// }
/// let rec = Recording::parse("r.csv", &text).unwrap();
/// let mean = average(&rec, 50).unwrap();
/// // cut where the hip rises through its mean: at 1, 2, 3 and 4 s (not at 0 s, where the
/// // recording starts), so three whole cycles
/// assert_eq!(mean.strides.len(), 3);
/// assert!((mean.strides[0].duration_s - 1.0).abs() < 0.01);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct AveragedGait {
    /// The mean cycle with SD columns, as a gait table.
    pub table: GaitTable,
    /// Every stride that went into it.
    pub strides: Vec<Stride>,
    /// Strides found but left out (a gap too long to bridge, a duration far from the
    /// median), with the reason.
    pub dropped: Vec<Dropped>,
    /// The median stride duration, s.
    pub median_s: f64,
    /// Where the cycle's phase 0 is.
    pub origin: CycleOrigin,
}

/// Fills missing samples by linear interpolation in time (the nearest value at the ends).
fn fill_missing(time: &[f64], v: &[f64]) -> Vec<f64> {
    let valid: Vec<usize> = (0..v.len()).filter(|&i| v[i].is_finite()).collect();
    let mut out = v.to_vec();
    for i in 0..v.len() {
        if out[i].is_finite() {
            continue;
        }
        let after = valid.partition_point(|&j| j < i);
        out[i] = match (after.checked_sub(1).map(|a| valid[a]), valid.get(after)) {
            (Some(a), Some(&b)) => {
                let w = (time[i] - time[a]) / (time[b] - time[a]);
                v[a] + w * (v[b] - v[a])
            }
            (Some(a), None) => v[a],
            (None, Some(&b)) => v[b],
            (None, None) => 0.0,
        };
    }
    out
}

/// Linear interpolation of `v(time)` at `t` (clamped to the ends).
fn interp(time: &[f64], v: &[f64], t: f64) -> f64 {
    let i = time.partition_point(|&x| x <= t);
    if i == 0 {
        return v[0];
    }
    if i >= time.len() {
        return v[time.len() - 1];
    }
    let w = (t - time[i - 1]) / (time[i] - time[i - 1]);
    v[i - 1] + w * (v[i] - v[i - 1])
}

/// Stride period in samples of a uniformly sampled signal, from its autocorrelation: the
/// highest peak after the first zero crossing, among lags that leave room for 3 strides.
fn period_samples(x: &[f64]) -> Option<usize> {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let r = |lag: usize| -> f64 {
        let s: f64 = d[..n - lag].iter().zip(&d[lag..]).map(|(a, b)| a * b).sum();
        s / (n - lag) as f64
    };
    let max_lag = n / 3;
    let mut lag = 1;
    while lag < max_lag && r(lag) > 0.0 {
        lag += 1;
    }
    if lag >= max_lag {
        return None;
    }
    let (mut best, mut best_r) = (None, 0.0);
    for l in lag..=max_lag {
        let v = r(l);
        if v > best_r {
            best = Some(l);
            best_r = v;
        }
    }
    best
}

/// Averages a recording into a mean cycle sampled at `samples` phases (k / samples).
///
/// Refuses, naming the file, a recording with too few valid samples, with no periodic
/// stride, or with fewer than 3 whole cycles.
///
/// ```
/// use exosynth::gait::recording::{average, Recording};
/// let rec = Recording::parse("r.csv", "time_s,hip_deg,knee_deg\n0,1,1\n1,2,2\n2,1,1\n3,2,2\n").unwrap();
/// assert!(average(&rec, 50).unwrap_err().to_string().contains("r.csv"));
/// ```
pub fn average(rec: &Recording, samples: usize) -> Result<AveragedGait, ProblemError> {
    average_between(rec, &hip_cuts(rec)?, samples, 3, CycleOrigin::HipRise)
}

/// Where a recording's cycles are cut when it has no gait events: each time the hip,
/// smoothed over an eighth of a stride, rises through its mean flexion (s). Refuses, naming
/// the file, a recording with too few valid samples or no periodic stride.
///
/// ```
/// use exosynth::gait::recording::{hip_cuts, Recording};
/// let mut text = String::from("time_s,hip_deg,knee_deg\n");
/// for i in 0..500 {
///     let t = i as f64 * 0.01;
///     text += &format!("{t},{},1\n", (std::f64::consts::TAU * t).sin());
/// }
/// let cuts = hip_cuts(&Recording::parse("r.csv", &text).unwrap()).unwrap();
/// assert_eq!(cuts.len(), 4); // 1, 2, 3 and 4 s
/// ```
pub fn hip_cuts(rec: &Recording) -> Result<Vec<f64>, ProblemError> {
    let err = |reason: String| ProblemError::new(&rec.source, None, None, reason);
    let n = rec.time_s.len();
    for (name, v) in [("hip_deg", &rec.hip_deg), ("knee_deg", &rec.knee_deg)] {
        let valid = v.iter().filter(|x| x.is_finite()).count();
        if n < 16 || valid * 2 < n {
            return Err(ProblemError::new(
                &rec.source,
                None,
                Some(name),
                format!("too few samples to average: {valid} valid of {n} rows"),
            ));
        }
    }
    let time = &rec.time_s;
    let hip = fill_missing(time, &rec.hip_deg);
    // Uniform resampling at the median step, for the period estimate and the smoothing.
    let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let m = ((time[n - 1] - time[0]) / dt).floor() as usize + 1;
    let grid: Vec<f64> = (0..m).map(|i| time[0] + i as f64 * dt).collect();
    let hip_u: Vec<f64> = grid.iter().map(|&t| interp(time, &hip, t)).collect();
    let period = period_samples(&hip_u).ok_or_else(|| {
        err("found no periodic stride in the hip signal (need at least 3 cycles)".into())
    })?;
    // Centred moving average over an eighth of a stride.
    let half = (period / 16).max(1);
    let smooth: Vec<f64> = (0..m)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(m));
            hip_u[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let level = smooth.iter().sum::<f64>() / m as f64;
    let (lo, hi) = crate::linkage::human::extent(&smooth);
    let band = 0.2 * 0.5 * (hi - lo);
    let mut crossings = Vec::new();
    let mut armed = false;
    for i in 1..m {
        if smooth[i] < level - band {
            armed = true;
        }
        if armed && smooth[i - 1] < level && smooth[i] >= level {
            let w = (level - smooth[i - 1]) / (smooth[i] - smooth[i - 1]);
            crossings.push(grid[i - 1] + w * dt);
            armed = false;
        }
    }
    Ok(crossings)
}

/// Averages the cycles between consecutive cut times (s) -- the hip's rises through its mean,
/// or a gait lab's foot strikes, as `origin` says -- into a mean cycle sampled at `samples`
/// phases; strides with a gap longer than [`MAX_GAP_FRACTION`] of them, outside
/// [`STRIDE_RANGE_S`], or more than 30 % off the median duration are left out. Refuses,
/// naming the file, fewer than `min_cycles` cycles.
///
/// ```
/// use exosynth::gait::recording::{average_between, CycleOrigin, Recording};
/// let mut text = String::from("time_s,hip_deg,knee_deg\n");
/// for i in 0..300 {
///     let t = i as f64 * 0.01;
///     text += &format!("{t},{},{}\n", (std::f64::consts::TAU * t).sin(), 1.0);
/// }
/// let rec = Recording::parse("r.csv", &text).unwrap();
/// let one = average_between(&rec, &[0.5, 1.5], 20, 1, CycleOrigin::FootStrike).unwrap();
/// assert_eq!(one.strides.len(), 1);
/// assert!(average_between(&rec, &[0.5, 1.5], 20, 2, CycleOrigin::FootStrike).is_err());
/// ```
pub fn average_between(
    rec: &Recording,
    cuts: &[f64],
    samples: usize,
    min_cycles: usize,
    origin: CycleOrigin,
) -> Result<AveragedGait, ProblemError> {
    let (strides, dropped) = cycles(rec, cuts, samples);
    pool(&rec.source, strides, dropped, samples, min_cycles, origin)
}

/// The missing runs of a channel: for each, the times of the valid samples either side
/// (infinite where there is none), and the times of its first and last missing sample.
fn missing_runs(time: &[f64], v: &[f64]) -> Vec<(f64, f64, f64, f64, usize)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < v.len() {
        if v[i].is_finite() {
            i += 1;
            continue;
        }
        let first = i;
        while i < v.len() && !v[i].is_finite() {
            i += 1;
        }
        let before = first.checked_sub(1).map_or(f64::NEG_INFINITY, |b| time[b]);
        let after = time.get(i).copied().unwrap_or(f64::INFINITY);
        runs.push((before, after, time[first], time[i - 1], i - first));
    }
    runs
}

/// The longest gap of a channel that a stride over `[a, b]` would bridge: its span (s,
/// between the valid samples either side), where it starts, and how many samples it misses.
fn longest_gap(runs: &[(f64, f64, f64, f64, usize)], a: f64, b: f64) -> Option<(f64, f64, usize)> {
    runs.iter()
        .filter(|r| r.2 <= b && r.3 >= a)
        .map(|r| (r.1 - r.0, r.2, r.4))
        .max_by(|x, y| x.0.total_cmp(&y.0))
}

/// Every cycle between consecutive cut times, resampled at `samples` phases, and those left
/// out: a stride whose hip or knee has a gap longer than [`MAX_GAP_FRACTION`] of it, or
/// whose duration is outside [`STRIDE_RANGE_S`]. A pelvic tilt with such a gap is left off
/// that stride (the mean then has none).
///
/// ```
/// use exosynth::gait::recording::{cycles, Recording};
/// let mut text = String::from("time_s,hip_deg,knee_deg\n");
/// for i in 0..300 {
///     let t = i as f64 * 0.01;
///     // the knee is missing from 1.2 to 1.4 s: a 0.21 s gap in the second stride
///     let knee = if (1.2..1.4).contains(&t) { String::new() } else { "1".into() };
///     text += &format!("{t},{},{knee}\n", (std::f64::consts::TAU * t).sin());
/// }
/// let rec = Recording::parse("r.csv", &text).unwrap();
/// let (kept, dropped) = cycles(&rec, &[0.0, 1.0, 2.0], 20);
/// assert_eq!((kept.len(), dropped.len()), (1, 1));
/// assert!(dropped[0].reason.contains("knee_deg"));
/// ```
pub fn cycles(rec: &Recording, cuts: &[f64], samples: usize) -> (Vec<Stride>, Vec<Dropped>) {
    let time = &rec.time_s;
    let hip = fill_missing(time, &rec.hip_deg);
    let knee = fill_missing(time, &rec.knee_deg);
    let tilt = rec.pelvic_tilt_deg.as_ref().map(|v| fill_missing(time, v));
    let hip_runs = missing_runs(time, &rec.hip_deg);
    let knee_runs = missing_runs(time, &rec.knee_deg);
    let tilt_runs = rec.pelvic_tilt_deg.as_ref().map(|v| missing_runs(time, v));
    let (lo, hi) = STRIDE_RANGE_S;
    let (mut kept, mut dropped) = (Vec::new(), Vec::new());
    for w in cuts.windows(2) {
        let duration = w[1] - w[0];
        let limit = MAX_GAP_FRACTION * duration;
        let drop = |reason: String| Dropped {
            start_s: w[0],
            duration_s: duration,
            reason,
        };
        if !(lo..=hi).contains(&duration) {
            dropped.push(drop(format!(
                "lasts {duration:.3} s, outside the {lo}-{hi} s of a stride of walking"
            )));
            continue;
        }
        let gap = [(&rec.names.hip, &hip_runs), (&rec.names.knee, &knee_runs)]
            .into_iter()
            .filter_map(|(name, runs)| longest_gap(runs, w[0], w[1]).map(|g| (name, g)))
            .find(|(_, g)| g.0 > limit);
        if let Some((name, (span, at, missing))) = gap {
            let span = if span.is_finite() {
                format!("{span:.3} s")
            } else {
                "to the end of the recording".into()
            };
            dropped.push(drop(format!(
                "{name} has a gap of {span} from {at:.3} s ({missing} samples missing): longer than the {limit:.3} s (5 % of the stride) that can be bridged"
            )));
            continue;
        }
        let at = |v: &[f64]| -> Vec<f64> {
            (0..samples)
                .map(|k| interp(time, v, w[0] + duration * k as f64 / samples as f64))
                .collect()
        };
        let tilt_ok = tilt_runs
            .as_ref()
            .is_some_and(|r| longest_gap(r, w[0], w[1]).is_none_or(|g| g.0 <= limit));
        kept.push(Stride {
            start_s: w[0],
            duration_s: duration,
            hip_deg: at(&hip),
            knee_deg: at(&knee),
            pelvic_tilt_deg: tilt.as_ref().filter(|_| tilt_ok).map(|v| at(v)),
        });
    }
    (kept, dropped)
}

/// The mean cycle of strides (from one recording or pooled from several), those more than
/// 30 % off the median duration left out and added to `dropped`; `source` names the table
/// and the refusal of fewer than `min_cycles` strides. The pelvic tilt is averaged where
/// every stride has it.
///
/// ```
/// use exosynth::gait::recording::{pool, CycleOrigin};
/// let e = pool("t.c3d".as_ref(), vec![], vec![], 50, 1, CycleOrigin::FootStrike).unwrap_err();
/// assert!(e.to_string().contains("found 0 whole gait cycles"));
/// ```
pub fn pool(
    source: &Path,
    all: Vec<Stride>,
    mut dropped: Vec<Dropped>,
    samples: usize,
    min_cycles: usize,
    origin: CycleOrigin,
) -> Result<AveragedGait, ProblemError> {
    let err = |reason: String| ProblemError::new(source, None, None, reason);
    let found = all.len();
    let need = min_cycles.max(1);
    if found < need {
        let why = match dropped.first() {
            Some(d) => format!(
                " ({} left out; the first, from {:.3} s: {})",
                dropped.len(),
                d.start_s,
                d.reason
            ),
            None => String::new(),
        };
        return Err(err(format!(
            "found {found} whole gait cycle{} in the recording{why}; at least {need} {} needed",
            if found == 1 { "" } else { "s" },
            if need > 1 { "are" } else { "is" }
        )));
    }
    let mut durations: Vec<f64> = all.iter().map(|s| s.duration_s).collect();
    durations.sort_by(f64::total_cmp);
    let median = durations[found / 2];
    let regular = |s: &Stride| (0.7 * median..=1.3 * median).contains(&s.duration_s);
    dropped.extend(all.iter().filter(|s| !regular(s)).map(|s| Dropped {
        start_s: s.start_s,
        duration_s: s.duration_s,
        reason: format!(
            "{:.3} s long, more than 30 % from the median {median:.3} s",
            s.duration_s
        ),
    }));
    let strides: Vec<Stride> = all.into_iter().filter(|s| regular(s)).collect();
    if strides.len() < need {
        return Err(err(format!(
            "only {} gait cycles have a regular duration (within 30 % of the median {median:.3} s); at least {need} needed",
            strides.len()
        )));
    }
    let c = strides.len() as f64;
    let mean_sd = |pick: fn(&Stride) -> &Vec<f64>| -> (Vec<f64>, Vec<f64>) {
        (0..samples)
            .map(|k| {
                let mean = strides.iter().map(|s| pick(s)[k]).sum::<f64>() / c;
                let var = strides
                    .iter()
                    .map(|s| (pick(s)[k] - mean).powi(2))
                    .sum::<f64>()
                    / (c - 1.0).max(1.0);
                (mean, var.sqrt())
            })
            .unzip()
    };
    let (hip_mean, hip_sd) = mean_sd(|s| &s.hip_deg);
    let (knee_mean, knee_sd) = mean_sd(|s| &s.knee_deg);
    let tilt_mean = strides
        .iter()
        .all(|s| s.pelvic_tilt_deg.is_some())
        .then(|| {
            (0..samples)
                .map(|k| {
                    strides
                        .iter()
                        .filter_map(|s| s.pelvic_tilt_deg.as_ref().map(|v| v[k]))
                        .sum::<f64>()
                        / c
                })
                .collect()
        });
    let table = GaitTable {
        source: source.to_path_buf(),
        phase: (0..samples).map(|k| k as f64 / samples as f64).collect(),
        hip_deg: hip_mean,
        knee_deg: knee_mean,
        hip_spread_deg: Some(hip_sd),
        knee_spread_deg: Some(knee_sd),
        pelvic_tilt_deg: tilt_mean,
    };
    Ok(AveragedGait {
        table,
        strides,
        dropped,
        median_s: median,
        origin,
    })
}
