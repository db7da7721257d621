//! Combining the folders of a sweep's shards into the folder one run would have written.

use super::run::{SweepReport, sweep_provenance, write_summary};
use crate::Error;
use crate::problem::ProblemError;
use crate::report::ResultFile;
use crate::report::records::{JobRecord, MergedManifest, SweepManifest, Tool, read_json, to_json};
use crate::store::{commit_dir, read, remove_leftovers, write_atomic};
use std::path::{Path, PathBuf};

/// Every committed job folder below a sweep folder, with its record. A job.json that is not a
/// job record is refused, naming it.
fn committed_jobs(root: &Path) -> Result<Vec<(PathBuf, JobRecord)>, Error> {
    crate::store::files_named(root, &["job.json"])
        .into_iter()
        .map(|p| {
            let dir = p.parent().unwrap_or(root).to_path_buf();
            Ok((dir, read_json(&p)?))
        })
        .collect()
}

/// Combines the folders of a sweep's shards into `out`, the folder one run would have written:
/// the same job folders, summary and plots byte for byte; the manifest lists every shard's run.
/// Refuses folders of different sweeps, a job that two shards wrote differently, and a set
/// that misses a job ([`Error::Incomplete`], naming the shards and jobs).
///
/// ```no_run
/// use std::path::PathBuf;
/// let shards = [PathBuf::from("a/default-sweep"), PathBuf::from("b/default-sweep")];
/// let merged = exosynth::sweep::merge(&shards, std::path::Path::new("results/default-sweep")).unwrap();
/// assert_eq!(merged.failed(), 0);
/// ```
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepReport, Error> {
    let mut runs: Vec<SweepManifest> = Vec::new();
    let mut sources: Vec<(PathBuf, JobRecord)> = Vec::new();
    for d in dirs {
        let m: SweepManifest = read_json(&d.join("manifest.json"))?;
        if let Some(first) = runs.first()
            && (first.sweep != m.sweep || first.sweep_sha256 != m.sweep_sha256)
        {
            return Err(ProblemError::new(
                d,
                None,
                None,
                format!(
                    "belongs to a different sweep ({} with sha256 {}; the first folder holds {} with sha256 {})",
                    m.sweep, m.sweep_sha256, first.sweep, first.sweep_sha256
                ),
            )
            .into());
        }
        runs.push(m);
        for (dir, r) in committed_jobs(d)? {
            if let Some(prev) = sources.iter().find(|(_, p)| p.dir == r.dir) {
                if read(&dir.join("job.json"))? != read(&prev.0.join("job.json"))? {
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
    let Some(first) = runs.first().cloned() else {
        return Err(ProblemError::new(out, None, None, "no folders to merge").into());
    };
    // every job of the sweep, or nothing: a merge of a partial set would look finished
    let status = super::status::status_of(
        dirs.iter()
            .map(|d| super::status::read_run(d))
            .collect::<Result<_, _>>()?,
    );
    if !status.missing.is_empty() {
        return Err(Error::Incomplete {
            path: out.to_path_buf(),
            what: format!(
                "{}; run the missing shards (with --resume) and merge again",
                status.what_is_missing()
            ),
        });
    }
    // a merge into a folder a sweep is writing would race it
    let _lock = crate::store::lock_folder(out)?;
    std::fs::create_dir_all(out).map_err(|source| Error::Write {
        path: out.to_path_buf(),
        source,
    })?;
    remove_leftovers(out);
    let mut records = Vec::new();
    for (dir, r) in &sources {
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .map_err(|source| Error::Read {
                path: dir.clone(),
                source,
            })?
            .flatten()
            .filter(|e| e.path().is_file())
            .collect();
        entries.sort_by_key(|e| e.file_name());
        let files = entries
            .iter()
            .map(|e| {
                Ok(ResultFile::new(
                    e.file_name().to_string_lossy().into_owned(),
                    read(&e.path())?,
                ))
            })
            .collect::<Result<Vec<_>, Error>>()?;
        commit_dir(&out.join(&r.dir), &files)?;
        records.push(r.clone());
    }
    records.sort_by_key(|r| r.index);
    let provenance = sweep_provenance(&first.sweep_file, first.sweep_sha256.clone());
    write_summary(out, &first.sweep, &records, &provenance)?;
    let manifest = MergedManifest {
        tool: Tool::this(),
        sweep: first.sweep.clone(),
        sweep_sha256: first.sweep_sha256.clone(),
        merged_from: dirs.iter().map(|d| d.display().to_string()).collect(),
        runs,
        jobs_done: records.iter().filter(|r| r.done()).count(),
        jobs_failed: records.iter().filter(|r| !r.done()).count(),
    };
    write_atomic(&out.join("manifest.json"), to_json(&manifest).as_bytes())?;
    Ok(SweepReport {
        records,
        skipped: 0,
        root: out.to_path_buf(),
    })
}
