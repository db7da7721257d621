//! A patient's gait-lab files (C3D trials, OpenSim motion files) imported into one gait
//! table: each file's cycles are cut (at the side's foot strikes where the file has events,
//! else where the hip rises through its mean), all files' cycles are pooled, and the mean
//! cycle is the table. A lab trial holds 1-3 strides, so several trials of one patient are
//! given together.

use super::c3d::parameters::EventSource;
use super::c3d::{AngleLabels, read_c3d};
use super::opensim::{KneeSign, Side, read_motion};
use super::recording::{
    AveragedGait, CycleOrigin, Dropped, Recording, STRIDE_RANGE_S, Stride, cycles, hip_cuts, pool,
};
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

/// Refuses the first file that is not a lab file (by [`is_lab_file`]): what `gait import` and
/// the Python package's `import_lab` check before reading anything.
///
/// ```
/// use exosynth::gait::lab::only_lab_files;
/// assert!(only_lab_files(&["a.c3d".into(), "b.mot".into()]).is_ok());
/// assert!(only_lab_files(&["a.c3d".into(), "mean.csv".into()]).unwrap_err().to_string().starts_with("mean.csv"));
/// ```
pub fn only_lab_files(files: &[PathBuf]) -> Result<(), ProblemError> {
    match files.iter().find(|f| !is_lab_file(f)) {
        Some(f) => Err(ProblemError::new(
            f,
            None,
            None,
            "cannot import this file: gait import reads C3D (.c3d) and OpenSim .mot and .sto files",
        )),
        None => Ok(()),
    }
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

/// How lab files are read: the side, the knee's sign in OpenSim files, the C3D angle
/// labels, and the phases per cycle of the table.
///
/// ```
/// use exosynth::gait::lab::LabOptions;
/// use exosynth::gait::opensim::Side;
/// let o = LabOptions::new(Side::Left);
/// assert_eq!(o.samples, 50);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabOptions {
    /// Which leg.
    pub side: Side,
    /// How OpenSim files count knee flexion.
    pub knee: KneeSign,
    /// The C3D point labels of the angles.
    pub labels: AngleLabels,
    /// Phases per cycle of the imported table.
    pub samples: usize,
}

impl LabOptions {
    /// `side`, with the knee's sign found from the data, the default Plug-in Gait labels and
    /// 50 phases.
    ///
    /// ```
    /// use exosynth::gait::lab::LabOptions;
    /// use exosynth::gait::opensim::{KneeSign, Side};
    /// assert_eq!(LabOptions::new(Side::Right).knee, KneeSign::Detect);
    /// ```
    pub fn new(side: Side) -> Self {
        LabOptions {
            side,
            knee: KneeSign::Detect,
            labels: AngleLabels::default(),
            samples: 50,
        }
    }
}

/// The side's name, as events' contexts and messages give it.
fn side_name(side: Side) -> &'static str {
    match side {
        Side::Left => "left",
        Side::Right => "right",
    }
}

/// Checks a trial's foot strikes (in time order) cut gait cycles: at least two, no two at
/// the same time, each stride within [`STRIDE_RANGE_S`]. The refusal names the file, the
/// side and the event times.
fn check_strikes(file: &Path, side: Side, strikes: &[f64]) -> Result<(), ProblemError> {
    let side = side_name(side);
    let times = || {
        strikes
            .iter()
            .map(|t| format!("{t:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let refuse = |reason: String| {
        Err(ProblemError::new(
            file,
            None,
            Some("EVENT"),
            format!(
                "the {side} foot strikes ({} s) {reason}: not a gait cycle",
                times()
            ),
        ))
    };
    if strikes.len() < 2 {
        return Err(ProblemError::new(
            file,
            None,
            Some("EVENT"),
            format!(
                "the {side} side has {} \"Foot Strike\" event{}{}: a cycle needs two",
                strikes.len(),
                if strikes.len() == 1 { "" } else { "s" },
                if strikes.is_empty() {
                    String::new()
                } else {
                    format!(" (at {} s)", times())
                }
            ),
        ));
    }
    if let Some(t) = strikes.iter().find(|t| !t.is_finite()) {
        return refuse(format!("hold a time that is not a number ({t})"));
    }
    let (lo, hi) = STRIDE_RANGE_S;
    for w in strikes.windows(2) {
        let d = w[1] - w[0];
        if d <= 0.0 {
            return refuse(format!(
                "do not increase: two at {:.3} s, a stride of {d:.3} s",
                w[0]
            ));
        }
        if !(lo..=hi).contains(&d) {
            return refuse(format!(
                "give a stride of {d:.3} s from {:.3} s, outside the {lo}-{hi} s of a stride of walking",
                w[0]
            ));
        }
    }
    Ok(())
}

/// How many samples of each angle a recording misses, for the refusal when no stride is
/// left.
fn missing_counts(name: &str, rec: &Recording) -> String {
    let n = rec.time_s.len();
    let count = |v: &[f64]| v.iter().filter(|x| !x.is_finite()).count();
    format!(
        "in {name}, {} misses {} of {n} frames and {} {} of {n}",
        rec.names.hip,
        count(&rec.hip_deg),
        rec.names.knee,
        count(&rec.knee_deg)
    )
}

/// Imports and pools `files` of one patient as `options` say. Every file is read and checked
/// before the pool is averaged; any bad file is refused naming it, and so are: foot strikes
/// that do not cut gait cycles (see `check_strikes`), files with events pooled with files
/// without (their cycles start at different phases), and no stride left once strides with
/// gaps too long to bridge are dropped (naming each angle and how many frames it misses).
///
/// ```no_run
/// use exosynth::gait::{lab::{import_lab, LabOptions}, opensim::Side};
/// let lab = import_lab(&["t1.c3d".into(), "t2.c3d".into()], &LabOptions::new(Side::Left)).unwrap();
/// println!("{} strides", lab.averaged.strides.len());
/// ```
pub fn import_lab(files: &[PathBuf], options: &LabOptions) -> Result<LabImport, ProblemError> {
    let side = options.side;
    let side_name = side_name(side);
    let samples = options.samples;
    let mut all: Vec<Stride> = Vec::new();
    let mut dropped: Vec<Dropped> = Vec::new();
    let mut notes = Vec::new();
    let mut missing = Vec::new();
    let mut origins: Vec<(CycleOrigin, String)> = Vec::new();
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
            let t = read_c3d(file, &bytes, side, &options.labels)?;
            if let (Some(a), Some(b)) = (t.thigh_mm, t.shank_mm) {
                thighs.push(a);
                shanks.push(b);
            }
            mass_kg = mass_kg.or(t.mass_kg);
            height_mm = height_mm.or(t.height_mm);
            notes.extend(t.notes.iter().map(|n| format!("{name}: {n}")));
            if t.foot_strikes.is_some() {
                notes.push(format!(
                    "{name}: events read from {}",
                    match t.events_from {
                        EventSource::Parameters => "the EVENT parameter group",
                        _ => "the header's event slots (the EVENT group has no TIMES)",
                    }
                ));
            }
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
            let m = read_motion(file, &text, side, options.knee)?;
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
        let (cuts, origin) = match strikes {
            Some(s) => {
                check_strikes(file, side, &s)?;
                notes.push(format!(
                    "{name}: cycles cut at the {side_name} foot strikes ({} events: {} s)",
                    s.len(),
                    s.iter()
                        .map(|t| format!("{t:.3}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                (s, CycleOrigin::FootStrike)
            }
            None => {
                notes.push(format!(
                    "{name}: no gait events: cycles cut where the hip rises through its mean (as `gait average` does)"
                ));
                (hip_cuts(&recording)?, CycleOrigin::HipRise)
            }
        };
        if let Some((other, other_name)) = origins.iter().find(|(o, _)| *o != origin) {
            let with = |o: &CycleOrigin| match o {
                CycleOrigin::FootStrike => "has gait events",
                CycleOrigin::HipRise => "has none",
            };
            return Err(ProblemError::new(
                file,
                None,
                Some("EVENT"),
                format!(
                    "{other_name} {} and this file {}: their cycles start at different phases and cannot be pooled",
                    with(other),
                    with(&origin)
                ),
            ));
        }
        origins.push((origin, name.clone()));
        let (found, lost) = cycles(&recording, &cuts, samples);
        notes.push(format!(
            "{name}: {} cycle{}{}",
            found.len(),
            if found.len() == 1 { "" } else { "s" },
            if lost.is_empty() {
                String::new()
            } else {
                format!(", {} dropped", lost.len())
            }
        ));
        missing.push(missing_counts(&name, &recording));
        all.extend(found);
        // the reason names the file, as several files are pooled
        dropped.extend(lost.into_iter().map(|d| Dropped {
            reason: format!("{name}: {}", d.reason),
            ..d
        }));
    }
    if all.is_empty() && !dropped.is_empty() {
        let source = files.first().cloned().unwrap_or_default();
        return Err(ProblemError::new(
            &source,
            None,
            None,
            format!(
                "no complete {side_name} stride: all {} were dropped (the first: {}); {}",
                dropped.len(),
                dropped[0].reason,
                missing.join("; ")
            ),
        ));
    }
    let source = files.first().cloned().unwrap_or_default();
    let origin = origins.first().map_or(CycleOrigin::FootStrike, |(o, _)| *o);
    let averaged = pool(&source, all, dropped, samples, 1, origin)?;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let measured = (!thighs.is_empty()).then(|| (mean(&thighs), mean(&shanks)));
    let (segments_mm, height_mm, mass_kg) =
        plausible_body(&source, measured, height_mm, mass_kg, &mut notes);
    Ok(LabImport {
        averaged,
        notes,
        segments_mm,
        mass_kg,
        height_mm,
    })
}

/// What a file measures of the body is kept only where an adult can have it: the segments by
/// the patient's own limits (lengths and their ratio), the height and mass by theirs. A
/// marker glitch or a file in other units must not become a patient file; the gait cycle is
/// still imported, and a note says what was left out and why.
///
/// ```
/// # use std::path::Path;
/// let mut notes = Vec::new();
/// let (seg, h, m) = exosynth::gait::lab::plausible_body(
///     Path::new("t.c3d"), Some((42.5, 45.3)), Some(1505.0), Some(475.0), &mut notes);
/// assert_eq!((seg, h, m), (None, Some(1505.0), None)); // cm read as mm; grams
/// assert_eq!(notes.len(), 2);
/// ```
pub fn plausible_body(
    source: &Path,
    segments_mm: Option<(f64, f64)>,
    height_mm: Option<f64>,
    mass_kg: Option<f64>,
    notes: &mut Vec<String>,
) -> (Option<(f64, f64)>, Option<f64>, Option<f64>) {
    use super::limits;
    let segments = segments_mm.filter(|&(thigh, shank)| {
        match super::Patient::new(source, None, Some(thigh), Some(shank)) {
            Ok(_) => true,
            Err(e) => {
                notes.push(format!(
                    "joint-centre lengths thigh {thigh:.1} mm, shank {shank:.1} mm left out, no patient file: {}",
                    e.reason
                ));
                false
            }
        }
    });
    let within = |v: f64, (lo, hi): (f64, f64)| v.is_finite() && (lo..=hi).contains(&v);
    let height = height_mm.filter(|&h| {
        let ok = within(h, limits::HEIGHT_MM);
        if !ok {
            notes.push(format!(
                "PROCESSING:Height {h} mm left out: an adult is {} to {} mm",
                limits::HEIGHT_MM.0,
                limits::HEIGHT_MM.1
            ));
        }
        ok
    });
    let mass = mass_kg.filter(|&m| {
        let ok = within(m, limits::MASS_KG);
        if !ok {
            notes.push(format!(
                "PROCESSING:Bodymass {m} kg left out: a body mass is {} to {} kg",
                limits::MASS_KG.0,
                limits::MASS_KG.1
            ));
        }
        ok
    });
    (segments, height, mass)
}
