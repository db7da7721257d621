//! Running a sweep: each job's files are rendered in memory and committed as one folder
//! ([`crate::store::commit_dir`]). A killed run leaves no half-written job; `resume` skips the
//! jobs whose folder is in place.

use super::{Job, Sweep};
use crate::Error;
use crate::optimise::optimise;
use crate::problem::ProblemError;
use crate::report::records::{
    BestDesign, InputFile, JobRecord, JobStatus, SweepManifest, Tool, VariantRecord, read_json,
    to_json,
};
use crate::report::{self, Provenance, ResultFile, sha256_hex};
use crate::store::{commit_dir, remove_leftovers, write_atomic};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// How a sweep runs: where, whether it resumes, which shard, and the flag that stops it.
///
/// ```
/// use exosynth::sweep::SweepOptions;
/// let stop = std::sync::atomic::AtomicBool::new(false);
/// let o = SweepOptions { resume: true, ..SweepOptions::new(std::path::Path::new("results"), &stop) };
/// assert!(o.resume && !o.force && o.shard.is_none());
/// ```
#[derive(Debug, Clone, Copy)]
pub struct SweepOptions<'a> {
    /// The folder that receives `<out>/<sweep name>/`.
    pub out: &'a Path,
    /// Keep the jobs already committed there.
    pub resume: bool,
    /// Resume even into a folder a different sweep file made.
    pub force: bool,
    /// Run only shard i of n (1-based): the jobs whose index is i-1 modulo n.
    pub shard: Option<(usize, usize)>,
    /// Set (by Ctrl-C) to stop after the running job.
    pub stop: &'a AtomicBool,
}

impl<'a> SweepOptions<'a> {
    /// A fresh, whole run into `out`.
    pub fn new(out: &'a Path, stop: &'a AtomicBool) -> Self {
        SweepOptions {
            out,
            resume: false,
            force: false,
            shard: None,
            stop,
        }
    }
}

/// How a sweep run went.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepReport {
    /// Every job's record, in job order.
    pub records: Vec<JobRecord>,
    /// Jobs skipped because `resume` found them committed.
    pub skipped: usize,
    /// The sweep's results folder.
    pub root: PathBuf,
}

impl SweepReport {
    /// Jobs that failed.
    pub fn failed(&self) -> usize {
        self.records.iter().filter(|r| !r.done()).count()
    }
}

/// summary.csv and the plots across sizes, from the job records (in job order).
pub(super) fn write_summary(
    root: &Path,
    name: &str,
    records: &[JobRecord],
    provenance: &Provenance,
) -> Result<(), Error> {
    let mut files = vec![ResultFile::new(
        "summary.csv",
        summary_csv(records, provenance),
    )];
    files.extend(size_plots(name, records, provenance)?);
    crate::store::write_files(root, &files)
}

fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// The command that reproduces a sweep, for its result files.
pub(super) fn sweep_provenance(sweep_file: &str, sha256: String) -> Provenance {
    let name = Path::new(sweep_file)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    Provenance {
        command: format!("exosynth sweep {name}"),
        problem_sha256: sha256,
    }
}

/// Runs every job of a sweep into `<out>/<name>/`, committing each job on its own.
///
/// With `resume`, jobs whose folder is already committed are kept as they are; a folder made
/// by a different sweep file (another sha256) is refused unless `force`. Without `resume`, the
/// folder is started afresh. `progress(done, total, record, skipped)` is called after each job.
pub fn run_sweep(
    sweep: &Sweep,
    sweep_file: &Path,
    options: SweepOptions,
    mut progress: impl FnMut(usize, usize, &JobRecord, bool),
) -> Result<SweepReport, Error> {
    let SweepOptions {
        out,
        resume,
        force,
        shard,
        stop,
    } = options;
    let started = unix_now();
    let root = out.join(&sweep.name);
    let sweep_sha = sha256_hex(&crate::store::read(sweep_file)?);
    let manifest_path = root.join("manifest.json");
    // One run per folder: a second one is refused before it touches anything.
    let _lock = crate::store::lock_folder(&root)?;
    if resume {
        if manifest_path.is_file() {
            let old: SweepManifest = read_json(&manifest_path)?;
            if old.sweep_sha256 != sweep_sha && !force {
                return Err(ProblemError::new(
                    &root,
                    None,
                    None,
                    format!(
                        "was made by a different sweep file (sha256 {}, this one is {sweep_sha}); resume into it with --force, or run without --resume to start afresh",
                        old.sweep_sha256
                    ),
                )
                .into());
            }
        }
    } else if root.exists() {
        fs::remove_dir_all(&root).map_err(|source| Error::Write {
            path: root.clone(),
            source,
        })?;
    }
    fs::create_dir_all(&root).map_err(|source| Error::Write {
        path: root.clone(),
        source,
    })?;
    // A killed run may have left temporary folders and files behind; they were never
    // committed, so they go.
    remove_leftovers(&root);
    // A manifest first, so that a killed run can be resumed against the right sweep.
    let inputs = sweep
        .inputs
        .iter()
        .map(|p| {
            Ok(InputFile {
                file: p.display().to_string(),
                sha256: sha256_hex(&crate::store::read(p)?),
                designs: None,
            })
        })
        .collect::<Result<Vec<_>, Error>>()?;
    let manifest = |finished: Option<u64>, records: &[JobRecord], skipped: usize| SweepManifest {
        tool: Tool::this(),
        git_commit: option_env!("EXOSYNTH_GIT_COMMIT")
            .unwrap_or("unknown")
            .into(),
        sweep: sweep.name.clone(),
        sweep_file: sweep_file.display().to_string(),
        sweep_sha256: sweep_sha.clone(),
        inputs: inputs.clone(),
        seeds: sweep.seeds.clone(),
        variants: sweep
            .variants
            .iter()
            .map(|v| VariantRecord {
                name: v.name.clone(),
                problem: v.problem_file.display().to_string(),
                constraints: v.problem.constraints(),
                budget: v.problem.budget,
            })
            .collect(),
        threads: rayon::current_num_threads(),
        started_unix_s: started,
        finished_unix_s: finished,
        jobs: sweep.jobs().len(),
        shard: shard.map(|(i, n)| format!("{i}/{n}")),
        stopped_early: stop.load(Ordering::Relaxed),
        jobs_done: records.iter().filter(|r| r.done()).count(),
        jobs_failed: records.iter().filter(|r| !r.done()).count(),
        jobs_skipped_on_resume: skipped,
    };
    write_atomic(&manifest_path, to_json(&manifest(None, &[], 0)).as_bytes())?;
    // A shard i of n runs the jobs whose index is i-1 modulo n: a fixed slice of the job order.
    let jobs: Vec<Job> = sweep
        .jobs()
        .into_iter()
        .filter(|j| shard.is_none_or(|(i, n)| j.index % n == i - 1))
        .collect();
    // No per-job state is held while the sweep runs: a committed job lives on disk only, and
    // the summary reads the records back at the end.
    let mut skipped = 0;
    let mut ran = Vec::new();
    for (i, job) in jobs.iter().enumerate() {
        // Ctrl-C: the running job finished; stop before the next.
        if stop.load(Ordering::Relaxed) {
            break;
        }
        ran.push(job.index);
        if resume && let Some(r) = committed(&root, sweep, job) {
            skipped += 1;
            progress(i + 1, jobs.len(), &r, true);
            continue;
        }
        let (record, files) = run_job(sweep, job)?;
        commit_dir(&root.join(sweep.job_dir(job)), &files)?;
        progress(i + 1, jobs.len(), &record, false);
    }
    let records: Vec<JobRecord> = jobs
        .iter()
        .filter(|j| ran.contains(&j.index))
        .filter_map(|j| committed(&root, sweep, j))
        .collect();
    let provenance = sweep_provenance(&sweep_file.display().to_string(), sweep_sha.clone());
    write_summary(&root, &sweep.name, &records, &provenance)?;
    write_atomic(
        &manifest_path,
        to_json(&manifest(Some(unix_now()), &records, skipped)).as_bytes(),
    )?;
    Ok(SweepReport {
        records,
        skipped,
        root,
    })
}

/// Runs one job and renders its files (designs, design files, plots, job.json). A job whose
/// problem fails for this patient is a failed record, not an error.
pub fn run_job(sweep: &Sweep, job: &Job) -> Result<(JobRecord, Vec<ResultFile>), Error> {
    let mut problem = sweep.job_problem(job);
    let variant = &sweep.variants[job.variant];
    let sizes = problem.patient_mut().and_then(|p| p.patient().ok());
    let mut record = JobRecord {
        index: job.index,
        dir: sweep.job_dir(job).to_string_lossy().into_owned(),
        patient: job.patient.id.clone(),
        height_mm: job.patient.height_mm,
        thigh_mm: sizes.map(|s| s.thigh_mm),
        shank_mm: sizes.map(|s| s.shank_mm),
        variant: variant.name.clone(),
        seed: job.seed,
        status: JobStatus::Done,
        reason: None,
        evaluations: 0,
        best: None,
    };
    let problem_text = crate::store::read(&variant.problem_file)?;
    let provenance = Provenance::new(
        format!("exosynth sweep {} (job {})", sweep.name, record.dir),
        &problem_text,
    );
    // The job's search and its files; its best design as (record, feasible, shortfall).
    type Ran = (u64, Option<(BestDesign, f64)>, Vec<ResultFile>);
    let ran: Result<Ran, Error> = {
        let p = &problem;
        {
            let target = match &p.goal {
                crate::problem::Goal::Leg { patient, .. } => patient.target().map_err(Error::from),
                crate::problem::Goal::Points { .. } => {
                    Err(Error::Solver(format!("{} is not a leg problem", p.name)))
                }
            };
            target.and_then(|target| {
                let started = std::time::Instant::now();
                let outcome = optimise(p, Some(&target), &Default::default())?;
                let best = outcome
                    .designs
                    .first()
                    .and_then(|b| BestDesign::of(b).map(|r| (r, b.violation)));
                let mut files = report::optimise_files(
                    p,
                    &outcome,
                    Some(&target),
                    &provenance,
                    started.elapsed().as_secs_f64(),
                )?;
                // a job's files carry no times: the sweep's manifest has them
                files.retain(|f| f.name != "manifest.json");
                Ok((outcome.evaluations, best, files))
            })
        }
    };
    let mut files = Vec::new();
    match ran {
        // Bad input for this patient (a size the modules cannot hold): the job fails, the
        // sweep goes on. A solver fault stops the sweep.
        Err(Error::Input(e)) => {
            record.status = JobStatus::Failed;
            record.reason = Some(e.to_string());
        }
        Err(e) => return Err(e),
        Ok((evaluations, best, job_files)) => {
            record.evaluations = evaluations;
            match best {
                Some((best, violation)) => {
                    if violation > 0.0 {
                        record.reason = Some(format!(
                            "the best design misses the constraints by {violation:.4}"
                        ));
                    }
                    record.best = Some(best);
                }
                None => {
                    record.status = JobStatus::Failed;
                    record.reason = Some("no design could be evaluated".into());
                }
            }
            files = job_files;
        }
    }
    files.push(ResultFile::new("job.json", to_json(&record)));
    Ok((record, files))
}

/// The record of a committed job, if its folder is in place.
fn committed(root: &Path, sweep: &Sweep, job: &Job) -> Option<JobRecord> {
    read_json(&root.join(sweep.job_dir(job)).join("job.json")).ok()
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
        let metric = |k: &str| r.best.as_ref().and_then(|b| b.value(k));
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.patient,
            num(r.height_mm),
            num(r.thigh_mm),
            num(r.shank_mm),
            r.variant,
            r.seed,
            if r.done() { "done" } else { "failed" },
            cols.iter()
                .map(|c| num(metric(c)))
                .collect::<Vec<_>>()
                .join(","),
            r.best
                .as_ref()
                .map(|b| b.feasible().to_string())
                .unwrap_or_default(),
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
            .filter(|r| r.variant == variant && r.done())
            .filter_map(|r| Some((r.height_mm?, r.best.as_ref()?.value(key)?)))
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
