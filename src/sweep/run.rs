//! Running a sweep: each job's files are rendered in memory, written into a temporary folder
//! beside their final place, fsynced, and the folder renamed into place. A killed run leaves no
//! half-written job; `resume` skips the jobs whose folder is in place.

use super::{Job, Sweep};
use crate::Error;
use crate::optimise::optimise;
use crate::report::{self, Provenance, ResultFile};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// What a committed job records about itself (job.json): no times, so it is reproducible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The job's place in the sweep's job order.
    pub index: usize,
    /// The job's folder, relative to the sweep's.
    pub dir: String,
    /// The patient's id.
    pub patient: String,
    /// Height, mm, where given.
    pub height_mm: Option<f64>,
    /// Thigh, mm, as used.
    pub thigh_mm: Option<f64>,
    /// Shank, mm, as used.
    pub shank_mm: Option<f64>,
    /// The variant.
    pub variant: String,
    /// The seed.
    pub seed: u64,
    /// "done" or "failed".
    pub status: String,
    /// Why it failed, if it did.
    pub reason: Option<String>,
    /// Global-stage evaluations.
    pub evaluations: u64,
    /// The best design's metrics and parameters, by their designs.csv names.
    pub best: Option<serde_json::Value>,
    /// Whether the best design meets every constraint.
    pub feasible: Option<bool>,
}

/// Writes `files` into `dir` as one commit: a temporary folder, every file fsynced, then one
/// rename. An existing `dir` is replaced.
pub fn commit_dir(dir: &Path, files: &[ResultFile]) -> Result<(), Error> {
    let err = |path: &Path, source| Error::Write {
        path: path.to_path_buf(),
        source,
    };
    let parent = dir.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(parent).map_err(|e| err(parent, e))?;
    let leaf = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = parent.join(format!(".{leaf}.tmp-{}", std::process::id()));
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(|e| err(&tmp, e))?;
    for f in files {
        let path = tmp.join(&f.name);
        let mut file = fs::File::create(&path).map_err(|e| err(&path, e))?;
        std::io::Write::write_all(&mut file, &f.bytes).map_err(|e| err(&path, e))?;
        file.sync_all().map_err(|e| err(&path, e))?;
    }
    if dir.exists() {
        fs::remove_dir_all(dir).map_err(|e| err(dir, e))?;
    }
    fs::rename(&tmp, dir).map_err(|e| err(dir, e))?;
    if let Ok(d) = fs::File::open(parent) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Runs one job and renders its files (designs, design files, plots, job.json). A job whose
/// problem fails for this patient is a failed record, not an error.
pub fn run_job(sweep: &Sweep, job: &Job) -> Result<(JobRecord, Vec<ResultFile>), Error> {
    let problem = sweep.job_problem(job);
    let variant = &sweep.variants[job.variant];
    let sizes = problem.patient.patient().ok();
    let mut record = JobRecord {
        index: job.index,
        dir: sweep.job_dir(job).to_string_lossy().into_owned(),
        patient: job.patient.id.clone(),
        height_mm: job.patient.height_mm,
        thigh_mm: sizes.map(|s| s.thigh_mm),
        shank_mm: sizes.map(|s| s.shank_mm),
        variant: variant.name.clone(),
        seed: job.seed,
        status: "done".into(),
        reason: None,
        evaluations: 0,
        best: None,
        feasible: None,
    };
    let result = problem
        .patient
        .target()
        .and_then(|target| optimise(&problem, &target, &Default::default()).map(|o| (target, o)));
    let mut files = Vec::new();
    match result {
        Err(e) => {
            record.status = "failed".into();
            record.reason = Some(e.to_string());
        }
        Ok((target, outcome)) => {
            record.evaluations = outcome.evaluations;
            if let Some(best) = outcome.designs.first() {
                let json: serde_json::Value =
                    serde_json::from_str(&report::ranked_json(&outcome)).unwrap_or_default();
                record.best = json["designs"].get(0).cloned();
                record.feasible = Some(best.feasible());
                if !best.feasible() {
                    record.reason = Some(format!(
                        "the best design misses the constraints by {:.4}",
                        best.violation
                    ));
                }
            } else {
                record.status = "failed".into();
                record.reason = Some("no design could be evaluated".into());
            }
            let problem_text = fs::read(&variant.problem_file).unwrap_or_default();
            let provenance = Provenance::new(
                format!("exosynth sweep {} (job {})", sweep.name, record.dir),
                &problem_text,
            );
            files = report::synthesis_files(&problem, &target, &outcome, &provenance)?;
        }
    }
    files.push(ResultFile::new(
        "job.json",
        serde_json::to_string_pretty(&record).unwrap_or_default(),
    ));
    Ok((record, files))
}

/// The record of a committed job, if its folder is in place.
pub fn committed(root: &Path, sweep: &Sweep, job: &Job) -> Option<JobRecord> {
    let text = fs::read_to_string(root.join(sweep.job_dir(job)).join("job.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// summary.csv: one row per job in job order.
pub fn summary_csv(records: &[JobRecord], provenance: &Provenance) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let cols = [
        "path_rms_mm",
        "shape_mm",
        "hip_rom_error_deg",
        "knee_rom_error_deg",
        "hip_rms_deg",
        "knee_rms_deg",
        "min_transmission_deg",
        "assembly_margin_mm",
        "knee_flexion_min_deg",
    ];
    let _ = writeln!(
        s,
        "patient,height_mm,thigh_mm,shank_mm,variant,seed,status,{},feasible,evaluations,reason",
        cols.join(",")
    );
    let num = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
    for r in records {
        let metric = |k: &str| r.best.as_ref().and_then(|b| b[k].as_f64());
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.patient,
            num(r.height_mm),
            num(r.thigh_mm),
            num(r.shank_mm),
            r.variant,
            r.seed,
            r.status,
            cols.iter()
                .map(|c| num(metric(c)))
                .collect::<Vec<_>>()
                .join(","),
            r.feasible.map(|f| f.to_string()).unwrap_or_default(),
            r.evaluations,
            r.reason.as_deref().unwrap_or("").replace(',', ";")
        );
    }
    s
}

/// Plots across sizes: best path RMS and range errors against height, and the best design's
/// parameters against height, one line per variant.
pub fn size_plots(
    name: &str,
    records: &[JobRecord],
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let mut files = Vec::new();
    let series = |key: &str, variant: &str| -> Vec<(f64, f64)> {
        records
            .iter()
            .filter(|r| r.variant == variant && r.status == "done")
            .filter_map(|r| Some((r.height_mm?, r.best.as_ref()?[key].as_f64()?)))
            .collect()
    };
    let plot = |name: &str,
                caption: &str,
                y: &str,
                lines: Vec<(String, Vec<(f64, f64)>)>|
     -> Result<ResultFile, Error> {
        let refs: Vec<(&str, Vec<(f64, f64)>)> =
            lines.iter().map(|(l, v)| (l.as_str(), v.clone())).collect();
        let svg = report::plots::line_chart(caption, "patient height (mm)", y, &refs, provenance)
            .map_err(|reason| Error::Plot {
            name: name.into(),
            reason,
        })?;
        Ok(ResultFile::new(name, svg))
    };
    if records.iter().all(|r| r.height_mm.is_none()) {
        return Ok(files);
    }
    // variants in order of first appearance
    let mut variants: Vec<&str> = Vec::new();
    for r in records {
        if !variants.contains(&r.variant.as_str()) {
            variants.push(&r.variant);
        }
    }
    files.push(plot(
        "path-rms-by-height.svg",
        &format!("{}: best design's path RMS against patient height", name),
        "path RMS (mm)",
        variants
            .iter()
            .map(|v| (v.to_string(), series("path_rms_mm", v)))
            .collect(),
    )?);
    files.push(plot(
        "rom-errors-by-height.svg",
        &format!(
            "{}: best design's range errors against patient height",
            name
        ),
        "range of motion minus the target's (deg)",
        variants
            .iter()
            .flat_map(|v| {
                [
                    (format!("{v}: hip"), series("hip_rom_error_deg", v)),
                    (format!("{v}: knee"), series("knee_rom_error_deg", v)),
                ]
            })
            .collect(),
    )?);
    for v in &variants {
        let lines = ["DE", "AB", "BE", "CE", "FG", "CG", "D.x", "D.y"]
            .iter()
            .map(|k| (k.to_string(), series(k, v)))
            .collect();
        files.push(plot(
            &format!("parameters-by-height-{v}.svg"),
            &format!(
                "{}: best design's dimensions against patient height ({v})",
                name
            ),
            "dimension (mm)",
            lines,
        )?);
    }
    Ok(files)
}

/// Where a sweep's results go.
pub fn sweep_root(out: &Path, sweep: &Sweep) -> PathBuf {
    out.join(&sweep.name)
}
