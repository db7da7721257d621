//! The library's error type. Bad input is one bottom-layer type ([`ProblemError`] in
//! [`crate::input`]: the file, the line, the key and the reason) and exits 2; reading,
//! writing, the solver and the plots each have their own case and exit 1. A design that merely performs badly, or a solver run
//! that stops short, is a value with its status, not an error.

use crate::input::ProblemError;
use std::path::PathBuf;

/// Everything that can go wrong in a command.
///
/// ```
/// use exosynth::{Error, problem::ProblemError};
/// let e: Error = ProblemError::new("p.toml", Some(2), Some("AB"), "must be > 0").into();
/// assert_eq!(e.exit_code(), 2);
/// assert_eq!(e.to_string(), "p.toml:2: `AB`: must be > 0");
/// ```
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem, data or result file the user gave was refused.
    #[error(transparent)]
    Input(#[from] ProblemError),
    /// A file the command needs could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A result file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The search could not run (not the user's input: a fault of the solver or its setup).
    #[error("solver: {0}")]
    Solver(String),
    /// A sweep's shards do not hold every job yet (a merge refused): which shards and jobs
    /// are missing. Exit code 4.
    #[error("{}: incomplete: {what}", path.display())]
    Incomplete {
        /// The folder that was to be merged into.
        path: PathBuf,
        /// What is missing.
        what: String,
    },
    /// A plot could not be drawn.
    #[error("plot {name}: {reason}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// What the plotting library said.
        reason: crate::report::plots::PlotError,
    },
}

impl Error {
    /// The process exit code the README gives for this error: 2 for bad input, 4 for a merge
    /// of an incomplete sweep, 1 otherwise.
    ///
    /// ```
    /// use exosynth::Error;
    /// let plot = exosynth::report::plots::PlotError("x".into());
    /// assert_eq!(Error::Plot { name: "a.svg".into(), reason: plot }.exit_code(), 1);
    /// assert_eq!(Error::Solver("no start".into()).exit_code(), 1);
    /// ```
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => 2,
            Error::Incomplete { .. } => 4,
            Error::Read { .. } | Error::Write { .. } | Error::Solver(_) | Error::Plot { .. } => 1,
        }
    }

    /// True for errors caused by the user's input (as opposed to the machine).
    ///
    /// ```
    /// use exosynth::Error;
    /// assert!(!Error::Solver("x".into()).is_bad_input());
    /// ```
    pub fn is_bad_input(&self) -> bool {
        self.exit_code() == 2
    }
}
