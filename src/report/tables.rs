//! The text a command shows on the terminal, rendered as strings: the library never prints,
//! and the binary prints these as they are.

use crate::optimise::FamilyOutcome;
use crate::optimise::frames::{Frame, Try};
use crate::problem::{Family, SweepPatient};
use crate::report::records::JobRecord;

use std::fmt::Write as _;
use std::path::Path;

/// What became of one job of a sweep, in a few words.
///
/// ```
/// use exosynth::report::{records::*, tables::job_outcome};
/// let r = JobRecord { index: 0, dir: "h1500/p".into(), patient: "h1500".into(), height_mm: None,
///     thigh_mm: None, shank_mm: None, variant: "p".into(), seed: 1, status: JobStatus::Failed,
///     reason: Some("no gait".into()), evaluations: 0, best: None };
/// assert_eq!(job_outcome(&r, false), "FAILED: no gait");
/// assert_eq!(job_outcome(&r, true), "already committed");
/// ```
pub fn job_outcome(r: &JobRecord, skipped: bool) -> String {
    if skipped {
        return "already committed".into();
    }
    match (&r.best, r.done()) {
        (Some(b), true) => format!(
            "path RMS {:.2} mm{}",
            b.metrics.path_rms_mm,
            if b.feasible() {
                ""
            } else {
                " (misses the constraints)"
            }
        ),
        _ => format!("FAILED: {}", r.reason.as_deref().unwrap_or("?")),
    }
}

/// The end-of-sweep table: the best design of every job (`skipped` of them kept from an
/// earlier run), and where they are.
pub fn sweep_table(name: &str, records: &[JobRecord], skipped: usize, root: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{name}: {} jobs, {} failed, {skipped} kept from an earlier run",
        records.len(),
        records.iter().filter(|r| !r.done()).count(),
    );
    let _ = writeln!(s, "best design per patient:");
    for r in records {
        let num = |k: &str| {
            r.best
                .as_ref()
                .and_then(|b| b.value(k))
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "-".into())
        };
        let _ = writeln!(
            s,
            "  {:<8} {:<16} path_rms {:>7} mm  transmission {:>6} deg  hip/knee range error {:>6}/{:>6} deg  {}",
            r.patient,
            r.variant,
            num("path_rms_mm"),
            num("min_transmission_deg"),
            num("hip_rom_error_deg"),
            num("knee_rom_error_deg"),
            match &r.best {
                _ if !r.done() => "FAILED",
                Some(b) if b.feasible() => "feasible",
                _ => "misses",
            }
        );
    }
    let _ = writeln!(s, "results: {}", root.display());
    s
}

/// The table of a family run: every patient's modules, settings and fit, and the share served.
pub fn family_table(family: &Family, outcome: &FamilyOutcome, dir: &Path) -> String {
    let t = &family.problem.topology;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: one {} frame for {} patients, {} evaluations ({} of them setting adjustments)",
        family.name,
        t.name,
        outcome.settings.len(),
        outcome.evaluations + outcome.inner_evaluations,
        outcome.inner_evaluations
    );
    let modules: Vec<usize> = t.roles.iter().flat_map(|r| [r.femur, r.tibia]).collect();
    let names: String = modules
        .iter()
        .map(|&i| format!(" {:>8}", t.dimensions[i].0))
        .chain(family.adjustments.iter().map(|a| format!(" {:>8}", a.name)))
        .collect();
    let _ = writeln!(
        s,
        "{:<8} {:>7}{names} {:>9} {:>8} {:>8}  served",
        "patient", "height", "path_rms", "hip_rom", "knee_rom"
    );
    for st in &outcome.settings {
        let m = &st.metrics;
        let set: String = modules
            .iter()
            .map(|&i| format!(" {:>8.2}", st.mechanism.values[i]))
            .chain(st.offsets_mm.iter().map(|o| format!(" {o:>+8.2}")))
            .collect();
        let _ = writeln!(
            s,
            "{:<8} {:>7}{set} {:>9.2} {:>+8.2} {:>+8.2}  {}",
            st.patient.id,
            st.patient
                .height_mm
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            m.path_rms_mm,
            m.hip_rom_error_deg,
            m.knee_rom_error_deg,
            served_word(st.served(family.threshold_mm), st.violation)
        );
    }
    if !family.adjustments.is_empty() {
        let _ = writeln!(
            s,
            "(adjustments: offset from each one's centre, mm; device.toml gives the slots)"
        );
    }
    if let (Some(t), Some(_)) = (&family.tolerance, outcome.tolerance.first()) {
        // the patient whose built devices do worst, by median
        let median = |st: &crate::fit::ToleranceStudy| st.quantile_mm(0.5).unwrap_or(f64::INFINITY);
        let worst = outcome
            .tolerance
            .iter()
            .map(median)
            .fold(f64::NEG_INFINITY, f64::max);
        let feasible = outcome
            .tolerance
            .iter()
            .map(|st| st.feasible_share())
            .fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            s,
            "built with +-{} mm and +-{} deg ({} samples per patient): median path RMS up to {worst:.2} mm, at least {:.0} % of each patient's devices meet the constraints (tolerance.csv)",
            t.mm,
            t.deg,
            t.samples,
            100.0 * feasible
        );
    }
    let _ = writeln!(
        s,
        "{} of {} patients served ({:.0} % of the weighted range); results: {}",
        outcome.served(family.threshold_mm),
        outcome.settings.len(),
        100.0 * outcome.served_share(family.threshold_mm),
        dir.display()
    );
    s
}

/// Whether a family's patient is served, and if not why.
fn served_word(served: bool, violation: f64) -> &'static str {
    if served {
        "yes"
    } else if violation > 0.0 {
        "no (misses the constraints)"
    } else {
        "no (over the threshold)"
    }
}

/// One line per try of a frame search, as it ends (`count` from 1).
pub fn try_line(count: usize, family: &Family, t: &Try) -> String {
    format!(
        "try {count}: {}..{} ({} patient{}): worst {:.2} mm, {} served{}",
        family.patients[t.first].id,
        family.patients[t.last].id,
        t.last - t.first + 1,
        if t.last == t.first { "" } else { "s" },
        t.worst_mm,
        t.served,
        if t.serves_all() {
            ""
        } else {
            " -- frame ends before"
        }
    )
}

/// The table of a frame search: each frame's height range, worst fit and patients served.
pub fn frames_table(family: &Family, frames: &[Frame], tries: usize, dir: &Path) -> String {
    let mut s = String::new();
    let all = frames
        .iter()
        .all(|f| f.outcome.served(family.threshold_mm) == f.outcome.settings.len());
    let _ = writeln!(
        s,
        "{}: {} frame sizes {} within {} mm ({tries} family searches)",
        family.name,
        frames.len(),
        if all {
            "serve every patient"
        } else {
            "are the fewest found; some patients are served by none"
        },
        family.threshold_mm.unwrap_or_default(),
    );
    let _ = writeln!(
        s,
        "{:<9} {:>8} {:>8} {:>9} {:>8}",
        "frame", "from", "to", "worst", "served"
    );
    let h = |p: Option<&SweepPatient>| {
        p.and_then(|p| p.height_mm)
            .map(|h| format!("{h}"))
            .unwrap_or_default()
    };
    for f in frames {
        let _ = writeln!(
            s,
            "{:<9} {:>8} {:>8} {:>9.2} {:>5}/{}",
            f.label,
            h(f.family.patients.first()),
            h(f.family.patients.last()),
            f.outcome.worst_mm(),
            f.outcome.served(family.threshold_mm),
            f.outcome.settings.len()
        );
    }
    let _ = writeln!(s, "results: {}", dir.display());
    s
}

/// A topology as a table: each joint with the step that places it, the dimensions, the
/// roles and the mobility.
///
/// ```
/// # let text = std::fs::read_to_string("problems/topologies/paper-second.toml").unwrap();
/// let t = exosynth::problem::parse_topology("paper-second.toml", &text).unwrap();
/// let s = exosynth::report::tables::topology_table(&t);
/// assert!(s.contains("B    dyad on A, E (mode_B)"));
/// assert!(s.contains("mobility 1"));
/// ```
pub fn topology_table(t: &crate::linkage::Topology) -> String {
    use crate::linkage::StepSpec;
    let mut s = String::new();
    let name = |j: usize| t.joints[j].as_str();
    let _ = writeln!(
        s,
        "{}: {} joints, {} dimensions, {} assembly modes, mobility {}",
        t.name,
        t.joints.len(),
        t.dimensions.len(),
        t.modes.len(),
        t.mobility().map_or("?".into(), |m| m.to_string())
    );
    for (j, step) in t.steps.iter().enumerate() {
        let what = match step {
            StepSpec::Fixed { .. } => "fixed".to_string(),
            StepSpec::Crank { pivot, .. } => format!("crank about {}", name(*pivot)),
            StepSpec::Dyad { p, q, mode, .. } => {
                let mode = match *mode {
                    crate::linkage::ModeRef::Chosen(i) => t.modes[i].clone(),
                    crate::linkage::ModeRef::Opposite(i) => format!("opposite of {}", t.modes[i]),
                    crate::linkage::ModeRef::Fixed(m) => format!("fixed {:+}", m.as_int()),
                };
                format!("dyad on {}, {} ({mode})", name(*p), name(*q))
            }
            StepSpec::OnLink { origin, toward, .. } | StepSpec::OnLinkAt { origin, toward, .. } => {
                format!("on the link {} -> {}", name(*origin), name(*toward))
            }
        };
        let _ = writeln!(s, "  {:<4} {what}", name(j));
    }
    let _ = writeln!(s, "dimensions: {}", t.dimension_names().join(", "));
    match &t.roles {
        Some(r) => {
            let _ = writeln!(
                s,
                "hip {}, knee {}, ankle {}; femur module {}, tibia module {}",
                name(r.hip),
                name(r.knee),
                name(r.ankle),
                t.dimensions[r.femur].0,
                t.dimensions[r.tibia].0
            );
        }
        None => {
            let _ = writeln!(s, "a plain mechanism tracing {}", name(t.trace));
        }
    }
    let banded: Vec<&str> = t
        .limits
        .iter()
        .zip(
            t.steps
                .iter()
                .enumerate()
                .filter(|(_, s)| matches!(s, StepSpec::Dyad { .. })),
        )
        .filter(|(l, _)| **l == crate::linkage::DyadLimit::KneeBand)
        .map(|(_, (j, _))| name(j))
        .collect();
    if !banded.is_empty() {
        let _ = writeln!(
            s,
            "bounded by the knee band, not the transmission minimum: dyad {}",
            banded.join(", ")
        );
    }
    s
}

/// The summary of a mechanism search: its best designs' objectives and, for a leg, ranges and
/// transmission; then where the files are.
pub fn ranked_table(
    problem: &crate::problem::Problem,
    outcome: &crate::optimise::Outcome,
    wall_s: f64,
    dir: &Path,
) -> String {
    use crate::optimise::Score;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} ({}): {} evaluations in {:.1} s",
        problem.name, problem.topology.name, outcome.evaluations, wall_s
    );
    for (i, d) in outcome.designs.iter().enumerate() {
        let state = if d.feasible() {
            "feasible".to_string()
        } else {
            format!("MISSES by {:.3}", d.violation)
        };
        let modes: Vec<String> = d
            .mechanism
            .modes
            .iter()
            .map(|m| format!("{:+}", m.as_int()))
            .collect();
        match &d.score {
            Score::Leg(m) => {
                let _ = writeln!(
                    s,
                    "  {:>2}. path RMS {:>7.2} mm  hip {:>5.1} deg  knee {:>5.1} deg  transmission {:>5.1} deg  modes {}  {state}",
                    i + 1,
                    m.path_rms_mm,
                    m.hip_rom_deg,
                    m.knee_rom_deg,
                    m.min_transmission_deg,
                    modes.join(" ")
                );
            }
            Score::Points { sum_sq, crank_rad } => {
                let start_rad = crank_rad.first().copied().unwrap_or(0.0);
                let _ = writeln!(
                    s,
                    "  {:>2}. sum of squares {:.6e}  first crank angle {:>6.2} deg  modes {}  {state}",
                    i + 1,
                    sum_sq,
                    start_rad.to_degrees(),
                    modes.join(" ")
                );
            }
        }
    }
    let _ = writeln!(s, "results: {}", dir.display());
    s
}

/// What `exosynth fit` prints: the frame chosen (and every frame's path RMS), the settings to
/// make with their ranges, the predicted metrics, and whether the patient is served.
///
/// ```no_run
/// # use exosynth::problem::{read_devices, SweepPatient};
/// let frames = read_devices(std::path::Path::new("results/family-1500-1900-adjustable")).unwrap();
/// let spec = frames[0].device.patient_spec(Some(1725.0), None, None);
/// let who = SweepPatient { id: "h1725".into(), height_mm: Some(1725.0), thigh_mm: None, shank_mm: None, gait: None };
/// let choice = exosynth::optimise::fit_frames(&frames, &who, &spec, 1).unwrap();
/// let text = exosynth::report::tables::fit_table(&frames, &choice, std::path::Path::new("out"));
/// assert!(text.contains("settings to make"));
/// ```
pub fn fit_table(
    frames: &[crate::problem::DeviceFrame],
    choice: &crate::optimise::FrameChoice,
    dir: &Path,
) -> String {
    use crate::problem::AdjustmentKind;
    let best = choice.best();
    let st = &best.setting;
    let d = super::device_fit::chosen_device(frames, choice);
    let t = &d.topology;
    let v = &st.mechanism.values;
    let [femur, tibia] = d.module_names();
    let index = |n: &str| t.dimensions.iter().position(|(k, _)| k == n).unwrap_or(0);
    let mut s = String::new();
    // the patient's own segments (a module on positions is set near them, not to them)
    let size = crate::gait::Patient::new(
        &d.file,
        st.patient.height_mm,
        st.patient.thigh_mm,
        st.patient.shank_mm,
    )
    .map_or((v[index(femur)], v[index(tibia)]), |p| {
        (p.thigh_mm, p.shank_mm)
    });
    let _ = writeln!(
        s,
        "patient {}: thigh {:.1} mm, shank {:.1} mm",
        st.patient.id, size.0, size.1
    );
    // where a part has positions, the one to set: "position i (0 to n-1)"
    let position = |p: Option<&[f64]>, value: f64| -> String {
        p.map_or(String::new(), |p| {
            crate::problem::position_index(p, value).map_or_else(
                || "   off its positions".to_string(),
                |i| format!("   position {i} (0 to {})", p.len() - 1),
            )
        })
    };
    if frames.len() > 1 {
        let each: Vec<String> = choice
            .fits
            .iter()
            .map(|f| {
                format!(
                    "{} {:.2} mm{}",
                    f.frame.as_deref().unwrap_or("?"),
                    f.setting.metrics.path_rms_mm,
                    if f.setting.violation > 0.0 {
                        " (misses the constraints)"
                    } else {
                        ""
                    }
                )
            })
            .chain(choice.unfit.iter().map(|u| {
                format!(
                    "{} cannot take the patient",
                    u.frame.as_deref().unwrap_or("?")
                )
            }))
            .collect();
        let _ = writeln!(
            s,
            "frame {} chosen (path RMS per frame: {})",
            best.frame.as_deref().unwrap_or("?"),
            each.join(", ")
        );
    }
    let _ = writeln!(s, "settings to make on {} ({}):", d.name, t.name);
    for (((name, what), range), positions) in [(femur, "femur module"), (tibia, "tibia module")]
        .into_iter()
        .zip(d.ranges)
        .zip(&d.module_positions)
    {
        let value = v[index(name)];
        let _ = writeln!(
            s,
            "  {name:<4} {what:<19} {value:>8.2} mm   range [{}, {}] mm{}",
            range.0,
            range.1,
            position(positions.as_deref(), value)
        );
    }
    for (a, off) in d.adjustments.iter().zip(&st.offsets_mm) {
        let h = 0.5 * a.travel;
        let at = position(a.positions.as_deref(), *off);
        let _ = match a.kind {
            AdjustmentKind::Turn => writeln!(
                s,
                "  {:<4} {:<19} {:>8.2} deg  centre {off:+.2} deg of +-{h} deg{at}",
                a.name, "clamped angle", v[a.moves[0].0]
            ),
            AdjustmentKind::Slot { slot_deg } => writeln!(
                s,
                "  {:<4} {:<19} {off:>+8.2} mm   on its {slot_deg} deg slot of +-{h} mm: ({:.2}, {:.2}){at}",
                a.name, "point on a slot", v[a.moves[0].0], v[a.moves[1].0]
            ),
            kind => writeln!(
                s,
                "  {:<4} {:<19} {:>8.2} mm   centre {off:+.2} mm of +-{h} mm{at}",
                a.name,
                if kind == AdjustmentKind::Telescope {
                    "telescoping link"
                } else {
                    "sliding pivot"
                },
                v[a.moves[0].0]
            ),
        };
    }
    let _ = writeln!(s, "  every other dimension as device.toml gives it");
    let m = &st.metrics;
    let centre = if d.adjustments.is_empty() {
        String::new()
    } else {
        format!(
            " (every adjustment at its centre: {:.2} mm)",
            best.centre.metrics.path_rms_mm
        )
    };
    let _ = writeln!(
        s,
        "predicted: path RMS {:.2} mm{centre}, shape {:.2} mm, hip range {:+.2} deg, knee range {:+.2} deg, transmission >= {:.1} deg, assembly margin {:.1} mm",
        m.path_rms_mm,
        m.shape_mm,
        m.hip_rom_error_deg,
        m.knee_rom_error_deg,
        m.min_transmission_deg,
        m.assembly_margin_mm
    );
    let schedule = &st.mechanism.schedule;
    if schedule.terms() > 0 {
        let (lo, hi) = schedule.speed_ratio_range();
        let _ = writeln!(
            s,
            "crank schedule: {} harmonics, speed {lo:.3} to {hi:.3} of the mean (schedule.csv for the drive; design file [schedule])",
            schedule.terms()
        );
    }
    let _ = writeln!(
        s,
        "{}",
        fit_verdict(
            st.served(d.threshold_mm()),
            st.violation,
            m.path_rms_mm,
            d.threshold_mm()
        )
    );
    let _ = writeln!(s, "results: {}", dir.display());
    s
}

/// Whether a fitted patient is served, and if not why: a fit's last line.
pub(crate) fn fit_verdict(
    served: bool,
    violation: f64,
    path_rms_mm: f64,
    threshold_mm: Option<f64>,
) -> String {
    if served {
        match threshold_mm {
            Some(t) => format!("served: meets every constraint, path RMS within {t} mm"),
            None => "served: meets every constraint (the device has no path RMS threshold)".into(),
        }
    } else if violation > 0.0 {
        format!("NOT served: misses the device's constraints (shortfall {violation:.3})")
    } else {
        format!(
            "NOT served: path RMS {path_rms_mm:.2} mm is over the device's threshold {} mm",
            threshold_mm.unwrap_or(f64::INFINITY)
        )
    }
}
