//! The report of `exosynth analyse`: the per-mode table, its JSON, and the curves.

use super::plots;
use super::{Provenance, ResultFile};
use crate::Error;
use crate::analysis::{LegAnalysis, PatientFit};
use crate::linkage::leg::{ModeSummary, joints};
use serde::Serialize;
use std::fmt::Write as _;

#[derive(Serialize)]
#[allow(non_snake_case)]
struct ModeJson {
    mode_B: i8,
    mode_G: i8,
    wearable: bool,
    assembles: bool,
    assembly_margin_mm: f64,
    assembly_margin_crank_deg: f64,
    assembly_margin_dyad: &'static str,
    hip_rom_deg: f64,
    hip_min_deg: f64,
    hip_max_deg: f64,
    knee_rom_deg: f64,
    knee_min_deg: f64,
    knee_max_deg: f64,
    m_extent_x_mm: f64,
    m_extent_y_mm: f64,
    min_transmission_deg: f64,
    min_transmission_crank_deg: f64,
    min_transmission_dyad: &'static str,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct AnalysisJson {
    problem: String,
    forward: &'static str,
    samples: usize,
    chosen: ChosenJson,
    modes: Vec<ModeJson>,
    fit: Option<FitJson>,
    forces: Option<serde_json::Value>,
}

#[derive(Serialize)]
struct PatientJson {
    height_mm: Option<f64>,
    thigh_mm: f64,
    shank_mm: f64,
    gait: String,
    gait_samples: usize,
    thigh_reference: &'static str,
}

#[derive(Serialize)]
struct FitJson {
    patient: PatientJson,
    #[serde(flatten)]
    metrics: crate::fit::Metrics,
}

fn fit_json(p: &PatientFit) -> FitJson {
    FitJson {
        patient: PatientJson {
            height_mm: p.target.patient.height_mm,
            thigh_mm: p.target.patient.thigh_mm,
            shank_mm: p.target.patient.shank_mm,
            gait: p.spec.gait.describe(),
            gait_samples: p.target.len(),
            thigh_reference: p.target.reference.as_str(),
        },
        metrics: p.fit.metrics,
    }
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct ChosenJson {
    mode_B: i8,
    mode_G: i8,
}

fn dyad_name(k: usize) -> &'static str {
    ["B", "G"].get(k).copied().unwrap_or("?")
}

fn mode_json(m: &ModeSummary) -> ModeJson {
    ModeJson {
        mode_B: m.mode_b.as_int(),
        mode_G: m.mode_g.as_int(),
        wearable: m.wearable,
        assembles: m.turn.assembles(),
        assembly_margin_mm: m.turn.margin.value,
        assembly_margin_crank_deg: m.turn.margin.crank_rad.to_degrees(),
        assembly_margin_dyad: dyad_name(m.turn.margin.dyad),
        hip_rom_deg: m.hip_rom_deg(),
        hip_min_deg: m.hip_deg.0,
        hip_max_deg: m.hip_deg.1,
        knee_rom_deg: m.knee_rom_deg(),
        knee_min_deg: m.knee_deg.0,
        knee_max_deg: m.knee_deg.1,
        m_extent_x_mm: m.m_x_mm.1 - m.m_x_mm.0,
        m_extent_y_mm: m.m_y_mm.1 - m.m_y_mm.0,
        min_transmission_deg: m.turn.transmission.value,
        min_transmission_crank_deg: m.turn.transmission.crank_rad.to_degrees(),
        min_transmission_dyad: dyad_name(m.turn.transmission.dyad),
    }
}

/// The analysis as pretty JSON (keys under `modes[]` as documented in README).
///
/// ```
/// use exosynth::{analysis::analyse_leg, problem::parse_leg_problem, report::analysis_json};
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let a = analyse_leg("problems/paper-leg.toml", parse_leg_problem("problems/paper-leg.toml", &text).unwrap(), 90, &Default::default()).unwrap();
/// let v: serde_json::Value = serde_json::from_str(&analysis_json(&a)).unwrap();
/// assert_eq!(v["modes"].as_array().unwrap().len(), 4);
/// ```
pub fn analysis_json(a: &LegAnalysis) -> String {
    let json = AnalysisJson {
        problem: a.problem.name.clone(),
        forward: a.design.forward.as_str(),
        samples: a.grid.len(),
        chosen: ChosenJson {
            mode_B: a.design.mode_b.as_int(),
            mode_G: a.design.mode_g.as_int(),
        },
        modes: a.modes.iter().map(mode_json).collect(),
        fit: a.patient.as_ref().map(fit_json),
        forces: a.forces.as_ref().map(super::forces::forces_json),
    };
    // Serialising plain numbers and strings cannot fail.
    serde_json::to_string_pretty(&json).unwrap_or_default()
}

/// The per-mode table for the terminal.
///
/// ```
/// use exosynth::{analysis::analyse_leg, problem::parse_leg_problem, report::analysis_table};
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let a = analyse_leg("problems/paper-leg.toml", parse_leg_problem("problems/paper-leg.toml", &text).unwrap(), 90, &Default::default()).unwrap();
/// assert!(analysis_table(&a).contains("wearable"));
/// ```
pub fn analysis_table(a: &LegAnalysis) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} crank angles per turn, forward is {} in the file's frame",
        a.problem.name,
        a.grid.len(),
        a.design.forward.as_str()
    );
    let _ = writeln!(
        s,
        "{:>6} {:>6}  {:>9} {:>10} {:>10}  {:>21}  {:>21}  {:>7} {:>7}",
        "mode_B",
        "mode_G",
        "assembles",
        "margin",
        "min trans",
        "hip flexion (ROM)",
        "knee flexion (ROM)",
        "M dx",
        "M dy"
    );
    let _ = writeln!(
        s,
        "{:>6} {:>6}  {:>9} {:>10} {:>10}  {:>21}  {:>21}  {:>7} {:>7}",
        "", "", "full turn", "mm", "deg", "deg", "deg", "mm", "mm"
    );
    for (i, m) in a.modes.iter().enumerate() {
        let range = |(lo, hi): (f64, f64)| format!("{lo:.1}..{hi:.1} ({:.1})", hi - lo);
        let mut marks = Vec::new();
        if m.wearable {
            marks.push("wearable");
        }
        if i == a.chosen {
            marks.push("<- curves and plots");
        }
        let row = format!(
            "{:>+6} {:>+6}  {:>9} {:>10.2} {:>10.1}  {:>21}  {:>21}  {:>7.1} {:>7.1}  {}",
            m.mode_b.as_int(),
            m.mode_g.as_int(),
            if m.turn.assembles() { "yes" } else { "no" },
            m.turn.margin.value,
            m.turn.transmission.value,
            range(m.hip_deg),
            range(m.knee_deg),
            m.m_x_mm.1 - m.m_x_mm.0,
            m.m_y_mm.1 - m.m_y_mm.0,
            marks.join(", ")
        );
        let _ = writeln!(s, "{}", row.trim_end());
    }
    if let Some(p) = &a.patient {
        s.push_str(&fit_table(p));
    }
    match &a.forces {
        Some(f) => s.push_str(&super::forces::forces_table(
            f,
            &a.problem.dynamics,
            a.patient.as_ref().map(|p| &p.fit.metrics),
        )),
        None => s.push_str("no forces or walking: they need an even number of --samples\n"),
    }
    s
}

/// The fit-to-patient section of the table.
fn fit_table(p: &PatientFit) -> String {
    let m = &p.fit.metrics;
    let pat = &p.target.patient;
    let mut s = String::new();
    let height = pat
        .height_mm
        .map(|h| format!("height {h} mm, "))
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "\nfit of the chosen mode to the patient: {height}thigh {:.1} mm, shank {:.1} mm; gait: {} ({} samples); thigh angles relative to the {}",
        pat.thigh_mm,
        pat.shank_mm,
        p.spec.gait.describe(),
        p.target.len(),
        p.target.reference.as_str()
    );
    let rows: [(&str, String, &str); 12] = [
        (
            "path_rms_mm",
            format!("{:.2}", m.path_rms_mm),
            "RMS distance of M from the ankle over the samples",
        ),
        (
            "path_max_mm",
            format!("{:.2}", m.path_max_mm),
            "largest such distance",
        ),
        (
            "shape_mm",
            format!("{:.2}", m.shape_mm),
            "symmetric mean closest-point distance of the paths (timing-free)",
        ),
        ("hip_rom_deg", format!("{:.2}", m.hip_rom_deg), ""),
        (
            "target_hip_rom_deg",
            format!("{:.2}", m.target_hip_rom_deg),
            "",
        ),
        ("knee_rom_deg", format!("{:.2}", m.knee_rom_deg), ""),
        (
            "target_knee_rom_deg",
            format!("{:.2}", m.target_knee_rom_deg),
            "",
        ),
        (
            "hip_rms_deg",
            format!("{:.2}", m.hip_rms_deg),
            "hip flexion against the target, same timing",
        ),
        (
            "knee_rms_deg",
            format!("{:.2}", m.knee_rms_deg),
            "knee flexion against the target, same timing",
        ),
        (
            "min_transmission_deg",
            format!("{:.2}", m.min_transmission_deg),
            "over a full turn",
        ),
        (
            "assembly_margin_mm",
            format!("{:.3}", m.assembly_margin_mm),
            "over a full turn",
        ),
        (
            "phase_offset_deg",
            format!("{:.3}", m.phase_offset_deg),
            if m.direction > 0 {
                "crank angle at gait phase 0; direction +1 (phase advances with the crank)"
            } else {
                "crank angle at gait phase 0; direction -1 (phase runs against the crank)"
            },
        ),
    ];
    for (key, value, note) in rows {
        let _ = writeln!(s, "  {key:<22} {value:>10}  {note}").map(|_| ());
    }
    s.lines().map(|l| format!("{}\n", l.trim_end())).collect()
}

/// `curves.csv` of the chosen mode: time, crank angle, every joint, phi2..phi5, hip and knee
/// flexion. The first line is a `#` comment saying how to reproduce the file.
///
/// ```
/// use exosynth::{analysis::analyse_leg, problem::parse_leg_problem};
/// use exosynth::report::{curves_csv, Provenance};
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let a = analyse_leg("problems/paper-leg.toml", parse_leg_problem("problems/paper-leg.toml", &text).unwrap(), 36, &Default::default()).unwrap();
/// let csv = curves_csv(&a, &Provenance::new("exosynth analyse p.toml", text.as_bytes()));
/// assert_eq!(csv.lines().count(), 1 + 1 + 36);
/// assert!(csv.lines().nth(1).unwrap().starts_with("t_s,crank_deg,A_x_mm,A_y_mm"));
/// ```
pub fn curves_csv(a: &LegAnalysis, provenance: &Provenance) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let mut header = vec!["t_s".to_string(), "crank_deg".to_string()];
    for name in joints::NAMES {
        header.push(format!("{name}_x_mm"));
        header.push(format!("{name}_y_mm"));
    }
    for k in 2..=5 {
        header.push(format!("phi{k}_deg"));
    }
    header.push("hip_flexion_deg".into());
    header.push("knee_flexion_deg".into());
    if a.forces.is_some() {
        header.extend(super::forces::TORQUE_COLUMNS.map(String::from));
    }
    let _ = writeln!(s, "{}", header.join(","));
    for (i, theta) in a.grid.angles().iter().enumerate() {
        let mut row = vec![
            format!("{:.6}", theta / a.design.omega_rad_s),
            format!("{:.6}", theta.to_degrees()),
        ];
        for p in a.cycle.pose(i) {
            row.push(format!("{:.6}", p.x));
            row.push(format!("{:.6}", p.y));
        }
        for phi in &a.curves.phi[1..] {
            row.push(format!("{:.6}", phi[i]));
        }
        row.push(format!("{:.6}", a.curves.hip_flexion_deg[i]));
        row.push(format!("{:.6}", a.curves.knee_flexion_deg[i]));
        if let Some(f) = &a.forces {
            row.extend(super::forces::torque_row(f, i).map(|t| format!("{t:.6}")));
        }
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

/// Every file `analyse` writes for the chosen mode: `curves.csv` and the SVG figures.
///
/// ```
/// use exosynth::{analysis::analyse_leg, problem::parse_leg_problem};
/// use exosynth::report::{leg_result_files, Provenance};
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let a = analyse_leg("problems/paper-leg.toml", parse_leg_problem("problems/paper-leg.toml", &text).unwrap(), 72, &Default::default()).unwrap();
/// let files = leg_result_files(&a, &Provenance::new("cmd", text.as_bytes())).unwrap();
/// assert!(files.iter().any(|f| f.name == "fig8-m-path.svg"));
/// ```
pub fn leg_result_files(
    a: &LegAnalysis,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let t: Vec<f64> = a
        .grid
        .angles()
        .iter()
        .map(|th| th / a.design.omega_rad_s)
        .collect();
    let series = |k: usize| -> Vec<(f64, f64)> {
        t.iter()
            .copied()
            .zip(a.curves.phi[k].iter().copied())
            .collect()
    };
    let joint = |j: usize, y: bool| -> Vec<(f64, f64)> {
        (0..a.cycle.len())
            .map(|i| {
                let p = a.cycle.joint(i, j);
                (t[i], if y { p.y } else { p.x })
            })
            .collect()
    };
    let walking = match a.design.forward {
        crate::linkage::human::Forward::PlusX => "walking towards +x",
        crate::linkage::human::Forward::MinusX => "walking towards -x",
    };
    let title = |what: &str| format!("{}: {what}", a.problem.name);
    let mut files = vec![ResultFile::new("curves.csv", curves_csv(a, provenance))];
    let figs = [
        (
            "fig3-phi2-phi3.svg",
            title("link angles phi2 (femur AB) and phi3 (link BC), cf. paper Fig. 3"),
            "link angle from +x axis (deg)",
            vec![
                ("phi2 femur A->B", series(1)),
                ("phi3 link B->C", series(2)),
            ],
        ),
        (
            "fig4-phi4-phi5.svg",
            title("link angles phi4 (link CG) and phi5 (tibia FG), cf. paper Fig. 4"),
            "link angle from +x axis (deg)",
            vec![
                ("phi4 link C->G", series(3)),
                ("phi5 tibia F->G", series(4)),
            ],
        ),
        (
            "fig5-m-xy.svg",
            title(&format!(
                "ankle M coordinates, cf. paper Fig. 5 ({walking})"
            )),
            "position relative to hip A (mm)",
            vec![
                ("x of M", joint(joints::M, false)),
                ("y of M", joint(joints::M, true)),
            ],
        ),
    ];
    for (name, caption, y_desc, lines) in figs {
        let svg = plots::line_chart(&caption, "time t (s)", y_desc, &lines, provenance).map_err(
            |reason| Error::Plot {
                name: name.to_string(),
                reason,
            },
        )?;
        files.push(ResultFile::new(name, svg));
    }
    let svg = plots::linkage_poses(
        &title(&format!(
            "path of ankle M and the leg at 8 poses, cf. paper Fig. 8 ({walking})"
        )),
        &a.cycle,
        &LEG_LINKS,
        &joints::NAMES,
        joints::M,
        8,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "fig8-m-path.svg".into(),
        reason,
    })?;
    files.push(ResultFile::new("fig8-m-path.svg", svg));
    if let Some(p) = &a.patient {
        files.extend(fit_files(a, p, provenance)?);
    }
    if let Some(f) = &a.forces {
        let linkage = a
            .design
            .linkage()
            .map_err(|e| Error::Solver(format!("the design does not build: {e}")))?;
        let g = super::forces::Geometry {
            linkage: &linkage,
            aligned: Some(crate::linkage::Aligned::LEG),
            forward: a.design.forward,
        };
        files.extend(super::forces::forces_files(
            &a.problem.name,
            f,
            g,
            provenance,
        )?);
    }
    Ok(files)
}

/// The leg's links as joint chains to draw: frame A-D, crank D-E, femur A-B-F, link 3 B-E-C,
/// link 4 C-G, tibia F-G-M.
pub(crate) const LEG_LINKS: [&[usize]; 6] = {
    use joints::*;
    [
        &[A, D],
        &[D, E],
        &[A, B, F],
        &[B, E, C],
        &[C, G],
        &[F, G, M],
    ]
};

/// The fit plots of `analyse`.
fn fit_files(
    a: &LegAnalysis,
    p: &PatientFit,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    fit_plots(
        &a.problem.name,
        "exoskeleton",
        ["fit-path.svg", "fit-angles.svg"],
        &p.target,
        &p.fit,
        provenance,
    )
}

/// Plots of one design's fit: M's path over the ankle path (with the error of each sample),
/// and hip and knee flexion against gait phase over the target (and its band). `who` names
/// the design in legends; `files` are the two file names.
pub(crate) fn fit_plots(
    title: &str,
    who: &str,
    files: [&str; 2],
    target: &crate::gait::Target,
    fit: &crate::fit::Fit,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let p = FitRef { target, fit };
    let xy =
        |v: &[nalgebra::Point2<f64>]| -> Vec<(f64, f64)> { v.iter().map(|q| (q.x, q.y)).collect() };
    let m = &p.fit.metrics;
    let series = [
        plots::PathSeries {
            label: "human ankle path".into(),
            points: xy(&p.target.dense_ankle_path(crate::fit::TURN_SAMPLES)),
            closed: true,
            dots: false,
        },
        plots::PathSeries {
            label: format!("ankle at the {} gait samples", p.target.len()),
            points: xy(&p.target.ankle),
            closed: true,
            dots: true,
        },
        plots::PathSeries {
            label: format!("{who}: M over a crank turn"),
            points: xy(&p.fit.path),
            closed: true,
            dots: false,
        },
        plots::PathSeries {
            label: "M at the samples' crank angles".into(),
            points: xy(&p.fit.ankle),
            closed: true,
            dots: true,
        },
    ];
    let links: Vec<_> = p
        .fit
        .ankle
        .iter()
        .zip(&p.target.ankle)
        .map(|(q, t)| ((q.x, q.y), (t.x, t.y)))
        .collect();
    let caption = format!(
        "{}: ankle M against the patient's ankle, relative to the hip (path RMS {:.1} mm, shape {:.1} mm)",
        title, m.path_rms_mm, m.shape_mm
    );
    let path_svg = plots::path_overlay(
        &caption,
        "forward (mm)",
        "up (mm)",
        &series,
        &links,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: files[0].into(),
        reason,
    })?;
    let pct: Vec<f64> = p.target.phase.iter().map(|x| 100.0 * x).collect();
    let line =
        |v: &[f64]| -> Vec<(f64, f64)> { pct.iter().copied().zip(v.iter().copied()).collect() };
    let band = |mean: &[f64], spread: &Option<Vec<f64>>| {
        spread.as_ref().map(|sd| {
            (
                "target +- the table's spread column".to_string(),
                pct.iter()
                    .zip(mean)
                    .zip(sd)
                    .map(|((&x, &m), &s)| (x, m - s, m + s))
                    .collect::<Vec<_>>(),
            )
        })
    };
    let panels = [
        plots::Panel {
            title: format!("hip flexion (RMS difference {:.1} deg)", m.hip_rms_deg),
            y_desc: "hip flexion (deg)".into(),
            band: band(&p.target.hip_deg, &p.target.hip_spread_deg),
            thin: None,
            lines: vec![
                ("target mean".into(), line(&p.target.hip_deg)),
                (who.into(), line(&p.fit.hip_deg)),
            ],
        },
        plots::Panel {
            title: format!("knee flexion (RMS difference {:.1} deg)", m.knee_rms_deg),
            y_desc: "knee flexion (deg)".into(),
            band: band(&p.target.knee_deg, &p.target.knee_spread_deg),
            thin: None,
            lines: vec![
                ("target mean".into(), line(&p.target.knee_deg)),
                (who.into(), line(&p.fit.knee_deg)),
            ],
        },
    ];
    let angles_svg = plots::panels_chart(
        &format!(
            "{}: joint angles against gait phase, at the best timing",
            title
        ),
        "gait phase (% of cycle)",
        &panels,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: files[1].into(),
        reason,
    })?;
    Ok(vec![
        ResultFile::new(files[0], path_svg),
        ResultFile::new(files[1], angles_svg),
    ])
}

/// The two things a fit plot needs, under the names the code above uses.
struct FitRef<'a> {
    target: &'a crate::gait::Target,
    fit: &'a crate::fit::Fit,
}
