//! A patient as a problem file or the command line describes one, resolved into the target.

use super::ProblemError;
use crate::gait::opensim::Side;
use crate::gait::{GaitTable, Patient, Target, ThighReference};

/// Phases per cycle of a table imported from gait-lab files named in a problem (as `gait
/// import` writes by default).
pub const LAB_SAMPLES: usize = 50;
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
    /// A patient's gait-lab files (C3D, OpenSim), one side, imported and pooled into a table
    /// (see [`crate::gait::lab`]).
    Lab {
        /// The files.
        files: Vec<PathBuf>,
        /// Which leg.
        side: Side,
        /// The C3D files' angle labels.
        labels: crate::gait::c3d::AngleLabels,
    },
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
            GaitSource::Lab {
                files,
                side,
                labels,
            } => {
                let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
                format!(
                    "{} ({} side{})",
                    names.join(", "),
                    if *side == Side::Left { "left" } else { "right" },
                    if labels.explicit {
                        format!(", angle labels '{}'", labels.template())
                    } else {
                        String::new()
                    }
                )
            }
        }
    }

    /// The source of `files`: one gait table, or gait-lab files of one `side` (which they
    /// then need). The reason is for the caller to place.
    ///
    /// ```
    /// use exosynth::problem::GaitSource;
    /// use exosynth::gait::opensim::Side;
    /// assert!(matches!(GaitSource::of_files(vec!["g.csv".into()], None), Ok(GaitSource::File(_))));
    /// assert!(GaitSource::of_files(vec!["t.c3d".into()], None).unwrap_err().contains("side"));
    /// let lab = GaitSource::of_files(vec!["a.c3d".into(), "b.mot".into()], Some(Side::Left)).unwrap();
    /// assert!(matches!(lab, GaitSource::Lab { .. }));
    /// ```
    pub fn of_files(files: Vec<PathBuf>, side: Option<Side>) -> Result<GaitSource, String> {
        let lab = files
            .iter()
            .filter(|f| crate::gait::lab::is_lab_file(f))
            .count();
        match (files.len(), lab, side) {
            (0, _, _) => Err("no gait file named".into()),
            (1, 0, None) => Ok(GaitSource::File(
                files.into_iter().next().unwrap_or_default(),
            )),
            (_, 0, Some(_)) => {
                Err("`side` is for gait-lab files (.c3d, .mot, .sto), not gait tables".into())
            }
            (n, 0, None) => Err(format!(
                "{n} gait tables: give one (several files pool gait-lab trials only)"
            )),
            (n, l, _) if l < n => Err(
                "mixes gait tables and gait-lab files: give one table, or lab files only".into(),
            ),
            (_, _, None) => Err("gait-lab files need a `side`: \"left\" or \"right\"".into()),
            (_, _, Some(side)) => Ok(GaitSource::Lab {
                files,
                side,
                labels: Default::default(),
            }),
        }
    }

    /// Lab files imported as a problem reads them (the knee's sign found from the data,
    /// [`LAB_SAMPLES`] phases); `None` for a gait table.
    ///
    /// ```
    /// use exosynth::problem::GaitSource;
    /// assert!(GaitSource::Normative.import().unwrap().is_none());
    /// ```
    pub fn import(&self) -> Result<Option<crate::gait::lab::LabImport>, ProblemError> {
        match self {
            GaitSource::Lab {
                files,
                side,
                labels,
            } => {
                let options = crate::gait::lab::LabOptions {
                    labels: labels.clone(),
                    samples: LAB_SAMPLES,
                    ..crate::gait::lab::LabOptions::new(*side)
                };
                crate::gait::lab::import_lab(files, &options).map(Some)
            }
            _ => Ok(None),
        }
    }

    /// The same source with C3D angle labels `labels`; the reason, for the caller to place,
    /// when it is not gait-lab files.
    ///
    /// ```
    /// use exosynth::problem::GaitSource;
    /// use exosynth::gait::c3d::AngleLabels;
    /// assert!(GaitSource::Normative.with_labels(AngleLabels::default()).is_err());
    /// ```
    pub fn with_labels(self, labels: crate::gait::c3d::AngleLabels) -> Result<GaitSource, String> {
        match self {
            GaitSource::Lab { files, side, .. } => Ok(GaitSource::Lab {
                files,
                side,
                labels,
            }),
            _ => Err("angle labels are for gait-lab files (.c3d), not gait tables".into()),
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
            GaitSource::Lab { .. } => {
                let lab = self
                    .import()?
                    .ok_or_else(|| ProblemError::new("gait", None, None, "not gait-lab files"))?;
                // as the CSV a results folder keeps, so that the folder re-checks exactly
                let text = lab.averaged.table.to_csv(&[]);
                GaitTable::parse(&lab.averaged.table.source, &text)
            }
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

/// Checks that the femur and tibia modules' ranges hold a patient's thigh and shank; the
/// refusal names `source` and the module (`modules.AF`, say, by the names given).
///
/// ```
/// use exosynth::problem::{GaitSource, PatientSpec, modules_hold};
/// use exosynth::gait::ThighReference;
/// let spec = PatientSpec { source: "command line".into(), height_mm: Some(2100.0), thigh_mm: None,
///     shank_mm: None, gait: GaitSource::Normative, reference: ThighReference::Pelvis };
/// let e = modules_hold(&spec, ("modules.AF", (350.0, 500.0)), ("modules.FM", (350.0, 550.0))).unwrap_err();
/// assert!(e.to_string().contains("cannot hold the patient's thigh"));
/// ```
pub fn modules_hold(
    spec: &PatientSpec,
    femur: (&str, (f64, f64)),
    tibia: (&str, (f64, f64)),
) -> Result<(), ProblemError> {
    let sizes = spec.patient()?;
    for ((key, (lo, hi)), need, what) in [
        (femur, sizes.thigh_mm, "thigh"),
        (tibia, sizes.shank_mm, "shank"),
    ] {
        if !(lo..=hi).contains(&need) {
            return Err(ProblemError::new(
                &spec.source,
                None,
                Some(key),
                format!(
                    "the module's range [{lo}, {hi}] mm cannot hold the patient's {what} of {need} mm"
                ),
            ));
        }
    }
    Ok(())
}
