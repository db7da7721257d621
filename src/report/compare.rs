//! The files of `exosynth compare`: one row per run (compare.csv), one plot of path RMS
//! against height per topology (compare.svg), the summary table (summary.md, also printed)
//! and manifest.json (the only file with times in it).

use super::{Provenance, ResultFile, plots};
use crate::Error;
use crate::optimise::{CompareRun, Score};
use crate::problem::Compare;
use serde::Serialize;
use std::fmt::Write as _;

/// compare.csv: topology, links, joints, height, seed, feasibility and the best design's
/// path RMS, ranges and transmission.
///
/// ```
/// # use exosynth::{optimise::CompareRun, report::*};
/// let run = CompareRun { problem: 0, topology: "t".into(), links_joints: (3, 4), height_mm: 1700.0,
///     seed: 1, best: None, evaluations: 10, seconds: 0.1 };
/// let csv = compare_csv(&[run], &Provenance::new("c", b""));
/// assert!(csv.contains("\nt,3,4,1700,1,false,"));
/// ```
pub fn compare_csv(runs: &[CompareRun], provenance: &Provenance) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let _ = writeln!(
        s,
        "topology,links,joints,height_mm,seed,feasible,path_rms_mm,hip_rom_deg,knee_rom_deg,target_hip_rom_deg,target_knee_rom_deg,min_transmission_deg,hip_rms_deg,knee_rms_deg,evaluations"
    );
    for r in runs {
        let (feasible, m) = match &r.best {
            Some(b) => match &b.score {
                Score::Leg(m) => (b.feasible(), Some(m)),
                Score::Points { .. } => (false, None),
            },
            None => (false, None),
        };
        let cell =
            |f: fn(&crate::fit::Metrics) -> f64| m.map_or(String::new(), |m| format!("{:?}", f(m)));
        let _ = writeln!(
            s,
            "{},{},{},{},{},{feasible},{},{},{},{},{},{},{},{},{}",
            r.topology,
            r.links_joints.0,
            r.links_joints.1,
            r.height_mm,
            r.seed,
            cell(|m| m.path_rms_mm),
            cell(|m| m.hip_rom_deg),
            cell(|m| m.knee_rom_deg),
            cell(|m| m.target_hip_rom_deg),
            cell(|m| m.target_knee_rom_deg),
            cell(|m| m.min_transmission_deg),
            cell(|m| m.hip_rms_deg),
            cell(|m| m.knee_rms_deg),
            r.evaluations
        );
    }
    s
}

/// The feasible runs' path RMS of one topology at one height, sorted.
fn feasible_rms(runs: &[CompareRun], problem: usize, height: f64) -> (usize, Vec<f64>) {
    let mine: Vec<&CompareRun> = runs
        .iter()
        .filter(|r| r.problem == problem && r.height_mm == height)
        .collect();
    let mut v: Vec<f64> = mine
        .iter()
        .filter_map(|r| {
            r.best
                .as_ref()
                .filter(|b| b.feasible())
                .map(|b| b.objective())
        })
        .collect();
    v.sort_by(f64::total_cmp);
    (mine.len(), v)
}

/// The median of sorted values (the lower middle for an even count).
fn median(sorted: &[f64]) -> Option<f64> {
    sorted.get(sorted.len().saturating_sub(1) / 2).copied()
}

/// The summary as a Markdown table: per topology and height, feasible runs out of all, and
/// the best, median and worst path RMS over the seeds.
///
/// ```
/// # use exosynth::{optimise::CompareRun, report::*};
/// # let path = "problems/compare-topologies.toml";
/// # let c = exosynth::problem::parse_compare(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let t = compare_table(&c, &[]);
/// assert!(t.starts_with("| topology |"));
/// ```
pub fn compare_table(c: &Compare, runs: &[CompareRun]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| topology | links, joints | height (mm) | feasible runs | path RMS best / median / worst (mm) | hip, knee range (deg; target) | min transmission (deg) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for &h in &c.heights_mm {
        for (i, p) in c.problems.iter().enumerate() {
            let (n, v) = feasible_rms(runs, i, h);
            let (l, j) = p.topology.counts().unwrap_or((0, 0));
            let rms = match (v.first(), median(&v), v.last()) {
                (Some(b), Some(m), Some(w)) => format!("{b:.1} / {m:.1} / {w:.1}"),
                _ => "none feasible".into(),
            };
            // ranges and transmission of the median feasible run
            let med = median(&v).and_then(|m| {
                runs.iter().find(|r| {
                    r.problem == i
                        && r.height_mm == h
                        && r.best
                            .as_ref()
                            .is_some_and(|b| b.feasible() && b.objective() == m)
                })
            });
            let (ranges, transmission) = match med.and_then(|r| r.best.as_ref()).map(|b| &b.score) {
                Some(Score::Leg(m)) => (
                    format!(
                        "{:.1}, {:.1} ({:.1}, {:.1})",
                        m.hip_rom_deg, m.knee_rom_deg, m.target_hip_rom_deg, m.target_knee_rom_deg
                    ),
                    format!("{:.1}", m.min_transmission_deg),
                ),
                _ => ("-".into(), "-".into()),
            };
            let _ = writeln!(
                s,
                "| {} | {l}, {j} | {h} | {}/{n} | {rms} | {ranges} | {transmission} |",
                p.topology.name,
                v.len()
            );
        }
    }
    s
}

#[derive(Serialize)]
struct CompareManifest<'a> {
    exosynth: &'a str,
    command: &'a str,
    compare_sha256: &'a str,
    problems: Vec<(String, String)>,
    threads: usize,
    runs: Vec<RunTime>,
}

#[derive(Serialize)]
struct RunTime {
    topology: String,
    height_mm: f64,
    seed: u64,
    evaluations: u64,
    wall_time_s: f64,
}

/// Every file of a comparison's result folder.
///
/// ```
/// # let path = "problems/compare-topologies.toml";
/// # let c = exosynth::problem::parse_compare(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let files = exosynth::report::compare_files(&c, &[], &exosynth::report::Provenance::new("c", b""), 2).unwrap();
/// let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
/// assert_eq!(names, ["compare.csv", "compare.svg", "summary.md", "manifest.json"]);
/// ```
pub fn compare_files(
    c: &Compare,
    runs: &[CompareRun],
    provenance: &Provenance,
    threads: usize,
) -> Result<Vec<ResultFile>, Error> {
    let mut medians = Vec::new();
    let mut all = Vec::new();
    for (i, p) in c.problems.iter().enumerate() {
        let mut line = Vec::new();
        let mut dots = Vec::new();
        for &h in &c.heights_mm {
            let (_, v) = feasible_rms(runs, i, h);
            if let Some(m) = median(&v) {
                line.push((h, m));
            }
            dots.extend(v.iter().map(|x| (h, *x)));
        }
        medians.push((format!("{} (median)", p.topology.name), line));
        all.push((format!("{} (each seed)", p.topology.name), dots));
    }
    let points: Vec<(&str, Vec<(f64, f64)>)> =
        all.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    let lines: Vec<(&str, Vec<(f64, f64)>)> = medians
        .iter()
        .map(|(n, v)| (n.as_str(), v.clone()))
        .collect();
    let svg = plots::points_chart(
        &format!(
            "{}: best feasible path RMS against height, per topology",
            c.name
        ),
        "patient height (mm)",
        "path RMS (mm)",
        &points,
        &lines,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "compare.svg".into(),
        reason,
    })?;
    let manifest = CompareManifest {
        exosynth: env!("CARGO_PKG_VERSION"),
        command: &provenance.command,
        compare_sha256: &provenance.problem_sha256,
        problems: c
            .problems
            .iter()
            .zip(&c.texts)
            .map(|(p, t)| (p.name.clone(), crate::store::sha256_hex(t.as_bytes())))
            .collect(),
        threads,
        runs: runs
            .iter()
            .map(|r| RunTime {
                topology: r.topology.clone(),
                height_mm: r.height_mm,
                seed: r.seed,
                evaluations: r.evaluations,
                wall_time_s: r.seconds,
            })
            .collect(),
    };
    let mut summary = String::new();
    let _ = writeln!(summary, "<!-- {} -->", provenance.line());
    summary.push_str(&compare_table(c, runs));
    Ok(vec![
        ResultFile::new("compare.csv", compare_csv(runs, provenance)),
        ResultFile::new("compare.svg", svg),
        ResultFile::new("summary.md", summary),
        ResultFile::new("manifest.json", super::records::to_json(&manifest)),
    ])
}
