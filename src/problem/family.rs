//! One frame for many patients, on any leg topology: every dimension the problem searches or
//! fixes is shared by the whole device; for each patient the femur and tibia modules are set
//! by rule to the patient's thigh and shank, and any adjustments the file declares (by the
//! topology's dimension names: a pivot sliding on its link, a telescoping link, a point on a
//! slot) are set by an inner optimisation within their travel. The search's objective is the
//! worst, the mean or a percentile of the patients' path RMS (mean and percentile weighted over
//! the patients as the file says), under every patient's constraints.
//!
//! ```toml
//! name = "family-1500-1900"
//! problem = "leg-synthesis.toml"   # the topology, bounds, modules' ranges and constraints
//! aggregate = "worst"              # or "mean", "percentile" with percentile = 90, or
//!                                  # "served" (the share within the threshold, then the worst)
//! path_rms_threshold_mm = 70.0     # a patient is served when feasible and under this
//! evaluations = 2000000
//!
//! [patients]
//! heights_mm = { from = 1500.0, to = 1900.0, step = 50.0 }
//!
//! [weighting]                      # optional; without it every patient counts the same
//! normal = { mean_mm = 1700.0, sd_mm = 100.0 }   # or weights = [...], one per patient
//!
//! [adjustments]                    # optional; each centre is a shared dimension, within the
//!                                  # problem's bounds
//! AB = { travel_mm = 40.0 }        # a length: B slides on its link (kind = "slide")
//! CG = { kind = "telescope", travel_mm = 20.0 }   # a link that telescopes
//! D = { slot_deg = 90.0, travel_mm = 40.0 }       # a point on a slotted bracket
//! # an angle (a "turn", on a topology with one): offset_C_deg = { travel_deg = 10.0 }
//! ```

use super::cohort::{RawPatients, SweepPatient, patients_of};
use super::{
    Adjustment, Problem, ProblemError, line_of, parse_problem, positions_from, read_text,
    toml_error,
};
use crate::fit::Constraints;
use crate::gait::Patient;
use crate::linkage::{DimensionKind, Topology};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A validated family problem.
#[derive(Debug, Clone)]
pub struct Family {
    /// Name; results go to results/<name>/.
    pub name: String,
    /// The problem it shares (its own patient is not used; its gait and thigh reference are,
    /// for a patient without a gait of its own).
    pub problem: Problem,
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
    /// Each patient's weight in a mean, a percentile and the share served (> 0).
    pub weights: Vec<f64>,
    /// The per-patient adjustments besides the modules, in the topology's dimension order; the
    /// problem's bounds hold each one's centre.
    pub adjustments: Vec<Adjustment>,
    /// The femur and tibia modules' positions, lengths in mm ascending (`None`: any length
    /// within the module's range).
    pub module_positions: [Option<Vec<f64>>; 2],
    /// The adjustments `family --plan` may add (`[plan]`), in the topology's order: none
    /// without a `[plan]`.
    pub plan_candidates: Vec<Adjustment>,
    /// The workshop tolerance every patient's design is built with in a Monte Carlo study
    /// after the search (`[tolerance]`), if any.
    pub tolerance: Option<WorkshopTolerance>,
    /// The constraints a built device is judged by: the problem's own. The search's
    /// (`problem`'s) are these made stricter by the tolerance's margin, if it has one.
    pub built_constraints: Constraints,
}

/// `[tolerance]` of a family file: each patient's design built `samples` times with uniform
/// errors of +-`mm` on every length and coordinate and +-`deg` on every angle. With a
/// `margin`, the search meets every constraint that much more strictly (deg or mm, as
/// [`Constraints::tightened`](crate::fit::Constraints::tightened)), while the built samples
/// are judged by the problem's own constraints: an optimum sits on its constraints, and a
/// device designed on them leaves the workshop's errors no room.
///
/// ```toml
/// [tolerance]
/// mm = 0.5
/// deg = 0.2
/// samples = 200
/// margin = 0.5
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkshopTolerance {
    /// The error bound on lengths and coordinates, mm.
    pub mm: f64,
    /// On angles, deg.
    #[serde(default)]
    pub deg: f64,
    /// Samples per patient.
    #[serde(default = "default_tolerance_samples")]
    pub samples: usize,
    /// How much stricter the search makes every constraint, deg or mm (0: none).
    #[serde(default)]
    pub margin: f64,
}

fn default_tolerance_samples() -> usize {
    200
}

impl Family {
    /// Whether any setting is made in discrete positions, so that each patient's settings are
    /// found by a search over them.
    ///
    /// ```
    /// let file = std::path::Path::new("problems/family-1500-1900-adjustable.toml");
    /// let f = exosynth::problem::parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// assert!(!f.discrete());
    /// ```
    pub fn discrete(&self) -> bool {
        self.module_positions.iter().any(Option::is_some)
            || self.adjustments.iter().any(|a| a.positions.is_some())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFamily {
    name: Option<Spanned<String>>,
    description: Option<String>,
    problem: Spanned<String>,
    aggregate: Option<Spanned<String>>,
    percentile: Option<f64>,
    path_rms_threshold_mm: Option<f64>,
    evaluations: Option<u64>,
    patients: RawPatients,
    weighting: Option<RawWeighting>,
    adjustments: Option<Spanned<RawAdjustments>>,
    modules: Option<std::collections::BTreeMap<String, Spanned<RawPositions>>>,
    plan: Option<Spanned<RawPlan>>,
    tolerance: Option<Spanned<WorkshopTolerance>>,
}

/// `[plan]`: the adjustments `family --plan K` chooses from: those listed under
/// `[plan.candidates]`, and with `every`, each length and point of the topology besides the
/// modules and the file's own adjustments, with that travel (a length whose bounds cannot
/// take it left out).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlan {
    every: Option<Spanned<RawAdjustment>>,
    candidates: Option<RawAdjustments>,
}

/// A module's positions in a family file: every `pitch_mm` from its range's low end, or a
/// list of lengths.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPositions {
    pitch_mm: Option<f64>,
    positions_mm: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWeighting {
    normal: Option<Spanned<RawNormal>>,
    weights: Option<Spanned<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNormal {
    mean_mm: f64,
    sd_mm: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAdjustment {
    kind: Option<String>,
    travel_mm: Option<f64>,
    travel_deg: Option<f64>,
    slot_deg: Option<f64>,
    pitch_mm: Option<f64>,
    positions_mm: Option<Vec<f64>>,
    pitch_deg: Option<f64>,
    positions_deg: Option<Vec<f64>>,
}

impl RawAdjustment {
    /// Whether it gives an angle's keys (`travel_deg`, `pitch_deg`, `positions_deg`) and
    /// whether a length's or a point's (`*_mm`).
    fn units(&self) -> (bool, bool) {
        let deg =
            self.travel_deg.is_some() || self.pitch_deg.is_some() || self.positions_deg.is_some();
        let mm = self.travel_mm.is_some() || self.pitch_mm.is_some() || self.positions_mm.is_some();
        (deg, mm)
    }

    /// The adjustment `name` of `topology` these keys describe: an angle's in degrees, any
    /// other's in millimetres (the reason of a refusal names the key to give).
    fn adjustment(&self, topology: &Topology, name: &str) -> Result<Adjustment, String> {
        let angle = topology
            .dimensions
            .iter()
            .any(|(n, k)| n == name && *k == DimensionKind::AngleDeg);
        let (travel, pitch, list) = match (angle, self.units()) {
            (true, (_, true)) => {
                return Err(format!(
                    "{name} is an angle: give travel_deg (and pitch_deg or positions_deg), not *_mm"
                ));
            }
            (false, (true, _)) => {
                return Err(format!(
                    "{name} is not an angle: give travel_mm (and pitch_mm or positions_mm), not *_deg"
                ));
            }
            (true, _) => (
                self.travel_deg,
                self.pitch_deg,
                self.positions_deg.as_deref(),
            ),
            (false, _) => (self.travel_mm, self.pitch_mm, self.positions_mm.as_deref()),
        };
        let Some(travel) = travel else {
            return Err(format!(
                "give its travel: travel_{}",
                if angle { "deg" } else { "mm" }
            ));
        };
        Adjustment::of(topology, name, self.kind.as_deref(), travel, self.slot_deg)
            .and_then(|a| a.with_positions(pitch, list))
    }
}

type RawAdjustments = std::collections::BTreeMap<String, Spanned<RawAdjustment>>;

/// What every family file gives, whichever problem it shares: the problem file and its text,
/// the patients, the objective over them and their weights.
pub(crate) struct FamilyHead {
    pub name: String,
    pub problem_file: PathBuf,
    pub problem_text: String,
    pub evaluations: Option<u64>,
    pub aggregate: Aggregate,
    pub threshold_mm: Option<f64>,
    pub patients: Vec<SweepPatient>,
    pub weights: Vec<f64>,
    /// The `[adjustments]` table, where the file has one.
    adjustments: Option<Spanned<RawAdjustments>>,
    /// The `[modules]` table of positions, where the file has one.
    modules: Option<std::collections::BTreeMap<String, Spanned<RawPositions>>>,
    /// The `[plan]` table, where the file has one.
    plan: Option<Spanned<RawPlan>>,
    /// The `[tolerance]` table, where the file has one.
    tolerance: Option<Spanned<WorkshopTolerance>>,
}

/// Reads a family file's own keys and the problem file's text (not yet parsed).
pub(crate) fn family_head(file: &Path, text: &str) -> Result<FamilyHead, ProblemError> {
    let raw: RawFamily = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let _ = raw.description;
    let dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let problem_file = dir.join(raw.problem.get_ref());
    let problem_text = read_text(&problem_file).map_err(|e| ProblemError {
        line: at(raw.problem.span()),
        ..e
    })?;
    if raw.evaluations == Some(0) {
        return Err(ProblemError::new(
            file,
            None,
            Some("evaluations"),
            "must be > 0",
        ));
    }
    let aggregate = match raw
        .aggregate
        .as_ref()
        .map(|a| (a.get_ref().as_str(), a.span()))
    {
        None | Some(("worst", _)) => Aggregate::Worst,
        Some(("mean", _)) => Aggregate::Mean,
        Some(("percentile", span)) => match raw.percentile {
            Some(p) if (0.0..=100.0).contains(&p) && p > 0.0 => Aggregate::Percentile(p),
            _ => {
                return Err(ProblemError::new(
                    file,
                    at(span),
                    Some("percentile"),
                    "give percentile = a number in (0, 100]",
                ));
            }
        },
        Some(("served", span)) => match raw.path_rms_threshold_mm {
            Some(t) if t.is_finite() && t > 0.0 => Aggregate::Served { threshold_mm: t },
            _ => {
                return Err(ProblemError::new(
                    file,
                    at(span),
                    Some("path_rms_threshold_mm"),
                    "aggregate = \"served\" counts the patients within path_rms_threshold_mm: give it, a number > 0",
                ));
            }
        },
        Some((other, span)) => {
            return Err(ProblemError::new(
                file,
                at(span),
                Some("aggregate"),
                format!("\"worst\", \"mean\", \"percentile\" or \"served\", got {other:?}"),
            ));
        }
    };
    let mut inputs = Vec::new();
    let patients = patients_of(file, text, &raw.patients, &dir, &mut inputs)?;
    if patients.len() > MAX_PATIENTS {
        return Err(ProblemError::new(
            file,
            None,
            Some("patients"),
            format!("a family serves at most {} patients", MAX_PATIENTS),
        ));
    }
    let weights = weights_of(file, text, raw.weighting.as_ref(), &patients)?;
    let name = crate::problem::folder_name(file, text, raw.name, "family")?;
    Ok(FamilyHead {
        name,
        problem_file,
        problem_text,
        evaluations: raw.evaluations,
        aggregate,
        threshold_mm: raw.path_rms_threshold_mm,
        patients,
        weights,
        adjustments: raw.adjustments,
        modules: raw.modules,
        plan: raw.plan,
        tolerance: raw.tolerance,
    })
}

/// Each patient's sizes, refusing a module range that cannot reach a patient's segment (named
/// by the problem's femur and tibia modules).
pub(crate) fn sizes_in_range(
    problem_file: &Path,
    file: &Path,
    patients: &[SweepPatient],
    (femur, tibia): (&str, &str),
    (f, t): ((f64, f64), (f64, f64)),
) -> Result<Vec<Patient>, ProblemError> {
    let mut sizes = Vec::new();
    for p in patients {
        let s = Patient::new(file, p.height_mm, p.thigh_mm, p.shank_mm)?;
        if !(f.0..=f.1).contains(&s.thigh_mm) || !(t.0..=t.1).contains(&s.shank_mm) {
            return Err(ProblemError::new(
                problem_file,
                None,
                Some("modules"),
                format!(
                    "the adjustment ranges {femur} {f:?} and {tibia} {t:?} mm cannot reach patient {}'s thigh {:.2} and shank {:.2} mm",
                    p.id, s.thigh_mm, s.shank_mm
                ),
            ));
        }
        sizes.push(s);
    }
    Ok(sizes)
}

/// Parses a family file and everything it names. Refuses a problem whose goal is target
/// points, a module range that cannot reach a patient's segment (naming the patient), and an
/// adjustment that names no adjustable dimension, has no travel, or would take a length to
/// zero, naming `adjustments.<name>` and its line.
///
/// ```
/// let file = std::path::Path::new("problems/family-1500-1900-adjustable.toml");
/// let f = exosynth::problem::parse_family(file, &std::fs::read_to_string(file).unwrap()).unwrap();
/// let names: Vec<&str> = f.adjustments.iter().map(|a| a.name.as_str()).collect();
/// assert_eq!(names, ["AB", "FG", "D"]); // in the topology's order
/// assert_eq!(f.problem.topology.name, "paper-second");
/// ```
pub fn parse_family(file: &Path, text: &str) -> Result<Family, ProblemError> {
    let head = family_head(file, text)?;
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let mut problem = parse_problem(&head.problem_file, &head.problem_text)?;
    if let Some(e) = head.evaluations {
        problem.budget.evaluations = e;
    }
    let Some((femur_range, tibia_range)) = problem.module_ranges() else {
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
    let names = problem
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
        (&names.0, &names.1),
        (femur_range, tibia_range),
    )?;
    let mut adjustments = Vec::new();
    for (name, raw) in head.adjustments.iter().flat_map(|a| a.get_ref().iter()) {
        let key = format!("adjustments.{name}");
        let refuse = |reason: String| ProblemError::new(file, at(raw.span()), Some(&key), reason);
        let adjustment = raw
            .get_ref()
            .adjustment(&problem.topology, name)
            .map_err(refuse)?;
        adjustment
            .check(&problem.dimensions)
            .map_err(|reason| refuse(format!("{reason} in {}", head.problem_file.display())))?;
        adjustments.push(adjustment);
    }
    let mut plan_candidates = Vec::new();
    if let Some(plan) = &head.plan {
        let taken = |n: &str| adjustments.iter().any(|a: &Adjustment| a.name == n);
        for (name, raw) in plan.get_ref().candidates.iter().flatten() {
            let key = format!("plan.candidates.{name}");
            let refuse =
                |reason: String| ProblemError::new(file, at(raw.span()), Some(&key), reason);
            if taken(name) {
                return Err(refuse(format!(
                    "{name} is already one of the file's [adjustments]: the plan adds to them"
                )));
            }
            let a = raw
                .get_ref()
                .adjustment(&problem.topology, name)
                .map_err(refuse)?;
            a.check(&problem.dimensions)
                .map_err(|reason| refuse(format!("{reason} in {}", head.problem_file.display())))?;
            plan_candidates.push(a);
        }
        if let Some(every) = &plan.get_ref().every {
            let r = every.get_ref();
            let refuse = |reason: String| {
                ProblemError::new(file, at(every.span()), Some("plan.every"), reason)
            };
            if r.kind.is_some() {
                return Err(refuse(
                    "every length is a slide and every point a slot: give kind per candidate under [plan.candidates]".into(),
                ));
            }
            if r.travel_mm.is_none() && r.travel_deg.is_none() {
                return Err(refuse(
                    "give travel_mm (every length and point) or travel_deg (every angle), or both"
                        .into(),
                ));
            }
            let slot_deg = r.slot_deg.unwrap_or(90.0);
            let t = &problem.topology;
            let roles: Vec<usize> = t.roles.iter().flat_map(|r| [r.femur, r.tibia]).collect();
            for (i, (name, kind)) in t.dimensions.iter().enumerate() {
                // lengths and points where the file gives a travel in mm, angles in deg
                let base = match kind {
                    DimensionKind::Length if !roles.contains(&i) && r.travel_mm.is_some() => {
                        name.as_str()
                    }
                    DimensionKind::PointX if r.travel_mm.is_some() => name.trim_end_matches(".x"),
                    DimensionKind::AngleDeg if r.travel_deg.is_some() => name.as_str(),
                    _ => continue,
                };
                // a dimension the problem fixes is a part the device does not search
                let fixed = |n: &str| {
                    t.dimensions
                        .iter()
                        .position(|(d, _)| d == n)
                        .is_some_and(|j| {
                            matches!(problem.dimensions[j], super::Dimension::Fixed(_))
                        })
                };
                let fixed_point = *kind == DimensionKind::PointX
                    && fixed(&format!("{base}.x"))
                    && fixed(&format!("{base}.y"));
                if taken(base)
                    || plan_candidates.iter().any(|a| a.name == base)
                    || (*kind != DimensionKind::PointX && fixed(base))
                    || fixed_point
                {
                    continue;
                }
                let a = match kind {
                    DimensionKind::AngleDeg => RawAdjustment {
                        travel_mm: None,
                        pitch_mm: None,
                        positions_mm: None,
                        slot_deg: None,
                        kind: None,
                        travel_deg: r.travel_deg,
                        pitch_deg: r.pitch_deg,
                        positions_deg: r.positions_deg.clone(),
                    },
                    _ => RawAdjustment {
                        travel_deg: None,
                        pitch_deg: None,
                        positions_deg: None,
                        slot_deg: (*kind == DimensionKind::PointX).then_some(slot_deg),
                        kind: None,
                        travel_mm: r.travel_mm,
                        pitch_mm: r.pitch_mm,
                        positions_mm: r.positions_mm.clone(),
                    },
                }
                .adjustment(t, base)
                .map_err(&refuse)?;
                if a.check(&problem.dimensions).is_ok() {
                    plan_candidates.push(a);
                }
            }
        }
        if plan_candidates.is_empty() {
            return Err(ProblemError::new(
                file,
                at(plan.span()),
                Some("plan"),
                "names no candidate: list [plan.candidates] or give every = { travel_mm = ... } (or travel_deg)",
            ));
        }
        plan_candidates.sort_by_key(|a| a.moves.first().map_or(usize::MAX, |m| m.0));
    }
    let tolerance = match &head.tolerance {
        None => None,
        Some(t) => {
            let w = *t.get_ref();
            let bad = |key: &str, reason: &str| {
                ProblemError::new(file, at(t.span()), Some(key), reason.to_string())
            };
            if !(w.mm.is_finite() && w.mm >= 0.0) {
                return Err(bad("tolerance.mm", "a tolerance is a number >= 0"));
            }
            if !(w.deg.is_finite() && w.deg >= 0.0) {
                return Err(bad("tolerance.deg", "a tolerance is a number >= 0"));
            }
            if !(1..=100_000).contains(&w.samples) {
                return Err(bad("tolerance.samples", "from 1 to 100000 samples"));
            }
            let c = problem.constraints();
            // the narrowest room a margin takes from: the ROM tolerance and half of each band
            let room = c
                .rom_tolerance_deg
                .min(0.5 * (c.knee_flexion_deg.1 - c.knee_flexion_deg.0))
                .min(0.5 * (c.hip_flexion_deg.1 - c.hip_flexion_deg.0));
            if !(w.margin.is_finite() && w.margin >= 0.0 && w.margin < room) {
                return Err(bad(
                    "tolerance.margin",
                    &format!(
                        "a margin is a number >= 0 and below the problem's rom_tolerance_deg and half its flexion bands ({room}), got {}",
                        w.margin
                    ),
                ));
            }
            Some(w)
        }
    };
    let mut module_positions = [None, None];
    for (name, raw) in head.modules.iter().flatten() {
        let key = format!("modules.{name}");
        let refuse = |reason: String| ProblemError::new(file, at(raw.span()), Some(&key), reason);
        let (slot, (lo, hi)) = if *name == names.0 {
            (0, femur_range)
        } else if *name == names.1 {
            (1, tibia_range)
        } else {
            return Err(refuse(format!(
                "not a module of {}: its modules are {} and {}",
                problem.topology.name, names.0, names.1
            )));
        };
        let r = raw.get_ref();
        // a module's list is of lengths; its positions are counted from the range's low end
        let list: Option<Vec<f64>> = r
            .positions_mm
            .as_ref()
            .map(|v| v.iter().map(|x| x - lo).collect());
        let from_low = positions_from(hi - lo, r.pitch_mm, list.as_deref(), "mm").map_err(|e| {
            refuse(e.replace(
                "0 (the low end) to",
                &format!("the module's range {lo} to {hi} mm; as an offset 0 to"),
            ))
        })?;
        module_positions[slot] = from_low.map(|v| v.iter().map(|x| lo + x).collect());
    }
    // the layout's order: the topology's, whatever the file's
    adjustments.sort_by_key(|a| a.moves.first().map_or(usize::MAX, |m| m.0));
    let built_constraints = problem.constraints();
    if let (Some(t), Some(c)) = (
        tolerance.filter(|t| t.margin > 0.0),
        problem.constraints_mut(),
    ) {
        *c = c.tightened(t.margin);
    }
    Ok(Family {
        name: head.name,
        problem,
        problem_file: head.problem_file,
        file: file.to_path_buf(),
        patients: head.patients,
        sizes,
        aggregate: head.aggregate,
        threshold_mm: head.threshold_mm,
        weights: head.weights,
        adjustments,
        module_positions,
        plan_candidates,
        tolerance,
        built_constraints,
    })
}

/// The patients' weights: all 1 without a `[weighting]`, a normal density over height, or a
/// list with one positive weight per patient.
fn weights_of(
    file: &Path,
    text: &str,
    raw: Option<&RawWeighting>,
    patients: &[SweepPatient],
) -> Result<Vec<f64>, ProblemError> {
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let Some(w) = raw else {
        return Ok(vec![1.0; patients.len()]);
    };
    match (&w.normal, &w.weights) {
        (Some(n), None) => {
            let RawNormal { mean_mm, sd_mm } = *n.get_ref();
            let refuse = |reason: String| {
                ProblemError::new(file, at(n.span()), Some("weighting.normal"), reason)
            };
            if !(mean_mm.is_finite() && sd_mm.is_finite() && sd_mm > 0.0) {
                return Err(refuse("needs a finite mean_mm and an sd_mm > 0".into()));
            }
            patients
                .iter()
                .map(|p| {
                    let h = p.height_mm.ok_or_else(|| {
                        refuse(format!(
                            "patient {} has no height to weigh by; give weights instead",
                            p.id
                        ))
                    })?;
                    let z = (h - mean_mm) / sd_mm;
                    let weight = (-0.5 * z * z).exp();
                    if weight > 0.0 {
                        Ok(weight)
                    } else {
                        Err(refuse(format!(
                            "patient {} ({h} mm) is {z:.0} sd from the mean: its weight is 0",
                            p.id
                        )))
                    }
                })
                .collect()
        }
        (None, Some(list)) => {
            let v = list.get_ref();
            let refuse = |reason: String| {
                ProblemError::new(file, at(list.span()), Some("weighting.weights"), reason)
            };
            if v.len() != patients.len() {
                return Err(refuse(format!(
                    "one weight per patient: {} patients, {} weights",
                    patients.len(),
                    v.len()
                )));
            }
            if let Some((p, w)) = patients
                .iter()
                .zip(v)
                .find(|(_, w)| !(w.is_finite() && **w > 0.0))
            {
                return Err(refuse(format!(
                    "patient {}'s weight must be a number > 0, got {w}",
                    p.id
                )));
            }
            Ok(v.clone())
        }
        _ => Err(ProblemError::new(
            file,
            None,
            Some("weighting"),
            "give either normal = { mean_mm, sd_mm } or weights = [...]",
        )),
    }
}

/// The most patients one search serves (the global stage keeps one phase per patient on the
/// stack).
pub const MAX_PATIENTS: usize = 64;

/// How the path RMS of several patients becomes one objective.
///
/// ```
/// use exosynth::problem::Aggregate;
/// let v = [40.0, 50.0, 70.0];
/// assert_eq!(Aggregate::Worst.of(&v), 70.0);
/// assert!((Aggregate::Mean.of(&v) - 160.0 / 3.0).abs() < 1e-12);
/// assert_eq!(Aggregate::Percentile(50.0).of(&v), 50.0);
/// assert_eq!(Aggregate::Mean.of(&[42.0]), 42.0); // one patient: the value itself
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aggregate {
    /// The largest.
    Worst,
    /// The mean.
    Mean,
    /// The nearest-rank percentile (0 to 100).
    Percentile(f64),
    /// The weighted share of patients within the threshold, ties broken by the worst: the
    /// share over it times [`Aggregate::SERVED_SCALE`], plus the worst path RMS. In a family's
    /// rank a patient who misses a constraint is not served, and the share served comes before
    /// feasibility (for every other aggregate feasibility comes first).
    Served {
        /// A patient within this path RMS is served, mm.
        threshold_mm: f64,
    },
}

impl Aggregate {
    /// What one unserved share (all the weight) costs in the served aggregate, mm: more than
    /// any worst path RMS, so that one more patient served always wins.
    pub const SERVED_SCALE: f64 = 1e4;

    /// The aggregate of some values (at least one), each counting the same.
    pub fn of(self, v: &[f64]) -> f64 {
        self.of_weighted(v, &vec![1.0; v.len()])
    }

    /// The aggregate of values with weights (> 0, one per value): the weighted mean, or the
    /// smallest value whose share of the weight at or below it reaches the percentile. The
    /// worst ignores the weights. Allocates nothing: the search calls it for every design.
    ///
    /// ```
    /// use exosynth::problem::Aggregate;
    /// let v = [40.0, 50.0, 70.0];
    /// assert_eq!(Aggregate::Mean.of_weighted(&v, &[2.0, 1.0, 1.0]), 50.0);
    /// // 50 % of the weight sits on 40 mm, so the median is 40 mm:
    /// assert_eq!(Aggregate::Percentile(50.0).of_weighted(&v, &[2.0, 1.0, 1.0]), 40.0);
    /// assert_eq!(Aggregate::Percentile(51.0).of_weighted(&v, &[2.0, 1.0, 1.0]), 50.0);
    /// assert_eq!(Aggregate::Worst.of_weighted(&v, &[5.0, 5.0, 0.1]), 70.0);
    /// // a quarter of the weight (70 mm) over 60 mm, then the worst:
    /// let served = Aggregate::Served { threshold_mm: 60.0 };
    /// assert_eq!(served.of_weighted(&v, &[2.0, 1.0, 1.0]), 0.25 * Aggregate::SERVED_SCALE + 70.0);
    /// assert!(served.of(&[40.0, 59.0, 61.0]) < served.of(&[40.0, 61.0, 61.0]));
    /// ```
    pub fn of_weighted(self, v: &[f64], w: &[f64]) -> f64 {
        let worst = || v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        match self {
            Aggregate::Worst => worst(),
            Aggregate::Mean => {
                let (mut sum, mut total) = (0.0, 0.0);
                for (x, wx) in v.iter().zip(w) {
                    sum += wx * x;
                    total += wx;
                }
                sum / total
            }
            Aggregate::Served { threshold_mm } => {
                let (mut over, mut total) = (0.0, 0.0);
                for (x, wx) in v.iter().zip(w) {
                    if *x > threshold_mm {
                        over += wx;
                    }
                    total += wx;
                }
                Self::SERVED_SCALE * over / total + worst().min(Self::SERVED_SCALE)
            }
            Aggregate::Percentile(p) => {
                // O(n^2) for no allocation; n is at most MAX_CASES in a search.
                let goal = (p / 100.0) * w.iter().sum::<f64>();
                let mut best = f64::INFINITY;
                for &x in v {
                    let below: f64 = v
                        .iter()
                        .zip(w)
                        .filter(|(y, _)| **y <= x)
                        .map(|(_, wy)| wy)
                        .sum();
                    if below >= goal && x < best {
                        best = x;
                    }
                }
                // Rounding can leave the largest value just short of a 100 % goal.
                if best.is_finite() { best } else { worst() }
            }
        }
    }
}
