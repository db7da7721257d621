//! C3D files from Vicon Nexus with Plug-in Gait, read with the `c3dio` crate.
//!
//! What is read:
//! - the model's angles `LHipAngles`/`RHipAngles`, `LKneeAngles`/`RKneeAngles` and
//!   `LPelvisAngles`/`RPelvisAngles`, flexion (and anterior tilt) as the first component, in
//!   degrees (a subject prefix such as `Anna:` is allowed);
//! - the gait events: "Foot Strike" with context "Left" or "Right" cut the side's cycles
//!   (c3dio reads the events the header holds, up to 18: a lab trial of 1-3 strides has
//!   fewer);
//! - the joint centres `LFEP` (hip), `LFEO` (knee) and `LTIO` (ankle), or the `R` ones, in
//!   `POINT:UNITS`: the thigh is the median over frames of |FEP - FEO|, the shank of
//!   |FEO - TIO|;
//! - the subject's `Bodymass` (kg) and `Height` (mm) from the `PROCESSING` group, where
//!   present.

use super::opensim::Side;
use super::recording::Recording;
use crate::input::ProblemError;
use c3dio::{C3d, ParameterData};
use std::path::Path;

/// A Plug-in Gait trial read: the recording of one side, its foot strikes, and the patient's
/// own measurements where the file has them.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Time (s, from the trial's first frame at `(first_frame - 1) / rate`), hip and knee
    /// flexion and, where present, anterior pelvic tilt (deg).
    pub recording: Recording,
    /// The side's foot strikes, s; `None` when the file has no events at all.
    pub foot_strikes: Option<Vec<f64>>,
    /// Hip joint centre to knee joint centre, median over frames, mm.
    pub thigh_mm: Option<f64>,
    /// Knee joint centre to ankle joint centre, mm.
    pub shank_mm: Option<f64>,
    /// `PROCESSING:Bodymass`, kg.
    pub mass_kg: Option<f64>,
    /// `PROCESSING:Height`, mm.
    pub height_mm: Option<f64>,
}

/// A label without its subject prefix ("Anna:LHipAngles" -> "LHipAngles").
fn bare(label: &str) -> &str {
    label.rsplit(':').next().unwrap_or(label).trim()
}

/// A number parameter of the PROCESSING group, by name in any case.
fn processing(c3d: &C3d, name: &str) -> Option<f64> {
    let p = c3d
        .parameters
        .get("PROCESSING", name)
        .or_else(|| c3d.parameters.get("PROCESSING", &name.to_ascii_uppercase()))?;
    match &p.data {
        ParameterData::Float(v) => v.first().map(|x| f64::from(*x)),
        ParameterData::Integer(v) => v.first().map(|x| f64::from(*x)),
        _ => None,
    }
    .filter(|x| x.is_finite() && *x > 0.0)
}

/// Reads a C3D file's `side`. Refuses, naming the file: bytes that are not a C3D file, a file
/// shorter than its header says (truncated), and missing angle labels (listing the labels
/// that are there).
///
/// ```no_run
/// use exosynth::gait::{c3d::read_c3d, opensim::Side};
/// let bytes = std::fs::read("trial.c3d").unwrap();
/// let t = read_c3d("trial.c3d", &bytes, Side::Left).unwrap();
/// println!("{} frames, thigh {:?} mm", t.recording.time_s.len(), t.thigh_mm);
/// ```
pub fn read_c3d(source: impl AsRef<Path>, bytes: &[u8], side: Side) -> Result<Trial, ProblemError> {
    let source = source.as_ref();
    let err = |key: Option<&str>, reason: String| ProblemError::new(source, None, key, reason);
    let c3d =
        C3d::from_bytes(bytes).map_err(|e| err(None, format!("not a readable C3D file: {e}")))?;
    let p = &c3d.points;
    let frames = p.points.rows();
    let expected = usize::from(p.last_frame).saturating_sub(usize::from(p.first_frame)) + 1;
    if frames < expected {
        return Err(err(
            None,
            format!("truncated: its header promises {expected} frames, the file holds {frames}"),
        ));
    }
    let rate = f64::from(p.frame_rate);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(err(Some("POINT:RATE"), format!("not a frame rate: {rate}")));
    }
    let s = match side {
        Side::Left => "L",
        Side::Right => "R",
    };
    let column = |name: &str| p.labels.iter().position(|l| bare(l) == name);
    let angles = |what: &str| -> Result<usize, ProblemError> {
        let name = format!("{s}{what}Angles");
        column(&name).ok_or_else(|| {
            let there: Vec<&str> = p.labels.iter().map(|l| bare(l)).collect();
            err(
                Some(&name),
                format!("no such point label; the file has: {}", there.join(", ")),
            )
        })
    };
    let (hip_c, knee_c) = (angles("Hip")?, angles("Knee")?);
    let pelvis_c = column(&format!("{s}PelvisAngles"));
    // a point the system could not reconstruct has a negative residual
    let value = |f: usize, c: usize, k: usize| -> f64 {
        let m = &p.points[(f, c)];
        if m.residual < 0.0 {
            f64::NAN
        } else {
            f64::from(m.point[k])
        }
    };
    let t0 = (f64::from(p.first_frame) - 1.0) / rate;
    let time_s: Vec<f64> = (0..frames).map(|f| t0 + f as f64 / rate).collect();
    let recording = Recording {
        source: source.to_path_buf(),
        hip_deg: (0..frames).map(|f| value(f, hip_c, 0)).collect(),
        knee_deg: (0..frames).map(|f| value(f, knee_c, 0)).collect(),
        pelvic_tilt_deg: pelvis_c.map(|c| (0..frames).map(|f| value(f, c, 0)).collect()),
        time_s,
    };
    // joint centres, in the file's point units
    let unit_mm = match p
        .units
        .iter()
        .collect::<String>()
        .trim()
        .to_ascii_lowercase()
        .as_str()
    {
        "m" => 1000.0,
        "cm" => 10.0,
        _ => 1.0,
    };
    let segment = |a: &str, b: &str| -> Option<f64> {
        let (ca, cb) = (column(&format!("{s}{a}"))?, column(&format!("{s}{b}"))?);
        let mut d: Vec<f64> = (0..frames)
            .filter_map(|f| {
                let (pa, pb) = (&p.points[(f, ca)], &p.points[(f, cb)]);
                (pa.residual >= 0.0 && pb.residual >= 0.0).then(|| {
                    let v: f64 = (0..3)
                        .map(|k| (f64::from(pa.point[k]) - f64::from(pb.point[k])).powi(2))
                        .sum();
                    v.sqrt() * unit_mm
                })
            })
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        Some(d[d.len() / 2])
    };
    let context = match side {
        Side::Left => "left",
        Side::Right => "right",
    };
    let foot_strikes = (c3d.events.num_events() > 0).then(|| {
        let mut t: Vec<f64> = c3d
            .events
            .iter()
            .filter(|e| {
                e.label.trim().eq_ignore_ascii_case("foot strike")
                    && e.context.trim().eq_ignore_ascii_case(context)
            })
            .map(|e| f64::from(e.time))
            .collect();
        t.sort_by(f64::total_cmp);
        t
    });
    Ok(Trial {
        recording,
        foot_strikes,
        thigh_mm: segment("FEP", "FEO"),
        shank_mm: segment("FEO", "TIO"),
        mass_kg: processing(&c3d, "Bodymass"),
        height_mm: processing(&c3d, "Height"),
    })
}
