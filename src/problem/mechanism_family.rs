//! One frame for many patients, on any leg topology: the family file of
//! [`crate::problem::family`] whose `problem` names a topology file. Every dimension the
//! problem searches or fixes is shared by the device; only the femur and tibia modules are set
//! per patient, to the patient's thigh and shank. The paper leg's sliding pivots
//! (`[adjustments]`) have no counterpart in a topology file, so such a family has none.
//!
//! ```toml
//! name = "family-stephenson-1700-1800"
//! problem = "stephenson-leg-synthesis.toml"   # names topologies/stephenson-leg.toml
//! aggregate = "worst"
//! evaluations = 1000000
//!
//! [patients]
//! heights_mm = { from = 1700.0, to = 1800.0, step = 50.0 }
//! ```

use super::family::{Aggregate, family_head, sizes_in_range};
use super::{Goal, MechanismProblem, ProblemError, parse_mechanism_problem};
use crate::gait::Patient;
use crate::problem::SweepPatient;
use std::path::{Path, PathBuf};

/// A validated family of a topology file.
///
/// ```
/// # let file = std::path::Path::new("problems/family-stephenson-1700-1800.toml");
/// let f = exosynth::problem::parse_mechanism_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// assert_eq!(f.problem.topology.name, "stephenson-leg");
/// assert_eq!(f.patients.len(), f.sizes.len());
/// ```
#[derive(Debug, Clone)]
pub struct MechanismFamily {
    /// Name; results go to results/<name>/.
    pub name: String,
    /// The mechanism problem it shares (its own patient is not used, its gait and thigh
    /// reference are, for a patient without a gait of its own).
    pub problem: MechanismProblem,
    /// The problem file.
    pub problem_file: PathBuf,
    /// The family file itself.
    pub file: PathBuf,
    /// The patients.
    pub patients: Vec<SweepPatient>,
    /// Each patient's sizes, in order.
    pub sizes: Vec<Patient>,
    /// The objective over patients.
    pub aggregate: Aggregate,
    /// A patient is served when feasible and at or under this path RMS, mm.
    pub threshold_mm: Option<f64>,
    /// Each patient's weight (> 0).
    pub weights: Vec<f64>,
}

/// Whether a family file's problem names a topology file (then it is a [`MechanismFamily`]);
/// `None` when the family file cannot be read as one.
///
/// ```
/// # use std::path::Path;
/// let yes = Path::new("problems/family-stephenson-1700-1800.toml");
/// let no = Path::new("problems/family-1500-1900.toml");
/// let read = |p: &Path| std::fs::read_to_string(p).unwrap();
/// assert!(exosynth::problem::family_names_topology(yes, &read(yes)));
/// assert!(!exosynth::problem::family_names_topology(no, &read(no)));
/// ```
pub fn family_names_topology(file: &Path, text: &str) -> bool {
    family_head(file, text).is_ok_and(|h| super::names_topology(&h.problem_text))
}

/// Parses a family file whose problem names a topology file, and everything it names.
/// Refuses `[adjustments]` (the paper leg's sliding pivots), a problem whose goal is target
/// points, and a module range that cannot reach a patient's segment, naming the patient.
///
/// ```
/// # let dir = std::env::temp_dir().join("exosynth-doc-mfamily");
/// # std::fs::create_dir_all(dir.join("topologies")).unwrap();
/// # for f in ["stephenson-leg-synthesis.toml", "topologies/stephenson-leg.toml"] {
/// #     std::fs::copy(format!("problems/{f}"), dir.join(f)).unwrap();
/// # }
/// # let text = std::fs::read_to_string("problems/stephenson-leg-synthesis.toml").unwrap()
/// #     .lines().filter(|l| !l.starts_with("seed_designs")).collect::<Vec<_>>().join("\n");
/// # std::fs::write(dir.join("stephenson-leg-synthesis.toml"), text).unwrap();
/// let file = dir.join("f.toml");
/// let text = "problem = \"stephenson-leg-synthesis.toml\"\n[patients]\nheights_mm = { from = 1700.0, to = 1800.0, step = 100.0 }\n[adjustments]\nAB = { travel_mm = 20.0 }\n";
/// let e = exosynth::problem::parse_mechanism_family(&file, text).unwrap_err();
/// assert_eq!(e.key.as_deref(), Some("adjustments"));
/// ```
pub fn parse_mechanism_family(file: &Path, text: &str) -> Result<MechanismFamily, ProblemError> {
    let head = family_head(file, text)?;
    if head.has_adjustments() {
        return Err(ProblemError::new(
            file,
            head.adjustments_line(text),
            Some("adjustments"),
            "the sliding pivots AB, FG and D are the paper leg's; a family of a topology file sets only its femur and tibia modules per patient",
        ));
    }
    if let Some(p) = head.patients.iter().find(|p| p.gait.is_some()) {
        return Err(ProblemError::new(
            file,
            None,
            Some("patients"),
            format!(
                "patient {} has a gait of its own: a topology family fits every patient to its problem's gait (a sweep fits each patient's own)",
                p.id
            ),
        ));
    }
    let mut problem = parse_mechanism_problem(&head.problem_file, &head.problem_text)?;
    if let Some(e) = head.evaluations {
        problem.budget.evaluations = e;
    }
    let Goal::Leg {
        femur_range_mm,
        tibia_range_mm,
        ..
    } = &problem.goal
    else {
        return Err(ProblemError::new(
            file,
            None,
            Some("problem"),
            format!(
                "{} has target points, not a patient: a family needs a leg",
                head.problem_file.display()
            ),
        ));
    };
    let (femur, tibia) = problem
        .topology
        .roles
        .map(|r| {
            (
                problem.topology.dimensions[r.femur].0.clone(),
                problem.topology.dimensions[r.tibia].0.clone(),
            )
        })
        .unwrap_or_default();
    let sizes = sizes_in_range(
        &head.problem_file,
        file,
        &head.patients,
        (&femur, &tibia),
        (*femur_range_mm, *tibia_range_mm),
    )?;
    Ok(MechanismFamily {
        name: head.name,
        problem,
        problem_file: head.problem_file,
        file: file.to_path_buf(),
        patients: head.patients,
        sizes,
        aggregate: head.aggregate,
        threshold_mm: head.threshold_mm,
        weights: head.weights,
    })
}
