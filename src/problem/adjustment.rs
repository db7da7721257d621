//! Per-patient adjustments of a shared device besides the femur and tibia modules, named by the
//! topology's dimensions:
//! - `slide`: a pivot that slides along its link, a length dimension (the paper leg's B on the
//!   femur, AB, and G on the tibia, FG);
//! - `telescope`: a link whose length telescopes, a length dimension;
//! - `slot`: a fixed point on a straight slotted bracket at `slot_deg` (the paper leg's crank
//!   pivot D), a point dimension;
//! - `turn`: an angle of a part clamped to its link in indexed holes, an angle dimension (set
//!   in degrees: `travel_deg`, `pitch_deg`).
//!
//! The device fixes each one's centre (a shared dimension, searched like any other) and its
//! travel; each patient's setting is an offset from the centre within the travel. The problem's
//! bounds (or fixed value) of an adjusted dimension hold the centre.

use super::Dimension;
use crate::linkage::{DimensionKind, Topology};

/// What an adjustment moves.
///
/// ```
/// use exosynth::problem::AdjustmentKind;
/// assert_eq!(AdjustmentKind::Slot { slot_deg: 90.0 }.name(), "slot");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AdjustmentKind {
    /// A pivot sliding along its link: a length dimension.
    Slide,
    /// A telescoping link: a length dimension.
    Telescope,
    /// A fixed point on a straight slot, at this angle from the frame's +x axis (deg).
    Slot {
        /// The slot's direction, deg.
        slot_deg: f64,
    },
    /// An angle of a part clamped to its link: an angle dimension, set in degrees.
    Turn,
}

impl AdjustmentKind {
    /// The family file's and device.toml's word for it.
    pub fn name(&self) -> &'static str {
        match self {
            AdjustmentKind::Slide => "slide",
            AdjustmentKind::Telescope => "telescope",
            AdjustmentKind::Slot { .. } => "slot",
            AdjustmentKind::Turn => "turn",
        }
    }

    /// The unit of its travel and settings: "deg" for a turn, "mm" for the rest.
    ///
    /// ```
    /// use exosynth::problem::AdjustmentKind;
    /// assert_eq!((AdjustmentKind::Turn.unit(), AdjustmentKind::Slide.unit()), ("deg", "mm"));
    /// ```
    pub fn unit(&self) -> &'static str {
        match self {
            AdjustmentKind::Turn => "deg",
            _ => "mm",
        }
    }
}

/// One adjustable part of a device, by the topology's dimension names.
///
/// ```
/// use exosynth::problem::{built_in_leg, Adjustment};
/// let t = built_in_leg();
/// let ab = Adjustment::of(&t, "AB", None, 40.0, None).unwrap();
/// assert_eq!(ab.setting_range(), (-20.0, 20.0));
/// let mut values = vec![0.0; t.dimensions.len()];
/// values[1] = 100.0; // AB
/// ab.apply(&mut values, 5.0);
/// assert_eq!(values[1], 105.0);
/// let d = Adjustment::of(&t, "D", None, 40.0, Some(90.0)).unwrap();
/// let mut v = vec![0.0; t.dimensions.len()];
/// d.apply(&mut v, -15.0);
/// assert!((v[9] + 15.0).abs() < 1e-12 && v[8].abs() < 1e-12); // D.y down 15 mm
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Adjustment {
    /// The dimension's name (a point's without `.x`/`.y`): the settings table's column.
    pub name: String,
    /// What it moves.
    pub kind: AdjustmentKind,
    /// Its total travel, in its unit ([`AdjustmentKind::unit`]: mm, or deg for a turn).
    pub travel: f64,
    /// The dimensions it moves and by how much each per unit of setting, in value order.
    pub moves: Vec<(usize, f64)>,
    /// The settings a workshop can make, offsets from the centre in ascending order (position
    /// 0 is the range's low end), in its unit; `None` where any setting within the travel is
    /// allowed.
    pub positions: Option<Vec<f64>>,
}

impl Adjustment {
    /// The adjustment `name` of `topology`: a length (a `slide` unless `kind` says
    /// `telescope`), a point (a `slot`, which needs `slot_deg`) or an angle (a `turn`), with
    /// its `travel` in the dimension's unit (mm, or deg for an angle). The reason of a refusal
    /// is for the caller to place: an unknown dimension, a module, a ratio, a kind that does
    /// not fit the dimension, a travel that is not a number > 0, a slot without a direction.
    ///
    /// ```
    /// use exosynth::problem::{built_in_leg, Adjustment};
    /// let t = built_in_leg();
    /// assert!(Adjustment::of(&t, "AF", None, 20.0, None).unwrap_err().contains("module"));
    /// assert!(Adjustment::of(&t, "D", None, 20.0, None).unwrap_err().contains("slot_deg"));
    /// assert!(Adjustment::of(&t, "XY", None, 20.0, None).unwrap_err().contains("no such dimension"));
    /// assert!(Adjustment::of(&t, "CG", Some("telescope"), 0.0, None).unwrap_err().contains("travel_mm"));
    /// let file = "problems/topologies/stephenson-leg.toml";
    /// let s = exosynth::problem::parse_topology(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    /// let turn = Adjustment::of(&s, "offset_M_deg", None, 10.0, None).unwrap();
    /// assert_eq!((turn.kind.name(), turn.setting_range()), ("turn", (-5.0, 5.0)));
    /// assert!(Adjustment::of(&s, "offset_M_deg", None, 0.0, None).unwrap_err().contains("travel_deg"));
    /// ```
    pub fn of(
        topology: &Topology,
        name: &str,
        kind: Option<&str>,
        travel: f64,
        slot_deg: Option<f64>,
    ) -> Result<Self, String> {
        let index = |n: &str| topology.dimensions.iter().position(|(d, _)| d == n);
        let angle =
            index(name).is_some_and(|i| topology.dimensions[i].1 == DimensionKind::AngleDeg);
        if !(travel.is_finite() && travel > 0.0) {
            return Err(if angle {
                format!(
                    "travel_deg must be a number > 0 (a clamp that cannot turn moves nothing), got {travel}"
                )
            } else {
                format!(
                    "travel_mm must be a number > 0 (a slot of zero length moves nothing), got {travel}"
                )
            });
        }
        let modules: Vec<usize> = topology
            .roles
            .iter()
            .flat_map(|r| [r.femur, r.tibia])
            .collect();
        if let Some(i) = index(name) {
            if modules.contains(&i) {
                return Err(format!(
                    "{name} is a module: the patient sets it (give its range in the problem's [modules])"
                ));
            }
            if angle {
                if kind.is_some_and(|k| k != "turn") {
                    return Err(format!("{name} is an angle: its kind is \"turn\""));
                }
                if slot_deg.is_some() {
                    return Err(format!("slot_deg is a slot's: {name} is an angle"));
                }
                return Ok(Adjustment {
                    name: name.to_string(),
                    kind: AdjustmentKind::Turn,
                    travel,
                    moves: vec![(i, 1.0)],
                    positions: None,
                });
            }
            if topology.dimensions[i].1 != DimensionKind::Length {
                return Err(format!(
                    "{name} is not a length, a point or an angle: a slide or a telescope moves a length, a slot a point, a turn an angle"
                ));
            }
            let kind = match kind {
                None | Some("slide") => AdjustmentKind::Slide,
                Some("telescope") => AdjustmentKind::Telescope,
                Some(other) => {
                    return Err(format!(
                        "{name} is a length: kind \"slide\" or \"telescope\", got {other:?}"
                    ));
                }
            };
            if slot_deg.is_some() {
                return Err(format!("slot_deg is a slot's: {name} is a length"));
            }
            return Ok(Adjustment {
                name: name.to_string(),
                kind,
                travel,
                moves: vec![(i, 1.0)],
                positions: None,
            });
        }
        if let (Some(x), Some(y)) = (index(&format!("{name}.x")), index(&format!("{name}.y"))) {
            if kind.is_some_and(|k| k != "slot") {
                return Err(format!("{name} is a point: its kind is \"slot\""));
            }
            let deg = slot_deg.ok_or_else(|| {
                format!("{name} is a point on a slot: give slot_deg, its direction")
            })?;
            if !deg.is_finite() {
                return Err(format!("slot_deg must be a finite angle, got {deg}"));
            }
            let (s, c) = deg.to_radians().sin_cos();
            return Ok(Adjustment {
                name: name.to_string(),
                kind: AdjustmentKind::Slot { slot_deg: deg },
                travel,
                moves: vec![(x, c), (y, s)],
                positions: None,
            });
        }
        let points: Vec<&str> = topology
            .dimensions
            .iter()
            .filter(|(_, k)| *k == DimensionKind::PointX)
            .filter_map(|(n, _)| n.strip_suffix(".x"))
            .collect();
        let lengths: Vec<&str> = topology
            .dimensions
            .iter()
            .enumerate()
            .filter(|(i, (_, k))| *k == DimensionKind::Length && !modules.contains(i))
            .map(|(_, (n, _))| n.as_str())
            .collect();
        let angles: Vec<&str> = topology
            .dimensions
            .iter()
            .filter(|(_, k)| *k == DimensionKind::AngleDeg)
            .map(|(n, _)| n.as_str())
            .collect();
        Err(format!(
            "no such dimension of {}: its lengths are {}, its points {} and its angles {}",
            topology.name,
            lengths.join(", "),
            points.join(", "),
            if angles.is_empty() {
                "none".to_string()
            } else {
                angles.join(", ")
            }
        ))
    }

    /// The adjustment with discrete positions: every `pitch` from the range's low end, or
    /// the listed `positions` (each from the low end, within the travel), in its unit
    /// (`pitch_mm`, or `pitch_deg` for a turn). The reason of a refusal names the key.
    ///
    /// ```
    /// use exosynth::problem::{built_in_leg, Adjustment};
    /// let ab = Adjustment::of(&built_in_leg(), "AB", None, 20.0, None).unwrap();
    /// let p = ab.clone().with_positions(Some(5.0), None).unwrap();
    /// assert_eq!(p.positions.as_deref(), Some(&[-10.0, -5.0, 0.0, 5.0, 10.0][..]));
    /// assert_eq!(p.position_of(5.0), Some(3));
    /// assert!(ab.clone().with_positions(Some(0.0), None).unwrap_err().contains("pitch_mm"));
    /// assert!(ab.with_positions(None, Some(&[0.0, 25.0])).unwrap_err().contains("outside"));
    /// ```
    pub fn with_positions(self, pitch: Option<f64>, list: Option<&[f64]>) -> Result<Self, String> {
        let low = self.setting_range().0;
        let positions = positions_from(self.travel, pitch, list, self.kind.unit())?;
        Ok(Adjustment {
            positions: positions.map(|p| p.iter().map(|v| low + v).collect()),
            ..self
        })
    }

    /// The index of a setting among the positions (`None` without positions or off them).
    pub fn position_of(&self, setting: f64) -> Option<usize> {
        position_index(self.positions.as_deref()?, setting)
    }

    /// The range of a patient's setting: an offset from the centre, in its unit.
    ///
    /// ```
    /// let d = exosynth::problem::Adjustment::of(&exosynth::problem::built_in_leg(), "D", None, 30.0, Some(0.0)).unwrap();
    /// assert_eq!(d.setting_range(), (-15.0, 15.0));
    /// ```
    pub fn setting_range(&self) -> (f64, f64) {
        let h = 0.5 * self.travel;
        (-h, h)
    }

    /// Writes a patient's setting into a design's values (the topology's order), which hold
    /// the device's centres.
    pub fn apply(&self, values: &mut [f64], setting: f64) {
        for &(i, per_mm) in &self.moves {
            if let Some(v) = values.get_mut(i) {
                *v += setting * per_mm;
            }
        }
    }

    /// Checks that every setting leaves an adjusted length positive: `dimensions` (the
    /// problem's, in the topology's order) hold the centre, and the travel reaches half either
    /// side. The reason names the dimension.
    ///
    /// ```
    /// use exosynth::problem::{built_in_leg, Adjustment, Dimension};
    /// let t = built_in_leg();
    /// let mut dims = vec![Dimension::Fixed(1.0); t.dimensions.len()];
    /// dims[1] = Dimension::Free { lo: 30.0, hi: 300.0 };
    /// assert!(Adjustment::of(&t, "AB", None, 40.0, None).unwrap().check(&dims).is_ok());
    /// let wide = Adjustment::of(&t, "AB", None, 60.0, None).unwrap();
    /// assert!(wide.check(&dims).unwrap_err().contains("AB"));
    /// ```
    pub fn check(&self, dimensions: &[Dimension]) -> Result<(), String> {
        if matches!(
            self.kind,
            AdjustmentKind::Slot { .. } | AdjustmentKind::Turn
        ) {
            return Ok(()); // a point may sit anywhere, an angle take any value
        }
        for &(i, _) in &self.moves {
            let lowest = match dimensions.get(i) {
                Some(Dimension::Free { lo, .. }) => *lo,
                Some(Dimension::Fixed(v)) => *v,
                None => continue,
            };
            if lowest - 0.5 * self.travel <= 0.0 {
                return Err(format!(
                    "a travel of {} mm would take {} from its lowest centre {lowest} mm to zero or below",
                    self.travel, self.name
                ));
            }
        }
        Ok(())
    }

    /// The dimension names it moves (a point's `.x` and `.y`), for the columns it changes.
    pub fn dimension_names<'a>(&self, topology: &'a Topology) -> Vec<&'a str> {
        self.moves
            .iter()
            .map(|&(i, _)| topology.dimensions[i].0.as_str())
            .collect()
    }
}

/// The positions of a travel, each from the range's low end (0 to `travel`), ascending: every
/// `pitch` from 0, or a `list`; none when neither is given. `unit` ("mm" or "deg") names the
/// keys (`pitch_mm`, `positions_deg`, ...). Refuses both at once, a pitch that is not a number
/// > 0, an empty list, a position outside the travel and a list out of order, naming the key.
///
/// ```
/// use exosynth::problem::positions_from;
/// assert_eq!(positions_from(10.0, Some(4.0), None, "mm").unwrap(), Some(vec![0.0, 4.0, 8.0]));
/// assert_eq!(positions_from(10.0, None, Some(&[0.0, 10.0]), "mm").unwrap(), Some(vec![0.0, 10.0]));
/// assert_eq!(positions_from(10.0, None, None, "mm").unwrap(), None);
/// assert!(positions_from(10.0, Some(-1.0), None, "deg").unwrap_err().contains("pitch_deg"));
/// assert!(positions_from(10.0, None, Some(&[5.0, 2.0]), "mm").unwrap_err().contains("ascending"));
/// ```
pub fn positions_from(
    travel: f64,
    pitch: Option<f64>,
    list: Option<&[f64]>,
    unit: &str,
) -> Result<Option<Vec<f64>>, String> {
    match (pitch, list) {
        (None, None) => Ok(None),
        (Some(_), Some(_)) => Err(format!("give pitch_{unit} or positions_{unit}, not both")),
        (Some(p), None) => {
            if !(p.is_finite() && p > 0.0) {
                return Err(format!("pitch_{unit} must be a number > 0, got {p}"));
            }
            // the count first, so that no sum of pitches drifts past the range's end
            let n = ((travel / p) + 1e-9).floor() as usize;
            if n > 10_000 {
                return Err(format!(
                    "pitch_{unit} {p} gives {} positions over {travel} {unit}: at most 10000",
                    n + 1
                ));
            }
            Ok(Some((0..=n).map(|i| i as f64 * p).collect()))
        }
        (None, Some(v)) => {
            if v.is_empty() {
                return Err(format!("positions_{unit} needs at least one position"));
            }
            if let Some(x) = v
                .iter()
                .find(|x| !(x.is_finite() && (0.0..=travel).contains(*x)))
            {
                return Err(format!(
                    "position {x} {unit} is outside its range: 0 (the low end) to {travel} {unit}"
                ));
            }
            if v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(format!(
                    "positions_{unit} must be in ascending order, each once"
                ));
            }
            Ok(Some(v.to_vec()))
        }
    }
}

/// The index of `value` among ascending `positions` (within 1e-9 mm), or `None`.
///
/// ```
/// assert_eq!(exosynth::problem::position_index(&[350.0, 355.0], 355.0), Some(1));
/// assert_eq!(exosynth::problem::position_index(&[350.0, 355.0], 352.0), None);
/// ```
pub fn position_index(positions: &[f64], value: f64) -> Option<usize> {
    positions
        .iter()
        .position(|p| (p - value).abs() <= 1e-9 * (1.0 + value.abs()))
}

/// The indices of the positions either side of `value` (one where it sits on a position or
/// beyond an end): the candidates a search over positions starts from.
///
/// ```
/// assert_eq!(exosynth::problem::bracket(&[0.0, 5.0, 10.0], 6.0), vec![1, 2]);
/// assert_eq!(exosynth::problem::bracket(&[0.0, 5.0, 10.0], 5.0), vec![1]);
/// assert_eq!(exosynth::problem::bracket(&[0.0, 5.0, 10.0], 12.0), vec![2]);
/// ```
pub fn bracket(positions: &[f64], value: f64) -> Vec<usize> {
    if let Some(i) = position_index(positions, value) {
        return vec![i];
    }
    let above = positions.partition_point(|p| *p < value);
    match above {
        0 => vec![0],
        n if n == positions.len() => vec![n - 1],
        n => vec![n - 1, n],
    }
}
