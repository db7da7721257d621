//! Seed designs: known good legs that a synthesis problem's global search starts from, scaled
//! to the patient.
//!
//! The target scales with the patient: the normative ankle path of a patient whose thigh and
//! shank are s times another's is that path scaled by s about the hip. So a leg designed for
//! one patient, with its lengths and its crank pivot scaled by s, traces the scaled path with
//! the same angles and the same timing: a strong first guess for the other patient. Each seed
//! goes into the first population of its own restart (see
//! [`crate::optimise::Schedule`]), which then ends no worse than the seed; the rest of the
//! search is unchanged. The file is an input like the gait table: its sha256 is in every
//! manifest, and a sweep's jobs all read the same file, so shards, resume and merge stay
//! byte-identical.
//!
//! The file is CSV (lines starting with `#` are comments) with these columns, by name:
//! `thigh_mm`, `shank_mm` (the patient the seed was designed for), `DE`, `AB`, `BE`, `CE`,
//! `FG`, `CG`, `D.x`, `D.y`, `offset_B_deg`, `offset_C_deg`, `offset_G_deg`, `mode_B`,
//! `mode_G`, `direction` (+1 or -1) and `phase_offset_deg`, the names `designs.csv` uses.
//! Other columns are ignored, so a row of an optimiser's `designs.csv` with `AF` and `FM`
//! renamed serves as it is.

use super::ProblemError;
use super::synthesis::{Dimension, PARAMETERS};
use crate::linkage::AssemblyMode;
use std::path::{Path, PathBuf};

/// One seed design.
///
/// ```
/// use exosynth::problem::SeedDesign;
/// use exosynth::linkage::AssemblyMode::Plus;
/// let s = SeedDesign { thigh_mm: 428.75, shank_mm: 430.5, parameters: [0.0; 11],
///     mode_b: Plus, mode_g: Plus, direction: -1, phase_offset_deg: 40.0 };
/// assert_eq!(s.direction, -1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SeedDesign {
    /// Thigh of the patient it was designed for, mm.
    pub thigh_mm: f64,
    /// Shank of that patient, mm.
    pub shank_mm: f64,
    /// Every one of [`PARAMETERS`], in that order.
    pub parameters: [f64; 11],
    /// Mode of the dyad that gives B.
    pub mode_b: AssemblyMode,
    /// Mode of the dyad that gives G.
    pub mode_g: AssemblyMode,
    /// Crank direction against gait phase.
    pub direction: i8,
    /// Crank angle at gait phase 0, deg.
    pub phase_offset_deg: f64,
}

impl SeedDesign {
    /// The seed for a patient of this thigh and shank: lengths and the crank pivot scaled by
    /// the patient's leg over the seed's, each searched dimension clipped into its bounds and
    /// each fixed one as the problem fixes it. Returns the searched dimensions in
    /// [`PARAMETERS`] order.
    ///
    /// ```
    /// use exosynth::problem::{Dimension, SeedDesign};
    /// use exosynth::linkage::AssemblyMode::Plus;
    /// let mut p = [0.0; 11];
    /// p[0] = 40.0; // DE
    /// p[1] = 100.0; // AB
    /// let s = SeedDesign { thigh_mm: 400.0, shank_mm: 400.0, parameters: p,
    ///     mode_b: Plus, mode_g: Plus, direction: 1, phase_offset_deg: 0.0 };
    /// let mut dims = [Dimension::Fixed(0.0); 11];
    /// dims[0] = Dimension::Free { lo: 5.0, hi: 150.0 };
    /// dims[1] = Dimension::Free { lo: 30.0, hi: 105.0 };
    /// // a patient 10 % larger: DE 44, AB 110 clipped to 105
    /// assert_eq!(s.scaled_to(440.0, 440.0, &dims), vec![44.0, 105.0]);
    /// ```
    pub fn scaled_to(&self, thigh_mm: f64, shank_mm: f64, dims: &[Dimension; 11]) -> Vec<f64> {
        let s = (thigh_mm + shank_mm) / (self.thigh_mm + self.shank_mm);
        self.parameters
            .iter()
            .zip(dims)
            .enumerate()
            .filter_map(|(i, (v, d))| match d {
                Dimension::Free { lo, hi } => {
                    let scaled = if i < LENGTHS { v * s } else { *v };
                    Some(scaled.clamp(*lo, *hi))
                }
                Dimension::Fixed(_) => None,
            })
            .collect()
    }
}

/// The first this many of [`PARAMETERS`] are lengths (DE .. CG, D.x, D.y): they scale with
/// the patient; the angle offsets after them do not.
const LENGTHS: usize = 8;

/// A file of seed designs, with its sha256 for the manifests.
///
/// ```
/// let s = exosynth::problem::SeedDesigns::from_path("problems/seeds/leg-designs.csv").unwrap();
/// assert!(!s.designs.is_empty() && s.sha256.len() == 64);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SeedDesigns {
    /// The file.
    pub file: PathBuf,
    /// sha256 of its bytes, hex.
    pub sha256: String,
    /// Its designs, in file order.
    pub designs: Vec<SeedDesign>,
}

#[derive(serde::Deserialize)]
#[allow(non_snake_case)]
struct RawSeed {
    thigh_mm: f64,
    shank_mm: f64,
    DE: f64,
    AB: f64,
    BE: f64,
    CE: f64,
    FG: f64,
    CG: f64,
    #[serde(rename = "D.x")]
    D_x: f64,
    #[serde(rename = "D.y")]
    D_y: f64,
    offset_B_deg: f64,
    offset_C_deg: f64,
    offset_G_deg: f64,
    mode_B: i64,
    mode_G: i64,
    direction: i64,
    phase_offset_deg: f64,
}

impl SeedDesigns {
    /// Reads and checks a seed file: every column present, every number finite, lengths
    /// positive (CE may be zero), modes and direction +1 or -1. Errors name the file, the
    /// line and the column.
    ///
    /// ```
    /// use exosynth::problem::SeedDesigns;
    /// let e = SeedDesigns::parse("s.csv", "thigh_mm,shank_mm\n400,400\n").unwrap_err();
    /// assert!(e.to_string().contains("s.csv"));
    /// ```
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path)
            .map_err(|e| ProblemError::new(path, None, None, format!("cannot read: {e}")))?;
        let text = String::from_utf8(bytes)
            .map_err(|_| ProblemError::new(path, None, None, "not UTF-8 text"))?;
        Self::parse(path, &text)
    }

    /// [`SeedDesigns::from_path`] on text already read.
    ///
    /// ```
    /// use exosynth::problem::SeedDesigns;
    /// let text = std::fs::read_to_string("problems/seeds/leg-designs.csv").unwrap();
    /// let bad = text.replacen(",1,1,", ",1,2,", 1);
    /// let e = SeedDesigns::parse("s.csv", &bad).unwrap_err().to_string();
    /// assert!(e.contains("s.csv:6") && e.contains("`mode_G`"), "{e}"); // file, line, column
    /// ```
    pub fn parse(path: impl AsRef<Path>, text: &str) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let headers = reader
            .headers()
            .map_err(|e| ProblemError::new(path, Some(1), None, format!("no header row: {e}")))?
            .clone();
        let mut designs = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                ProblemError::new(path, line, None, format!("not a CSV row: {e}"))
            })?;
            let line = record.position().map(|p| p.line() as usize);
            let r: RawSeed = record.deserialize(Some(&headers)).map_err(|e| {
                ProblemError::new(path, line, None, format!("not a seed design row: {e}"))
            })?;
            let bad = |column: &str, why: &str| {
                ProblemError::new(path, line, Some(column), why.to_string())
            };
            let parameters = [
                r.DE,
                r.AB,
                r.BE,
                r.CE,
                r.FG,
                r.CG,
                r.D_x,
                r.D_y,
                r.offset_B_deg,
                r.offset_C_deg,
                r.offset_G_deg,
            ];
            let numbers = PARAMETERS.iter().copied().zip(parameters).chain([
                ("thigh_mm", r.thigh_mm),
                ("shank_mm", r.shank_mm),
                ("phase_offset_deg", r.phase_offset_deg),
            ]);
            for (name, v) in numbers {
                if !v.is_finite() {
                    return Err(bad(name, "must be a finite number"));
                }
            }
            for (name, v) in PARAMETERS.iter().zip(&parameters).take(6) {
                let least_ok = if *name == "CE" { *v >= 0.0 } else { *v > 0.0 };
                if !least_ok {
                    return Err(bad(name, "a length must be positive (CE may be zero)"));
                }
            }
            if r.thigh_mm <= 0.0 || r.shank_mm <= 0.0 {
                return Err(bad(
                    "thigh_mm",
                    "the seed's patient needs a positive thigh and shank",
                ));
            }
            let mode = |name: &str, v: i64| {
                AssemblyMode::from_sign(v).ok_or_else(|| bad(name, "must be +1 or -1"))
            };
            let mode_b = mode("mode_B", r.mode_B)?;
            let mode_g = mode("mode_G", r.mode_G)?;
            let direction = mode("direction", r.direction)?.as_int();
            designs.push(SeedDesign {
                thigh_mm: r.thigh_mm,
                shank_mm: r.shank_mm,
                parameters,
                mode_b,
                mode_g,
                direction,
                phase_offset_deg: r.phase_offset_deg,
            });
        }
        if designs.is_empty() {
            return Err(ProblemError::new(path, None, None, "holds no seed design"));
        }
        Ok(SeedDesigns {
            file: path.to_path_buf(),
            sha256: crate::store::sha256_hex(text.as_bytes()),
            designs,
        })
    }
}
