//! A patient's gait-lab files (C3D trials, OpenSim motion files) imported into one gait
//! table: each file's cycles are cut (at the side's foot strikes where the file has events,
//! else where the hip rises through its mean), all files' cycles are pooled, and the mean
//! cycle is the table. A lab trial holds 1-3 strides, so several trials of one patient are
//! given together.

use super::c3d::read_c3d;
use super::opensim::{KneeSign, Side, read_motion};
use super::recording::{AveragedGait, Stride, cycles, hip_cuts, pool};
use crate::input::ProblemError;
use std::path::{Path, PathBuf};

/// Whether a file is a gait-lab file (by its extension: .c3d, .mot, .sto) rather than a gait
/// table.
///
/// ```
/// use exosynth::gait::lab::is_lab_file;
/// assert!(is_lab_file("trial.C3D".as_ref()) && is_lab_file("walk.mot".as_ref()));
/// assert!(!is_lab_file("mean.csv".as_ref()));
/// ```
pub fn is_lab_file(path: &Path) -> bool {
    matches!(
        path.extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .as_deref(),
        Some("c3d" | "mot" | "sto")
    )
}

/// Lab files imported: the pooled mean cycle, what each file gave, and the patient's own
/// measurements where the C3D files have them.
#[derive(Debug, Clone, PartialEq)]
pub struct LabImport {
    /// The pooled mean cycle (a gait table) and its strides.
    pub averaged: AveragedGait,
    /// One line per file and per convention applied.
    pub notes: Vec<String>,
    /// Thigh and shank from the joint centres (the mean of the files' medians), mm.
    pub segments_mm: Option<(f64, f64)>,
    /// The subject's body mass, kg, and height, mm, where a C3D file has them.
    pub mass_kg: Option<f64>,
    /// See `mass_kg`.
    pub height_mm: Option<f64>,
}

/// Imports and pools `files` of one patient's `side`. Every file is read and checked before
/// the pool is averaged; any bad file is refused naming it.
///
/// ```no_run
/// use exosynth::gait::{lab::import_lab, opensim::{KneeSign, Side}};
/// let lab = import_lab(&["t1.c3d".into(), "t2.c3d".into()], Side::Left, KneeSign::Detect, 50).unwrap();
/// println!("{} strides", lab.averaged.strides.len());
/// ```
pub fn import_lab(
    files: &[PathBuf],
    side: Side,
    knee: KneeSign,
    samples: usize,
) -> Result<LabImport, ProblemError> {
    let side_name = match side {
        Side::Left => "left",
        Side::Right => "right",
    };
    let mut all: Vec<Stride> = Vec::new();
    let mut notes = Vec::new();
    let (mut thighs, mut shanks) = (Vec::new(), Vec::new());
    let (mut mass_kg, mut height_mm) = (None, None);
    for file in files {
        let name = file.display().to_string();
        let bytes = std::fs::read(file)
            .map_err(|e| ProblemError::new(file, None, None, format!("cannot read: {e}")))?;
        let c3d = file
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("c3d"));
        let (recording, strikes) = if c3d {
            let t = read_c3d(file, &bytes, side)?;
            if let (Some(a), Some(b)) = (t.thigh_mm, t.shank_mm) {
                thighs.push(a);
                shanks.push(b);
            }
            mass_kg = mass_kg.or(t.mass_kg);
            height_mm = height_mm.or(t.height_mm);
            (t.recording, t.foot_strikes)
        } else if is_lab_file(file) {
            let text = String::from_utf8(bytes).map_err(|_| {
                ProblemError::new(
                    file,
                    None,
                    None,
                    "not a text file (an OpenSim motion file is text)",
                )
            })?;
            let m = read_motion(file, &text, side, knee)?;
            notes.extend(m.notes.iter().map(|n| format!("{name}: {n}")));
            (m.recording, None)
        } else {
            return Err(ProblemError::new(
                file,
                None,
                None,
                "not a gait-lab file: C3D (.c3d) and OpenSim (.mot, .sto) files are read",
            ));
        };
        let cuts = match strikes {
            Some(s) if s.len() >= 2 => {
                notes.push(format!(
                    "{name}: cycles cut at the {side_name} foot strikes ({} events)",
                    s.len()
                ));
                s
            }
            Some(s) => {
                return Err(ProblemError::new(
                    file,
                    None,
                    Some("EVENT"),
                    format!(
                        "the {side_name} side has {} \"Foot Strike\" event{}: a cycle needs two",
                        s.len(),
                        if s.len() == 1 { "" } else { "s" }
                    ),
                ));
            }
            None => {
                notes.push(format!(
                    "{name}: no gait events: cycles cut where the hip rises through its mean (as `gait average` does)"
                ));
                hip_cuts(&recording)?
            }
        };
        let found = cycles(&recording, &cuts, samples);
        notes.push(format!(
            "{name}: {} cycle{}",
            found.len(),
            if found.len() == 1 { "" } else { "s" }
        ));
        all.extend(found);
    }
    let source = files.first().cloned().unwrap_or_default();
    let averaged = pool(&source, all, samples, 1)?;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    Ok(LabImport {
        averaged,
        notes,
        segments_mm: (!thighs.is_empty()).then(|| (mean(&thighs), mean(&shanks))),
        mass_kg,
        height_mm,
    })
}
