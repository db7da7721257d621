//! The report of `exosynth analyse` on a design of any topology: the table of every mode
//! combination (and its JSON), the chosen combination's curves, its fit to the patient or its
//! target points, and the figures.

use super::fit_plots::fit_plots;
use super::topology::mechanism_svg;
use super::{Provenance, ResultFile, plots};
use crate::Error;
use crate::analysis::{Analysis, ModeSummary, PatientFit};
use std::fmt::Write as _;

/// Each dyad's name in messages and keys: the joint it places.
fn apex_names(a: &Analysis) -> Vec<String> {
    match a.linkage() {
        Ok(l) => l
            .dyad_apexes()
            .iter()
            .map(|&j| l.joint_names()[j].clone())
            .collect(),
        Err(_) => Vec::new(),
    }
}

fn dyad_name(names: &[String], k: usize) -> &str {
    names.get(k).map_or("?", String::as_str)
}

/// One mode combination as JSON: each mode under its name, then the figures.
fn mode_json(a: &Analysis, names: &[String], m: &ModeSummary) -> serde_json::Value {
    let mut v = serde_json::Map::new();
    for (n, mode) in a.design.mechanism.topology.modes.iter().zip(&m.modes) {
        v.insert(n.clone(), mode.as_int().into());
    }
    let mut put = |k: &str, x: serde_json::Value| {
        v.insert(k.to_string(), x);
    };
    put("wearable", m.wearable.into());
    put("assembles", m.turn.assembles().into());
    put("assembly_margin_mm", m.turn.margin.value.into());
    put(
        "assembly_margin_crank_deg",
        m.turn.margin.crank_rad.to_degrees().into(),
    );
    put(
        "assembly_margin_dyad",
        dyad_name(names, m.turn.margin.dyad).into(),
    );
    if let (Some(h), Some(k)) = (m.hip_deg, m.knee_deg) {
        put("hip_rom_deg", (h.1 - h.0).into());
        put("hip_min_deg", h.0.into());
        put("hip_max_deg", h.1.into());
        put("knee_rom_deg", (k.1 - k.0).into());
        put("knee_min_deg", k.0.into());
        put("knee_max_deg", k.1.into());
    }
    put(
        "trace_extent_x_mm",
        (m.trace_x_mm.1 - m.trace_x_mm.0).into(),
    );
    put(
        "trace_extent_y_mm",
        (m.trace_y_mm.1 - m.trace_y_mm.0).into(),
    );
    put("min_transmission_deg", m.turn.transmission.value.into());
    put(
        "min_transmission_crank_deg",
        m.turn.transmission.crank_rad.to_degrees().into(),
    );
    put(
        "min_transmission_dyad",
        dyad_name(names, m.turn.transmission.dyad).into(),
    );
    serde_json::Value::Object(v)
}

/// The analysis as pretty JSON: `design`, `topology`, `forward`, `samples`, `chosen` (the
/// modes by name), `modes[]` (each combination: its modes by name, `wearable`, `assembles`,
/// the margin, transmission and, for a leg, hip and knee extremes, where each occurs), `fit`
/// (a leg's patient and metrics), `points` and `forces`.
///
/// ```
/// use exosynth::{analysis::analyse, report::analysis_json};
/// let path = "problems/paper-leg.toml";
/// let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let v: serde_json::Value = serde_json::from_str(&analysis_json(&analyse(d, 90, &Default::default()).unwrap())).unwrap();
/// assert_eq!(v["modes"].as_array().unwrap().len(), 4);
/// assert_eq!(v["chosen"]["mode_B"], -1);
/// ```
pub fn analysis_json(a: &Analysis) -> String {
    let names = apex_names(a);
    let m = &a.design.mechanism;
    let mut chosen = serde_json::Map::new();
    for (n, mode) in m.topology.modes.iter().zip(&m.modes) {
        chosen.insert(n.clone(), mode.as_int().into());
    }
    let fit = a.patient.as_ref().map(|p| {
        let mut v = serde_json::to_value(p.fit.metrics).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert(
                "patient".into(),
                serde_json::json!({
                    "height_mm": p.target.patient.height_mm,
                    "thigh_mm": p.target.patient.thigh_mm,
                    "shank_mm": p.target.patient.shank_mm,
                    "gait": p.spec.gait.describe(),
                    "gait_samples": p.target.len(),
                    "thigh_reference": p.target.reference.as_str(),
                }),
            );
        }
        v
    });
    let points: Vec<serde_json::Value> = a
        .points
        .iter()
        .map(|p| {
            serde_json::json!({
                "x": p.target.x, "y": p.target.y, "crank_deg": p.crank_rad.to_degrees(),
                "traced_x": p.traced.x, "traced_y": p.traced.y,
                "distance": (p.traced - p.target).norm(), "assembles": p.assembles,
            })
        })
        .collect();
    let json = serde_json::json!({
        "design": a.design.name,
        "topology": m.topology.name,
        "forward": m.forward.as_str(),
        "samples": a.grid.len(),
        "chosen": chosen,
        "modes": a.modes.iter().map(|x| mode_json(a, &names, x)).collect::<Vec<_>>(),
        "fit": fit,
        "points": points,
        "forces": a.forces.as_ref().map(super::forces::forces_json),
        "schedule": a.drive.as_ref().map(super::schedule::schedule_json),
    });
    // Serialising plain numbers and strings cannot fail.
    serde_json::to_string_pretty(&json).unwrap_or_default()
}

/// The table for the terminal: every mode combination (the chosen one marked), then the fit to
/// the patient or the target points, then the forces.
///
/// ```
/// use exosynth::{analysis::analyse, report::analysis_table};
/// let path = "problems/paper-leg.toml";
/// let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let t = analysis_table(&analyse(d, 90, &Default::default()).unwrap());
/// assert!(t.contains("wearable") && t.contains("mode_B"));
/// ```
pub fn analysis_table(a: &Analysis) -> String {
    let m = &a.design.mechanism;
    let t = &m.topology;
    let leg = t.roles.is_some();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} ({}): {} crank angles per turn, forward is {} in the file's frame",
        a.design.name,
        t.name,
        a.grid.len(),
        m.forward.as_str()
    );
    let trace = &t.joints[t.trace];
    let mut head: Vec<String> = t.modes.iter().map(|n| format!("{n:>6}")).collect();
    let mut unit: Vec<String> = t.modes.iter().map(|_| format!("{:>6}", "")).collect();
    for (h, u, w) in [
        ("assembles", "full turn", 9),
        ("margin", "mm", 10),
        ("min trans", "deg", 10),
    ] {
        head.push(format!("{h:>w$}"));
        unit.push(format!("{u:>w$}"));
    }
    if leg {
        for h in ["hip flexion (ROM)", "knee flexion (ROM)"] {
            head.push(format!("{h:>21}"));
            unit.push(format!("{:>21}", "deg"));
        }
    }
    for h in [format!("{trace} dx"), format!("{trace} dy")] {
        head.push(format!("{h:>7}"));
        unit.push(format!("{:>7}", "mm"));
    }
    let _ = writeln!(s, "{}", head.join(" "));
    let _ = writeln!(s, "{}", unit.join(" "));
    let range = |(lo, hi): (f64, f64)| format!("{lo:.1}..{hi:.1} ({:.1})", hi - lo);
    for (i, x) in a.modes.iter().enumerate() {
        let mut row: Vec<String> = x
            .modes
            .iter()
            .map(|v| format!("{:>+6}", v.as_int()))
            .collect();
        row.push(format!(
            "{:>9}",
            if x.turn.assembles() { "yes" } else { "no" }
        ));
        row.push(format!("{:>10.2}", x.turn.margin.value));
        row.push(format!("{:>10.1}", x.turn.transmission.value));
        if let (Some(h), Some(k)) = (x.hip_deg, x.knee_deg) {
            row.push(format!("{:>21}", range(h)));
            row.push(format!("{:>21}", range(k)));
        }
        row.push(format!("{:>7.1}", x.trace_x_mm.1 - x.trace_x_mm.0));
        row.push(format!("{:>7.1}", x.trace_y_mm.1 - x.trace_y_mm.0));
        let mut marks = Vec::new();
        if x.wearable && leg {
            marks.push("wearable");
        }
        if i == a.chosen {
            marks.push("<- curves and plots");
        }
        let line = format!("{}  {}", row.join(" "), marks.join(", "));
        let _ = writeln!(s, "{}", line.trim_end());
    }
    if let Some(p) = &a.patient {
        s.push_str(&fit_table(p));
    }
    if !a.points.is_empty() {
        for (i, p) in a.points.iter().enumerate() {
            let _ = writeln!(
                s,
                "  point {:>2} at crank {:>8.3} deg: target ({:.4}, {:.4}), traced ({:.6}, {:.6}), off {:.3e}{}",
                i + 1,
                p.crank_rad.to_degrees(),
                p.target.x,
                p.target.y,
                p.traced.x,
                p.traced.y,
                (p.traced - p.target).norm(),
                if p.assembles {
                    ""
                } else {
                    "  -- does not assemble"
                }
            );
        }
        let _ = writeln!(s, "sum of squares {:.4e}", a.sum_sq());
    }
    match &a.forces {
        Some(f) => s.push_str(&super::forces::forces_table(
            f,
            &a.design.dynamics,
            a.patient.as_ref().map(|p| &p.fit.metrics),
        )),
        None => s.push_str("no forces or walking: they need an even number of --samples\n"),
    }
    if let (Some(d), Some(f)) = (&a.drive, &a.forces) {
        s.push_str(&super::schedule::schedule_table(d, f));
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
    let timing = if m.direction > 0 {
        "crank angle at gait phase 0; direction +1 (phase advances with the crank)"
    } else {
        "crank angle at gait phase 0; direction -1 (phase runs against the crank)"
    };
    let rows: [(&str, String, &str); 12] = [
        (
            "path_rms_mm",
            format!("{:.2}", m.path_rms_mm),
            "RMS distance of the ankle from the patient's over the samples",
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
            timing,
        ),
    ];
    for (key, value, note) in rows {
        let _ = writeln!(s, "  {key:<22} {value:>10}  {note}");
    }
    s.lines().map(|l| format!("{}\n", l.trim_end())).collect()
}

/// `curves.csv` of the chosen modes: time, crank angle, every joint, the topology's link
/// angles, a leg's hip and knee flexion and the torque columns. The first line is a `#`
/// comment saying how to reproduce the file.
///
/// ```
/// use exosynth::{analysis::analyse, report::{curves_csv, Provenance}};
/// let path = "problems/paper-leg.toml";
/// let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let csv = curves_csv(&analyse(d, 36, &Default::default()).unwrap(), &Provenance::new("cmd", b""));
/// assert_eq!(csv.lines().count(), 1 + 1 + 36);
/// assert!(csv.lines().nth(1).unwrap().starts_with("t_s,crank_deg,A_x_mm,A_y_mm"));
/// assert!(csv.contains(",phi2_deg,phi3_deg,phi4_deg,phi5_deg,hip_flexion_deg,"));
/// ```
pub fn curves_csv(a: &Analysis, provenance: &Provenance) -> String {
    let t = &a.design.mechanism.topology;
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let mut header = vec!["t_s".to_string(), "crank_deg".to_string()];
    for name in &t.joints {
        header.push(format!("{name}_x_mm"));
        header.push(format!("{name}_y_mm"));
    }
    for angle in &t.angles {
        header.push(format!("{}_deg", angle.name));
    }
    if a.flexion.is_some() {
        header.push("hip_flexion_deg".into());
        header.push("knee_flexion_deg".into());
    }
    if a.forces.is_some() {
        header.extend(super::forces::TORQUE_COLUMNS.map(String::from));
    }
    let _ = writeln!(s, "{}", header.join(","));
    let omega = a.design.mechanism.omega_rad_s;
    for (i, theta) in a.grid.angles().iter().enumerate() {
        let mut row = vec![
            format!("{:.6}", theta / omega),
            format!("{:.6}", theta.to_degrees()),
        ];
        for p in a.cycle.pose(i) {
            row.push(format!("{:.6}", p.x));
            row.push(format!("{:.6}", p.y));
        }
        for curve in &a.angles {
            row.push(format!("{:.6}", curve[i]));
        }
        if let Some((hip, knee)) = &a.flexion {
            row.push(format!("{:.6}", hip[i]));
            row.push(format!("{:.6}", knee[i]));
        }
        if let Some(f) = &a.forces {
            row.extend(super::forces::torque_row(f, i).map(|t| format!("{t:.6}")));
        }
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

/// `check.csv`: a leg's metrics against its patient, or each target point re-checked.
fn check_csv(a: &Analysis, provenance: &Provenance) -> String {
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    if let Some(p) = &a.patient {
        let _ = writeln!(csv, "metric,value");
        for (k, v) in p.fit.metrics.named() {
            let _ = writeln!(csv, "{k},{v:?}");
        }
    } else {
        let _ = writeln!(
            csv,
            "point,x,y,crank_deg,traced_x,traced_y,distance,assembles"
        );
        for (i, p) in a.points.iter().enumerate() {
            let _ = writeln!(
                csv,
                "{},{:?},{:?},{:?},{:?},{:?},{:?},{}",
                i + 1,
                p.target.x,
                p.target.y,
                p.crank_rad.to_degrees(),
                p.traced.x,
                p.traced.y,
                (p.traced - p.target).norm(),
                p.assembles
            );
        }
    }
    csv
}

/// Every file `analyse` writes for the chosen modes: curves.csv, check.csv (with a patient or
/// target points), mechanism.svg (the linkage at 8 poses over its traced point's path),
/// trace-xy.svg (that point's x and y against time), angles.svg (the topology's named link
/// angles), a leg's fit plots, and the forces' figures.
///
/// ```
/// use exosynth::{analysis::analyse, report::{analysis_files, Provenance}};
/// let path = "problems/paper-leg.toml";
/// let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let files = analysis_files(&analyse(d, 72, &Default::default()).unwrap(), &Provenance::new("cmd", b"")).unwrap();
/// for name in ["curves.csv", "mechanism.svg", "trace-xy.svg", "angles.svg", "fit-path.svg"] {
///     assert!(files.iter().any(|f| f.name == name), "{name}");
/// }
/// ```
pub fn analysis_files(a: &Analysis, provenance: &Provenance) -> Result<Vec<ResultFile>, Error> {
    let m = &a.design.mechanism;
    let t = &m.topology;
    let linkage = a
        .linkage()
        .map_err(|e| Error::Solver(format!("the design does not build: {e}")))?;
    let walking = match t.roles {
        Some(_) => format!(", walking towards {}", m.forward.as_str()),
        None => String::new(),
    };
    let title = |what: &str| format!("{}: {what}", a.design.name);
    let trace = &t.joints[t.trace];
    let mut files = vec![ResultFile::new("curves.csv", curves_csv(a, provenance))];
    if a.patient.is_some() || !a.points.is_empty() {
        files.push(ResultFile::new("check.csv", check_csv(a, provenance)));
    }
    let caption = title(&format!(
        "{} at 8 crank angles over the path of {trace}{walking}",
        t.name
    ));
    files.push(ResultFile::new(
        "mechanism.svg",
        mechanism_svg(&caption, &linkage, t, "mechanism.svg", provenance)?,
    ));
    let time: Vec<f64> = a
        .grid
        .angles()
        .iter()
        .map(|th| th / m.omega_rad_s)
        .collect();
    let coordinate = |y: bool| -> Vec<(f64, f64)> {
        (0..a.cycle.len())
            .map(|i| {
                let p = a.cycle.joint(i, t.trace);
                (time[i], if y { p.y } else { p.x })
            })
            .collect()
    };
    let plot = |name: &str, svg: Result<String, plots::PlotError>| -> Result<ResultFile, Error> {
        svg.map(|s| ResultFile::new(name, s))
            .map_err(|reason| Error::Plot {
                name: name.into(),
                reason,
            })
    };
    files.push(plot(
        "trace-xy.svg",
        plots::line_chart(
            &title(&format!("{trace}'s coordinates against time{walking}")),
            "time t (s)",
            &format!("position relative to {} (mm)", t.joints[0]),
            &[
                (format!("x of {trace}").as_str(), coordinate(false)),
                (format!("y of {trace}").as_str(), coordinate(true)),
            ],
            provenance,
        ),
    )?);
    if !t.angles.is_empty() {
        // one panel per named group, in the order the topology first names each
        let mut groups: Vec<&str> = Vec::new();
        for angle in &t.angles {
            if !groups.contains(&angle.panel.as_str()) {
                groups.push(&angle.panel);
            }
        }
        let panels: Vec<plots::Panel> = groups
            .iter()
            .map(|g| plots::Panel {
                title: if g.is_empty() {
                    "link angles".to_string()
                } else {
                    (*g).to_string()
                },
                y_desc: "link angle from +x axis (deg)".into(),
                band: None,
                thin: None,
                lines: t
                    .angles
                    .iter()
                    .zip(&a.angles)
                    .filter(|(angle, _)| angle.panel == *g)
                    .map(|(angle, curve)| {
                        (
                            format!("{} {}", angle.name, angle.about).trim().to_string(),
                            time.iter().copied().zip(curve.iter().copied()).collect(),
                        )
                    })
                    .collect(),
            })
            .collect();
        files.push(plot(
            "angles.svg",
            plots::panels_chart(
                &title("link angles against time"),
                "time t (s)",
                &panels,
                provenance,
            ),
        )?);
    }
    if let Some(p) = &a.patient {
        files.extend(fit_plots(
            &a.design.name,
            "exoskeleton",
            ["fit-path.svg", "fit-angles.svg"],
            &p.target,
            &p.fit,
            provenance,
        )?);
    }
    if let Some(f) = &a.forces {
        let g = super::forces::Geometry {
            linkage: &linkage,
            aligned: t.aligned(),
            forward: m.forward,
        };
        files.extend(super::forces::forces_files(
            &a.design.name,
            f,
            g,
            provenance,
        )?);
    }
    if let Some(d) = &a.drive {
        files.extend(super::schedule::schedule_files(
            &a.design.name,
            d,
            provenance,
        )?);
    }
    Ok(files)
}
