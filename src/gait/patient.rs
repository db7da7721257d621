//! Patients: segment lengths from height (Winter, after Drillis & Contini) or as measured,
//! checked against plausible adult limits.

use crate::input::ProblemError;
use std::path::Path;

/// Thigh (hip joint to knee joint) as a fraction of body height.
pub const THIGH_PER_HEIGHT: f64 = 0.245;
/// Shank (knee joint to ankle joint) as a fraction of body height.
pub const SHANK_PER_HEIGHT: f64 = 0.246;

/// Plausible adult limits. Adult stature runs from about 1500 mm (5th percentile women) to
/// 1870 mm (95th percentile men); the limits leave room on both sides for real patients and
/// refuse what is surely a typo or a wrong unit.
pub mod limits {
    /// Body height, mm.
    pub const HEIGHT_MM: (f64, f64) = (1200.0, 2200.0);
    /// Thigh length, mm (0.245 x the height limits, widened by about 10 %).
    pub const THIGH_MM: (f64, f64) = (260.0, 600.0);
    /// Shank length, mm.
    pub const SHANK_MM: (f64, f64) = (260.0, 600.0);
    /// Thigh-to-shank ratio: Winter's proportions give 0.996; measured adults stay well
    /// inside this band.
    pub const THIGH_TO_SHANK: (f64, f64) = (0.8, 1.25);
    /// Body mass, kg.
    pub const MASS_KG: (f64, f64) = (30.0, 200.0);
}

/// A patient's segment lengths.
///
/// ```
/// use exosynth::gait::Patient;
/// let p = Patient::from_height("p.toml", 1750.0).unwrap();
/// assert!((p.thigh_mm - 428.75).abs() < 1e-9);
/// assert!((p.shank_mm - 430.5).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patient {
    /// Body height, mm, where given.
    pub height_mm: Option<f64>,
    /// Hip joint to knee joint, mm.
    pub thigh_mm: f64,
    /// Knee joint to ankle joint, mm.
    pub shank_mm: f64,
}

fn check(
    source: &Path,
    key: &str,
    value: f64,
    (lo, hi): (f64, f64),
    what: &str,
) -> Result<f64, ProblemError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(ProblemError::new(
            source,
            None,
            Some(key),
            format!("{what} {value} is outside the plausible adult range [{lo}, {hi}]"),
        ))
    }
}

impl Patient {
    /// From height alone: thigh 0.245 H, shank 0.246 H.
    ///
    /// ```
    /// use exosynth::gait::Patient;
    /// let e = Patient::from_height("p.toml", 17.5).unwrap_err(); // metres, not mm
    /// assert!(e.to_string().contains("[1200, 2200]"));
    /// ```
    pub fn from_height(source: impl AsRef<Path>, height_mm: f64) -> Result<Self, ProblemError> {
        Self::new(source, Some(height_mm), None, None)
    }

    /// From any of height, thigh and shank: measured lengths override the height's
    /// proportions; a length that is not measured comes from the height.
    ///
    /// ```
    /// use exosynth::gait::Patient;
    /// let p = Patient::new("p.toml", Some(1750.0), Some(450.0), None).unwrap();
    /// assert_eq!((p.thigh_mm, p.shank_mm), (450.0, 430.5));
    /// let e = Patient::new("p.toml", None, Some(450.0), Some(300.0)).unwrap_err();
    /// assert!(e.to_string().contains("thigh-to-shank ratio"));
    /// assert!(Patient::new("p.toml", None, Some(450.0), None).is_err());
    /// ```
    pub fn new(
        source: impl AsRef<Path>,
        height_mm: Option<f64>,
        thigh_mm: Option<f64>,
        shank_mm: Option<f64>,
    ) -> Result<Self, ProblemError> {
        let source = source.as_ref();
        let height = height_mm
            .map(|h| check(source, "height_mm", h, limits::HEIGHT_MM, "height"))
            .transpose()?;
        let from_height = |k: f64| height.map(|h| k * h);
        let thigh = thigh_mm.or(from_height(THIGH_PER_HEIGHT));
        let shank = shank_mm.or(from_height(SHANK_PER_HEIGHT));
        let (Some(thigh), Some(shank)) = (thigh, shank) else {
            let missing = if thigh.is_none() {
                "thigh_mm"
            } else {
                "shank_mm"
            };
            return Err(ProblemError::new(
                source,
                None,
                Some(missing),
                "a patient needs height_mm, or both thigh_mm and shank_mm",
            ));
        };
        let thigh = check(source, "thigh_mm", thigh, limits::THIGH_MM, "thigh length")?;
        let shank = check(source, "shank_mm", shank, limits::SHANK_MM, "shank length")?;
        let ratio = thigh / shank;
        let (lo, hi) = limits::THIGH_TO_SHANK;
        if !(lo..=hi).contains(&ratio) {
            return Err(ProblemError::new(
                source,
                None,
                Some("thigh_mm"),
                format!(
                    "thigh-to-shank ratio {ratio:.3} ({thigh} / {shank} mm) is outside the plausible range [{lo}, {hi}]"
                ),
            ));
        }
        Ok(Patient {
            height_mm: height,
            thigh_mm: thigh,
            shank_mm: shank,
        })
    }
}
