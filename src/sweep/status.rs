//! What a sweep folder holds so far: its runs (the folder's own, or each array task's under
//! `shards/`), and which jobs are done, failed or missing. `sweep status` prints it; `merge`
//! refuses a set of folders that misses a job, naming the shards and jobs.

use crate::Error;
use crate::report::records::{JobRecord, SweepManifest, read_json};
use std::path::{Path, PathBuf};

/// One run's folder: its shard, whether it finished, and its committed jobs.
///
/// ```
/// let r = exosynth::sweep::RunStatus { dir: "s/1/x".into(), shard: Some((1, 3)), finished: false, done: 2, failed: 0 };
/// assert!(!r.finished);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RunStatus {
    /// The run's sweep folder.
    pub dir: PathBuf,
    /// Its shard (i of n), if it ran one.
    pub shard: Option<(usize, usize)>,
    /// Whether its manifest says it finished (a killed or running task has not).
    pub finished: bool,
    /// Jobs committed and done.
    pub done: usize,
    /// Jobs committed and failed.
    pub failed: usize,
}

/// A job no run has committed.
///
/// ```
/// let m = exosynth::sweep::MissingJob { index: 4, shard: Some(2), dir: Some("h1700/base".into()) };
/// assert_eq!(m.to_string(), "h1700/base (job 5, shard 2)");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MissingJob {
    /// Its index in the sweep's job order.
    pub index: usize,
    /// The shard that runs it (1-based), where the runs were shards.
    pub shard: Option<usize>,
    /// Its folder, where the sweep file the manifests name could be read.
    pub dir: Option<String>,
}

impl std::fmt::Display for MissingJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let dir = self.dir.as_deref().unwrap_or("?");
        match self.shard {
            Some(s) => write!(f, "{dir} (job {}, shard {s})", self.index + 1),
            None => write!(f, "{dir} (job {})", self.index + 1),
        }
    }
}

/// What a set of runs of one sweep holds.
///
/// ```no_run
/// let s = exosynth::sweep::sweep_status(std::path::Path::new("results/big-sweep")).unwrap();
/// println!("{} of {} jobs missing", s.missing.len(), s.jobs);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SweepStatus {
    /// The sweep's name.
    pub name: String,
    /// Its jobs in all.
    pub jobs: usize,
    /// Its shard count, where the runs were shards.
    pub shards: Option<usize>,
    /// Each run, in folder order.
    pub runs: Vec<RunStatus>,
    /// Shards (1-based) no folder holds.
    pub missing_shards: Vec<usize>,
    /// Jobs committed by some run, done or failed, in job order.
    pub committed: Vec<JobRecord>,
    /// Jobs no run has committed, in job order.
    pub missing: Vec<MissingJob>,
}

impl SweepStatus {
    /// What is missing, in one line: the missing shards, then the first jobs missing.
    ///
    /// ```
    /// let s = exosynth::sweep::SweepStatus { name: "x".into(), jobs: 3, shards: Some(3),
    ///     runs: vec![], missing_shards: vec![3], committed: vec![],
    ///     missing: vec![exosynth::sweep::MissingJob { index: 2, shard: Some(3), dir: None }] };
    /// assert_eq!(s.what_is_missing(), "1 of 3 jobs missing: no folder for shard 3; ? (job 3, shard 3)");
    /// ```
    pub fn what_is_missing(&self) -> String {
        let mut parts = Vec::new();
        if !self.missing_shards.is_empty() {
            let list: Vec<String> = self.missing_shards.iter().map(|s| s.to_string()).collect();
            parts.push(format!("no folder for shard {}", list.join(", ")));
        }
        const SHOWN: usize = 10;
        let mut jobs: Vec<String> = self
            .missing
            .iter()
            .take(SHOWN)
            .map(|m| m.to_string())
            .collect();
        if self.missing.len() > SHOWN {
            jobs.push(format!("and {} more", self.missing.len() - SHOWN));
        }
        parts.push(jobs.join(", "));
        format!(
            "{} of {} jobs missing: {}",
            self.missing.len(),
            self.jobs,
            parts.join("; ")
        )
    }
}

/// The shard "i/n" of a manifest, parsed.
fn shard_of(m: &SweepManifest) -> Option<(usize, usize)> {
    let (i, n) = m.shard.as_deref()?.split_once('/')?;
    Some((i.parse().ok()?, n.parse().ok()?))
}

/// The status of runs of one sweep: `runs` are (sweep folder, its manifest, its committed
/// jobs). The job folders of missing jobs come from the sweep file the first manifest names,
/// where it still reads and has the same sha256.
pub(super) fn status_of(runs: Vec<(PathBuf, SweepManifest, Vec<JobRecord>)>) -> SweepStatus {
    let first = runs.first().map(|r| r.1.clone());
    let (name, jobs) = first
        .as_ref()
        .map_or((String::new(), 0), |m| (m.sweep.clone(), m.jobs));
    let shards = first.as_ref().and_then(shard_of).map(|s| s.1);
    let mut committed: Vec<JobRecord> = Vec::new();
    let mut statuses = Vec::new();
    let mut present_shards = Vec::new();
    for (dir, m, records) in runs {
        let shard = shard_of(&m);
        present_shards.extend(shard.map(|s| s.0));
        statuses.push(RunStatus {
            dir,
            shard,
            finished: m.finished_unix_s.is_some(),
            done: records.iter().filter(|r| r.done()).count(),
            failed: records.iter().filter(|r| !r.done()).count(),
        });
        for r in records {
            if !committed.iter().any(|c| c.index == r.index) {
                committed.push(r);
            }
        }
    }
    committed.sort_by_key(|r| r.index);
    let missing_shards = shards.map_or(Vec::new(), |n| {
        (1..=n).filter(|i| !present_shards.contains(i)).collect()
    });
    let dirs = first.as_ref().and_then(job_dirs);
    let missing = (0..jobs)
        .filter(|i| !committed.iter().any(|r| r.index == *i))
        .map(|index| MissingJob {
            index,
            shard: shards.map(|n| index % n + 1),
            dir: dirs.as_ref().and_then(|d| d.get(index).cloned()),
        })
        .collect();
    SweepStatus {
        name,
        jobs,
        shards,
        runs: statuses,
        missing_shards,
        committed,
        missing,
    }
}

/// The job folders of the sweep file a manifest names, if it reads and is unchanged.
fn job_dirs(m: &SweepManifest) -> Option<Vec<String>> {
    let file = Path::new(&m.sweep_file);
    let bytes = std::fs::read(file).ok()?;
    if crate::report::sha256_hex(&bytes) != m.sweep_sha256 {
        return None;
    }
    let sweep = super::parse_sweep(file, std::str::from_utf8(&bytes).ok()?).ok()?;
    let jobs = sweep.jobs();
    Some(
        jobs.iter()
            .map(|j| sweep.job_dir(j).display().to_string())
            .collect(),
    )
}

/// A run's folder read: its manifest and committed jobs.
pub(super) fn read_run(dir: &Path) -> Result<(PathBuf, SweepManifest, Vec<JobRecord>), Error> {
    let m: SweepManifest = read_json(&dir.join("manifest.json"))?;
    let records = crate::store::files_named(dir, &["job.json"])
        .into_iter()
        .map(|p| read_json(&p))
        .collect::<Result<Vec<JobRecord>, Error>>()?;
    Ok((dir.to_path_buf(), m, records))
}

/// The status of a sweep folder: of each array task's run under `<dir>/shards/` where there
/// are any (`sweep --slurm` puts task i's sweep folder at `shards/<i>/<name>/`), else of the
/// folder's own run.
///
/// ```no_run
/// let s = exosynth::sweep::sweep_status(std::path::Path::new("results/default-sweep")).unwrap();
/// assert!(s.missing.is_empty());
/// ```
pub fn sweep_status(dir: &Path) -> Result<SweepStatus, Error> {
    let mut runs = Vec::new();
    let shards = dir.join("shards");
    if shards.is_dir() {
        let mut task_dirs: Vec<PathBuf> = std::fs::read_dir(&shards)
            .map_err(|source| Error::Read {
                path: shards.clone(),
                source,
            })?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_dir())
            .collect();
        task_dirs.sort();
        for t in task_dirs {
            let Ok(entries) = std::fs::read_dir(&t) else {
                continue;
            };
            let mut inner: Vec<PathBuf> = entries
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.join("manifest.json").is_file())
                .collect();
            inner.sort();
            for d in inner {
                runs.push(read_run(&d)?);
            }
        }
    }
    if runs.is_empty() {
        runs.push(read_run(dir)?);
    }
    Ok(status_of(runs))
}
