//! A sweep as a Slurm job array: `array.sbatch` runs one shard per array task, each into its
//! own folder (`<out>/<name>/shards/<i>/`), resumable and requeueable; `merge.sbatch` merges
//! the shards into `<out>/<name>/` and verifies it once the array has ended, whatever became
//! of its tasks; `submit.sh` submits both. A shard's folder is its own, so two tasks never
//! share a manifest, a summary or a clean-up of leftovers, and each folder's lock
//! ([`crate::store::lock_folder`]) refuses a second instance of one task.

use super::Sweep;
use crate::Error;
use crate::problem::ProblemError;
use crate::report::{Provenance, sha256_hex};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How the job array is asked of Slurm. `None` leaves a setting to the cluster's defaults.
///
/// ```
/// let o = exosynth::sweep::SlurmOptions { shards: Some(3), ..Default::default() };
/// assert_eq!(o.parallel, None);
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SlurmOptions {
    /// Array tasks (shards); by default [`default_shards`].
    pub shards: Option<usize>,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` per task, in Slurm's format (`2:00:00`).
    pub time: Option<String>,
    /// `--mem` per task (`4G`).
    pub mem: Option<String>,
    /// `--cpus-per-task`; the task's exosynth uses that many threads.
    pub cpus_per_task: Option<u32>,
    /// At most this many tasks at once (the array's `%K`).
    pub parallel: Option<usize>,
}

/// What [`slurm_scripts`] wrote.
///
/// ```
/// let s = exosynth::sweep::SlurmScripts { dir: "r/x/slurm".into(), shards: 3, submit: "r/x/slurm/submit.sh".into() };
/// assert_eq!(s.shards, 3);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmScripts {
    /// The scripts' folder, `<out>/<name>/slurm/`.
    pub dir: PathBuf,
    /// Array tasks.
    pub shards: usize,
    /// The script that submits the array and the merge.
    pub submit: PathBuf,
}

/// The default number of array tasks for `jobs` jobs: one per 10 jobs, at least one. A task
/// then runs long enough that its start-up and its wait in the queue cost little beside its
/// work, a requeued task redoes at most its running job (the rest are committed), and a
/// 1,000-job sweep is 100 tasks, inside Slurm's default array limit (`MaxArraySize` 1,001).
///
/// ```
/// assert_eq!(exosynth::sweep::default_shards(9), 1);
/// assert_eq!(exosynth::sweep::default_shards(15_000), 1_500);
/// ```
pub fn default_shards(jobs: usize) -> usize {
    (jobs / 10).max(1)
}

/// A word quoted for bash: inside single quotes, each single quote closed, escaped and
/// reopened.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A path made absolute (the scripts run on other nodes, from other folders).
fn absolute(p: &Path) -> Result<PathBuf, Error> {
    std::fs::canonicalize(p).map_err(|source| Error::Read {
        path: p.to_path_buf(),
        source,
    })
}

/// A value that goes into an `#SBATCH` line: one line, no quote that would end it.
fn sbatch_value(flag: &str, v: &str) -> Result<(), ProblemError> {
    if v.is_empty() || v.contains(['\n', '\r', '"', '\'']) {
        return Err(ProblemError::new(
            "command line",
            None,
            Some(flag),
            format!("{v:?} cannot go into an #SBATCH line (empty, a line break or a quote)"),
        ));
    }
    Ok(())
}

/// Writes `<out>/<name>/slurm/` for a sweep: `array.sbatch`, `merge.sbatch`, `submit.sh`,
/// `logs/` and `shared-folder`, a marker each task reads to make sure the folder it sees
/// is the one the scripts were written in (a node that mounts another file system at the
/// same path fails at once, loudly, instead of writing results nobody collects). Every path
/// in the scripts is absolute: `exe` (this binary), the sweep file and the results folder.
///
/// ```no_run
/// use exosynth::sweep::{parse_sweep, slurm_scripts, SlurmOptions};
/// let file = std::path::Path::new("problems/default-sweep.toml");
/// let sweep = parse_sweep(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let exe = std::env::current_exe().unwrap();
/// let s = slurm_scripts(&sweep, file, "results".as_ref(), &exe, &SlurmOptions::default()).unwrap();
/// assert!(s.submit.ends_with("slurm/submit.sh"));
/// ```
pub fn slurm_scripts(
    sweep: &Sweep,
    sweep_file: &Path,
    out: &Path,
    exe: &Path,
    options: &SlurmOptions,
) -> Result<SlurmScripts, Error> {
    let jobs = sweep.jobs().len();
    let shards = options.shards.unwrap_or_else(|| default_shards(jobs));
    if shards == 0 || shards > jobs {
        return Err(ProblemError::new(
            "command line",
            None,
            Some("--shards"),
            format!("give 1 to {jobs} array tasks (the sweep has {jobs} jobs), got {shards}"),
        )
        .into());
    }
    if options.parallel == Some(0) {
        return Err(ProblemError::new(
            "command line",
            None,
            Some("--parallel"),
            "must be at least 1",
        )
        .into());
    }
    for (flag, v) in [
        ("--partition", &options.partition),
        ("--time", &options.time),
        ("--mem", &options.mem),
    ] {
        if let Some(v) = v {
            sbatch_value(flag, v)?;
        }
    }
    let sweep_bytes = crate::store::read(sweep_file)?;
    let sha = sha256_hex(&sweep_bytes);
    std::fs::create_dir_all(out).map_err(|source| Error::Write {
        path: out.to_path_buf(),
        source,
    })?;
    let (file, exe) = (absolute(sweep_file)?, absolute(exe)?);
    let root = absolute(out)?.join(&sweep.name);
    let dir = root.join("slurm");
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|source| Error::Write {
        path: logs.clone(),
        source,
    })?;
    let mut command = format!(
        "exosynth sweep {} --slurm --shards {shards}",
        file.file_name()
            .map(|f| f.to_string_lossy())
            .unwrap_or_default()
    );
    if let Some(k) = options.parallel {
        let _ = write!(command, " --parallel {k}");
    }
    let provenance = Provenance {
        command,
        problem_sha256: sha.clone(),
    }
    .line();
    let marker = format!("{sha} {}", root.display());
    let (q_exe, q_file, q_root) = (
        quoted(&exe.display().to_string()),
        quoted(&file.display().to_string()),
        quoted(&root.display().to_string()),
    );
    let mut head = String::new();
    let sbatch = |s: &mut String, line: String| {
        let _ = writeln!(s, "#SBATCH {line}");
    };
    for (flag, v) in [
        ("partition", &options.partition),
        ("time", &options.time),
        ("mem", &options.mem),
    ] {
        if let Some(v) = v {
            sbatch(&mut head, format!("--{flag}={v}"));
        }
    }
    if let Some(c) = options.cpus_per_task {
        sbatch(&mut head, format!("--cpus-per-task={c}"));
    }
    for line in &sweep.slurm_sbatch {
        sbatch(&mut head, line.clone());
    }
    // Checks every script makes on its node before it writes anything.
    let checks = format!(
        r#"EXE={q_exe}
FILE={q_file}
ROOT={q_root}
if [ ! -x "$EXE" ]; then
  echo "exosynth: $EXE is not on node $(hostname): put the binary on a file system every node sees" >&2
  exit 1
fi
if [ ! -r "$FILE" ]; then
  echo "exosynth: $FILE is not on node $(hostname): put the sweep and its problems on a file system every node sees" >&2
  exit 1
fi
if [ "$(cat "$ROOT/slurm/shared-folder" 2>/dev/null)" != {marker} ]; then
  echo "exosynth: $ROOT on node $(hostname) is not the folder these scripts were written in: the results folder must be on a file system every node sees" >&2
  exit 1
fi
"#,
        marker = quoted(&marker)
    );
    let parallel = options.parallel.map_or(String::new(), |k| format!("%{k}"));
    let array = format!(
        r#"#!/bin/bash
# {provenance}
# One shard of the sweep per array task, each into its own folder; a requeued task resumes
# (its committed jobs are kept) and ends with the same bytes.
#SBATCH --job-name=exosynth-{name}
#SBATCH --array=1-{shards}{parallel}
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output={logs}/array-%A_%a.log
{head}set -euo pipefail
{checks}# the task's threads: its CPUs
export RAYON_NUM_THREADS="${{SLURM_CPUS_PER_TASK:-1}}"
exec "$EXE" sweep "$FILE" --shard "$SLURM_ARRAY_TASK_ID/{shards}" --resume --quiet \
  --out "$ROOT/shards/$SLURM_ARRAY_TASK_ID"
"#,
        name = sweep.name,
        logs = logs.display(),
    );
    let merge = format!(
        r#"#!/bin/bash
# {provenance}
# Once the array has ended (afterany: a failed task must not leave this pending forever),
# the shards merged into the sweep folder and verified. A missing shard or job makes the merge
# refuse with exit code 4, naming them; `exosynth sweep status {root}` says the same.
#SBATCH --job-name=exosynth-{name}-merge
#SBATCH --open-mode=append
#SBATCH --output={logs}/merge-%j.log
{head}set -euo pipefail
{checks}shopt -s nullglob
dirs=("$ROOT"/shards/*/{name_q})
"$EXE" merge "${{dirs[@]}}" -o "$ROOT"
"$EXE" verify "$ROOT"
"#,
        name = sweep.name,
        name_q = quoted(&sweep.name),
        logs = logs.display(),
        root = root.display(),
    );
    let submit = format!(
        r#"#!/bin/bash
# {provenance}
# Submits the array, then the merge to run after it, and prints both job ids.
set -euo pipefail
array=$(sbatch --parsable {dir}/array.sbatch)
array=${{array%%;*}}
merge=$(sbatch --parsable --dependency=afterany:"$array" {dir}/merge.sbatch)
merge=${{merge%%;*}}
echo "array job $array ({shards} tasks), merge job $merge"
"#,
        dir = quoted(&dir.display().to_string()),
    );
    let write = |name: &str, text: &str, executable: bool| -> Result<PathBuf, Error> {
        let path = dir.join(name);
        crate::store::write_atomic(&path, text.as_bytes())?;
        #[cfg(unix)]
        if executable {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).map_err(
                |source| Error::Write {
                    path: path.clone(),
                    source,
                },
            )?;
        }
        #[cfg(not(unix))]
        let _ = executable;
        Ok(path)
    };
    write("shared-folder", &marker, false)?;
    write("array.sbatch", &array, false)?;
    write("merge.sbatch", &merge, false)?;
    let submit = write("submit.sh", &submit, true)?;
    Ok(SlurmScripts {
        dir,
        shards,
        submit,
    })
}
