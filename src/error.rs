//! The library's error type: bad input is an error, with the file and the reason; a design
//! that merely performs badly is a value, not an error.

use crate::problem::ProblemError;
use std::path::PathBuf;

/// Everything that can go wrong in a command.
///
/// ```
/// use exosynth::{Error, problem::ProblemError};
/// let e: Error = ProblemError::new("p.toml", Some(2), Some("AB"), "must be > 0").into();
/// assert!(e.is_bad_input());
/// assert_eq!(e.to_string(), "p.toml:2: `AB`: must be > 0");
/// ```
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem or data file was refused.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// A result file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("plot {name}: {reason}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// What the plotting library said.
        reason: String,
    },
}

impl Error {
    /// True for errors caused by the user's input (as opposed to the machine).
    ///
    /// ```
    /// use exosynth::Error;
    /// let e = Error::Plot { name: "a.svg".into(), reason: "x".into() };
    /// assert!(!e.is_bad_input());
    /// ```
    pub fn is_bad_input(&self) -> bool {
        matches!(self, Error::Problem(_))
    }
}
