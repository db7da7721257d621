//! The one place that commits files to disk. A result is rendered in memory first; a file is
//! written to a temporary name beside its final place, fsynced and renamed over it, and a
//! folder is filled under a temporary name and renamed into place whole. So a failure or a
//! kill never leaves a half-written result, and [`remove_leftovers`] knows every temporary
//! name because [`temporary`] makes them all.

use crate::Error;
use sha2::{Digest, Sha256};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file rendered in memory, to be committed into a result folder.
///
/// ```
/// let f = exosynth::store::ResultFile::new("a.csv", "x\n");
/// assert_eq!(f.bytes, b"x\n");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResultFile {
    /// File name within the result folder (it may name a subfolder: `S/designs.csv`).
    pub name: String,
    /// Its content.
    pub bytes: Vec<u8>,
}

impl ResultFile {
    /// A file named `name` holding `content`.
    ///
    /// ```
    /// assert_eq!(exosynth::store::ResultFile::new("a", "b").name, "a");
    /// ```
    pub fn new(name: impl Into<String>, content: impl Into<Vec<u8>>) -> Self {
        ResultFile {
            name: name.into(),
            bytes: content.into(),
        }
    }
}

/// The folders a sweep folder keeps for a cluster run (`sweep --slurm`): `shards/<i>/` holds
/// each array task's own run and `slurm/` the scripts and logs. [`files_named`] and
/// [`remove_leftovers`] never look into them, so that a merge into the sweep folder or a
/// verify of it neither counts a task's jobs twice nor touches a running task's files.
///
/// ```
/// assert!(exosynth::store::CLUSTER_FOLDERS.contains(&"shards"));
/// ```
pub const CLUSTER_FOLDERS: [&str; 2] = ["shards", "slurm"];

fn is_cluster_folder(path: &Path) -> bool {
    path.file_name()
        .is_some_and(|n| CLUSTER_FOLDERS.iter().any(|c| n == *c))
}

/// Takes the lock of a results folder for one run: an exclusive advisory lock on a hidden
/// file beside it (`.<folder>.lock`), held while the returned guard lives and removed with it.
/// A second run on the same folder is refused at once instead of racing the first on its
/// manifest and its jobs (two array tasks given one folder, or a requeued task whose first
/// instance still runs). The file sits beside the folder, not in it, so that a results folder
/// holds only results.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let folder = dir.path().join("sweep");
/// let held = exosynth::store::lock_folder(&folder).unwrap();
/// let e = exosynth::store::lock_folder(&folder).unwrap_err();
/// assert!(e.to_string().contains("another exosynth run"));
/// drop(held);
/// assert!(exosynth::store::lock_folder(&folder).is_ok());
/// ```
pub fn lock_folder(dir: &Path) -> Result<FolderLock, Error> {
    let leaf = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let path = dir.with_file_name(format!(".{leaf}.lock"));
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(write_error(parent))?;
    }
    let file = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(write_error(&path))?;
    match file.try_lock() {
        Ok(()) => Ok(FolderLock { path, _file: file }),
        Err(fs::TryLockError::WouldBlock) => Err(Error::Write {
            path,
            source: std::io::Error::new(
                std::io::ErrorKind::WouldBlock,
                "another exosynth run holds this folder; wait for it, or give this run its own --out",
            ),
        }),
        Err(fs::TryLockError::Error(source)) => Err(Error::Write { path, source }),
    }
}

/// A results folder's lock ([`lock_folder`]): released, and its file removed, when dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    _file: fs::File,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // removed while still held: a run that opened the file before cannot lock it now
        let _ = fs::remove_file(&self.path);
    }
}

/// The marker every temporary name carries: `.<leaf>.tmp-<pid>`.
const TEMPORARY: &str = ".tmp-";

/// The temporary name beside `path` under which it is written before the rename.
///
/// ```
/// use std::path::Path;
/// let t = exosynth::store::temporary(Path::new("out/designs.csv"));
/// assert!(exosynth::store::is_temporary(&t));
/// assert_eq!(t.parent(), Some(Path::new("out")));
/// ```
pub fn temporary(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new("."));
    let leaf = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    dir.join(format!(".{leaf}{TEMPORARY}{}", std::process::id()))
}

/// Whether `path` is a temporary name made by [`temporary`].
///
/// ```
/// use std::path::Path;
/// assert!(!exosynth::store::is_temporary(Path::new("out/designs.csv")));
/// assert!(exosynth::store::is_temporary(Path::new("out/.designs.csv.tmp-42")));
/// ```
pub fn is_temporary(path: &Path) -> bool {
    path.file_name()
        .map(|n| n.to_string_lossy())
        .is_some_and(|n| n.starts_with('.') && n.contains(TEMPORARY))
}

fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Syncs a folder so that a rename into it is durable (best effort: not every file system
/// can open a folder).
fn sync_folder(dir: &Path) {
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, fsynced, then
/// renamed over the target.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("x.txt");
/// exosynth::store::write_atomic(&path, b"hello").unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hello");
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let tmp = temporary(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(write_error(path))?;
    sync_folder(path.parent().unwrap_or(Path::new(".")));
    Ok(())
}

/// Creates `dir` (and the subfolders the names need) and writes every file into it atomically.
/// Files already in `dir` and not among `files` stay.
///
/// ```
/// use exosynth::store::{write_files, ResultFile};
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("results/x");
/// write_files(&out, &[ResultFile::new("a.csv", "1\n"), ResultFile::new("S/b.csv", "2\n")]).unwrap();
/// assert!(out.join("a.csv").exists() && out.join("S/b.csv").exists());
/// ```
pub fn write_files(dir: &Path, files: &[ResultFile]) -> Result<(), Error> {
    fs::create_dir_all(dir).map_err(write_error(dir))?;
    for f in files {
        let path = dir.join(&f.name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(write_error(parent))?;
        }
        write_atomic(&path, &f.bytes)?;
    }
    Ok(())
}

/// Writes `files` into `dir` as one commit: a temporary folder, every file fsynced, then one
/// rename. An existing `dir` is replaced whole.
///
/// ```
/// use exosynth::store::{commit_dir, ResultFile};
/// let root = tempfile::tempdir().unwrap();
/// let job = root.path().join("h1500/paper");
/// commit_dir(&job, &[ResultFile::new("job.json", "{}")]).unwrap();
/// commit_dir(&job, &[ResultFile::new("other.csv", "")]).unwrap();
/// assert!(!job.join("job.json").exists() && job.join("other.csv").exists());
/// ```
pub fn commit_dir(dir: &Path, files: &[ResultFile]) -> Result<(), Error> {
    let parent = dir.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(parent).map_err(write_error(parent))?;
    let tmp = temporary(dir);
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(write_error(&tmp))?;
    for f in files {
        let path = tmp.join(&f.name);
        if let Some(sub) = path.parent() {
            fs::create_dir_all(sub).map_err(write_error(sub))?;
        }
        let mut file = fs::File::create(&path).map_err(write_error(&path))?;
        file.write_all(&f.bytes).map_err(write_error(&path))?;
        file.sync_all().map_err(write_error(&path))?;
    }
    if dir.exists() {
        fs::remove_dir_all(dir).map_err(write_error(dir))?;
    }
    fs::rename(&tmp, dir).map_err(write_error(dir))?;
    sync_folder(parent);
    Ok(())
}

/// Removes, below `dir`, every temporary file and folder an interrupted run left: they were
/// never committed, so nothing is lost.
///
/// ```
/// let root = tempfile::tempdir().unwrap();
/// let left = exosynth::store::temporary(&root.path().join("job"));
/// std::fs::create_dir(&left).unwrap();
/// exosynth::store::remove_leftovers(root.path());
/// assert!(!left.exists());
/// ```
pub fn remove_leftovers(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        if is_temporary(&path) {
            let _ = if path.is_dir() {
                fs::remove_dir_all(&path)
            } else {
                fs::remove_file(&path)
            };
        } else if path.is_dir() && !is_cluster_folder(&path) {
            remove_leftovers(&path);
        }
    }
}

/// Every committed file below `root` whose name is one of `names`, sorted by path
/// (temporary folders of an interrupted run and [`CLUSTER_FOLDERS`] are not looked into).
///
/// ```
/// let root = tempfile::tempdir().unwrap();
/// std::fs::create_dir_all(root.path().join("h1500/v")).unwrap();
/// std::fs::write(root.path().join("h1500/v/job.json"), "{}").unwrap();
/// let found = exosynth::store::files_named(root.path(), &["job.json"]);
/// assert_eq!(found, [root.path().join("h1500/v/job.json")]);
/// ```
pub fn files_named(root: &Path, names: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                if !is_temporary(&p) && !is_cluster_folder(&p) {
                    stack.push(p);
                }
            } else if names.iter().any(|n| e.file_name() == *n) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Reads a file a command needs but the user did not name (a result file, a job record):
/// failure is a read error, not bad input.
///
/// ```
/// let e = exosynth::store::read(std::path::Path::new("/no/such/file")).unwrap_err();
/// assert!(e.to_string().contains("cannot read"));
/// ```
pub fn read(path: &Path) -> Result<Vec<u8>, Error> {
    fs::read(path).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Hex sha256 of some bytes.
///
/// ```
/// assert_eq!(exosynth::store::sha256_hex(b"abc").len(), 64);
/// ```
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}
