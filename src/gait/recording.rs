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
    /// Strides found but left out because their duration was far from the median (from a
    /// long gap in the data, say).
    pub rejected: usize,
    /// Those strides: start and duration, s.
    pub dropped: Vec<(f64, f64)>,
    /// The median stride duration, s.
    pub median_s: f64,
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
    average_between(rec, &hip_cuts(rec)?, samples, 3)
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
    let (lo, hi) = crate::linkage::leg::extent(&smooth);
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
/// or a gait lab's foot strikes -- into a mean cycle sampled at `samples` phases; cycles more
/// than 30 % off the median duration are left out. Refuses, naming the file, fewer than
/// `min_cycles` cycles.
///
/// ```
/// use exosynth::gait::recording::{average_between, Recording};
/// let mut text = String::from("time_s,hip_deg,knee_deg\n");
/// for i in 0..300 {
///     let t = i as f64 * 0.01;
///     text += &format!("{t},{},{}\n", (std::f64::consts::TAU * t).sin(), 1.0);
/// }
/// let rec = Recording::parse("r.csv", &text).unwrap();
/// let one = average_between(&rec, &[0.5, 1.5], 20, 1).unwrap();
/// assert_eq!(one.strides.len(), 1);
/// assert!(average_between(&rec, &[0.5, 1.5], 20, 2).is_err());
/// ```
pub fn average_between(
    rec: &Recording,
    cuts: &[f64],
    samples: usize,
    min_cycles: usize,
) -> Result<AveragedGait, ProblemError> {
    pool(&rec.source, cycles(rec, cuts, samples), samples, min_cycles)
}

/// Every cycle between consecutive cut times, resampled at `samples` phases (none dropped).
pub fn cycles(rec: &Recording, cuts: &[f64], samples: usize) -> Vec<Stride> {
    let time = &rec.time_s;
    let hip = fill_missing(time, &rec.hip_deg);
    let knee = fill_missing(time, &rec.knee_deg);
    let tilt = rec.pelvic_tilt_deg.as_ref().map(|v| fill_missing(time, v));
    cuts.windows(2)
        .map(|w| {
            let duration = w[1] - w[0];
            let at = |v: &[f64]| -> Vec<f64> {
                (0..samples)
                    .map(|k| interp(time, v, w[0] + duration * k as f64 / samples as f64))
                    .collect()
            };
            Stride {
                start_s: w[0],
                duration_s: duration,
                hip_deg: at(&hip),
                knee_deg: at(&knee),
                pelvic_tilt_deg: tilt.as_ref().map(|v| at(v)),
            }
        })
        .collect()
}

/// The mean cycle of strides (from one recording or pooled from several), those more than
/// 30 % off the median duration left out; `source` names the table and the refusal of fewer
/// than `min_cycles` strides. The pelvic tilt is averaged where every stride has it.
pub fn pool(
    source: &Path,
    all: Vec<Stride>,
    samples: usize,
    min_cycles: usize,
) -> Result<AveragedGait, ProblemError> {
    let err = |reason: String| ProblemError::new(source, None, None, reason);
    let found = all.len();
    let need = min_cycles.max(1);
    if found < need {
        return Err(err(format!(
            "found {found} whole gait cycle{} in the recording; at least {need} {} needed",
            if found == 1 { "" } else { "s" },
            if need > 1 { "are" } else { "is" }
        )));
    }
    let mut durations: Vec<f64> = all.iter().map(|s| s.duration_s).collect();
    durations.sort_by(f64::total_cmp);
    let median = durations[found / 2];
    let regular = |s: &Stride| (0.7 * median..=1.3 * median).contains(&s.duration_s);
    let dropped = all
        .iter()
        .filter(|s| !regular(s))
        .map(|s| (s.start_s, s.duration_s))
        .collect();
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
        rejected: found - strides.len(),
        strides,
        dropped,
        median_s: median,
    })
}
