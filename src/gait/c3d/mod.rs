//! C3D files from Vicon Nexus with Plug-in Gait: points through the `c3dio` crate, the header
//! and parameter section (events above all) through [`parameters`], this module's own reader.
//!
//! What is read:
//! - the model's angles, by default `LHipAngles`/`RHipAngles`, `LKneeAngles`/`RKneeAngles`
//!   and `LPelvisAngles`/`RPelvisAngles` (other names by an [`AngleLabels`] template),
//!   flexion (and anterior tilt) as the first component, in degrees; a subject prefix such as
//!   `Anna:` is allowed;
//! - the gait events from the EVENT parameter group (EVENT:TIMES, minutes and seconds, with
//!   LABELS and CONTEXTS), else from the header's 18 slots: "Foot Strike" with context "Left"
//!   or "Right" cut the side's cycles; an event outside the trial's frames is not used, and
//!   the trial's notes say so;
//! - the joint centres `LFEP` (hip), `LFEO` (knee) and `LTIO` (ankle), or the `R` ones, in
//!   `POINT:UNITS`: the thigh is the median over frames of |FEP - FEO|, the shank of
//!   |FEO - TIO|;
//! - the subject's `Bodymass` (kg) and `Height` (mm) from the `PROCESSING` group, where
//!   present.
//!
//! Frame k (1-based) of a file whose header's first frame is f is at (f + k - 2) / rate s,
//! the clock the events are given on.

pub mod parameters;

use super::opensim::Side;
use super::recording::{ChannelNames, Recording};
use crate::input::ProblemError;
use c3dio::{C3d, ParameterData};
use parameters::{EventSource, ParameterSection, events, without_events};
use std::cell::Cell;
use std::path::Path;

/// Which point labels hold the hip, knee and (optionally) pelvis angles: templates in which
/// `{S}` stands for the side's letter, L or R.
///
/// ```
/// use exosynth::gait::c3d::AngleLabels;
/// let l = AngleLabels::parse("{S}HipAnglesV,{S}KneeAnglesV").unwrap();
/// assert_eq!(l.for_side("L").0, "LHipAnglesV");
/// assert!(l.pelvis.is_none());
/// assert_eq!(AngleLabels::default().for_side("R").1, "RKneeAngles");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AngleLabels {
    /// The hip's label template.
    pub hip: String,
    /// The knee's.
    pub knee: String,
    /// The pelvis', where its tilt is read.
    pub pelvis: Option<String>,
    /// Whether a user gave the templates (then a missing pelvis label is refused; by default
    /// the pelvis is read where the file has it).
    pub explicit: bool,
}

impl Default for AngleLabels {
    fn default() -> Self {
        AngleLabels {
            hip: "{S}HipAngles".into(),
            knee: "{S}KneeAngles".into(),
            pelvis: Some("{S}PelvisAngles".into()),
            explicit: false,
        }
    }
}

impl AngleLabels {
    /// Parses `hip,knee[,pelvis]`: two or three comma-separated labels, each of letters,
    /// digits, `_`, `:` and `{S}`. The reason is for the caller to place.
    ///
    /// ```
    /// use exosynth::gait::c3d::AngleLabels;
    /// assert!(AngleLabels::parse("{S}HipAngles").unwrap_err().contains("two or three"));
    /// assert!(AngleLabels::parse("{S}Hip Angles,{S}KneeAngles").is_err());
    /// assert_eq!(AngleLabels::parse("{S}HipAngles,{S}KneeAngles,{S}PelvisAngles").unwrap().template(),
    ///            "{S}HipAngles,{S}KneeAngles,{S}PelvisAngles");
    /// ```
    pub fn parse(template: &str) -> Result<Self, String> {
        let parts: Vec<&str> = template.split(',').map(str::trim).collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(format!(
                "two or three comma-separated labels (hip, knee[, pelvis]), such as '{{S}}HipAnglesV,{{S}}KneeAnglesV', got {template:?}"
            ));
        }
        for p in &parts {
            let bare = p.replace("{S}", "");
            if p.is_empty()
                || !bare
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':')
            {
                return Err(format!(
                    "{p:?} is not a point label: letters, digits, '_', ':' and {{S}} (the side's L or R)"
                ));
            }
        }
        Ok(AngleLabels {
            hip: parts[0].to_string(),
            knee: parts[1].to_string(),
            pelvis: parts.get(2).map(|s| s.to_string()),
            explicit: true,
        })
    }

    /// The templates as `parse` reads them.
    ///
    /// ```
    /// use exosynth::gait::c3d::AngleLabels;
    /// assert_eq!(AngleLabels::default().template(), "{S}HipAngles,{S}KneeAngles,{S}PelvisAngles");
    /// ```
    pub fn template(&self) -> String {
        let mut t = format!("{},{}", self.hip, self.knee);
        if let Some(p) = &self.pelvis {
            t.push(',');
            t.push_str(p);
        }
        t
    }

    /// The labels for a side's letter ("L" or "R"): hip, knee, pelvis.
    ///
    /// ```
    /// use exosynth::gait::c3d::AngleLabels;
    /// assert_eq!(AngleLabels::default().for_side("L").2.as_deref(), Some("LPelvisAngles"));
    /// ```
    pub fn for_side(&self, s: &str) -> (String, String, Option<String>) {
        let at = |t: &str| t.replace("{S}", s);
        (
            at(&self.hip),
            at(&self.knee),
            self.pelvis.as_deref().map(at),
        )
    }
}

/// A Plug-in Gait trial read: the recording of one side, its foot strikes, and the patient's
/// own measurements where the file has them.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Time (s, frame k at `(first_frame + k - 2) / rate`), hip and knee flexion and, where
    /// present, anterior pelvic tilt (deg).
    pub recording: Recording,
    /// The side's foot strikes inside the trial, in time order, s; `None` when the file has
    /// no events at all.
    pub foot_strikes: Option<Vec<f64>>,
    /// Where the events were read.
    pub events_from: EventSource,
    /// What the reader noticed: events outside the trial, say.
    pub notes: Vec<String>,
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

thread_local! {
    /// Set while this thread runs `c3dio`, so that the panic hook [`quiet_reader_panics`]
    /// installs stays silent for a panic that [`read_c3d`] catches and reports.
    static IN_READER: Cell<bool> = const { Cell::new(false) };
}

/// Installs (once) a panic hook that prints nothing for a panic inside the C3D reader, which
/// [`read_c3d`] turns into a refusal naming the file; every other panic is printed by the
/// hook that was there before. A binary calls it at start; without it such a panic is still
/// caught, only printed as well.
///
/// ```
/// exosynth::gait::c3d::quiet_reader_panics();
/// exosynth::gait::c3d::quiet_reader_panics(); // a second call changes nothing
/// ```
pub fn quiet_reader_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let before = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_READER.with(Cell::get) {
                before(info);
            }
        }));
    });
}

/// `c3dio`'s reading of a file, a panic inside it caught and returned as its message.
fn c3dio_read(bytes: &[u8]) -> Result<Result<C3d, String>, String> {
    IN_READER.with(|f| f.set(true));
    let out = std::panic::catch_unwind(|| C3d::from_bytes(bytes).map_err(|e| e.to_string()));
    IN_READER.with(|f| f.set(false));
    out.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into())
    })
}

/// The file's labels closest to `wanted` (edit distance, any case), at most `n`.
fn closest<'a>(labels: &[&'a str], wanted: &str, n: usize) -> Vec<&'a str> {
    let w = wanted.to_ascii_lowercase();
    let mut scored: Vec<(usize, &str)> = labels
        .iter()
        .map(|l| (strsim::levenshtein(&l.to_ascii_lowercase(), &w), *l))
        .collect();
    scored.sort();
    scored.dedup_by(|a, b| a.1 == b.1);
    scored.into_iter().take(n).map(|(_, l)| l).collect()
}

/// A template for the file's labels where they are the default ones with something before or
/// after (`LHipAnglesV`: `{S}HipAnglesV,{S}KneeAnglesV[,{S}PelvisAnglesV]`), if every part
/// of it is there for side `s`.
fn suggested_template(labels: &[&str], s: &str) -> Option<String> {
    let wanted = format!("{s}HipAngles");
    let found = labels.iter().find(|l| l.contains(&wanted))?;
    let at = found.find(&wanted)?;
    let (before, after) = (&found[..at], &found[at + wanted.len()..]);
    let make = |what: &str| format!("{before}{{S}}{what}{after}");
    let knee = make("KneeAngles");
    if !labels.contains(&knee.replace("{S}", s).as_str()) {
        return None;
    }
    let pelvis = make("PelvisAngles");
    let mut t = format!("{},{knee}", make("HipAngles"));
    if labels.contains(&pelvis.replace("{S}", s).as_str()) {
        t.push(',');
        t.push_str(&pelvis);
    }
    Some(t)
}

/// Reads a C3D file's `side`, its angles under `labels`. Refuses, naming the file: bytes that
/// are not a C3D file, a file shorter than its header says (truncated), a malformed EVENT
/// group, a panic of the C3D reader, and missing angle labels (listing the closest labels the
/// file has, a template where the file's labels look like the defaults with a suffix, and
/// then every label).
///
/// ```no_run
/// use exosynth::gait::{c3d::{read_c3d, AngleLabels}, opensim::Side};
/// let bytes = std::fs::read("trial.c3d").unwrap();
/// let t = read_c3d("trial.c3d", &bytes, Side::Left, &AngleLabels::default()).unwrap();
/// println!("{} frames, thigh {:?} mm", t.recording.time_s.len(), t.thigh_mm);
/// ```
pub fn read_c3d(
    source: impl AsRef<Path>,
    bytes: &[u8],
    side: Side,
    labels: &AngleLabels,
) -> Result<Trial, ProblemError> {
    let source = source.as_ref();
    let err = |key: Option<&str>, reason: String| ProblemError::new(source, None, key, reason);
    let section = ParameterSection::read(bytes)
        .map_err(|e| err(None, format!("not a readable C3D file: {e}")))?;
    let (all_events, events_from) =
        events(bytes, &section).map_err(|(key, reason)| err(Some(&key), reason))?;
    let c3d = c3dio_read(&without_events(bytes, &section))
        .map_err(|panic| {
            err(
                None,
                format!("the C3D reader (c3dio) failed on this file: {panic}"),
            )
        })?
        .map_err(|e| err(None, format!("not a readable C3D file: {e}")))?;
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
    // a label past the points the frames hold names nothing
    let there: Vec<&str> = p
        .labels
        .iter()
        .take(p.points.cols())
        .map(|l| bare(l))
        .collect();
    let column = |name: &str| there.iter().position(|l| *l == name);
    let (hip_name, knee_name, pelvis_name) = labels.for_side(s);
    let angles = |name: &str| -> Result<usize, ProblemError> {
        column(name).ok_or_else(|| {
            let near = closest(&there, name, 5);
            let hint = match (labels.explicit, suggested_template(&there, s)) {
                (false, Some(t)) => format!(
                    "; they look like the model's outputs under other names: give --angle-labels '{t}' (or angle_labels in [patient])"
                ),
                _ => String::new(),
            };
            let from = if labels.explicit {
                format!(" (angle labels '{}')", labels.template())
            } else {
                String::new()
            };
            err(
                Some(name),
                format!(
                    "no such point label{from}; the closest the file has: {}{hint}; all {} labels: {}",
                    near.join(", "),
                    there.len(),
                    there.join(", ")
                ),
            )
        })
    };
    let (hip_c, knee_c) = (angles(&hip_name)?, angles(&knee_name)?);
    let pelvis_c = match &pelvis_name {
        Some(n) if labels.explicit => Some(angles(n)?),
        Some(n) => column(n),
        None => None,
    };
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
        names: ChannelNames {
            hip: hip_name,
            knee: knee_name,
            pelvis: pelvis_name.unwrap_or_else(|| "pelvic tilt".into()),
        },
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
    // the trial's frames span [t0, t_last]; an event half a frame beyond is outside it
    let t_last = t0 + frames.saturating_sub(1) as f64 / rate;
    let inside = |t: f64| t >= t0 - 0.5 / rate && t <= t_last + 0.5 / rate;
    let mut notes = Vec::new();
    let foot_strikes = (!all_events.is_empty()).then(|| {
        let mut t: Vec<f64> = Vec::new();
        for e in all_events.iter().filter(|e| {
            e.label.trim().eq_ignore_ascii_case("foot strike")
                && e.context.trim().eq_ignore_ascii_case(context)
        }) {
            if inside(e.time_s) {
                t.push(e.time_s);
            } else {
                notes.push(format!(
                    "the {context} foot strike at {:.3} s is outside the trial's frames ({t0:.3} to {t_last:.3} s): not used",
                    e.time_s
                ));
            }
        }
        // the format does not order events; the file's order is kept for equal times
        t.sort_by(f64::total_cmp);
        t
    });
    Ok(Trial {
        recording,
        foot_strikes,
        events_from,
        notes,
        thigh_mm: segment("FEP", "FEO"),
        shank_mm: segment("FEO", "TIO"),
        mass_kg: processing(&c3d, "Bodymass"),
        height_mm: processing(&c3d, "Height"),
    })
}
