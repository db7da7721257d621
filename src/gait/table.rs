//! Gait tables: a mean cycle of hip and knee flexion against the phase of the gait cycle.
//!
//! Columns are found by header name (case and surrounding blanks do not matter; other columns
//! are ignored):
//!
//! | role | accepted headers |
//! | --- | --- |
//! | phase in percent | `phase_pct`, `phase_percent`, `percent` |
//! | phase as a 0-1 fraction | `phase_frac`, `phase_fraction` |
//! | phase, either (percent when any value exceeds 1) | `phase` |
//! | hip flexion, deg | `hip_flexion_deg`, `hip_deg`, `hip` |
//! | knee flexion, deg | `knee_flexion_deg`, `knee_deg`, `knee` |
//! | hip spread, deg (optional) | `hip_flexion_sd_deg`, `hip_flexion_dev_deg`, `hip_sd_deg`, `hip_dev_deg` |
//! | knee spread, deg (optional) | `knee_flexion_sd_deg`, `knee_flexion_dev_deg`, `knee_sd_deg`, `knee_dev_deg` |
//! | anterior pelvic tilt, deg (optional) | `pelvic_tilt_deg`, `pelvis_tilt_deg` |
//!
//! Samples are used as given; a last row at 100 % repeats the first and is dropped.

use super::PeriodicSpline;
use crate::input::ProblemError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A validated gait table.
///
/// ```
/// use exosynth::gait::GaitTable;
/// let t = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// assert_eq!(t.len(), 50); // 0 to 98 %, the repeated 100 % row dropped
/// assert!((t.phase[1] - 0.02).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GaitTable {
    /// Where it came from, for messages.
    pub source: PathBuf,
    /// Phase of each sample as a fraction of the cycle, strictly increasing in [0, 1).
    pub phase: Vec<f64>,
    /// Hip flexion, deg (thigh relative to the pelvis).
    pub hip_deg: Vec<f64>,
    /// Knee flexion, deg.
    pub knee_deg: Vec<f64>,
    /// Spread of hip flexion (SD or whatever the source gives), deg.
    pub hip_spread_deg: Option<Vec<f64>>,
    /// Spread of knee flexion, deg.
    pub knee_spread_deg: Option<Vec<f64>>,
    /// Anterior pelvic tilt, deg.
    pub pelvic_tilt_deg: Option<Vec<f64>>,
}

#[derive(Clone, Copy, PartialEq)]
enum PhaseUnit {
    Percent,
    Fraction,
    Either,
}

fn find(headers: &[String], names: &[&str]) -> Vec<usize> {
    headers
        .iter()
        .enumerate()
        .filter(|(_, h)| names.contains(&h.as_str()))
        .map(|(i, _)| i)
        .collect()
}

impl GaitTable {
    /// Number of samples.
    ///
    /// ```
    /// # use exosynth::gait::GaitTable;
    /// assert_eq!(GaitTable::from_path("problems/gait/normative.csv").unwrap().len(), 50);
    /// ```
    pub fn len(&self) -> usize {
        self.phase.len()
    }

    /// True when there are no samples (never, for a validated table).
    ///
    /// ```
    /// # use exosynth::gait::GaitTable;
    /// assert!(!GaitTable::from_path("problems/gait/normative.csv").unwrap().is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.phase.is_empty()
    }

    /// Reads and validates a gait table file.
    ///
    /// ```
    /// use exosynth::gait::GaitTable;
    /// let e = GaitTable::from_path("no/such.csv").unwrap_err();
    /// assert!(e.to_string().contains("cannot read"));
    /// ```
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let text = crate::input::read_text(path)?;
        Self::parse(path, &text)
    }

    /// Parses and validates a gait table; `source` names it in messages.
    ///
    /// ```
    /// use exosynth::gait::GaitTable;
    /// let t = GaitTable::parse("t.csv", "phase,hip,knee\n0,10,0\n0.25,5,20\n0.5,-5,40\n0.75,0,10\n").unwrap();
    /// assert_eq!(t.phase, vec![0.0, 0.25, 0.5, 0.75]); // "phase" up to 1: a fraction
    /// let e = GaitTable::parse("t.csv", "phase,hip\n0,1\n").unwrap_err();
    /// assert!(e.to_string().contains("knee"));
    /// ```
    pub fn parse(source: impl AsRef<Path>, text: &str) -> Result<Self, ProblemError> {
        let source = source.as_ref();
        let err = |line: Option<usize>, key: Option<&str>, reason: String| {
            ProblemError::new(source, line, key, reason)
        };
        let (mut reader, headers) = super::csv_with_headers(source, text, false)?;
        let one =
            |role: &str, names: &[&str], required: bool| -> Result<Option<usize>, ProblemError> {
                let found = find(&headers, names);
                match found.as_slice() {
                    [] if required => Err(err(
                        None,
                        Some(role),
                        format!("no {role} column: name one of {}", names.join(", ")),
                    )),
                    [] => Ok(None),
                    [i] => Ok(Some(*i)),
                    _ => Err(err(
                        Some(1),
                        Some(role),
                        format!(
                            "more than one {role} column: {}",
                            found
                                .iter()
                                .map(|&i| headers[i].as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )),
                }
            };
        let pct = one("phase", &["phase_pct", "phase_percent", "percent"], false)?;
        let frac = one("phase", &["phase_frac", "phase_fraction"], false)?;
        let either = one("phase", &["phase"], false)?;
        let (phase_col, unit) = match (pct, frac, either) {
            (Some(i), None, None) => (i, PhaseUnit::Percent),
            (None, Some(i), None) => (i, PhaseUnit::Fraction),
            (None, None, Some(i)) => (i, PhaseUnit::Either),
            (None, None, None) => {
                return Err(err(
                    None,
                    Some("phase"),
                    "no phase column: name one phase_pct, phase_frac or phase".into(),
                ));
            }
            _ => {
                return Err(err(
                    Some(1),
                    Some("phase"),
                    "more than one phase column".into(),
                ));
            }
        };
        let hip_col =
            one("hip flexion", &["hip_flexion_deg", "hip_deg", "hip"], true)?.unwrap_or(0);
        let knee_col = one(
            "knee flexion",
            &["knee_flexion_deg", "knee_deg", "knee"],
            true,
        )?
        .unwrap_or(0);
        let hip_sd_col = one(
            "hip spread",
            &[
                "hip_flexion_sd_deg",
                "hip_flexion_dev_deg",
                "hip_sd_deg",
                "hip_dev_deg",
            ],
            false,
        )?;
        let knee_sd_col = one(
            "knee spread",
            &[
                "knee_flexion_sd_deg",
                "knee_flexion_dev_deg",
                "knee_sd_deg",
                "knee_dev_deg",
            ],
            false,
        )?;
        let tilt_col = one(
            "pelvic tilt",
            &["pelvic_tilt_deg", "pelvis_tilt_deg"],
            false,
        )?;

        let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
        let cols: Vec<Option<usize>> = vec![
            Some(phase_col),
            Some(hip_col),
            Some(knee_col),
            hip_sd_col,
            knee_sd_col,
            tilt_col,
        ];
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                err(line, None, format!("malformed row: {e}"))
            })?;
            let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
            let mut values = Vec::with_capacity(cols.len());
            for col in cols.iter().flatten() {
                let name = headers[*col].as_str();
                let cell = record.get(*col).unwrap_or("");
                let v: f64 = cell
                    .parse()
                    .map_err(|_| err(Some(line), Some(name), format!("not a number: {cell:?}")))?;
                if !v.is_finite() {
                    return Err(err(
                        Some(line),
                        Some(name),
                        format!("not a finite number: {cell:?}"),
                    ));
                }
                values.push(v);
            }
            rows.push((line, values));
        }
        let phase_key = headers[phase_col].clone();
        let scale = match unit {
            PhaseUnit::Percent => 0.01,
            PhaseUnit::Fraction => 1.0,
            PhaseUnit::Either => {
                if rows.iter().any(|(_, v)| v[0] > 1.0) {
                    0.01
                } else {
                    1.0
                }
            }
        };
        // A last row one full cycle after the first repeats it.
        if rows.len() >= 2 {
            let first = rows[0].1[0] * scale;
            let last = rows[rows.len() - 1].1[0] * scale;
            if (last - first - 1.0).abs() < 1e-9 {
                rows.pop();
            }
        }
        if rows.len() < 4 {
            return Err(err(
                None,
                None,
                format!(
                    "a gait table needs at least 4 samples over the cycle, found {}",
                    rows.len()
                ),
            ));
        }
        let mut prev: Option<f64> = None;
        for (line, v) in &rows {
            let p = v[0] * scale;
            if !(0.0..1.0).contains(&p) {
                let range = if scale == 1.0 { "[0, 1)" } else { "[0, 100)" };
                return Err(err(
                    Some(*line),
                    Some(&phase_key),
                    format!("phase {} is outside {range}", v[0]),
                ));
            }
            if prev.is_some_and(|q| p <= q) {
                return Err(err(
                    Some(*line),
                    Some(&phase_key),
                    format!("phase {} does not increase", v[0]),
                ));
            }
            prev = Some(p);
        }
        let column = |k: usize| -> Vec<f64> { rows.iter().map(|(_, v)| v[k]).collect() };
        let mut k = 3;
        let mut next_optional = |present: bool| {
            present.then(|| {
                let c = column(k);
                k += 1;
                c
            })
        };
        let hip_spread = next_optional(hip_sd_col.is_some());
        let knee_spread = next_optional(knee_sd_col.is_some());
        let tilt = next_optional(tilt_col.is_some());
        for (spread, col) in [(&hip_spread, hip_sd_col), (&knee_spread, knee_sd_col)] {
            if let (Some(values), Some(col)) = (spread, col)
                && let Some(i) = values.iter().position(|v| *v < 0.0)
            {
                return Err(err(
                    Some(rows[i].0),
                    Some(&headers[col]),
                    format!("a spread cannot be negative, got {}", values[i]),
                ));
            }
        }
        Ok(GaitTable {
            source: source.to_path_buf(),
            phase: rows.iter().map(|(_, v)| v[0] * scale).collect(),
            hip_deg: column(1),
            knee_deg: column(2),
            hip_spread_deg: hip_spread,
            knee_spread_deg: knee_spread,
            pelvic_tilt_deg: tilt,
        })
    }

    /// Periodic cubic splines of hip and knee flexion.
    ///
    /// ```
    /// # use exosynth::gait::GaitTable;
    /// let t = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// let (hip, _knee) = t.splines();
    /// assert!((hip.eval(t.phase[7]) - t.hip_deg[7]).abs() < 1e-12);
    /// ```
    pub fn splines(&self) -> (PeriodicSpline, PeriodicSpline) {
        // A validated table has >= 4 increasing phases in [0, 1) and finite values.
        let make = |y: &[f64]| {
            PeriodicSpline::new(&self.phase, y).unwrap_or_else(|| unreachable!("validated table"))
        };
        (make(&self.hip_deg), make(&self.knee_deg))
    }

    /// The table as CSV in the shipped layout (`phase_pct`, `hip_flexion_deg`,
    /// `hip_flexion_sd_deg`, `knee_flexion_deg`, `knee_flexion_sd_deg`), after `#` comment
    /// lines. Reading it back gives the same table.
    ///
    /// ```
    /// use exosynth::gait::GaitTable;
    /// let t = GaitTable::from_path("problems/gait/normative.csv").unwrap();
    /// let again = GaitTable::parse("x.csv", &t.to_csv(&["made by a doc test"])).unwrap();
    /// assert_eq!(again.hip_deg, t.hip_deg);
    /// ```
    pub fn to_csv(&self, comments: &[&str]) -> String {
        let mut s = String::new();
        for c in comments {
            let _ = writeln!(s, "# {c}");
        }
        let hip_sd = self.hip_spread_deg.is_some();
        let knee_sd = self.knee_spread_deg.is_some();
        let mut header = vec!["phase_pct", "hip_flexion_deg"];
        if hip_sd {
            header.push("hip_flexion_sd_deg");
        }
        header.push("knee_flexion_deg");
        if knee_sd {
            header.push("knee_flexion_sd_deg");
        }
        if self.pelvic_tilt_deg.is_some() {
            header.push("pelvic_tilt_deg");
        }
        let _ = writeln!(s, "{}", header.join(","));
        for i in 0..self.len() {
            let percent = (self.phase[i] * 100.0 * 1e9).round() / 1e9;
            let mut row = vec![format_number(percent), format_number(self.hip_deg[i])];
            if let Some(sd) = &self.hip_spread_deg {
                row.push(format_number(sd[i]));
            }
            row.push(format_number(self.knee_deg[i]));
            if let Some(sd) = &self.knee_spread_deg {
                row.push(format_number(sd[i]));
            }
            if let Some(tilt) = &self.pelvic_tilt_deg {
                row.push(format_number(tilt[i]));
            }
            let _ = writeln!(s, "{}", row.join(","));
        }
        s
    }
}

/// Shortest text that reads back as the same f64 (so tables round-trip exactly).
fn format_number(v: f64) -> String {
    format!("{v}")
}
