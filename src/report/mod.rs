//! Result files (CSV, JSON) and plots (SVG). Everything is rendered in memory first and then
//! committed file by file through a temporary name, so a failure or a kill never leaves a
//! half-written result.

mod family;
mod gait;
mod leg;
pub mod plots;
mod synthesis;

pub use family::{family_files, frames_files};
pub use gait::gait_average_files;
pub use leg::{analysis_json, analysis_table, curves_csv, leg_result_files};
pub use synthesis::{METRIC_COLUMNS, designs_csv, manifest_json, ranked_json, synthesis_files};

use crate::Error;
use sha2::{Digest, Sha256};
use std::fs;
use std::io::Write;
use std::path::Path;

/// How a result file can be reproduced: written into every result file.
///
/// ```
/// use exosynth::report::Provenance;
/// let p = Provenance::new("exosynth analyse problems/paper-leg.toml", b"DE = 12.5");
/// assert!(p.line().starts_with("exosynth "));
/// assert!(p.line().contains("sha256 "));
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Provenance {
    /// The command that makes the file.
    pub command: String,
    /// sha256 of the problem file, hex.
    pub problem_sha256: String,
}

impl Provenance {
    /// The provenance of a result made by `command` from a problem file holding `problem`.
    ///
    /// ```
    /// use exosynth::report::Provenance;
    /// let p = Provenance::new("cmd", b"");
    /// assert_eq!(p.problem_sha256, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    /// ```
    pub fn new(command: impl Into<String>, problem: &[u8]) -> Self {
        Provenance {
            command: command.into(),
            problem_sha256: sha256_hex(problem),
        }
    }

    /// One line: tool and version, the command, and the problem file's hash.
    ///
    /// ```
    /// use exosynth::report::Provenance;
    /// let line = Provenance::new("exosynth analyse p.toml", b"").line();
    /// assert!(line.contains("reproduce with: exosynth analyse p.toml"));
    /// ```
    pub fn line(&self) -> String {
        format!(
            "exosynth {}; reproduce with: {}; problem sha256 {}",
            env!("CARGO_PKG_VERSION"),
            self.command,
            self.problem_sha256
        )
    }
}

/// Hex sha256 of some bytes.
///
/// ```
/// assert_eq!(exosynth::report::sha256_hex(b"abc").len(), 64);
/// ```
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A result file rendered in memory.
///
/// ```
/// let f = exosynth::report::ResultFile::new("a.csv", "x\n");
/// assert_eq!(f.bytes, b"x\n");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResultFile {
    /// File name within the result folder.
    pub name: String,
    /// Its content.
    pub bytes: Vec<u8>,
}

impl ResultFile {
    /// A file named `name` holding `content`.
    ///
    /// ```
    /// assert_eq!(exosynth::report::ResultFile::new("a", "b").name, "a");
    /// ```
    pub fn new(name: impl Into<String>, content: impl Into<Vec<u8>>) -> Self {
        ResultFile {
            name: name.into(),
            bytes: content.into(),
        }
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, fsynced, then
/// renamed over the target.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("x.txt");
/// exosynth::report::write_atomic(&path, b"hello").unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let err = |source| Error::Write {
        path: path.to_path_buf(),
        source,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)?;
        // The rename is durable once the folder is synced too.
        if let Ok(d) = fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// Creates `dir` and writes every file into it atomically.
///
/// ```
/// use exosynth::report::{write_result_files, ResultFile};
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("results/x");
/// write_result_files(&out, &[ResultFile::new("a.csv", "1\n")]).unwrap();
/// assert!(out.join("a.csv").exists());
/// ```
pub fn write_result_files(dir: &Path, files: &[ResultFile]) -> Result<(), Error> {
    fs::create_dir_all(dir).map_err(|source| Error::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    for f in files {
        let path = dir.join(&f.name);
        // a file may sit in a subfolder of the result folder
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(|source| Error::Write {
                path: parent.to_path_buf(),
                source,
            })?;
        }
        write_atomic(&path, &f.bytes)?;
    }
    Ok(())
}
