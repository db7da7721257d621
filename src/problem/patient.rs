//! A patient as a problem file or the command line describes one, resolved into the target.

use super::ProblemError;
use crate::gait::{GaitTable, Patient, Target, ThighReference};
use std::path::PathBuf;

/// Where a patient's gait table comes from.
///
/// ```
/// use exosynth::problem::GaitSource;
/// assert_eq!(GaitSource::Normative.describe(), "built-in normative table");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GaitSource {
    /// The normative table built into the binary (a copy of problems/gait/normative.csv).
    Normative,
    /// A gait table file.
    File(PathBuf),
}

impl GaitSource {
    /// A short description for reports.
    ///
    /// ```
    /// use exosynth::problem::GaitSource;
    /// assert_eq!(GaitSource::File("g.csv".into()).describe(), "g.csv");
    /// ```
    pub fn describe(&self) -> String {
        match self {
            GaitSource::Normative => "built-in normative table".into(),
            GaitSource::File(p) => p.display().to_string(),
        }
    }

    /// Loads the table.
    ///
    /// ```
    /// use exosynth::problem::GaitSource;
    /// assert_eq!(GaitSource::Normative.load().unwrap().len(), 50);
    /// assert!(GaitSource::File("no/such.csv".into()).load().is_err());
    /// ```
    pub fn load(&self) -> Result<GaitTable, ProblemError> {
        match self {
            GaitSource::Normative => {
                GaitTable::parse("built-in normative gait", crate::gait::NORMATIVE_CSV)
            }
            GaitSource::File(p) => GaitTable::from_path(p),
        }
    }
}

/// A patient as described: sizes, gait and the reference of thigh angles.
///
/// ```
/// use exosynth::problem::{GaitSource, PatientSpec};
/// use exosynth::gait::ThighReference;
/// let spec = PatientSpec {
///     source: "cli".into(), height_mm: Some(1750.0), thigh_mm: None, shank_mm: None,
///     gait: GaitSource::Normative, reference: ThighReference::Pelvis,
/// };
/// assert_eq!(spec.target().unwrap().len(), 50);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PatientSpec {
    /// The file (or `command line`) that described it, for messages.
    pub source: PathBuf,
    /// Body height, mm.
    pub height_mm: Option<f64>,
    /// Measured thigh, mm.
    pub thigh_mm: Option<f64>,
    /// Measured shank, mm.
    pub shank_mm: Option<f64>,
    /// The gait table.
    pub gait: GaitSource,
    /// What the table's hip flexion is relative to.
    pub reference: ThighReference,
}

impl PatientSpec {
    /// The patient's sizes, checked against the plausible limits.
    ///
    /// ```
    /// use exosynth::problem::{GaitSource, PatientSpec};
    /// use exosynth::gait::ThighReference;
    /// let spec = PatientSpec {
    ///     source: "p.toml".into(), height_mm: Some(3000.0), thigh_mm: None, shank_mm: None,
    ///     gait: GaitSource::Normative, reference: ThighReference::Pelvis,
    /// };
    /// assert!(spec.patient().unwrap_err().to_string().contains("outside the plausible"));
    /// ```
    pub fn patient(&self) -> Result<Patient, ProblemError> {
        Patient::new(&self.source, self.height_mm, self.thigh_mm, self.shank_mm)
    }

    /// The target: sizes, gait table and reference together.
    ///
    /// ```
    /// use exosynth::problem::{GaitSource, PatientSpec};
    /// use exosynth::gait::ThighReference;
    /// let spec = PatientSpec {
    ///     source: "p.toml".into(), height_mm: Some(1700.0), thigh_mm: None, shank_mm: None,
    ///     gait: GaitSource::Normative, reference: ThighReference::Vertical,
    /// };
    /// assert!(spec.target().is_ok()); // the normative table has pelvic tilt
    /// ```
    pub fn target(&self) -> Result<Target, ProblemError> {
        Target::new(self.patient()?, &self.gait.load()?, self.reference)
    }
}
