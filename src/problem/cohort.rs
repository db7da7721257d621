//! The patients of a sweep or a family: a grid of heights or a patient list (CSV), every size
//! checked before any job runs.

use crate::problem::{ProblemError, line_of, read_text};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// One patient of a sweep.
///
/// ```
/// use exosynth::problem::SweepPatient;
/// let p = SweepPatient { id: "h1500".into(), height_mm: Some(1500.0), thigh_mm: None, shank_mm: None, gait: None };
/// assert_eq!(p.id, "h1500");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPatient {
    /// The patient's id (a folder name).
    pub id: String,
    /// Height, mm.
    pub height_mm: Option<f64>,
    /// Measured thigh, mm.
    pub thigh_mm: Option<f64>,
    /// Measured shank, mm.
    pub shank_mm: Option<f64>,
    /// The patient's own gait: a table, or gait-lab files of one side.
    pub gait: Option<super::GaitSource>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPatients {
    heights_mm: Option<Spanned<RawGrid>>,
    csv: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    from: f64,
    to: f64,
    step: f64,
}

/// Reads a patient list: `id,height_mm` or `id,thigh_mm,shank_mm`, optionally `gait_file`
/// (relative to the list; lab trials separated by ';'), `side` and `angle_labels` (as
/// `[patient]`'s). Refuses a malformed row, a duplicate id, an impossible size or a missing
/// gait file, naming the row.
fn read_patients(file: &Path) -> Result<Vec<SweepPatient>, ProblemError> {
    let text = read_text(file)?;
    let (mut reader, headers) = crate::gait::csv_with_headers(file, &text, false)?;
    let col = |n: &str| headers.iter().position(|h| h == n);
    let id =
        col("id").ok_or_else(|| ProblemError::new(file, Some(1), Some("id"), "no id column"))?;
    let (h, t, s, g, side, labels) = (
        col("height_mm"),
        col("thigh_mm"),
        col("shank_mm"),
        col("gait_file"),
        col("side"),
        col("angle_labels"),
    );
    if h.is_none() && (t.is_none() || s.is_none()) {
        return Err(ProblemError::new(
            file,
            Some(1),
            Some("height_mm"),
            "a patient list needs height_mm, or thigh_mm and shank_mm",
        ));
    }
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            ProblemError::new(
                file,
                e.position().map(|p| p.line() as usize),
                None,
                format!("malformed row: {e}"),
            )
        })?;
        let line = record.position().map(|p| p.line() as usize);
        let cell = |c: Option<usize>| c.and_then(|c| record.get(c)).filter(|v| !v.is_empty());
        let number = |c: Option<usize>, key: &str| -> Result<Option<f64>, ProblemError> {
            match cell(c) {
                None => Ok(None),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| {
                        ProblemError::new(file, line, Some(key), format!("not a number: {v:?}"))
                    }),
            }
        };
        let pid = cell(Some(id)).unwrap_or("").to_string();
        if !crate::problem::valid_folder_name(&pid) {
            return Err(ProblemError::new(
                file,
                line,
                Some("id"),
                format!("an id is letters, digits, '-', '_' and '.', got {pid:?}"),
            ));
        }
        if !seen.insert(pid.clone()) {
            return Err(ProblemError::new(
                file,
                line,
                Some("id"),
                format!("duplicate id {pid:?}"),
            ));
        }
        let patient = SweepPatient {
            id: pid,
            height_mm: number(h, "height_mm")?,
            thigh_mm: number(t, "thigh_mm")?,
            shank_mm: number(s, "shank_mm")?,
            gait: None,
        };
        crate::gait::Patient::new(file, patient.height_mm, patient.thigh_mm, patient.shank_mm)
            .map_err(|e| ProblemError { line, ..e })?;
        // several lab trials of one patient are separated by ';'
        let files: Vec<PathBuf> = cell(g)
            .map(|v| {
                v.split(';')
                    .map(str::trim)
                    .filter(|f| !f.is_empty())
                    .map(|f| file.parent().unwrap_or(Path::new("")).join(f))
                    .collect()
            })
            .unwrap_or_default();
        if let Some(missing) = files.iter().find(|f| !f.is_file()) {
            return Err(ProblemError::new(
                file,
                line,
                Some("gait_file"),
                format!("no such gait file: {}", missing.display()),
            ));
        }
        let side_value = match cell(side) {
            None => None,
            Some("left") => Some(crate::gait::opensim::Side::Left),
            Some("right") => Some(crate::gait::opensim::Side::Right),
            Some(other) => {
                return Err(ProblemError::new(
                    file,
                    line,
                    Some("side"),
                    format!("\"left\" or \"right\", got {other:?}"),
                ));
            }
        };
        let gait = match (files.is_empty(), side_value) {
            (true, None) => None,
            (true, Some(_)) => {
                return Err(ProblemError::new(
                    file,
                    line,
                    Some("side"),
                    "a side without gait-lab files in gait_file",
                ));
            }
            (false, side) => Some(
                super::GaitSource::of_files(files, side)
                    .map_err(|reason| ProblemError::new(file, line, Some("gait_file"), reason))?,
            ),
        };
        let gait = match (gait, cell(labels)) {
            (gait, None) => gait,
            (Some(g), Some(l)) => Some(
                crate::gait::c3d::AngleLabels::parse(l)
                    .and_then(|l| g.with_labels(l))
                    .map_err(|reason| {
                        ProblemError::new(file, line, Some("angle_labels"), reason)
                    })?,
            ),
            (None, Some(_)) => {
                return Err(ProblemError::new(
                    file,
                    line,
                    Some("angle_labels"),
                    "angle labels without gait-lab files in gait_file",
                ));
            }
        };
        // a lab import is checked now, before any job starts, as a table is read
        if let Some(lab @ super::GaitSource::Lab { .. }) = &gait {
            lab.load().map_err(|e| ProblemError {
                reason: format!(
                    "{} (patient {}, line {})",
                    e.reason,
                    patient.id,
                    line.unwrap_or(0)
                ),
                ..e
            })?;
        }
        out.push(SweepPatient { gait, ..patient });
    }
    if out.is_empty() {
        return Err(ProblemError::new(
            file,
            None,
            None,
            "the patient list is empty",
        ));
    }
    Ok(out)
}

/// The patients of a `[patients]` section: a height grid or a patient list (its gait tables
/// added to `inputs`), every size checked.
pub(crate) fn patients_of(
    file: &Path,
    text: &str,
    raw: &RawPatients,
    dir: &Path,
    inputs: &mut Vec<PathBuf>,
) -> Result<Vec<SweepPatient>, ProblemError> {
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let patients = match (&raw.heights_mm, &raw.csv) {
        (Some(g), None) => {
            let grid = g.get_ref();
            if !(grid.step > 0.0
                && grid.from <= grid.to
                && grid.from.is_finite()
                && grid.to.is_finite())
            {
                return Err(ProblemError::new(
                    file,
                    at(g.span()),
                    Some("patients.heights_mm"),
                    "needs from <= to and step > 0",
                ));
            }
            let n = ((grid.to - grid.from) / grid.step + 1e-9).floor() as usize + 1;
            let mut out = Vec::with_capacity(n);
            for i in 0..n {
                let h = grid.from + i as f64 * grid.step;
                crate::gait::Patient::new(file, Some(h), None, None).map_err(|e| ProblemError {
                    line: at(g.span()),
                    key: Some("patients.heights_mm".into()),
                    ..e
                })?;
                out.push(SweepPatient {
                    id: format!("h{}", h.round() as i64),
                    height_mm: Some(h),
                    thigh_mm: None,
                    shank_mm: None,
                    gait: None,
                });
            }
            out
        }
        (None, Some(c)) => {
            let path = dir.join(c.get_ref());
            inputs.push(path.clone());
            let list = read_patients(&path)?;
            inputs.extend(list.iter().flat_map(|p| match &p.gait {
                Some(super::GaitSource::File(f)) => vec![f.clone()],
                Some(super::GaitSource::Lab { files, .. }) => files.clone(),
                _ => Vec::new(),
            }));
            list
        }
        _ => {
            return Err(ProblemError::new(
                file,
                None,
                Some("patients"),
                "give heights_mm or csv, one of them",
            ));
        }
    };
    Ok(patients)
}
