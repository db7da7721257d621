//! Problem files: TOML in, validated problems out. Every refusal names the file, the key, the
//! line where it can, and the reason.

mod adjustment;
pub mod cohort;
pub mod family;
mod leg_file;
mod patient;
mod seeds;
mod synthesis;
mod topology_file;

pub use adjustment::{Adjustment, SLIDING};
pub use cohort::SweepPatient;
pub use family::{Aggregate, Family, MAX_PATIENTS, parse_family};
pub use leg_file::{LegProblem, parse_leg_problem};
pub use patient::{GaitSource, PatientSpec};
pub use seeds::{SeedDesign, SeedDesigns};
pub use synthesis::{
    Budget, Dimension, ModeChoice, PARAMETERS, ScaledSeed, SynthesisProblem,
    parse_synthesis_problem,
};
pub use topology_file::parse_topology;

use std::fmt;
use std::path::{Path, PathBuf};

/// Why a problem file was refused.
///
/// ```
/// use exosynth::problem::ProblemError;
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
    /// use exosynth::problem::ProblemError;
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
/// assert_eq!(exosynth::problem::line_of("a\nb\nc", 4), 3);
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
/// let e = exosynth::problem::read_text("no/such/file.toml").unwrap_err();
/// assert!(e.to_string().starts_with("no/such/file.toml: cannot read"));
/// ```
pub fn read_text(path: impl AsRef<Path>) -> Result<String, ProblemError> {
    let path = path.as_ref();
    std::fs::read_to_string(path)
        .map_err(|e| ProblemError::new(path, None, None, format!("cannot read: {e}")))
}

/// A TOML parse error as a [`ProblemError`] naming the file and the line; a missing key has no
/// line of its own (its span is the whole table), so none is given for it.
pub(crate) fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> ProblemError {
    let line = e
        .span()
        .filter(|_| !e.message().starts_with("missing field"))
        .map(|s| line_of(text, s.start));
    ProblemError::new(file, line, None, e.message().trim().to_string())
}

/// A result folder's name: the file's `name` key, else its stem, else `fallback`. A name is
/// letters, digits, '-', '_' and '.', and does not start with '.'.
pub(crate) fn folder_name(
    file: &Path,
    text: &str,
    name: Option<toml::Spanned<String>>,
    fallback: &str,
) -> Result<String, ProblemError> {
    let valid = |s: &str| {
        !s.is_empty()
            && !s.starts_with('.')
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
    };
    match name {
        Some(n) if valid(n.get_ref()) => Ok(n.into_inner()),
        Some(n) => Err(ProblemError::new(
            file,
            Some(line_of(text, n.span().start)),
            Some("name"),
            "a name is letters, digits, '-', '_' and '.', and does not start with '.'",
        )),
        None => Ok(file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| valid(s))
            .unwrap_or_else(|| fallback.to_string())),
    }
}

/// True for a name that is safe as a folder: letters, digits, '-', '_' and '.', not starting
/// with '.'.
pub(crate) fn valid_folder_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}
