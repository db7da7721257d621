//! The files of `exosynth pareto`: the series as CSV and a table, the front as design files
//! `analyse` accepts, and a plot of path RMS against the motor's peak torque.

use super::optimise::{TOPOLOGY_FILE, design_toml};
use super::{Provenance, ResultFile, copy_gait, plots};
use crate::Error;
use crate::optimise::{ParetoPoint, design_forces};
use crate::problem::{Goal, Problem};
use serde::Serialize;
use std::fmt::Write as _;

fn design_name(i: usize) -> String {
    format!("pareto-{i}.toml")
}

fn limit_text(p: &ParetoPoint) -> String {
    p.limit_nm.map_or("none".to_string(), |l| format!("{l:.4}"))
}

/// The series as a Markdown table: each limit, what it found, and whether it is on the front.
///
/// ```
/// use exosynth::optimise::ParetoPoint;
/// let p = ParetoPoint { limit_nm: Some(2.0), best: None, peak_torque_nm: f64::INFINITY, path_rms_mm: f64::INFINITY, on_front: false, seed: 1 };
/// assert!(exosynth::report::pareto_table("leg", &[p]).contains("| 2.0000 | no feasible design |"));
/// ```
pub fn pareto_table(name: &str, points: &[ParetoPoint]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{name}: path RMS against the peak torque of the shaft driving both legs\n"
    );
    let _ = writeln!(
        s,
        "| limit (N m) | path RMS (mm) | peak shaft torque (N m) | on the front | design file | best seed |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for (i, p) in points.iter().enumerate() {
        if p.best.is_none() {
            let _ = writeln!(s, "| {} | no feasible design |  |  |  |  |", limit_text(p));
            continue;
        }
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.4} | {} | {} | {} |",
            limit_text(p),
            p.path_rms_mm,
            p.peak_torque_nm,
            if p.on_front { "yes" } else { "no" },
            if p.on_front {
                design_name(i)
            } else {
                String::new()
            },
            p.seed
        );
    }
    s
}

#[derive(Serialize)]
struct ParetoManifest<'a> {
    exosynth: &'static str,
    command: &'a str,
    problem_sha256: &'a str,
    threads: usize,
    wall_time_s: f64,
    limits_nm: Vec<Option<f64>>,
}

/// Every file of a pareto run: pareto.csv, summary.md, pareto.svg, manifest.json, and for
/// each point on the front a design file (with topology.toml and the gait beside them).
pub fn pareto_files(
    problem: &Problem,
    points: &[ParetoPoint],
    provenance: &Provenance,
    threads: usize,
    wall_time_s: f64,
) -> Result<Vec<ResultFile>, Error> {
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(
        csv,
        "point,limit_nm,found,on_front,path_rms_mm,shaft_peak_torque_nm,shaft_rms_torque_nm,shaft_peak_power_w,crank_peak_torque_nm,hip_vertical_excursion_mm,design_file,seed"
    );
    let mut files = vec![ResultFile::new(
        TOPOLOGY_FILE,
        problem.topology_text.clone(),
    )];
    let gait = match &problem.goal {
        Goal::Leg { patient, .. } => copy_gait(&patient.gait, &mut files)?,
        Goal::Points { .. } => None,
    };
    for (i, p) in points.iter().enumerate() {
        let limit = p.limit_nm.map_or(String::new(), |l| format!("{l:?}"));
        let Some(d) = &p.best else {
            let _ = writeln!(csv, "{i},{limit},false,false,,,,,,,,{}", p.seed);
            continue;
        };
        let f = design_forces(problem, d)
            .ok_or_else(|| Error::Solver("a kept design has no forces".into()))?;
        let file = if p.on_front {
            let mut limited = problem.clone();
            limited.limits.max_peak_torque_nm = p.limit_nm;
            limited.budget.seed = p.seed;
            let name = format!("{}-pareto-{i}", problem.name);
            files.push(ResultFile::new(
                design_name(i),
                design_toml(&limited, d, &name, gait, provenance),
            ));
            design_name(i)
        } else {
            String::new()
        };
        let _ = writeln!(
            csv,
            "{i},{limit},true,{},{:?},{:?},{:?},{:?},{:?},{},{file},{}",
            p.on_front,
            p.path_rms_mm,
            f.at_file_speed.shaft.peak_crank_torque_nm,
            f.at_file_speed.shaft.rms_crank_torque_nm,
            f.at_file_speed.shaft.peak_crank_power_w,
            f.at_file_speed.crank.peak_crank_torque_nm,
            f.walking.as_ref().map_or(String::new(), |w| format!(
                "{:?}",
                w.hip_vertical_excursion_mm
            )),
            p.seed,
        );
    }
    let found: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.best.is_some())
        .map(|p| (p.peak_torque_nm, p.path_rms_mm))
        .collect();
    let mut front: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.on_front)
        .map(|p| (p.peak_torque_nm, p.path_rms_mm))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let svg = plots::points_chart(
        &format!(
            "{}: path RMS against the motor's peak torque (shaft of both legs, {:.2} rad/s)",
            problem.name, problem.omega_rad_s
        ),
        "peak shaft torque (N m)",
        "path RMS (mm)",
        &[("best design under each limit", found)],
        &[("non-dominated front", front)],
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "pareto.svg".into(),
        reason,
    })?;
    let mut summary = String::new();
    let _ = writeln!(summary, "<!-- {} -->", provenance.line());
    summary.push_str(&pareto_table(&problem.name, points));
    let manifest = ParetoManifest {
        exosynth: env!("CARGO_PKG_VERSION"),
        command: &provenance.command,
        problem_sha256: &provenance.problem_sha256,
        threads,
        wall_time_s,
        limits_nm: points.iter().map(|p| p.limit_nm).collect(),
    };
    files.extend([
        ResultFile::new("pareto.csv", csv),
        ResultFile::new("summary.md", summary),
        ResultFile::new("pareto.svg", svg),
        ResultFile::new("manifest.json", super::records::to_json(&manifest)),
    ]);
    Ok(files)
}
