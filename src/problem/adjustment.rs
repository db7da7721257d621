//! Per-patient adjustments of a shared device besides the femur and tibia modules: a pivot that
//! slides along a module (AB on the femur, FG on the tibia) or the crank pivot D on a slotted
//! bracket. The device fixes each slot's centre (a shared dimension, searched like any other)
//! and its travel; each patient's setting is an offset within the travel, found by an inner
//! optimisation.
//!
//! The problem's bounds (or fixed value) of an adjustable dimension hold the slot's centre; the
//! slot reaches half its travel either side, and a sliding length must stay positive over it.

use super::synthesis::{Dimension, PARAMETERS};

/// One adjustable pivot of a device.
///
/// ```
/// use exosynth::problem::Adjustment;
/// let ab = Adjustment::Length { parameter: "AB", travel_mm: 40.0 };
/// assert_eq!(ab.setting_range(), (-20.0, 20.0));
/// let mut all = [0.0; 11];
/// all[1] = 100.0; // AB is the second of PARAMETERS
/// ab.apply(&mut all, 5.0);
/// assert_eq!(all[1], 105.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Adjustment {
    /// A pivot sliding along a module: the length `parameter` ("AB" or "FG") is set per
    /// patient within `travel_mm` centred on the device's value.
    Length {
        /// "AB" or "FG".
        parameter: &'static str,
        /// Total travel of the slot, mm.
        travel_mm: f64,
    },
    /// The crank pivot D on a straight slot through the device's D, at `slot_deg`
    /// (counterclockwise from the problem frame's +x), `travel_mm` long.
    Slot {
        /// Direction of the slot, degrees.
        slot_deg: f64,
        /// Total travel of the slot, mm.
        travel_mm: f64,
    },
}

/// The parameters a [`Adjustment::Length`] may slide.
pub const SLIDING: [&str; 2] = ["AB", "FG"];

fn index(name: &str) -> usize {
    PARAMETERS.iter().position(|p| *p == name).unwrap_or(0)
}

impl Adjustment {
    /// The name the settings table and the device use: "AB", "FG" or "D".
    ///
    /// ```
    /// use exosynth::problem::Adjustment;
    /// assert_eq!(Adjustment::Slot { slot_deg: 90.0, travel_mm: 30.0 }.name(), "D");
    /// ```
    pub fn name(&self) -> &'static str {
        match self {
            Adjustment::Length { parameter, .. } => parameter,
            Adjustment::Slot { .. } => "D",
        }
    }

    /// The travel, mm.
    ///
    /// ```
    /// use exosynth::problem::Adjustment;
    /// assert_eq!(Adjustment::Slot { slot_deg: 0.0, travel_mm: 30.0 }.travel_mm(), 30.0);
    /// ```
    pub fn travel_mm(&self) -> f64 {
        match self {
            Adjustment::Length { travel_mm, .. } | Adjustment::Slot { travel_mm, .. } => *travel_mm,
        }
    }

    /// The range of a patient's setting: an offset from the slot's centre, mm.
    ///
    /// ```
    /// use exosynth::problem::Adjustment;
    /// assert_eq!(Adjustment::Slot { slot_deg: 0.0, travel_mm: 30.0 }.setting_range(), (-15.0, 15.0));
    /// ```
    pub fn setting_range(&self) -> (f64, f64) {
        let h = 0.5 * self.travel_mm();
        (-h, h)
    }

    /// Writes a patient's setting into a full parameter vector (in [`PARAMETERS`] order) that
    /// holds the device's centres.
    ///
    /// ```
    /// use exosynth::problem::Adjustment;
    /// let d = Adjustment::Slot { slot_deg: 90.0, travel_mm: 40.0 };
    /// let mut all = [0.0; 11];
    /// all[6] = 10.0; // D.x
    /// all[7] = -200.0; // D.y
    /// d.apply(&mut all, -15.0);
    /// assert!((all[6] - 10.0).abs() < 1e-12 && (all[7] + 215.0).abs() < 1e-12);
    /// ```
    pub fn apply(&self, all: &mut [f64; 11], setting: f64) {
        match self {
            Adjustment::Length { parameter, .. } => all[index(parameter)] += setting,
            Adjustment::Slot { slot_deg, .. } => {
                let (s, c) = slot_deg.to_radians().sin_cos();
                all[index("D.x")] += setting * c;
                all[index("D.y")] += setting * s;
            }
        }
    }

    /// Checks that every setting leaves the pivot's length positive: the problem's bounds (or
    /// fixed value) hold the slot's centre, and the slot reaches half its travel either side.
    /// The reason of a refusal names the dimension.
    ///
    /// ```
    /// use exosynth::problem::{Adjustment, Dimension};
    /// let mut dims = [Dimension::Fixed(1.0); 11];
    /// dims[1] = Dimension::Free { lo: 30.0, hi: 300.0 };
    /// assert!(Adjustment::Length { parameter: "AB", travel_mm: 40.0 }.check(&dims).is_ok());
    /// let wide = Adjustment::Length { parameter: "AB", travel_mm: 60.0 };
    /// assert!(wide.check(&dims).unwrap_err().contains("AB"));
    /// ```
    pub fn check(&self, dims: &[Dimension; 11]) -> Result<(), String> {
        let Adjustment::Length {
            parameter,
            travel_mm,
        } = self
        else {
            return Ok(()); // D may sit anywhere
        };
        let lowest = match dims[index(parameter)] {
            Dimension::Free { lo, .. } => lo,
            Dimension::Fixed(v) => v,
        };
        if lowest - 0.5 * travel_mm <= 0.0 {
            return Err(format!(
                "a travel of {travel_mm} mm would take {parameter} from its lowest centre {lowest} mm to zero or below"
            ));
        }
        Ok(())
    }
}
