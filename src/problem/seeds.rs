//! Seed designs of a topology file's leg: known good designs that a mechanism search starts
//! from, scaled to the patient, as the paper's leg's seeds ([`super::SeedDesigns`]) are.
//!
//! The file is CSV (lines starting with `#` are comments) whose columns are named by the
//! topology: every dimension (the femur and tibia modules among them: they give the patient
//! the seed was designed for), every mode, `direction` (+1 or -1) and `phase_offset_deg`. Other
//! columns are ignored, and where a name repeats the first column counts, so a row of a
//! mechanism search's `designs.csv` serves as it is.
//!
//! A seed scales to a patient whose thigh plus shank is s times the seed's femur plus tibia:
//! lengths and points (the hip is the origin) by s, angles and ratios not at all.

use super::ProblemError;
use crate::linkage::{AssemblyMode, DimensionKind, Topology};
use std::path::{Path, PathBuf};

/// One seed design of a topology.
///
/// ```
/// use exosynth::problem::Seed;
/// let s = Seed { values: vec![1.0], modes: vec![], direction: 1, phase_offset_deg: 0.0 };
/// assert_eq!(s.direction, 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Seed {
    /// Every dimension's value, in the topology's order (angles in degrees).
    pub values: Vec<f64>,
    /// Every mode, in the topology's order.
    pub modes: Vec<AssemblyMode>,
    /// Crank direction against gait phase.
    pub direction: i8,
    /// Crank angle at gait phase 0, deg.
    pub phase_offset_deg: f64,
}

impl Seed {
    /// Its values for a patient of this thigh and shank (the modules set to them), scaled as
    /// the module notes say.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// # let seeds = exosynth::problem::Seeds::from_path("problems/seeds/four-bar-leg.csv", &t).unwrap();
    /// let s = &seeds.designs[0];
    /// let r = t.roles.unwrap();
    /// let (thigh, shank) = (2.0 * s.values[r.femur], 2.0 * s.values[r.tibia]);
    /// let v = s.scaled_to(&t, thigh, shank);
    /// assert_eq!((v[0], v[r.femur]), (2.0 * s.values[0], thigh)); // DE, a length, doubles
    /// ```
    pub fn scaled_to(&self, topology: &Topology, thigh_mm: f64, shank_mm: f64) -> Vec<f64> {
        let Some(roles) = &topology.roles else {
            return self.values.clone();
        };
        let s = (thigh_mm + shank_mm) / (self.values[roles.femur] + self.values[roles.tibia]);
        let mut out: Vec<f64> = self
            .values
            .iter()
            .zip(&topology.dimensions)
            .map(|(v, (_, kind))| match kind {
                DimensionKind::AngleDeg | DimensionKind::Ratio => *v,
                DimensionKind::Length
                | DimensionKind::PointX
                | DimensionKind::PointY
                | DimensionKind::Coordinate => v * s,
            })
            .collect();
        out[roles.femur] = thigh_mm;
        out[roles.tibia] = shank_mm;
        out
    }
}

/// A file of a topology's seed designs, with its sha256 for the manifests.
///
/// ```
/// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
/// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
/// let s = exosynth::problem::Seeds::from_path("problems/seeds/four-bar-leg.csv", &t).unwrap();
/// assert!(!s.designs.is_empty() && s.sha256.len() == 64);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Seeds {
    /// The file.
    pub file: PathBuf,
    /// sha256 of its bytes, hex.
    pub sha256: String,
    /// Its designs, in file order.
    pub designs: Vec<Seed>,
}

impl Seeds {
    /// Reads and checks a seed file of `topology`.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let e = exosynth::problem::Seeds::from_path("no/such.csv", &t).unwrap_err();
    /// assert!(e.to_string().contains("no/such.csv"));
    /// ```
    pub fn from_path(path: impl AsRef<Path>, topology: &Topology) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        Self::parse(path, &super::read_text(path)?, topology)
    }

    /// [`Seeds::from_path`] on text already read: every column present, every number
    /// finite, lengths not negative and the modules positive, modes and direction +1 or -1.
    /// Errors name the file, the line and the column.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let csv = std::fs::read_to_string("problems/seeds/four-bar-leg.csv").unwrap();
    /// let bad = csv.replace(",direction", ",dir");
    /// let e = exosynth::problem::Seeds::parse("s.csv", &bad, &t).unwrap_err().to_string();
    /// assert!(e.contains("s.csv") && e.contains("`direction`"), "{e}");
    /// ```
    pub fn parse(
        path: impl AsRef<Path>,
        text: &str,
        topology: &Topology,
    ) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let Some(roles) = &topology.roles else {
            return Err(ProblemError::new(
                path,
                None,
                None,
                format!("{} has no [roles]: seed designs are a leg's", topology.name),
            ));
        };
        let (mut reader, _) = crate::gait::csv_with_headers(path, text, false)?;
        // the names as written: a topology's names are case-sensitive
        let headers = reader.headers().cloned().unwrap_or_default();
        // the header is the first line that is not a comment
        let header_line = text
            .lines()
            .position(|l| !l.trim_start().starts_with('#'))
            .map_or(1, |i| i + 1);
        let column = |name: &str| {
            headers.iter().position(|h| h == name).ok_or_else(|| {
                ProblemError::new(path, Some(header_line), Some(name), "no such column")
            })
        };
        // A module's column may be named for the patient it holds (the paper leg's seed files
        // of earlier versions give thigh_mm and shank_mm, not AF and FM).
        let dims: Vec<usize> = topology
            .dimensions
            .iter()
            .enumerate()
            .map(|(i, (n, _))| {
                let alias = match i {
                    i if i == roles.femur => "thigh_mm",
                    i if i == roles.tibia => "shank_mm",
                    _ => "",
                };
                column(n).or_else(|e| {
                    headers
                        .iter()
                        .position(|h| !alias.is_empty() && h == alias)
                        .ok_or(e)
                })
            })
            .collect::<Result<_, _>>()?;
        let modes: Vec<usize> = topology
            .modes
            .iter()
            .map(|n| column(n))
            .collect::<Result<_, _>>()?;
        let (direction, phase) = (column("direction")?, column("phase_offset_deg")?);
        let mut designs = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                ProblemError::new(path, line, None, format!("not a CSV row: {e}"))
            })?;
            let line = record.position().map(|p| p.line() as usize);
            let bad = |name: &str, why: &str| ProblemError::new(path, line, Some(name), why);
            let number = |i: usize, name: &str| -> Result<f64, ProblemError> {
                let v: f64 = record
                    .get(i)
                    .unwrap_or("")
                    .parse()
                    .map_err(|_| bad(name, "not a number"))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(bad(name, "must be a finite number"))
                }
            };
            let sign = |i: usize, name: &str| -> Result<AssemblyMode, ProblemError> {
                // designs.csv writes the direction as a number (1.0)
                record
                    .get(i)
                    .and_then(|s| s.parse::<f64>().ok())
                    .filter(|v| v.abs() == 1.0)
                    .and_then(|v| AssemblyMode::from_sign(v as i64))
                    .ok_or_else(|| bad(name, "must be +1 or -1"))
            };
            let mut values = Vec::with_capacity(dims.len());
            for (&i, (name, kind)) in dims.iter().zip(&topology.dimensions) {
                let v = number(i, name)?;
                if *kind == DimensionKind::Length && v < 0.0 {
                    return Err(bad(name, "a length cannot be negative"));
                }
                values.push(v);
            }
            for m in [roles.femur, roles.tibia] {
                if values[m] <= 0.0 {
                    let name = &topology.dimensions[m].0;
                    return Err(bad(name, "a module (the seed's patient) must be positive"));
                }
            }
            let modes = modes
                .iter()
                .zip(&topology.modes)
                .map(|(&i, name)| sign(i, name))
                .collect::<Result<_, _>>()?;
            designs.push(Seed {
                values,
                modes,
                direction: sign(direction, "direction")?.as_int(),
                phase_offset_deg: number(phase, "phase_offset_deg")?,
            });
        }
        if designs.is_empty() {
            return Err(ProblemError::new(path, None, None, "holds no seed design"));
        }
        Ok(Seeds {
            file: path.to_path_buf(),
            sha256: crate::store::sha256_hex(text.as_bytes()),
            designs,
        })
    }
}
