//! OpenSim motion files (.mot, .sto): a text header ending in `endheader`, then a
//! tab-separated table with a `time` column and the model's coordinates, such as
//! `hip_flexion_r` and `knee_angle_r`. `inDegrees=yes|no` in the header gives the unit.
//!
//! Conventions assumed, and said in every import's notes:
//! - hip flexion is `hip_flexion_<side>`, flexion positive (both gait2392 and Rajagopal);
//! - the knee's sign depends on the model: gait2392 counts flexion negative, Rajagopal
//!   positive. It is found from the data (walking flexes the knee some 60 deg and never
//!   hyperextends it much, so the sign with the larger excursion is flexion) unless given;
//! - `pelvis_tilt` is OpenSim's rotation about the pelvis' z axis, positive when the pelvis
//!   tilts backwards (posterior): anterior tilt, as gait tables hold it, is its negative.

use super::recording::Recording;
use crate::input::ProblemError;
use std::path::Path;

/// Which leg's coordinates to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// `_l` coordinates.
    Left,
    /// `_r` coordinates.
    Right,
}

impl Side {
    /// The coordinate suffix.
    ///
    /// ```
    /// assert_eq!(exosynth::gait::opensim::Side::Left.suffix(), "_l");
    /// ```
    pub fn suffix(self) -> &'static str {
        match self {
            Side::Left => "_l",
            Side::Right => "_r",
        }
    }
}

/// How the file counts knee flexion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KneeSign {
    /// Found from the data.
    Detect,
    /// Flexion positive (Rajagopal).
    FlexionPositive,
    /// Flexion negative (gait2392).
    FlexionNegative,
}

/// A motion file read: the recording exosynth averages, and what was assumed or found.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Time, hip and knee flexion (deg, flexion positive), and anterior pelvic tilt where
    /// the file has `pelvis_tilt`.
    pub recording: Recording,
    /// One line for each convention applied (unit, knee sign, pelvis sign).
    pub notes: Vec<String>,
}

/// Reads an OpenSim .mot or .sto file's `side` coordinates.
///
/// Refuses, naming the file and what is wrong: no `endheader`, an `inDegrees` that is neither
/// yes nor no, a missing coordinate (listing the columns that are there), a cell that is not
/// a number, time not increasing, or a coordinate with no value at all.
///
/// ```
/// use exosynth::gait::opensim::{read_motion, KneeSign, Side};
/// let text = "walk\ninDegrees=no\nendheader\ntime\thip_flexion_r\tknee_angle_r\n0\t0.1\t-0.5\n0.01\t0.2\t-0.6\n";
/// let m = read_motion("walk.mot", text, Side::Right, KneeSign::Detect).unwrap();
/// assert!((m.recording.hip_deg[1] - 0.2f64.to_degrees()).abs() < 1e-12);
/// assert!((m.recording.knee_deg[0] - 0.5f64.to_degrees()).abs() < 1e-12); // flexion made positive
/// assert!(m.notes.iter().any(|n| n.contains("negative")));
/// ```
pub fn read_motion(
    source: impl AsRef<Path>,
    text: &str,
    side: Side,
    knee_sign: KneeSign,
) -> Result<Motion, ProblemError> {
    let source = source.as_ref();
    let err = |line: Option<usize>, key: Option<&str>, reason: String| {
        ProblemError::new(source, line, key, reason)
    };
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .ok_or_else(|| {
            err(
                None,
                Some("endheader"),
                "not an OpenSim motion file: its header never ends with an `endheader` line".into(),
            )
        })?;
    let mut notes = Vec::new();
    let mut degrees = None;
    let mut n_rows: Option<(usize, usize)> = None;
    for (i, l) in lines[..end].iter().enumerate() {
        if let Some((k, v)) = l.split_once('=')
            && k.trim().eq_ignore_ascii_case("nrows")
        {
            let n = v.trim().parse::<usize>().map_err(|_| {
                err(
                    Some(i + 1),
                    Some("nRows"),
                    format!("is a whole number of rows, got {:?}", v.trim()),
                )
            })?;
            n_rows = Some((n, i + 1));
        }
        if let Some((k, v)) = l.split_once('=')
            && k.trim().eq_ignore_ascii_case("indegrees")
        {
            degrees = Some(match v.trim().to_ascii_lowercase().as_str() {
                "yes" => true,
                "no" => false,
                other => {
                    return Err(err(
                        Some(i + 1),
                        Some("inDegrees"),
                        format!("is \"yes\" or \"no\", got {other:?}"),
                    ));
                }
            });
        }
    }
    let degrees = match degrees {
        Some(d) => {
            notes.push(format!(
                "angles in {} (inDegrees={})",
                if d { "degrees" } else { "radians, converted" },
                if d { "yes" } else { "no" }
            ));
            d
        }
        None => {
            notes.push("no inDegrees in the header: angles taken as degrees".into());
            true
        }
    };
    let header_line = end + 2; // 1-based line of the column names
    let mut rows = lines[end + 1..]
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, names)) = rows.next() else {
        return Err(err(None, None, "no table after `endheader`".into()));
    };
    let names: Vec<&str> = names.split('\t').map(str::trim).collect();
    // columns are found in any case; two that differ only in case are ambiguous
    let find_any = |name: &str| -> Result<Option<usize>, ProblemError> {
        let hits: Vec<usize> = (0..names.len())
            .filter(|&i| names[i].eq_ignore_ascii_case(name))
            .collect();
        match hits.as_slice() {
            [] => Ok(None),
            [one] => Ok(Some(*one)),
            [a, b, ..] => Err(err(
                Some(header_line),
                Some(name),
                format!(
                    "ambiguous: columns `{}` and `{}` differ only in case",
                    names[*a], names[*b]
                ),
            )),
        }
    };
    let find = |name: &str| -> Result<usize, ProblemError> {
        find_any(name)?.ok_or_else(|| {
            err(
                Some(header_line),
                Some(name),
                format!("no such column; the file has: {}", names.join(", ")),
            )
        })
    };
    let t_col = find("time")?;
    let hip_name = format!("hip_flexion{}", side.suffix());
    let knee_name = format!("knee_angle{}", side.suffix());
    let (h_col, k_col) = (find(&hip_name)?, find(&knee_name)?);
    let p_col = find_any("pelvis_tilt")?;
    let scale = if degrees {
        1.0
    } else {
        180.0 / std::f64::consts::PI
    };
    let (mut time, mut hip, mut knee, mut tilt) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, row) in rows {
        let line = end + 2 + i;
        let cells: Vec<&str> = row.split('\t').map(str::trim).collect();
        let value = |c: usize, name: &str| -> Result<f64, ProblemError> {
            let s = cells.get(c).copied().unwrap_or("");
            if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                return Ok(f64::NAN);
            }
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(Some(line), Some(name), format!("not a number: {s:?}")))
        };
        let t = value(t_col, "time")?;
        if !t.is_finite() || time.last().is_some_and(|&p| t <= p) {
            return Err(err(
                Some(line),
                Some("time"),
                format!("time must increase from row to row, got {t}"),
            ));
        }
        time.push(t);
        hip.push(value(h_col, &hip_name)? * scale);
        knee.push(value(k_col, &knee_name)? * scale);
        if let Some(p) = p_col {
            // OpenSim's pelvis_tilt is positive backwards; gait tables hold anterior tilt
            tilt.push(-value(p, "pelvis_tilt")? * scale);
        }
    }
    if let Some((n, line)) = n_rows
        && n != time.len()
    {
        return Err(err(
            Some(line),
            Some("nRows"),
            format!(
                "the header promises {n} rows, the table holds {}: {}",
                time.len(),
                if time.len() < n {
                    "truncated"
                } else {
                    "the header and the table disagree"
                }
            ),
        ));
    }
    for (name, v) in [(&hip_name, &hip), (&knee_name, &knee)] {
        if !v.iter().any(|x| x.is_finite()) {
            return Err(err(
                Some(header_line),
                Some(name),
                "has no value at all (every cell empty or NaN)".into(),
            ));
        }
    }
    // walking flexes the knee far more than it hyperextends it
    let (lo, hi) = v_extent(&knee);
    let negative = match knee_sign {
        KneeSign::FlexionPositive => false,
        KneeSign::FlexionNegative => true,
        KneeSign::Detect => -lo > hi,
    };
    notes.push(format!(
        "{knee_name}: flexion counted {} ({}; gait2392 counts it negative, Rajagopal positive)",
        if negative {
            "negative, sign flipped"
        } else {
            "positive"
        },
        match knee_sign {
            KneeSign::Detect => format!("found from the data: it spans {lo:.1} to {hi:.1} deg"),
            _ => "as the command line says".into(),
        }
    ));
    if negative {
        knee.iter_mut().for_each(|k| *k = -*k);
    }
    let pelvic_tilt_deg = match p_col {
        Some(_) if tilt.iter().any(|x| x.is_finite()) => {
            notes.push(
                "pelvis_tilt read as posterior-positive (OpenSim): anterior tilt is its negative"
                    .into(),
            );
            Some(tilt)
        }
        _ => None,
    };
    Ok(Motion {
        recording: Recording {
            source: source.to_path_buf(),
            time_s: time,
            hip_deg: hip,
            knee_deg: knee,
            pelvic_tilt_deg,
            names: super::recording::ChannelNames {
                hip: names[h_col].to_string(),
                knee: names[k_col].to_string(),
                pelvis: "pelvis_tilt".into(),
            },
        },
        notes,
    })
}

/// (min, max) of the finite values.
fn v_extent(v: &[f64]) -> (f64, f64) {
    v.iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(*x), hi.max(*x))
        })
}
