//! `exosynth verify`: every design below a folder re-evaluated from its own files.

use crate::Error;
use crate::problem::{DeviceRecord, ProblemError, read_device_record, read_text};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// One problem `verify` found.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The file concerned.
    pub file: PathBuf,
    /// What is wrong.
    pub what: String,
}

/// Re-evaluates every design below `dir` from its own files: each row of every designs.csv
/// against its design-<rank>.toml (parameters, and every metric recomputed, to 1e-9), each
/// point on a pareto front against its pareto-<k>.toml (and its torque against its limit), and each
/// row of a family's settings.csv against its design-<patient>.toml (the columns the table has,
/// and every dimension that is not set per patient equal to device.toml's); reports a design
/// file the table lacks, or a row whose file is missing. Returns the number of designs checked
/// and the findings.
pub fn verify(dir: &Path) -> Result<(usize, Vec<Finding>), Error> {
    let tables = crate::store::files_named(dir, &["designs.csv", "settings.csv", "pareto.csv"]);
    if tables.is_empty() {
        return Err(ProblemError::new(
            dir,
            None,
            None,
            "no designs.csv or settings.csv below this folder",
        )
        .into());
    }
    let mut checked = 0;
    let mut findings = Vec::new();
    for csv_path in tables {
        let (n, mut f) = verify_table(&csv_path)?;
        checked += n;
        findings.append(&mut f);
    }
    Ok((checked, findings))
}

/// One table of [`verify`]: a ranked designs.csv (every parameter and metric column required)
/// or a family's settings.csv (the columns it has, and the device's shared dimensions).
fn verify_table(csv_path: &Path) -> Result<(usize, Vec<Finding>), Error> {
    let t = csv_path.parent().unwrap_or(Path::new("")).to_path_buf();
    let table = csv_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let family = table == "settings.csv";
    // a pareto series names the design file of each point on its front
    let pareto = table == "pareto.csv";
    let prefix = if pareto { "pareto-" } else { "design-" };
    let text = read_text(csv_path)?;
    let (mut reader, headers) = crate::gait::csv_with_headers(csv_path, &text, false)?;
    let col = |n: &str| headers.iter().position(|h| h == &n.to_ascii_lowercase());
    // The family's device: its shared dimensions, less those set per patient.
    let device_file = t.join("device.toml");
    let device: Option<DeviceRecord> = if family {
        Some(read_device_record(&device_file)?)
    } else {
        None
    };
    let shared = |k: &str| device.as_ref().and_then(|d| d.shared(k));
    let mut checked = 0;
    let mut findings = Vec::new();
    let mut listed = BTreeSet::new();
    for rec in reader.records().flatten() {
        let key = rec.get(0).unwrap_or("").to_string();
        let name = if pareto {
            match col("design_file").and_then(|c| rec.get(c)) {
                Some(n) if !n.is_empty() => n.to_string(),
                _ => continue,
            }
        } else {
            format!("design-{key}.toml")
        };
        listed.insert(name.clone());
        let file = t.join(&name);
        let Ok(design_text) = std::fs::read_to_string(&file) else {
            findings.push(Finding {
                file,
                what: format!("missing: {table} lists {key}"),
            });
            continue;
        };
        checked += 1;
        let stored = |k: &str| {
            col(k)
                .and_then(|c| rec.get(c))
                .and_then(|v| v.parse::<f64>().ok())
        };
        let mut named: Vec<(String, f64)> = Vec::new();
        // every design file: its own columns, re-checked by `analyse`'s code
        match mechanism_columns(&file, &design_text) {
            Ok(fresh) => {
                for (k, v) in fresh {
                    named.push((k.clone(), v));
                    // force and walking figures are in the tables that bound them, and each
                    // point's angle in the tables of a free timing
                    if (FORCE_COLUMNS.contains(&k.as_str()) || k.starts_with("crank_deg_"))
                        && col(&k).is_none()
                    {
                        continue;
                    }
                    // a family's device holds what its patients share
                    if let Some(d) = shared(&k)
                        && (d - v).abs() > 1e-9 * (1.0 + v.abs())
                    {
                        findings.push(Finding {
                            file: file.clone(),
                            what: format!("{k} is {v} in the design file, {d} in device.toml"),
                        });
                    }
                    if let Some(m) = device.as_ref().and_then(|d| d.modules.get(&k))
                        && !(m.range_mm[0] - 1e-9..=m.range_mm[1] + 1e-9).contains(&v)
                    {
                        findings.push(Finding {
                            file: file.clone(),
                            what: format!(
                                "{k} is {v}, outside device.toml's modules.{k}.range_mm {:?}",
                                m.range_mm
                            ),
                        });
                    }
                    // a pareto series lists its figures, not every value and metric; a
                    // settings table the values set per patient and the metrics
                    if (pareto || family) && col(&k).is_none() && k != "path_rms_mm" {
                        continue;
                    }
                    match stored(&k) {
                        Some(s) if (s - v).abs() <= 1e-9 * (1.0 + v.abs()) => {}
                        s => findings.push(Finding {
                            file: file.clone(),
                            what: format!("{k}: recomputed {v}, {table} says {s:?}"),
                        }),
                    }
                }
            }
            Err(what) => findings.push(Finding {
                file: file.clone(),
                what,
            }),
        }
        let limit = col("limit_nm")
            .and_then(|c| rec.get(c))
            .and_then(|v| v.parse::<f64>().ok());
        if let (Some(l), Some(peak)) = (limit, stored("shaft_peak_torque_nm"))
            && peak > l
        {
            findings.push(Finding {
                file: file.clone(),
                what: format!("peak shaft torque {peak} N m over its limit {l}"),
            });
        }
        if let Some(d) = &device {
            findings.extend(outside_device(&file, &named, d));
        }
    }
    if let Ok(entries) = std::fs::read_dir(&t) {
        let mut extra: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(prefix) && n.ends_with(".toml") && !listed.contains(n))
            .collect();
        extra.sort();
        for n in extra {
            findings.push(Finding {
                file: t.join(&n),
                what: format!("extra: not listed in {table}"),
            });
        }
    }
    Ok((checked, findings))
}

/// What a patient's design sets beyond the device's adjustments: a length off its slot, a
/// point off its slot's line or past its ends.
fn outside_device(file: &Path, named: &[(String, f64)], d: &DeviceRecord) -> Vec<Finding> {
    let mut out = Vec::new();
    let value = |k: &str| {
        named
            .iter()
            .find(|(n, _)| n == k)
            .map_or(f64::NAN, |(_, v)| *v)
    };
    let mut within = |what: &str, v: f64, [lo, hi]: [f64; 2], range: &str| {
        if !(lo - 1e-9..=hi + 1e-9).contains(&v) {
            out.push(Finding {
                file: file.to_path_buf(),
                what: format!("{what} is {v}, outside device.toml's {range} [{lo}, {hi}]"),
            });
        }
    };
    // a setting of a device built with positions must be one of them
    let mut off_positions = Vec::new();
    let mut on_position = |what: &str, v: f64, positions: &[f64], key: &str| {
        if crate::problem::position_index(positions, v).is_none() {
            off_positions.push(Finding {
                file: file.to_path_buf(),
                what: format!("{what} is {v}, not one of device.toml's {key}"),
            });
        }
    };
    for (name, m) in &d.modules {
        if let Some(p) = &m.positions_mm {
            on_position(
                name,
                value(name),
                p,
                &format!("modules.{name}.positions_mm"),
            );
        }
    }
    for (name, a) in &d.adjustments {
        let key = format!(
            "adjustments.{name}.positions_{}",
            if a.kind == "turn" { "deg" } else { "mm" }
        );
        match (a.positions(), a.ends(), a.from, a.to, a.slot_deg) {
            (Some(p), Some(slot), ..) => {
                on_position(
                    &format!("{name} from its low end"),
                    value(name) - slot[0],
                    p,
                    &key,
                );
            }
            (Some(p), None, Some(from), Some(_), Some(deg)) => {
                let (sn, cs) = deg.to_radians().sin_cos();
                let (dx, dy) = (
                    value(&format!("{name}.x")) - from[0],
                    value(&format!("{name}.y")) - from[1],
                );
                on_position(
                    &format!("{name} from its slot's low end"),
                    dx * cs + dy * sn,
                    p,
                    &key,
                );
            }
            _ => {}
        }
    }
    for (name, a) in &d.adjustments {
        if let Some(ends) = a.ends() {
            within(
                name,
                value(name),
                ends,
                &format!(
                    "adjustments.{name}.{}",
                    if a.kind == "turn" {
                        "range_deg"
                    } else {
                        "slot_mm"
                    }
                ),
            );
        }
        if let (Some(deg), Some(from), Some(to)) = (a.slot_deg, a.from, a.to) {
            // the point's offset along the slot from its centre, and its distance off the
            // slot's line
            let (sn, cs) = deg.to_radians().sin_cos();
            let centre = [0.5 * (from[0] + to[0]), 0.5 * (from[1] + to[1])];
            let (dx, dy) = (
                value(&format!("{name}.x")) - centre[0],
                value(&format!("{name}.y")) - centre[1],
            );
            let h = 0.5 * a.travel().unwrap_or(0.0);
            within(
                &format!("{name}'s offset on its slot"),
                dx * cs + dy * sn,
                [-h, h],
                &format!("adjustments.{name} travel"),
            );
            within(
                &format!("{name}'s distance off its slot"),
                -dx * sn + dy * cs,
                [0.0, 0.0],
                &format!("adjustments.{name} line"),
            );
        }
    }
    out.extend(off_positions);
    out
}

/// A design file of a topology, re-checked: every value under its name, and its path RMS and
/// metrics (a patient) or its sum of squares (target points), as designs.csv names them.
fn mechanism_columns(file: &Path, text: &str) -> Result<Vec<(String, f64)>, String> {
    use crate::analysis::{PatientOverrides, analyse};
    let design = crate::problem::parse_design(file, text)
        .map_err(|e| format!("not a valid design file: {e}"))?;
    if matches!(design.goal, crate::problem::DesignGoal::None) {
        return Err("has no [patient] or [target] to evaluate against".into());
    }
    let a = analyse(
        design,
        crate::fit::TURN_SAMPLES,
        &PatientOverrides::default(),
    )
    .map_err(|e| format!("cannot be evaluated: {e}"))?;
    let mut out = a.design.mechanism.named_values();
    match &a.patient {
        Some(p) => {
            out.extend(
                p.fit
                    .metrics
                    .named()
                    .iter()
                    .map(|(k, v)| (k.to_string(), *v)),
            );
        }
        None => {
            out.push(("sum_sq".into(), a.sum_sq()));
            // each point's crank angle, as designs.csv gives it (the first for every timing,
            // every one for a free timing)
            let angles: Vec<f64> = a.points.iter().map(|p| p.crank_rad.to_degrees()).collect();
            if let Some(first) = angles.first() {
                out.push(("start_deg".into(), *first));
            }
            for (i, v) in angles.iter().enumerate() {
                out.push((format!("crank_deg_{}", i + 1), *v));
            }
        }
    }
    let Some(forces) = &a.forces else {
        return Ok(out);
    };
    let f = &forces.at_file_speed;
    out.extend(
        [
            f.shaft.peak_crank_torque_nm,
            f.shaft.rms_crank_torque_nm,
            f.shaft.peak_crank_power_w,
            f.crank.peak_crank_torque_nm,
        ]
        .into_iter()
        .zip(&FORCE_COLUMNS[..4])
        .map(|(v, k)| (k.to_string(), v)),
    );
    if let Some(w) = &forces.walking {
        out.push((FORCE_COLUMNS[4].into(), w.hip_vertical_excursion_mm));
    }
    Ok(out)
}

/// The force and walking columns a designs.csv or pareto.csv may have (those of a problem
/// with limits, and of a pareto series), re-checked where the table has them.
const FORCE_COLUMNS: [&str; 5] = [
    "shaft_peak_torque_nm",
    "shaft_rms_torque_nm",
    "shaft_peak_power_w",
    "crank_peak_torque_nm",
    "hip_vertical_excursion_mm",
];
