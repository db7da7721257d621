//! Design files of the paper's leg as earlier versions wrote them, with the paper's joint pairs
//! as top-level keys, read into the one design form (the built-in paper-second topology, its
//! values and modes). A file without modes leaves them to `analyse`, which picks the wearable
//! one.
//!
//! ```toml
//! DE = 12.5
//! AB = 100.0
//! AF = 450.0
//! BE = 180.0
//! CE = 120.0
//! FG = 190.0
//! CG = 290.0
//! FM = 440.0
//! D = [71.0, -252.0]
//! omega_rad_s = 3.0
//! forward = "-x"      # optional, default "+x"
//! mode_B = -1         # optional: without modes, the wearable one is analysed
//! mode_G = -1
//! offset_B_deg = 0.0  # optional, as are offset_C_deg and offset_G_deg
//! ```

use super::{Design, DesignGoal, ProblemError, line_of, toml_error};
use crate::linkage::{AssemblyMode, Mechanism, human::Forward};
use nalgebra::Point2;
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct RawLeg {
    name: Option<Spanned<String>>,
    description: Option<String>,
    topology: Option<Spanned<String>>,
    forward: Option<Spanned<String>>,
    omega_rad_s: Spanned<f64>,
    DE: Spanned<f64>,
    AB: Spanned<f64>,
    AF: Spanned<f64>,
    BE: Spanned<f64>,
    CE: Spanned<f64>,
    FG: Spanned<f64>,
    CG: Spanned<f64>,
    FM: Spanned<f64>,
    D: Spanned<Vec<f64>>,
    offset_B_deg: Option<Spanned<f64>>,
    offset_C_deg: Option<Spanned<f64>>,
    offset_G_deg: Option<Spanned<f64>>,
    mode_B: Option<Spanned<i64>>,
    mode_G: Option<Spanned<i64>>,
    patient: Option<super::sections::RawPatientSection>,
    dynamics: Option<super::sections::RawDynamics>,
}

/// Reads a leg design file of the earlier form into the one design form: the built-in
/// paper-second topology with the file's numbers under its names. Every refusal names the
/// file, the key and its line, as the earlier reader did.
///
/// ```
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let d = exosynth::problem::parse_design("problems/paper-leg.toml", &text).unwrap();
/// assert_eq!((d.name.as_str(), d.mechanism.topology.name.as_str()), ("paper-leg", "paper-second"));
/// assert!(d.modes_given);
/// let e = exosynth::problem::parse_design("x.toml", "DE = 12.5\nAB = -100\n").unwrap_err();
/// assert!(e.to_string().starts_with("x.toml"));
/// ```
pub(crate) fn leg_design(file: &Path, text: &str) -> Result<Design, ProblemError> {
    let raw: RawLeg = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    super::synthesis::check_built_in(file, text, raw.topology.as_ref())?;
    let at = |s: &std::ops::Range<usize>| Some(line_of(text, s.start));
    let length = |key: &str, v: &Spanned<f64>, allow_zero: bool| {
        let x = *v.get_ref();
        let ok = x.is_finite() && (x > 0.0 || (allow_zero && x == 0.0));
        if ok {
            Ok(x)
        } else {
            let need = if allow_zero { ">= 0" } else { "> 0" };
            Err(ProblemError::new(
                file,
                at(&v.span()),
                Some(key),
                format!("a length must be a finite number {need} mm, got {x}"),
            ))
        }
    };
    let angle = |key: &str, v: &Option<Spanned<f64>>| match v {
        None => Ok(0.0),
        Some(s) if s.get_ref().is_finite() => Ok(*s.get_ref()),
        Some(s) => Err(ProblemError::new(
            file,
            at(&s.span()),
            Some(key),
            format!(
                "an angle must be a finite number of degrees, got {}",
                s.get_ref()
            ),
        )),
    };
    let mode = |key: &str, v: &Option<Spanned<i64>>| match v {
        None => Ok(None),
        Some(s) => AssemblyMode::from_sign(*s.get_ref())
            .map(Some)
            .ok_or_else(|| {
                ProblemError::new(
                    file,
                    at(&s.span()),
                    Some(key),
                    format!("an assembly mode is +1 or -1, got {}", s.get_ref()),
                )
            }),
    };
    let d = match raw.D.get_ref().as_slice() {
        [x, y] if x.is_finite() && y.is_finite() => Point2::new(*x, *y),
        other => {
            return Err(ProblemError::new(
                file,
                at(&raw.D.span()),
                Some("D"),
                format!("the crank pivot is two finite numbers [x, y] in mm, got {other:?}"),
            ));
        }
    };
    let forward = match raw.forward.as_ref() {
        None => Forward::PlusX,
        Some(s) => match s.get_ref().as_str() {
            "+x" => Forward::PlusX,
            "-x" => Forward::MinusX,
            other => {
                return Err(ProblemError::new(
                    file,
                    at(&s.span()),
                    Some("forward"),
                    format!("the walking direction is \"+x\" or \"-x\", got {other:?}"),
                ));
            }
        },
    };
    let omega = length("omega_rad_s", &raw.omega_rad_s, false).map_err(|e| ProblemError {
        reason: format!(
            "the crank speed must be a finite number > 0 rad/s, got {}",
            raw.omega_rad_s.get_ref()
        ),
        ..e
    })?;
    let mode_b = mode("mode_B", &raw.mode_B)?;
    let mode_g = mode("mode_G", &raw.mode_G)?;
    let modes_given = match (mode_b, mode_g) {
        (Some(_), Some(_)) => true,
        (None, None) => false,
        (Some(_), None) | (None, Some(_)) => {
            let (key, span) = match (&raw.mode_B, &raw.mode_G) {
                (Some(s), None) => ("mode_G", s.span()),
                (_, Some(s)) => ("mode_B", s.span()),
                _ => ("mode_B", 0..0),
            };
            return Err(ProblemError::new(
                file,
                at(&span),
                Some(key),
                "give both mode_B and mode_G, or neither (then the wearable mode is chosen)",
            ));
        }
    };
    let values_by_name = [
        ("DE", length("DE", &raw.DE, false)?),
        ("AB", length("AB", &raw.AB, false)?),
        ("AF", length("AF", &raw.AF, false)?),
        ("BE", length("BE", &raw.BE, false)?),
        ("CE", length("CE", &raw.CE, true)?),
        ("FG", length("FG", &raw.FG, false)?),
        ("CG", length("CG", &raw.CG, false)?),
        ("FM", length("FM", &raw.FM, false)?),
        ("D.x", d.x),
        ("D.y", d.y),
        ("offset_B_deg", angle("offset_B_deg", &raw.offset_B_deg)?),
        ("offset_C_deg", angle("offset_C_deg", &raw.offset_C_deg)?),
        ("offset_G_deg", angle("offset_G_deg", &raw.offset_G_deg)?),
    ];
    let topology = super::built_in_leg();
    let values = topology
        .dimensions
        .iter()
        .map(|(n, _)| {
            values_by_name
                .iter()
                .find(|(k, _)| k == n)
                .map_or(0.0, |(_, v)| *v)
        })
        .collect();
    let modes = [mode_b, mode_g]
        .iter()
        .map(|m| m.unwrap_or(AssemblyMode::Minus))
        .collect();
    let mechanism = Mechanism {
        topology,
        values,
        modes,
        forward,
        omega_rad_s: omega,
        schedule: Default::default(),
    };
    mechanism
        .linkage()
        .map_err(|e| ProblemError::new(file, None, None, format!("not a valid linkage: {e}")))?;
    let _ = raw.description;
    let name = super::folder_name(file, text, raw.name, "problem")?;
    let cx = super::sections::Ctx { file, text };
    let dynamics = cx.dynamics(
        raw.dynamics.as_ref(),
        raw.patient.as_ref().and_then(|p| p.mass_kg()),
    )?;
    let patient = raw
        .patient
        .map(|p| super::sections::Ctx { file, text }.patient(&p))
        .transpose()?;
    Ok(Design {
        file: file.to_path_buf(),
        name,
        mechanism,
        goal: patient.map_or(DesignGoal::None, DesignGoal::Patient),
        dynamics,
        modes_given,
        modules_set: false,
    })
}
