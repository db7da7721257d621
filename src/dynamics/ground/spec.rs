//! The numbers of a walk on the ground: the `[ground]` table (contact law, feet, masses, motor,
//! time), whether the frame may pitch, and the walking limits a search can set.

use super::{ContactLaw, GroundFigures};

/// Everything the ground simulation needs besides the design, with the paper's values and
/// stated assumptions as defaults (docs/method.md, "The walk on the ground").
///
/// ```
/// use exosynth::dynamics::ground::GroundSpec;
/// let s = GroundSpec::default();
/// assert_eq!((s.stiffness_n_per_mm, s.exponent, s.damping_n_s_per_mm), (1200.0, 1.2, 400.0));
/// assert_eq!((s.penetration_mm, s.friction, s.bar_kg_per_m), (0.1, 0.4, 0.78));
/// assert!(s.check().is_ok());
/// let bad = GroundSpec { exponent: 0.9, ..s };
/// assert_eq!(bad.check().unwrap_err().0, "exponent");
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundSpec {
    /// Contact stiffness `k`, N/mm^e (Table 1: 1200).
    pub stiffness_n_per_mm: f64,
    /// Force exponent `e`, >= 1 (Table 1: 1.2).
    pub exponent: f64,
    /// Full damping `c`, N s/mm (Table 1: 400).
    pub damping_n_s_per_mm: f64,
    /// Penetration at which the damping is full, mm (Table 1: 0.1).
    pub penetration_mm: f64,
    /// Coulomb friction coefficient (Table 1: 0.4).
    pub friction: f64,
    /// Slip speed below which friction is regularised, mm/s (not in Table 1: 1).
    pub slip_velocity_mm_s: f64,
    /// The heel's contact point behind the ankle, mm.
    pub heel_mm: f64,
    /// The toe's contact point ahead of the ankle, mm.
    pub toe_mm: f64,
    /// The sole below the ankle along the shank, mm (0: the ankle on the ground, as the
    /// kinematic walk has it).
    pub sole_mm: f64,
    /// The sole's angle to the shank's perpendicular, deg, positive toe down when the shank
    /// is vertical (default: level at mid-stance, where the ankle is lowest).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foot_angle_deg: Option<f64>,
    /// Linear density of every bar, the foot's included, kg/m (steel 20 x 5 mm: 0.78).
    pub bar_kg_per_m: f64,
    /// The frame's own mass beside its bars (motor, reducer, cross-member), at the hip, kg.
    pub frame_mass_kg: f64,
    /// A payload on the frame at the hip (the wearer's trunk), kg.
    pub payload_kg: f64,
    /// Carry the wearer's thigh, shank and foot on each leg (the design's `[dynamics]`
    /// mass_kg, Winter's segment table).
    pub wearer: bool,
    /// Each foot's mass, kg (default: its bar, heel to toe, at `bar_kg_per_m`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foot_mass_kg: Option<f64>,
    /// Crank speed, rad/s (default: the design's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega_rad_s: Option<f64>,
    /// The motor's torque limit on the shaft, N m (default: none, the speed is held).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_max_torque_nm: Option<f64>,
    /// The speed loop's gain when the motor saturates, 1/s.
    pub speed_gain_per_s: f64,
    /// The frame's pitch: free (the paper's model), or held level by the wearer or a harness
    /// (its holding torque is then reported).
    pub pitch: Pitch,
    /// Crank turns measured, after the settling turns.
    pub turns: u32,
    /// Crank turns simulated first and not measured.
    pub settle_turns: u32,
    /// Time between recorded samples, s.
    pub output_step_s: f64,
    /// The integrator's relative tolerance (absolute: a thousandth of it, in m, rad and J).
    pub tolerance: f64,
}

impl Default for GroundSpec {
    fn default() -> Self {
        let law = ContactLaw::paper();
        GroundSpec {
            stiffness_n_per_mm: law.stiffness_n_per_mm,
            exponent: law.exponent,
            damping_n_s_per_mm: law.damping_n_s_per_mm,
            penetration_mm: law.penetration_mm,
            friction: law.friction,
            slip_velocity_mm_s: law.slip_velocity_mm_s,
            heel_mm: 50.0,
            toe_mm: 150.0,
            sole_mm: 0.0,
            foot_angle_deg: None,
            bar_kg_per_m: 0.78,
            frame_mass_kg: 2.0,
            payload_kg: 0.0,
            wearer: false,
            foot_mass_kg: None,
            omega_rad_s: None,
            motor_max_torque_nm: None,
            speed_gain_per_s: 50.0,
            pitch: Pitch::Free,
            turns: 10,
            settle_turns: 1,
            output_step_s: 0.002,
            tolerance: 1e-9,
        }
    }
}

impl GroundSpec {
    /// The first key whose value cannot be simulated, and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let finite = [
            ("stiffness_n_per_mm", self.stiffness_n_per_mm),
            ("exponent", self.exponent),
            ("damping_n_s_per_mm", self.damping_n_s_per_mm),
            ("penetration_mm", self.penetration_mm),
            ("friction", self.friction),
            ("slip_velocity_mm_s", self.slip_velocity_mm_s),
            ("heel_mm", self.heel_mm),
            ("toe_mm", self.toe_mm),
            ("sole_mm", self.sole_mm),
            ("bar_kg_per_m", self.bar_kg_per_m),
            ("frame_mass_kg", self.frame_mass_kg),
            ("payload_kg", self.payload_kg),
            ("speed_gain_per_s", self.speed_gain_per_s),
            ("output_step_s", self.output_step_s),
            ("tolerance", self.tolerance),
        ];
        for (key, v) in finite {
            if !v.is_finite() {
                return Err((key, format!("must be a finite number, got {v}")));
            }
        }
        let positive = [
            ("stiffness_n_per_mm", self.stiffness_n_per_mm),
            ("penetration_mm", self.penetration_mm),
            ("slip_velocity_mm_s", self.slip_velocity_mm_s),
            ("speed_gain_per_s", self.speed_gain_per_s),
            ("output_step_s", self.output_step_s),
            ("tolerance", self.tolerance),
        ];
        for (key, v) in positive {
            if v <= 0.0 {
                return Err((key, format!("must be > 0, got {v}")));
            }
        }
        let non_negative = [
            ("damping_n_s_per_mm", self.damping_n_s_per_mm),
            ("friction", self.friction),
            ("heel_mm", self.heel_mm),
            ("toe_mm", self.toe_mm),
            ("sole_mm", self.sole_mm),
            ("bar_kg_per_m", self.bar_kg_per_m),
            ("frame_mass_kg", self.frame_mass_kg),
            ("payload_kg", self.payload_kg),
        ];
        for (key, v) in non_negative {
            if v < 0.0 {
                return Err((key, format!("must be >= 0, got {v}")));
            }
        }
        if self.exponent < 1.0 {
            return Err((
                "exponent",
                format!(
                    "the force exponent must be >= 1 (below 1 the contact stiffness is infinite at first touch), got {}",
                    self.exponent
                ),
            ));
        }
        if self.heel_mm + self.toe_mm <= 0.0 {
            return Err((
                "toe_mm",
                "the foot has zero length: heel_mm + toe_mm must be > 0 (one contact point cannot stand)".into(),
            ));
        }
        if self.tolerance >= 0.1 {
            return Err((
                "tolerance",
                format!("must be < 0.1, got {}", self.tolerance),
            ));
        }
        if self.turns == 0 {
            return Err(("turns", "simulate at least one turn".into()));
        }
        if let Some(m) = self.foot_mass_kg
            && !(m.is_finite() && m >= 0.0)
        {
            return Err(("foot_mass_kg", format!("must be >= 0, got {m}")));
        }
        if let Some(a) = self.foot_angle_deg
            && !(a.is_finite() && a.abs() < 90.0)
        {
            return Err((
                "foot_angle_deg",
                format!("must be within +-90 deg, got {a}"),
            ));
        }
        if let Some(w) = self.omega_rad_s
            && !(w.is_finite() && w > 0.0)
        {
            return Err(("omega_rad_s", format!("must be > 0, got {w}")));
        }
        if let Some(t) = self.motor_max_torque_nm
            && !(t.is_finite() && t > 0.0)
        {
            return Err(("motor_max_torque_nm", format!("must be > 0, got {t}")));
        }
        Ok(())
    }

    /// The contact law these numbers give.
    pub fn law(&self) -> ContactLaw {
        ContactLaw {
            stiffness_n_per_mm: self.stiffness_n_per_mm,
            exponent: self.exponent,
            damping_n_s_per_mm: self.damping_n_s_per_mm,
            penetration_mm: self.penetration_mm,
            friction: self.friction,
            slip_velocity_mm_s: self.slip_velocity_mm_s,
        }
    }
}

/// Whether the frame may pitch.
///
/// ```
/// use exosynth::dynamics::ground::Pitch;
/// assert_eq!(toml::from_str::<std::collections::BTreeMap<String, Pitch>>("p = \"held\"").unwrap()["p"], Pitch::Held);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pitch {
    /// Free: the frame pitches as the forces make it.
    #[default]
    Free,
    /// Held level: something (the wearer's trunk, a harness) gives the torque.
    Held,
}

/// Bounds on a simulated walk, as search constraints (`[constraints]` max_slip_mm and
/// min_advance_per_turn_mm), each off by default. Both presume a walk: one that fell, or did
/// not finish its turns, advanced 0 mm a turn and misses the slip limit by the limit itself
/// besides any excess (a design that falls at once slips little, and must not pass for one
/// that walks).
///
/// ```
/// use exosynth::dynamics::ground::{GroundFigures, WalkLimits};
/// let l = WalkLimits { max_slip_mm: Some(10.0), min_advance_per_turn_mm: Some(500.0) };
/// let f = GroundFigures { walks: true, max_slip_per_step_mm: 12.5, min_advance_per_turn_mm: 450.0, ..Default::default() };
/// assert_eq!(l.violation(&f), 2.5 + 50.0);
/// let fell = GroundFigures { walks: false, max_slip_per_step_mm: 3.0, min_advance_per_turn_mm: 450.0, ..Default::default() };
/// assert_eq!(l.violation(&fell), 10.0 + 500.0);
/// assert!(WalkLimits::default().is_empty());
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WalkLimits {
    /// The worst step's slip on the ground, mm.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub max_slip_mm: Option<f64>,
    /// The least advance of a measured turn, mm.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub min_advance_per_turn_mm: Option<f64>,
}

impl WalkLimits {
    /// True when neither is set: the search never simulates.
    pub fn is_empty(&self) -> bool {
        self.max_slip_mm.is_none() && self.min_advance_per_turn_mm.is_none()
    }

    /// The summed shortfall of a walk, mm.
    pub fn violation(&self, f: &GroundFigures) -> f64 {
        let advance = if f.walks {
            f.min_advance_per_turn_mm
        } else {
            0.0
        };
        let fell = if f.walks { 0.0 } else { 1.0 };
        self.max_slip_mm
            .map_or(0.0, |l| (f.max_slip_per_step_mm - l).max(0.0) + fell * l)
            + self
                .min_advance_per_turn_mm
                .map_or(0.0, |l| (l - advance).max(0.0))
    }
}
