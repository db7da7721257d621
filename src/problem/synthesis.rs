//! Synthesis problem files: the leg's topology, which of its dimensions are searched and within
//! what bounds, the femur and tibia modules, the patient, the constraints and the
//! budget.
//!
//! ```toml
//! name = "leg-synthesis"
//! forward = "+x"
//! omega_rad_s = 3.0
//!
//! [patient]
//! height_mm = 1750.0
//!
//! [free]                      # searched, with bounds [lo, hi]
//! DE = [5.0, 150.0]
//! "D.x" = [-300.0, 300.0]
//! # ...
//!
//! [fixed]                     # every leg parameter that is not free
//! offset_B_deg = 0.0
//!
//! [modules]                   # adjustment ranges; AF = thigh, FM = shank of the patient
//! AF = [350.0, 550.0]
//! FM = [350.0, 550.0]
//!
//! [modes]                     # "search", +1 or -1
//! mode_B = "search"
//! mode_G = "search"
//!
//! [constraints]
//! rom_tolerance_deg = 2.0
//! min_transmission_deg = 30.0
//! min_assembly_margin_mm = 1.0
//! knee_flexion_deg = [-5.0, 110.0]
//! hip_flexion_deg = [-30.0, 90.0]
//!
//! [budget]
//! evaluations = 2000000
//! seed = 1
//! keep = 10
//! ```

use super::sections::{Ctx, RawBudget, RawConstraints, RawPatientSection};
use super::{PatientSpec, ProblemError, SeedDesigns, line_of, toml_error};
use crate::fit::Constraints;
use crate::linkage::AssemblyMode;
use crate::linkage::{human::Forward, leg::LegDesign};
use nalgebra::Point2;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

/// The leg's dimensions a synthesis problem may search or fix, in vector order. AF and FM are
/// not among them: they are the femur and tibia modules, set to the patient's thigh and shank.
pub const PARAMETERS: [&str; 11] = [
    "DE",
    "AB",
    "BE",
    "CE",
    "FG",
    "CG",
    "D.x",
    "D.y",
    "offset_B_deg",
    "offset_C_deg",
    "offset_G_deg",
];

/// Whether a parameter is a length (must stay positive; CE may be zero).
pub(super) fn is_length(name: &str) -> bool {
    matches!(name, "DE" | "AB" | "BE" | "CE" | "FG" | "CG")
}

/// A dimension: searched within bounds, or fixed.
///
/// ```
/// use exosynth::problem::Dimension;
/// assert!(matches!(Dimension::Free { lo: 1.0, hi: 2.0 }, Dimension::Free { .. }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dimension {
    /// Searched in `[lo, hi]`.
    Free {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Held at this value.
    Fixed(f64),
}

/// How an assembly mode is chosen.
///
/// ```
/// use exosynth::problem::ModeChoice;
/// assert_eq!(ModeChoice::Search.candidates().len(), 2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeChoice {
    /// Both modes are searched (each gets its own starts).
    Search,
    /// This mode only.
    Fixed(AssemblyMode),
}

impl ModeChoice {
    /// The modes to start from.
    ///
    /// ```
    /// use exosynth::{problem::ModeChoice, linkage::AssemblyMode};
    /// assert_eq!(ModeChoice::Fixed(AssemblyMode::Minus).candidates(), vec![AssemblyMode::Minus]);
    /// ```
    pub fn candidates(self) -> Vec<AssemblyMode> {
        match self {
            ModeChoice::Search => AssemblyMode::BOTH.to_vec(),
            ModeChoice::Fixed(m) => vec![m],
        }
    }
}

/// The search budget.
///
/// ```
/// use exosynth::problem::Budget;
/// let b = Budget { evaluations: 1000, seconds: None, seed: 1, keep: 10 };
/// assert!(b.reproducible());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Budget {
    /// Objective evaluations of the global stage, over all starts.
    pub evaluations: u64,
    /// A wall-clock limit, s; a run stopped by it depends on the machine's speed.
    pub seconds: Option<f64>,
    /// The seed of every random choice.
    pub seed: u64,
    /// How many distinct designs to keep.
    pub keep: usize,
}

impl Budget {
    /// True when the outcome depends only on the problem and the seed (no time limit).
    ///
    /// ```
    /// use exosynth::problem::Budget;
    /// assert!(!Budget { evaluations: 1, seconds: Some(5.0), seed: 1, keep: 1 }.reproducible());
    /// ```
    pub fn reproducible(&self) -> bool {
        self.seconds.is_none()
    }
}

/// A seed design made ready for one patient of a problem (see
/// [`SynthesisProblem::seeds_for`]).
///
/// ```
/// use exosynth::problem::ScaledSeed;
/// use exosynth::linkage::AssemblyMode::Minus;
/// let s = ScaledSeed { mode_b: Minus, mode_g: Minus, direction: 1, free: vec![1.0], phase_rad: 0.5 };
/// assert_eq!(s.free.len(), 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledSeed {
    /// Mode of the dyad that gives B.
    pub mode_b: AssemblyMode,
    /// Mode of the dyad that gives G.
    pub mode_g: AssemblyMode,
    /// Crank direction against gait phase.
    pub direction: i8,
    /// The searched dimensions, in [`PARAMETERS`] order, within their bounds.
    pub free: Vec<f64>,
    /// Crank angle at gait phase 0, rad in [0, 2 pi).
    pub phase_rad: f64,
}

/// A validated synthesis problem.
///
/// ```
/// use exosynth::problem::parse_synthesis_problem;
/// let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
/// assert_eq!(p.free_count(), 8);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisProblem {
    /// Name; results go to results/<name>/.
    pub name: String,
    /// Walking direction in the problem's frame.
    pub forward: Forward,
    /// Crank speed, rad/s.
    pub omega_rad_s: f64,
    /// Each of [`PARAMETERS`], free or fixed.
    pub dimensions: [Dimension; 11],
    /// Femur module (AF) adjustment range, mm.
    pub femur_range_mm: (f64, f64),
    /// Tibia module (FM) adjustment range, mm.
    pub tibia_range_mm: (f64, f64),
    /// Mode of the dyad that gives B.
    pub mode_b: ModeChoice,
    /// Mode of the dyad that gives G.
    pub mode_g: ModeChoice,
    /// The patient.
    pub patient: PatientSpec,
    /// The constraints.
    pub constraints: Constraints,
    /// The budget.
    pub budget: Budget,
    /// Known designs the global search starts from, scaled to the patient (`seed_designs`).
    pub seed_designs: Option<SeedDesigns>,
}

impl SynthesisProblem {
    /// Number of searched dimensions.
    ///
    /// ```
    /// # use exosynth::problem::parse_synthesis_problem;
    /// # let text = std::fs::read_to_string("problems/leg-synthesis-offsets.toml").unwrap();
    /// let p = parse_synthesis_problem("problems/leg-synthesis-offsets.toml", &text).unwrap();
    /// assert_eq!(p.free_count(), 10);
    /// ```
    pub fn free_count(&self) -> usize {
        self.dimensions
            .iter()
            .filter(|d| matches!(d, Dimension::Free { .. }))
            .count()
    }

    /// Bounds of the searched dimensions, in [`PARAMETERS`] order.
    ///
    /// ```
    /// # use exosynth::problem::parse_synthesis_problem;
    /// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
    /// # let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
    /// assert_eq!(p.free_bounds()[0], (5.0, 150.0)); // DE
    /// ```
    pub fn free_bounds(&self) -> Vec<(f64, f64)> {
        self.dimensions
            .iter()
            .filter_map(|d| match d {
                Dimension::Free { lo, hi } => Some((*lo, *hi)),
                Dimension::Fixed(_) => None,
            })
            .collect()
    }

    /// Names of the searched dimensions.
    ///
    /// ```
    /// # use exosynth::problem::parse_synthesis_problem;
    /// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
    /// # let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
    /// assert_eq!(p.free_names()[6], "D.x");
    /// ```
    pub fn free_names(&self) -> Vec<&'static str> {
        PARAMETERS
            .iter()
            .zip(&self.dimensions)
            .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
            .map(|(n, _)| *n)
            .collect()
    }

    /// The full parameter vector (all of [`PARAMETERS`]) with `free` in the searched slots.
    ///
    /// ```
    /// # use exosynth::problem::parse_synthesis_problem;
    /// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
    /// # let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
    /// let all = p.full_parameters(&[10.0, 100.0, 200.0, 50.0, 150.0, 250.0, 20.0, -200.0]);
    /// assert_eq!(all[8], 0.0); // offset_B_deg is fixed at 0
    /// ```
    pub fn full_parameters(&self, free: &[f64]) -> [f64; 11] {
        let mut out = [0.0; 11];
        let mut k = 0;
        for (slot, d) in out.iter_mut().zip(&self.dimensions) {
            *slot = match d {
                Dimension::Fixed(v) => *v,
                Dimension::Free { .. } => {
                    let v = free.get(k).copied().unwrap_or(0.0);
                    k += 1;
                    v
                }
            };
        }
        out
    }

    /// The problem's seed designs for a patient of this thigh and shank, each scaled and
    /// clipped into the bounds (see [`crate::problem::SeedDesign::scaled_to`]), with its
    /// modes, crank direction and phase offset (rad). Seeds in a mode the problem does not
    /// search are left out.
    ///
    /// ```
    /// # use exosynth::problem::parse_synthesis_problem;
    /// # let text = std::fs::read_to_string("problems/leg-synthesis-offsets.toml").unwrap();
    /// let p = parse_synthesis_problem("problems/leg-synthesis-offsets.toml", &text).unwrap();
    /// let seeds = p.seeds_for(400.0, 400.0);
    /// assert!(!seeds.is_empty() && seeds.iter().all(|s| s.free.len() == p.free_count()));
    /// ```
    pub fn seeds_for(&self, thigh_mm: f64, shank_mm: f64) -> Vec<ScaledSeed> {
        let Some(seeds) = &self.seed_designs else {
            return Vec::new();
        };
        seeds
            .designs
            .iter()
            .filter(|s| {
                self.mode_b.candidates().contains(&s.mode_b)
                    && self.mode_g.candidates().contains(&s.mode_g)
            })
            .map(|s| ScaledSeed {
                mode_b: s.mode_b,
                mode_g: s.mode_g,
                direction: s.direction,
                free: s.scaled_to(thigh_mm, shank_mm, &self.dimensions),
                phase_rad: s
                    .phase_offset_deg
                    .to_radians()
                    .rem_euclid(std::f64::consts::TAU),
            })
            .collect()
    }

    /// The leg design of a full parameter vector for a patient's thigh and shank.
    ///
    /// ```
    /// # use exosynth::problem::parse_synthesis_problem;
    /// # use exosynth::linkage::AssemblyMode::Minus;
    /// # let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
    /// # let p = parse_synthesis_problem("problems/leg-synthesis.toml", &text).unwrap();
    /// let all = p.full_parameters(&[10.0, 100.0, 200.0, 50.0, 150.0, 250.0, 20.0, -200.0]);
    /// let d = p.design(&all, 428.75, 430.5, Minus, Minus);
    /// assert_eq!((d.af, d.fm, d.d.x), (428.75, 430.5, 20.0));
    /// ```
    pub fn design(
        &self,
        all: &[f64; 11],
        thigh_mm: f64,
        shank_mm: f64,
        mode_b: AssemblyMode,
        mode_g: AssemblyMode,
    ) -> LegDesign {
        LegDesign {
            de: all[0],
            ab: all[1],
            af: thigh_mm,
            be: all[2],
            ce: all[3],
            fg: all[4],
            cg: all[5],
            fm: shank_mm,
            d: Point2::new(all[6], all[7]),
            offset_b_deg: all[8],
            offset_c_deg: all[9],
            offset_g_deg: all[10],
            mode_b,
            mode_g,
            forward: self.forward,
            omega_rad_s: self.omega_rad_s,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSynthesis {
    name: Option<Spanned<String>>,
    description: Option<String>,
    topology: Option<Spanned<String>>,
    forward: Option<Spanned<String>>,
    omega_rad_s: Option<Spanned<f64>>,
    patient: RawPatientSection,
    free: BTreeMap<String, Spanned<Vec<f64>>>,
    #[serde(default)]
    fixed: BTreeMap<String, Spanned<f64>>,
    modules: RawModules,
    modes: Option<RawModes>,
    /// Refused with a message: the objective is always the path RMS.
    objective: Option<Spanned<toml::Value>>,
    constraints: Option<RawConstraints>,
    budget: RawBudget,
    seed_designs: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct RawModules {
    AF: Spanned<Vec<f64>>,
    FM: Spanned<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct RawModes {
    mode_B: Option<Spanned<toml::Value>>,
    mode_G: Option<Spanned<toml::Value>>,
}

/// The paper's coded leg searches kinematics only: force and walking limits (and the mass
/// they need) belong to a topology problem, whose `paper-second` topology is the same leg.
fn refuse_forces(
    cx: Ctx,
    constraints: Option<&RawConstraints>,
    patient: &RawPatientSection,
) -> Result<(), ProblemError> {
    let limits = cx.limits(constraints)?;
    let why = "force and walking limits are searched on a topology: name `topology = \"topologies/paper-second.toml\"` (the same leg; see problems/paper-second-synthesis.toml)";
    if !limits.is_empty() {
        let key = if limits.max_peak_torque_nm.is_some() {
            "constraints.max_peak_torque_nm"
        } else {
            "constraints.max_hip_vertical_excursion_mm"
        };
        return Err(ProblemError::new(cx.file, None, Some(key), why));
    }
    if let Some(m) = patient.mass_kg() {
        return Err(cx.err(m.span(), "patient.mass_kg", why.into()));
    }
    Ok(())
}

/// Parses and validates a synthesis problem; `file` names it in messages, and relative gait
/// paths are found from its folder. The patient's sizes are checked here, and that the module
/// ranges can hold them.
///
/// ```
/// use exosynth::problem::parse_synthesis_problem;
/// let text = std::fs::read_to_string("problems/leg-synthesis.toml").unwrap();
/// let bad = text.replace("DE = [5.0, 150.0]", "DE = [150.0, 5.0]");
/// let e = parse_synthesis_problem("p.toml", &bad).unwrap_err();
/// assert!(e.to_string().contains("`free.DE`"));
/// ```
pub fn parse_synthesis_problem(
    file: impl AsRef<Path>,
    text: &str,
) -> Result<SynthesisProblem, ProblemError> {
    let file = file.as_ref();
    let raw: RawSynthesis = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    super::mechanism::check_built_in(file, text, raw.topology.as_ref())?;
    let _ = &raw.description;
    // The optimiser minimises the path RMS under the constraints, always; a section that
    // claimed to choose would be a promise the search does not keep.
    if let Some(o) = &raw.objective {
        return Err(ProblemError::new(
            file,
            Some(line_of(text, o.span().start)),
            Some("objective"),
            "is not a setting: the search always minimises path_rms_mm under [constraints]; remove the section",
        ));
    }
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let err = |span: std::ops::Range<usize>, key: &str, reason: String| {
        ProblemError::new(file, at(span), Some(key), reason)
    };
    let cx = Ctx { file, text };
    let pair = |key: &str, v: &Spanned<Vec<f64>>| cx.pair(key, v);
    // Dimensions: each free or fixed, never both, never neither.
    for (name, v) in &raw.free {
        if !PARAMETERS.contains(&name.as_str()) {
            return Err(err(
                v.span(),
                &format!("free.{name}"),
                format!(
                    "no such parameter; the leg's parameters are {} (AF and FM are [modules])",
                    PARAMETERS.join(", ")
                ),
            ));
        }
    }
    for (name, v) in &raw.fixed {
        if !PARAMETERS.contains(&name.as_str()) {
            return Err(err(
                v.span(),
                &format!("fixed.{name}"),
                format!(
                    "no such parameter; the leg's parameters are {}",
                    PARAMETERS.join(", ")
                ),
            ));
        }
    }
    let mut dimensions = [Dimension::Fixed(0.0); 11];
    for (slot, name) in dimensions.iter_mut().zip(PARAMETERS) {
        *slot = match (raw.free.get(name), raw.fixed.get(name)) {
            (Some(b), None) => {
                let key = format!("free.{name}");
                let (lo, hi) = pair(&key, b)?;
                if is_length(name) && (lo < 0.0 || (lo == 0.0 && name != "CE") || hi <= 0.0) {
                    return Err(err(
                        b.span(),
                        &key,
                        format!(
                            "a length's bounds must be > 0 (CE may start at 0), got [{lo}, {hi}]"
                        ),
                    ));
                }
                Dimension::Free { lo, hi }
            }
            (None, Some(v)) => {
                let x = *v.get_ref();
                let bad =
                    !x.is_finite() || (is_length(name) && (x < 0.0 || (x == 0.0 && name != "CE")));
                if bad {
                    return Err(err(
                        v.span(),
                        &format!("fixed.{name}"),
                        format!("not a valid value: {x}"),
                    ));
                }
                Dimension::Fixed(x)
            }
            (Some(b), Some(_)) => {
                return Err(err(
                    b.span(),
                    &format!("free.{name}"),
                    "is both free and fixed".into(),
                ));
            }
            (None, None) => {
                return Err(ProblemError::new(
                    file,
                    None,
                    Some(name),
                    "is neither free (in [free]) nor fixed (in [fixed])".to_string(),
                ));
            }
        };
    }
    let femur = pair("modules.AF", &raw.modules.AF)?;
    let tibia = pair("modules.FM", &raw.modules.FM)?;
    let forward = cx.forward(&raw.forward)?;
    let omega = cx.omega(&raw.omega_rad_s)?;
    let (mode_b, mode_g) = match &raw.modes {
        None => (ModeChoice::Search, ModeChoice::Search),
        Some(m) => (
            cx.mode("modes.mode_B", &m.mode_B)?,
            cx.mode("modes.mode_G", &m.mode_G)?,
        ),
    };
    let constraints = cx.constraints(raw.constraints.as_ref())?;
    refuse_forces(cx, raw.constraints.as_ref(), &raw.patient)?;
    let budget = cx.budget(&raw.budget)?;
    let patient = cx.patient(&raw.patient)?;
    let sizes = patient.patient()?;
    for (key, span, (lo, hi), need, what) in [
        (
            "modules.AF",
            raw.modules.AF.span(),
            femur,
            sizes.thigh_mm,
            "thigh",
        ),
        (
            "modules.FM",
            raw.modules.FM.span(),
            tibia,
            sizes.shank_mm,
            "shank",
        ),
    ] {
        if !(lo..=hi).contains(&need) {
            return Err(err(
                span,
                key,
                format!(
                    "the module's range [{lo}, {hi}] mm cannot hold the patient's {what} of {need} mm"
                ),
            ));
        }
    }
    let seed_designs = match &raw.seed_designs {
        Some(f) => {
            let path = file.parent().unwrap_or(Path::new("")).join(f.get_ref());
            if !path.is_file() {
                return Err(err(
                    f.span(),
                    "seed_designs",
                    format!("no file {}", path.display()),
                ));
            }
            Some(SeedDesigns::from_path(&path)?)
        }
        None => None,
    };
    let name = super::folder_name(file, text, raw.name, "synthesis")?;
    Ok(SynthesisProblem {
        name,
        forward,
        omega_rad_s: omega,
        dimensions,
        femur_range_mm: femur,
        tibia_range_mm: tibia,
        mode_b,
        mode_g,
        patient,
        constraints,
        budget,
        seed_designs,
    })
}
