//! Patient-size sweeps: one synthesis problem crossed with many patients, variants and seeds,
//! each job committed on its own so that an interrupted sweep loses nothing and resumes.
//!
//! A sweep file:
//!
//! ```toml
//! name = "default-sweep"
//! problem = "leg-synthesis.toml"       # relative to the sweep file
//! seeds = [1]
//! evaluations = 300000                 # per job; overrides the problem's budget
//!
//! [patients]
//! heights_mm = { from = 1500.0, to = 1900.0, step = 50.0 }
//! # or: csv = "patients.csv"   (id,height_mm  or  id,thigh_mm,shank_mm; optional gait_file)
//!
//! [[variants]]
//! name = "paper-topology"
//! # problem = "other.toml", min_transmission_deg = 35.0, rom_tolerance_deg = 3.0
//! ```

use crate::problem::{
    GaitSource, ProblemError, SynthesisProblem, line_of, parse_synthesis_problem, read_text,
    toml_error,
};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// One patient of a sweep.
///
/// ```
/// use exosynth::sweep::SweepPatient;
/// let p = SweepPatient { id: "h1500".into(), height_mm: Some(1500.0), thigh_mm: None, shank_mm: None, gait: None };
/// assert_eq!(p.id, "h1500");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPatient {
    /// The patient's id (a folder name).
    pub id: String,
    /// Height, mm.
    pub height_mm: Option<f64>,
    /// Measured thigh, mm.
    pub thigh_mm: Option<f64>,
    /// Measured shank, mm.
    pub shank_mm: Option<f64>,
    /// The patient's own gait table.
    pub gait: Option<PathBuf>,
}

/// One variant: a problem, possibly with constraints changed.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// The variant's name (a folder name).
    pub name: String,
    /// Its synthesis problem as parsed (patient to be replaced per job).
    pub problem: SynthesisProblem,
    /// The problem file, for the manifest.
    pub problem_file: PathBuf,
}

/// A validated sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The sweep's name; results go to results/<name>/.
    pub name: String,
    /// The patients, in order.
    pub patients: Vec<SweepPatient>,
    /// The variants, in order.
    pub variants: Vec<Variant>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Every input file (sweep, problems, patient list, gait tables), for hashing.
    pub inputs: Vec<PathBuf>,
}

/// One job: a patient, a variant and a seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Index in the sweep's job order.
    pub index: usize,
    /// The patient.
    pub patient: SweepPatient,
    /// Index of the variant.
    pub variant: usize,
    /// The seed.
    pub seed: u64,
}

impl Sweep {
    /// Every job, patients outermost, then variants, then seeds: a fixed order, whatever
    /// finishes first.
    ///
    /// ```
    /// let f = std::path::Path::new("problems/default-sweep.toml");
    /// let s = exosynth::sweep::parse_sweep(f, &std::fs::read_to_string(f).unwrap()).unwrap();
    /// assert_eq!(s.jobs().len(), 9 * 1 * 1);
    /// assert_eq!(s.jobs()[8].patient.id, "h1900");
    /// ```
    pub fn jobs(&self) -> Vec<Job> {
        let mut out = Vec::new();
        for p in &self.patients {
            for v in 0..self.variants.len() {
                for &seed in &self.seeds {
                    out.push(Job {
                        index: out.len(),
                        patient: p.clone(),
                        variant: v,
                        seed,
                    });
                }
            }
        }
        out
    }

    /// The folder of a job, relative to the sweep's results folder.
    pub fn job_dir(&self, job: &Job) -> PathBuf {
        let v = &self.variants[job.variant].name;
        let leaf = if self.seeds.len() > 1 {
            format!("{v}-seed{}", job.seed)
        } else {
            v.clone()
        };
        PathBuf::from(&job.patient.id).join(leaf)
    }

    /// The problem of a job: the variant's, for this patient and seed.
    pub fn job_problem(&self, job: &Job) -> SynthesisProblem {
        let mut p = self.variants[job.variant].problem.clone();
        p.patient.height_mm = job.patient.height_mm;
        p.patient.thigh_mm = job.patient.thigh_mm;
        p.patient.shank_mm = job.patient.shank_mm;
        if let Some(g) = &job.patient.gait {
            p.patient.gait = GaitSource::File(g.clone());
        }
        p.budget.seed = job.seed;
        p.name = format!("{}-{}", job.patient.id, self.variants[job.variant].name);
        p
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: Option<Spanned<String>>,
    description: Option<String>,
    problem: Spanned<String>,
    seeds: Option<Spanned<Vec<i64>>>,
    evaluations: Option<Spanned<i64>>,
    patients: RawPatients,
    variants: Option<Vec<RawVariant>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPatients {
    heights_mm: Option<Spanned<RawGrid>>,
    csv: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    from: f64,
    to: f64,
    step: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariant {
    name: Spanned<String>,
    problem: Option<Spanned<String>>,
    min_transmission_deg: Option<f64>,
    rom_tolerance_deg: Option<f64>,
}

fn valid_name(s: &str) -> bool {
    crate::problem::valid_folder_name(s)
}

/// Reads a patient list: `id,height_mm` or `id,thigh_mm,shank_mm`, optionally `gait_file`
/// (relative to the list). Refuses a malformed row, a duplicate id, an impossible size or a
/// missing gait file, naming the row.
fn read_patients(file: &Path) -> Result<Vec<SweepPatient>, ProblemError> {
    let text = read_text(file)?;
    let (mut reader, headers) = crate::gait::csv_with_headers(file, &text, false)?;
    let col = |n: &str| headers.iter().position(|h| h == n);
    let id =
        col("id").ok_or_else(|| ProblemError::new(file, Some(1), Some("id"), "no id column"))?;
    let (h, t, s, g) = (
        col("height_mm"),
        col("thigh_mm"),
        col("shank_mm"),
        col("gait_file"),
    );
    if h.is_none() && (t.is_none() || s.is_none()) {
        return Err(ProblemError::new(
            file,
            Some(1),
            Some("height_mm"),
            "a patient list needs height_mm, or thigh_mm and shank_mm",
        ));
    }
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            ProblemError::new(
                file,
                e.position().map(|p| p.line() as usize),
                None,
                format!("malformed row: {e}"),
            )
        })?;
        let line = record.position().map(|p| p.line() as usize);
        let cell = |c: Option<usize>| c.and_then(|c| record.get(c)).filter(|v| !v.is_empty());
        let number = |c: Option<usize>, key: &str| -> Result<Option<f64>, ProblemError> {
            match cell(c) {
                None => Ok(None),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| {
                        ProblemError::new(file, line, Some(key), format!("not a number: {v:?}"))
                    }),
            }
        };
        let pid = cell(Some(id)).unwrap_or("").to_string();
        if !valid_name(&pid) {
            return Err(ProblemError::new(
                file,
                line,
                Some("id"),
                format!("an id is letters, digits, '-', '_' and '.', got {pid:?}"),
            ));
        }
        if !seen.insert(pid.clone()) {
            return Err(ProblemError::new(
                file,
                line,
                Some("id"),
                format!("duplicate id {pid:?}"),
            ));
        }
        let patient = SweepPatient {
            id: pid,
            height_mm: number(h, "height_mm")?,
            thigh_mm: number(t, "thigh_mm")?,
            shank_mm: number(s, "shank_mm")?,
            gait: cell(g).map(|v| file.parent().unwrap_or(Path::new("")).join(v)),
        };
        crate::gait::Patient::new(file, patient.height_mm, patient.thigh_mm, patient.shank_mm)
            .map_err(|e| ProblemError { line, ..e })?;
        if let Some(g) = &patient.gait
            && !g.is_file()
        {
            return Err(ProblemError::new(
                file,
                line,
                Some("gait_file"),
                format!("no such gait file: {}", g.display()),
            ));
        }
        out.push(patient);
    }
    if out.is_empty() {
        return Err(ProblemError::new(
            file,
            None,
            None,
            "the patient list is empty",
        ));
    }
    Ok(out)
}

/// The patients of a `[patients]` section: a height grid or a patient list (its gait tables
/// added to `inputs`), every size checked.
pub(crate) fn patients_of(
    file: &Path,
    text: &str,
    raw: &RawPatients,
    dir: &Path,
    inputs: &mut Vec<PathBuf>,
) -> Result<Vec<SweepPatient>, ProblemError> {
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let patients = match (&raw.heights_mm, &raw.csv) {
        (Some(g), None) => {
            let grid = g.get_ref();
            if !(grid.step > 0.0
                && grid.from <= grid.to
                && grid.from.is_finite()
                && grid.to.is_finite())
            {
                return Err(ProblemError::new(
                    file,
                    at(g.span()),
                    Some("patients.heights_mm"),
                    "needs from <= to and step > 0",
                ));
            }
            let n = ((grid.to - grid.from) / grid.step + 1e-9).floor() as usize + 1;
            let mut out = Vec::with_capacity(n);
            for i in 0..n {
                let h = grid.from + i as f64 * grid.step;
                crate::gait::Patient::new(file, Some(h), None, None).map_err(|e| ProblemError {
                    line: at(g.span()),
                    key: Some("patients.heights_mm".into()),
                    ..e
                })?;
                out.push(SweepPatient {
                    id: format!("h{}", h.round() as i64),
                    height_mm: Some(h),
                    thigh_mm: None,
                    shank_mm: None,
                    gait: None,
                });
            }
            out
        }
        (None, Some(c)) => {
            let path = dir.join(c.get_ref());
            inputs.push(path.clone());
            let list = read_patients(&path)?;
            inputs.extend(list.iter().filter_map(|p| p.gait.clone()));
            list
        }
        _ => {
            return Err(ProblemError::new(
                file,
                None,
                Some("patients"),
                "give heights_mm or csv, one of them",
            ));
        }
    };
    Ok(patients)
}

/// Parses and validates a sweep file and everything it names, before any job runs.
pub fn parse_sweep(file: &Path, text: &str) -> Result<Sweep, ProblemError> {
    let raw: RawSweep = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let _ = raw.description;
    let dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let mut inputs = vec![file.to_path_buf()];
    let load = |rel: &Spanned<String>,
                inputs: &mut Vec<PathBuf>|
     -> Result<(SynthesisProblem, PathBuf), ProblemError> {
        let path = dir.join(rel.get_ref());
        let t = read_text(&path).map_err(|e| ProblemError {
            line: at(rel.span()),
            ..e
        })?;
        inputs.push(path.clone());
        let problem = parse_synthesis_problem(&path, &t)?;
        // The seed designs are an input too: a changed file changes the results.
        if let Some(s) = &problem.seed_designs
            && !inputs.contains(&s.file)
        {
            inputs.push(s.file.clone());
        }
        Ok((problem, path))
    };
    let (base, base_file) = load(&raw.problem, &mut inputs)?;
    let evaluations = match &raw.evaluations {
        None => None,
        Some(e) if *e.get_ref() > 0 => Some(*e.get_ref() as u64),
        Some(e) => {
            return Err(ProblemError::new(
                file,
                at(e.span()),
                Some("evaluations"),
                "must be a whole number > 0",
            ));
        }
    };
    let mut variants = Vec::new();
    let raw_variants = raw.variants.unwrap_or_default();
    if raw_variants.is_empty() {
        variants.push(Variant {
            name: "base".into(),
            problem: base.clone(),
            problem_file: base_file.clone(),
        });
    }
    let mut names = BTreeSet::new();
    for v in &raw_variants {
        let name = v.name.get_ref().clone();
        if !valid_name(&name) || !names.insert(name.clone()) {
            return Err(ProblemError::new(
                file,
                at(v.name.span()),
                Some("variants.name"),
                format!("a variant needs a unique folder name, got {name:?}"),
            ));
        }
        let (mut problem, problem_file) = match &v.problem {
            Some(p) => load(p, &mut inputs)?,
            None => (base.clone(), base_file.clone()),
        };
        if let Some(t) = v.min_transmission_deg {
            problem.constraints.min_transmission_deg = t;
        }
        if let Some(t) = v.rom_tolerance_deg {
            problem.constraints.rom_tolerance_deg = t;
        }
        variants.push(Variant {
            name,
            problem,
            problem_file,
        });
    }
    for v in &mut variants {
        if let Some(e) = evaluations {
            v.problem.budget.evaluations = e;
        }
    }
    let patients = patients_of(file, text, &raw.patients, &dir, &mut inputs)?;
    // every variant's modules must hold every patient
    for p in &patients {
        for v in &variants {
            let sizes = crate::gait::Patient::new(file, p.height_mm, p.thigh_mm, p.shank_mm)?;
            let (f, t) = (v.problem.femur_range_mm, v.problem.tibia_range_mm);
            if !(f.0..=f.1).contains(&sizes.thigh_mm) || !(t.0..=t.1).contains(&sizes.shank_mm) {
                return Err(ProblemError::new(
                    &v.problem_file,
                    None,
                    Some("modules"),
                    format!(
                        "patient {} (thigh {:.1}, shank {:.1} mm) does not fit the module ranges {f:?} and {t:?} of variant {}",
                        p.id, sizes.thigh_mm, sizes.shank_mm, v.name
                    ),
                ));
            }
        }
    }
    let seeds = match &raw.seeds {
        None => vec![1],
        Some(s) if !s.get_ref().is_empty() && s.get_ref().iter().all(|x| *x >= 0) => {
            s.get_ref().iter().map(|x| *x as u64).collect()
        }
        Some(s) => {
            return Err(ProblemError::new(
                file,
                at(s.span()),
                Some("seeds"),
                "a list of whole numbers >= 0",
            ));
        }
    };
    let name = crate::problem::folder_name(file, text, raw.name, "sweep")?;
    Ok(Sweep {
        name,
        patients,
        variants,
        seeds,
        inputs,
    })
}

pub mod family;
pub mod frames;
mod run;

pub use run::{JobRecord, commit_dir, committed, run_job, summary_csv};

use crate::Error;
use crate::report::{Provenance, ResultFile, sha256_hex, write_atomic};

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
        self.records.iter().filter(|r| r.status != "done").count()
    }
}

/// summary.csv and the plots across sizes, from the job records (in job order).
fn write_summary(
    root: &Path,
    name: &str,
    records: &[JobRecord],
    provenance: &Provenance,
) -> Result<(), Error> {
    let mut files = vec![ResultFile::new(
        "summary.csv",
        summary_csv(records, provenance),
    )];
    files.extend(run::size_plots(name, records, provenance)?);
    for f in &files {
        write_atomic(&root.join(&f.name), &f.bytes)?;
    }
    Ok(())
}

/// Removes the temporary files and folders (`.<name>.tmp-<pid>`) of an interrupted run.
fn remove_leftovers(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp-") {
            let _ = if path.is_dir() {
                std::fs::remove_dir_all(&path)
            } else {
                std::fs::remove_file(&path)
            };
        } else if path.is_dir() {
            remove_leftovers(&path);
        }
    }
}

fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// Runs every job of a sweep into `out/<name>/`, committing each job on its own.
///
/// With `resume`, jobs whose folder is already committed are kept as they are; a folder made
/// by a different sweep file (another sha256) is refused unless `force`. Without `resume`, the
/// folder is started afresh. `progress(done, total, record, skipped)` is called after each job.
#[allow(clippy::too_many_arguments)]
pub fn run_sweep(
    sweep: &Sweep,
    sweep_file: &Path,
    out: &Path,
    resume: bool,
    force: bool,
    shard: Option<(usize, usize)>,
    stop: &std::sync::atomic::AtomicBool,
    mut progress: impl FnMut(usize, usize, &JobRecord, bool),
) -> Result<SweepReport, Error> {
    let started = unix_now();
    let root = run::sweep_root(out, sweep);
    let sweep_sha = sha256_hex(&std::fs::read(sweep_file).unwrap_or_default());
    let manifest_path = root.join("manifest.json");
    if resume {
        if let Ok(text) = std::fs::read_to_string(&manifest_path) {
            let old: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
            let old_sha = old["sweep_sha256"].as_str().unwrap_or("");
            if old_sha != sweep_sha && !force {
                return Err(ProblemError::new(
                    &root,
                    None,
                    None,
                    format!(
                        "was made by a different sweep file (sha256 {old_sha}, this one is {sweep_sha}); resume into it with --force, or run without --resume to start afresh"
                    ),
                )
                .into());
            }
        }
    } else if root.exists() {
        std::fs::remove_dir_all(&root).map_err(|source| Error::Write {
            path: root.clone(),
            source,
        })?;
    }
    std::fs::create_dir_all(&root).map_err(|source| Error::Write {
        path: root.clone(),
        source,
    })?;
    // A killed run may have left temporary folders and files behind; they were never
    // committed, so they go.
    remove_leftovers(&root);
    // A manifest first, so that a killed run can be resumed against the right sweep.
    let inputs: Vec<serde_json::Value> = sweep
        .inputs
        .iter()
        .map(|p| {
            serde_json::json!({
                "file": p.display().to_string(),
                "sha256": sha256_hex(&std::fs::read(p).unwrap_or_default()),
            })
        })
        .collect();
    let manifest = |finished: Option<u64>, records: &[JobRecord], skipped: usize| {
        serde_json::json!({
            "tool": "exosynth",
            "version": env!("CARGO_PKG_VERSION"),
            "git_commit": option_env!("EXOSYNTH_GIT_COMMIT").unwrap_or("unknown"),
            "sweep": sweep.name,
            "sweep_file": sweep_file.display().to_string(),
            "sweep_sha256": sweep_sha,
            "inputs": inputs,
            "seeds": sweep.seeds,
            "variants": sweep.variants.iter().map(|v| serde_json::json!({
                "name": v.name,
                "problem": v.problem_file.display().to_string(),
                "constraints": v.problem.constraints,
                "budget": v.problem.budget,
            })).collect::<Vec<_>>(),
            "threads": rayon::current_num_threads(),
            "started_unix_s": started,
            "finished_unix_s": finished,
            "jobs": sweep.jobs().len(),
            "shard": shard.map(|(i, n)| format!("{i}/{n}")),
            "stopped_early": stop.load(std::sync::atomic::Ordering::Relaxed),
            "jobs_done": records.iter().filter(|r| r.status == "done").count(),
            "jobs_failed": records.iter().filter(|r| r.status != "done").count(),
            "jobs_skipped_on_resume": skipped,
        })
    };
    write_atomic(
        &manifest_path,
        serde_json::to_string_pretty(&manifest(None, &[], 0))
            .unwrap_or_default()
            .as_bytes(),
    )?;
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
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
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
    let sweep_text = std::fs::read(sweep_file).unwrap_or_default();
    let provenance = Provenance::new(
        format!(
            "exosynth sweep {}",
            sweep_file
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        &sweep_text,
    );
    write_summary(&root, &sweep.name, &records, &provenance)?;
    write_atomic(
        &manifest_path,
        serde_json::to_string_pretty(&manifest(Some(unix_now()), &records, skipped))
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(SweepReport {
        records,
        skipped,
        root,
    })
}

/// Every committed job folder below a sweep folder, with its record.
fn committed_jobs(root: &Path) -> Vec<(PathBuf, JobRecord)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() && !e.file_name().to_string_lossy().starts_with('.') {
                stack.push(p);
            } else if e.file_name() == "job.json"
                && let Some(r) = std::fs::read_to_string(&p)
                    .ok()
                    .and_then(|t| serde_json::from_str::<JobRecord>(&t).ok())
            {
                out.push((d.clone(), r));
            }
        }
    }
    out
}

/// Combines the folders of a sweep's shards into `out`, the folder one run would have written:
/// the same job folders, summary and plots byte for byte; the manifest lists every shard's run.
/// Refuses folders of different sweeps, and a job that two shards wrote differently.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepReport, Error> {
    let mut name = None;
    let mut sha = None;
    let mut sweep_file = String::new();
    let mut runs = Vec::new();
    let mut records: Vec<JobRecord> = Vec::new();
    let mut sources: Vec<(PathBuf, JobRecord)> = Vec::new();
    for d in dirs {
        let text = std::fs::read_to_string(d.join("manifest.json")).map_err(|e| {
            ProblemError::new(
                d,
                None,
                None,
                format!("not a sweep folder (no manifest.json: {e})"),
            )
        })?;
        let m: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            ProblemError::new(
                d.join("manifest.json"),
                None,
                None,
                format!("malformed: {e}"),
            )
        })?;
        let (n, s) = (
            m["sweep"].as_str().unwrap_or("").to_string(),
            m["sweep_sha256"].as_str().unwrap_or("").to_string(),
        );
        if name.get_or_insert(n.clone()) != &n || sha.get_or_insert(s.clone()) != &s {
            return Err(ProblemError::new(d, None, None, "belongs to a different sweep (its name or sweep sha256 differs from the first folder's)").into());
        }
        sweep_file = m["sweep_file"].as_str().unwrap_or("").to_string();
        runs.push(m);
        for (dir, r) in committed_jobs(d) {
            if let Some(prev) = sources.iter().find(|(_, p)| p.dir == r.dir) {
                let same = std::fs::read(dir.join("job.json")).ok()
                    == std::fs::read(prev.0.join("job.json")).ok();
                if !same {
                    return Err(ProblemError::new(
                        &dir,
                        None,
                        None,
                        format!(
                            "job {} differs from the same job in {}",
                            r.dir,
                            prev.0.display()
                        ),
                    )
                    .into());
                }
                continue;
            }
            sources.push((dir, r));
        }
    }
    let name = name.unwrap_or_default();
    std::fs::create_dir_all(out).map_err(|source| Error::Write {
        path: out.to_path_buf(),
        source,
    })?;
    remove_leftovers(out);
    for (dir, r) in &sources {
        let mut files = Vec::new();
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .map_err(|source| Error::Write {
                path: dir.clone(),
                source,
            })?
            .flatten()
            .collect();
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            if e.path().is_file() {
                let bytes = std::fs::read(e.path()).map_err(|source| Error::Write {
                    path: e.path(),
                    source,
                })?;
                files.push(ResultFile::new(
                    e.file_name().to_string_lossy().into_owned(),
                    bytes,
                ));
            }
        }
        commit_dir(&out.join(&r.dir), &files)?;
        records.push(r.clone());
    }
    records.sort_by_key(|r| r.index);
    let file_name = Path::new(&sweep_file)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let provenance = Provenance {
        command: format!("exosynth sweep {file_name}"),
        problem_sha256: sha.unwrap_or_default(),
    };
    write_summary(out, &name, &records, &provenance)?;
    let manifest = serde_json::json!({
        "tool": "exosynth",
        "version": env!("CARGO_PKG_VERSION"),
        "sweep": name,
        "sweep_sha256": provenance.problem_sha256,
        "merged_from": dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(),
        "runs": runs,
        "jobs_done": records.iter().filter(|r| r.status == "done").count(),
        "jobs_failed": records.iter().filter(|r| r.status != "done").count(),
    });
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(SweepReport {
        records,
        skipped: 0,
        root: out.to_path_buf(),
    })
}

/// One problem `verify` found.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The file concerned.
    pub file: PathBuf,
    /// What is wrong.
    pub what: String,
}

/// Re-evaluates every design below `dir` from its own files: each row of every designs.csv
/// against its design-<rank>.toml (parameters, and every metric recomputed, to 1e-9), and each
/// row of a family's settings.csv against its design-<patient>.toml (the columns the table has,
/// and every dimension that is not set per patient equal to device.toml's); reports a design
/// file the table lacks, or a row whose file is missing. Returns the number of designs checked
/// and the findings.
pub fn verify(dir: &Path) -> Result<(usize, Vec<Finding>), Error> {
    let mut tables = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            } else if e.file_name() == "designs.csv" || e.file_name() == "settings.csv" {
                tables.push(e.path());
            }
        }
    }
    tables.sort();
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
    use crate::report::METRIC_COLUMNS;
    let t = csv_path.parent().unwrap_or(Path::new("")).to_path_buf();
    let table = csv_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let family = table == "settings.csv";
    let text = read_text(csv_path)?;
    let (mut reader, headers) = crate::gait::csv_with_headers(csv_path, &text, false)?;
    let col = |n: &str| headers.iter().position(|h| h == &n.to_ascii_lowercase());
    // The family's device: its shared dimensions, less those set per patient.
    let device: Option<toml::Value> = family
        .then(|| std::fs::read_to_string(t.join("device.toml")).ok())
        .flatten()
        .and_then(|d| toml::from_str(&d).ok());
    let shared = |k: &str| -> Option<f64> {
        let d = device.as_ref()?;
        let adjusted = d.get("adjustment").is_some_and(|a| {
            a.get(format!("{k}_mm")).is_some() || (k.starts_with("D.") && a.get("D_slot").is_some())
        });
        if adjusted || k == "AF" || k == "FM" {
            return None;
        }
        d.get(k)?.as_float()
    };
    let mut checked = 0;
    let mut findings = Vec::new();
    let mut listed = BTreeSet::new();
    for rec in reader.records().flatten() {
        let key = rec.get(0).unwrap_or("").to_string();
        listed.insert(format!("design-{key}.toml"));
        let file = t.join(format!("design-{key}.toml"));
        let Ok(design_text) = std::fs::read_to_string(&file) else {
            findings.push(Finding {
                file,
                what: format!("missing: {table} lists {key}"),
            });
            continue;
        };
        checked += 1;
        let problem = match crate::problem::parse_leg_problem(&file, &design_text) {
            Ok(p) => p,
            Err(e) => {
                findings.push(Finding {
                    file,
                    what: format!("not a valid design file: {e}"),
                });
                continue;
            }
        };
        let Some(spec) = &problem.patient else {
            findings.push(Finding {
                file,
                what: "has no [patient] to evaluate against".into(),
            });
            continue;
        };
        let metrics = spec.target().map_err(|e| e.to_string()).and_then(|target| {
            crate::fit::evaluate(&problem.design, &target).map_err(|e| e.to_string())
        });
        let metrics = match metrics {
            Ok(f) => f.metrics,
            Err(e) => {
                findings.push(Finding {
                    file,
                    what: format!("cannot be evaluated: {e}"),
                });
                continue;
            }
        };
        let json = serde_json::to_value(metrics).unwrap_or_default();
        let stored = |k: &str| {
            col(k)
                .and_then(|c| rec.get(c))
                .and_then(|v| v.parse::<f64>().ok())
        };
        // A ranked table has every column; a settings table only those set per patient.
        let mut compare = |k: &str, fresh: f64, what: &str| match stored(k) {
            Some(s) if (s - fresh).abs() <= 1e-9 => {}
            None if family && col(k).is_none() => {}
            s => findings.push(Finding {
                file: file.clone(),
                what: format!("{k}: {what} {fresh}, {table} says {s:?}"),
            }),
        };
        for (k, v) in problem.design.named_parameters() {
            compare(k, v, "the design file has");
        }
        for k in METRIC_COLUMNS {
            compare(k, json[k].as_f64().unwrap_or(f64::NAN), "recomputed");
        }
        for (k, v) in problem.design.named_parameters() {
            if let Some(d) = shared(k)
                && (d - v).abs() > 1e-9
            {
                findings.push(Finding {
                    file: file.clone(),
                    what: format!("{k} is {v} in the design file, {d} in device.toml"),
                });
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(&t) {
        let mut extra: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("design-") && n.ends_with(".toml") && !listed.contains(n))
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
