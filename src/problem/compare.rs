//! Compare files: several mechanism problems, one per topology, run for each patient height
//! and seed under their shared rules (`exosynth compare`).
//!
//! ```toml
//! name = "compare-topologies"
//! problems = ["paper-first-synthesis.toml", "paper-second-synthesis.toml"]
//! heights_mm = [1500.0, 1700.0, 1900.0]
//! seeds = [1, 2, 3]
//! evaluations = 2000000   # optional: every run's budget, the same for every topology
//! ```

use super::{Goal, Problem, ProblemError, line_of, parse_problem, read_text, toml_error};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// A validated compare file: its problems, each with the patient's height to be replaced by
/// every height in turn, and the seeds every run is repeated with.
///
/// ```
/// use exosynth::problem::parse_compare;
/// let path = "problems/compare-topologies.toml";
/// let c = parse_compare(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// assert_eq!(c.problems.len(), 4);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Compare {
    /// Name; results go to results/<name>/.
    pub name: String,
    /// One problem per topology, as read.
    pub problems: Vec<Problem>,
    /// The problem files' texts (for their hashes).
    pub texts: Vec<String>,
    /// The patients' heights, mm.
    pub heights_mm: Vec<f64>,
    /// The seeds.
    pub seeds: Vec<u64>,
}

impl Compare {
    /// Problem `i` for a patient of this height and this seed.
    ///
    /// ```
    /// # use exosynth::problem::{parse_compare, Goal};
    /// # let path = "problems/compare-topologies.toml";
    /// let c = parse_compare(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// let p = c.problem(0, 1600.0, 7);
    /// assert_eq!(p.budget.seed, 7);
    /// assert!(matches!(&p.goal, Goal::Leg { patient, .. } if patient.height_mm == Some(1600.0)));
    /// ```
    pub fn problem(&self, i: usize, height_mm: f64, seed: u64) -> Problem {
        let mut p = self.problems[i].clone();
        p.budget.seed = seed;
        if let Goal::Leg { patient, .. } = &mut p.goal {
            patient.height_mm = Some(height_mm);
            patient.thigh_mm = None;
            patient.shank_mm = None;
        }
        p
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCompare {
    name: Option<Spanned<String>>,
    #[allow(dead_code)]
    description: Option<String>,
    problems: Spanned<Vec<Spanned<String>>>,
    heights_mm: Spanned<Vec<f64>>,
    seeds: Option<Spanned<Vec<i64>>>,
    evaluations: Option<Spanned<i64>>,
}

/// Parses a compare file: every problem a leg problem of its own topology, every height a
/// patient every problem's modules can hold.
///
/// ```
/// use exosynth::problem::parse_compare;
/// let path = "problems/compare-topologies.toml";
/// let text = std::fs::read_to_string(path).unwrap();
/// let e = parse_compare(path, &text.replace("1500.0", "900.0")).unwrap_err();
/// assert!(e.to_string().contains("heights_mm"));
/// let e = parse_compare(path, &text.replace("evaluations = 2000000", "evaluations = 0")).unwrap_err();
/// assert!(e.to_string().contains("`evaluations`"));
/// let c = parse_compare(path, &text).unwrap();
/// assert!(c.problems.iter().all(|p| p.budget.evaluations == 2_000_000));
/// ```
pub fn parse_compare(file: impl AsRef<Path>, text: &str) -> Result<Compare, ProblemError> {
    let file = file.as_ref();
    let raw: RawCompare = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let err = |span: std::ops::Range<usize>, key: &str, reason: String| {
        ProblemError::new(file, Some(line_of(text, span.start)), Some(key), reason)
    };
    if raw.problems.get_ref().is_empty() {
        return Err(err(
            raw.problems.span(),
            "problems",
            "list at least one problem".into(),
        ));
    }
    let folder = file.parent().unwrap_or(Path::new(""));
    let (mut problems, mut texts) = (Vec::new(), Vec::new());
    for p in raw.problems.get_ref() {
        let path = folder.join(p.get_ref());
        let t = read_text(&path)?;
        let problem = parse_problem(&path, &t)?;
        if !matches!(problem.goal, Goal::Leg { .. }) {
            return Err(err(
                p.span(),
                "problems",
                format!(
                    "{} has a point target: a comparison is of legs for patients",
                    p.get_ref()
                ),
            ));
        }
        if problems.iter().any(|q: &Problem| q.name == problem.name) {
            return Err(err(
                p.span(),
                "problems",
                format!("{} is listed twice", problem.name),
            ));
        }
        problems.push(problem);
        texts.push(t);
    }
    let heights = raw.heights_mm.get_ref().clone();
    if heights.is_empty() {
        return Err(err(
            raw.heights_mm.span(),
            "heights_mm",
            "list at least one height".into(),
        ));
    }
    for h in &heights {
        let sizes = crate::gait::Patient::from_height("compare", *h)
            .map_err(|e| err(raw.heights_mm.span(), "heights_mm", e.reason.clone()))?;
        for p in &problems {
            if let Goal::Leg {
                femur_range_mm: (flo, fhi),
                tibia_range_mm: (tlo, thi),
                ..
            } = p.goal
            {
                let fits =
                    (flo..=fhi).contains(&sizes.thigh_mm) && (tlo..=thi).contains(&sizes.shank_mm);
                if !fits {
                    return Err(err(
                        raw.heights_mm.span(),
                        "heights_mm",
                        format!(
                            "a {h} mm patient (thigh {:.1}, shank {:.1} mm) does not fit the modules of {}",
                            sizes.thigh_mm, sizes.shank_mm, p.name
                        ),
                    ));
                }
            }
        }
    }
    let seeds = match &raw.seeds {
        None => vec![1],
        Some(s) => {
            if s.get_ref().is_empty() || s.get_ref().iter().any(|v| *v < 0) {
                return Err(err(s.span(), "seeds", "list whole numbers >= 0".into()));
            }
            s.get_ref().iter().map(|v| *v as u64).collect()
        }
    };
    if let Some(e) = &raw.evaluations {
        if *e.get_ref() <= 0 {
            return Err(err(
                e.span(),
                "evaluations",
                "must be a whole number > 0".into(),
            ));
        }
        for p in &mut problems {
            p.budget.evaluations = *e.get_ref() as u64;
        }
    }
    let name = super::folder_name(file, text, raw.name, "compare")?;
    Ok(Compare {
        name,
        problems,
        texts,
        heights_mm: heights,
        seeds,
    })
}
