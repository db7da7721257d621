//! Bad input, the bottom layer: every refusal of a file the user gave is a [`ProblemError`]
//! naming the file, the line where it can, the key and the reason (exit code 2). Problem
//! files, gait tables, patient lists and topology files all refuse through it, so this module
//! knows none of them.

use std::fmt;
use std::path::{Path, PathBuf};

/// Why a problem file was refused.
///
/// ```
/// use exosynth::input::ProblemError;
/// let e = ProblemError::new("p.toml", Some(3), Some("AB"), "must be > 0");
/// assert_eq!(e.to_string(), "p.toml:3: `AB`: must be > 0");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProblemError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// The key, where one is to blame.
    pub key: Option<String>,
    /// What is wrong.
    pub reason: String,
}

impl ProblemError {
    /// A refusal of `file`.
    ///
    /// ```
    /// use exosynth::input::ProblemError;
    /// let e = ProblemError::new("p.toml", None, None, "malformed");
    /// assert_eq!(e.to_string(), "p.toml: malformed");
    /// ```
    pub fn new(
        file: impl AsRef<Path>,
        line: Option<usize>,
        key: Option<&str>,
        reason: impl Into<String>,
    ) -> Self {
        ProblemError {
            file: file.as_ref().to_path_buf(),
            line,
            key: key.map(str::to_string),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for ProblemError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": `{key}`")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for ProblemError {}

/// 1-based line of a byte offset in `text`.
///
/// ```
/// assert_eq!(exosynth::input::line_of("a\nb\nc", 4), 3);
/// ```
pub fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Reads a problem file, mapping I/O failure to a [`ProblemError`].
///
/// ```
/// let e = exosynth::input::read_text("no/such/file.toml").unwrap_err();
/// assert!(e.to_string().starts_with("no/such/file.toml: cannot read"));
/// ```
pub fn read_text(path: impl AsRef<Path>) -> Result<String, ProblemError> {
    let path = path.as_ref();
    std::fs::read_to_string(path)
        .map_err(|e| ProblemError::new(path, None, None, format!("cannot read: {e}")))
}
