//! What a designer reads from a simulated walk, measured over the turns after settling.

use super::Simulation;

/// The walk's figures (every one from the simulated forces and motion, none from geometry).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct GroundFigures {
    /// It advanced on every measured turn and never fell.
    pub walks: bool,
    /// The measured turns completed.
    pub turns_completed: u32,
    /// How far the hip moved forward on each measured turn, mm.
    pub advance_per_turn_mm: Vec<f64>,
    /// Their mean, mm.
    pub mean_advance_per_turn_mm: f64,
    /// The smallest, mm.
    pub min_advance_per_turn_mm: f64,
    /// Mean advance per turn over a turn's time, m/s.
    pub speed_m_s: f64,
    /// The frame's lowest and highest pitch, deg.
    pub pitch_min_deg: f64,
    /// See `pitch_min_deg`.
    pub pitch_max_deg: f64,
    /// Highest minus lowest hip height, mm.
    pub hip_height_excursion_mm: f64,
    /// Slip along the ground per step (one foot's stance), force-weighted over its heel and
    /// toe: the mean over the measured steps, mm.
    pub mean_slip_per_step_mm: f64,
    /// The largest step's slip, mm.
    pub max_slip_per_step_mm: f64,
    /// Complete stances measured (both feet).
    pub steps: usize,
    /// Share of the time each foot (right, left) carries more than 1 % of the weight.
    pub duty_factor: [f64; 2],
    /// Largest normal force of a foot, N.
    pub peak_normal_n: f64,
    /// Largest |tangential force| of a foot, N.
    pub peak_tangential_n: f64,
    /// Largest |motor torque|, N m.
    pub peak_motor_torque_nm: f64,
    /// RMS motor torque, N m.
    pub rms_motor_torque_nm: f64,
    /// Largest motor power, W.
    pub peak_motor_power_w: f64,
    /// RMS motor power, W.
    pub rms_motor_power_w: f64,
    /// Largest |torque holding the frame level|, N m (0 with the pitch free).
    pub peak_pitch_torque_nm: f64,
}

/// The motor's work against where it went, J, over the whole simulated time:
/// `motor = kinetic + potential + stored in the ground springs + damping + friction`.
///
/// ```
/// use exosynth::dynamics::ground::EnergyBalance;
/// let e = EnergyBalance { motor_work_j: 10.0, kinetic_change_j: 1.0, potential_change_j: 2.0,
///     stored_change_j: 0.0, damping_j: 4.0, friction_j: 2.9 };
/// assert!((e.residual_j() - 0.1).abs() < 1e-12);
/// assert!((e.relative_residual() - 0.01).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct EnergyBalance {
    /// The integral of torque times crank speed, J.
    pub motor_work_j: f64,
    /// Kinetic energy at the end less at the start, J.
    pub kinetic_change_j: f64,
    /// Gravitational potential energy, end less start, J.
    pub potential_change_j: f64,
    /// Energy in the contact springs, end less start, J.
    pub stored_change_j: f64,
    /// Dissipated in the normal direction, J.
    pub damping_j: f64,
    /// Dissipated by friction, J.
    pub friction_j: f64,
}

impl EnergyBalance {
    /// Motor work less everything it went into, J.
    pub fn residual_j(&self) -> f64 {
        self.motor_work_j
            - (self.kinetic_change_j
                + self.potential_change_j
                + self.stored_change_j
                + self.damping_j
                + self.friction_j)
    }

    /// The residual over the largest term (the motor's work, as a rule).
    pub fn relative_residual(&self) -> f64 {
        let scale = [
            self.motor_work_j.abs(),
            self.kinetic_change_j.abs(),
            self.potential_change_j.abs(),
            self.damping_j + self.friction_j,
        ]
        .into_iter()
        .fold(f64::MIN_POSITIVE, f64::max);
        self.residual_j().abs() / scale
    }
}

/// The figures of a walk over its measured turns (over all of it if it fell before); a foot is in stance while it carries more
/// than 1 % of `weight_n`.
pub(super) fn measure(sim: &Simulation, weight_n: f64) -> GroundFigures {
    // a walk that fell while settling is measured over what it did
    let first = sim.first_measured();
    let first = if first + 1 >= sim.samples.len() {
        0
    } else {
        first
    };
    let s = &sim.samples[first..];
    let mut f = GroundFigures::default();
    if s.len() < 2 {
        return f;
    }
    let t0 = s[0].time_s;
    let at_time = |t: f64| {
        s.iter()
            .position(|x| (x.time_s - t).abs() < 1e-6 * sim.turn_s)
    };
    for k in 0..sim.spec.turns {
        let (a, b) = (
            at_time(t0 + k as f64 * sim.turn_s),
            at_time(t0 + (k + 1) as f64 * sim.turn_s),
        );
        let (Some(a), Some(b)) = (a, b) else { break };
        f.advance_per_turn_mm.push(s[b].hip_x_mm - s[a].hip_x_mm);
    }
    f.turns_completed = f.advance_per_turn_mm.len() as u32;
    if !f.advance_per_turn_mm.is_empty() {
        let n = f.advance_per_turn_mm.len() as f64;
        f.mean_advance_per_turn_mm = f.advance_per_turn_mm.iter().sum::<f64>() / n;
        f.min_advance_per_turn_mm = f
            .advance_per_turn_mm
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        f.speed_m_s = f.mean_advance_per_turn_mm * 1e-3 / sim.turn_s;
    }
    f.walks = sim.fell.is_none()
        && f.turns_completed == sim.spec.turns
        && f.min_advance_per_turn_mm > 0.0;
    let fold = |v: &dyn Fn(&super::GroundSample) -> f64| {
        s.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(v(x)), hi.max(v(x)))
            })
    };
    (f.pitch_min_deg, f.pitch_max_deg) = fold(&|x| x.pitch_deg);
    let (lo, hi) = fold(&|x| x.hip_y_mm);
    f.hip_height_excursion_mm = hi - lo;
    let threshold = 0.01 * weight_n;
    let mut slips = Vec::new();
    for foot in 0..2 {
        let on = |i: usize| s[i].feet[foot].normal_n > threshold;
        f.duty_factor[foot] = (0..s.len()).filter(|&i| on(i)).count() as f64 / s.len() as f64;
        // complete stances only: from a sample off the ground to the next one off it
        let mut run: Option<f64> = None;
        for i in 1..s.len() {
            match (on(i - 1), on(i), run) {
                (false, true, _) => run = Some(0.0),
                (true, true, Some(slip)) => {
                    let x = &s[i].feet[foot];
                    let p = &s[i - 1].feet[foot];
                    let heel = x.heel_normal_n / x.normal_n;
                    run = Some(
                        slip + heel * (x.heel_x_mm - p.heel_x_mm).abs()
                            + (1.0 - heel) * (x.toe_x_mm - p.toe_x_mm).abs(),
                    );
                }
                (true, false, Some(slip)) => {
                    slips.push(slip);
                    run = None;
                }
                _ => {}
            }
        }
    }
    f.steps = slips.len();
    if !slips.is_empty() {
        f.mean_slip_per_step_mm = slips.iter().sum::<f64>() / slips.len() as f64;
        f.max_slip_per_step_mm = slips.iter().copied().fold(0.0, f64::max);
    }
    let (mut sq_t, mut sq_p) = (0.0, 0.0);
    f.peak_motor_power_w = f64::NEG_INFINITY;
    for x in s {
        for foot in &x.feet {
            f.peak_normal_n = f.peak_normal_n.max(foot.normal_n);
            f.peak_tangential_n = f.peak_tangential_n.max(foot.tangential_n.abs());
        }
        f.peak_motor_torque_nm = f.peak_motor_torque_nm.max(x.motor_torque_nm.abs());
        f.peak_pitch_torque_nm = f.peak_pitch_torque_nm.max(x.pitch_torque_nm.abs());
        f.peak_motor_power_w = f.peak_motor_power_w.max(x.motor_power_w);
        sq_t += x.motor_torque_nm * x.motor_torque_nm;
        sq_p += x.motor_power_w * x.motor_power_w;
    }
    f.rms_motor_torque_nm = (sq_t / s.len() as f64).sqrt();
    f.rms_motor_power_w = (sq_p / s.len() as f64).sqrt();
    f
}

/// The same design's kinematic figures, to set beside the simulated walk: the walk that
/// assumes the lower foot sticks to the floor ([`crate::dynamics::walk`]) and the shaft torque
/// at constant speed with the frame held ([`super::held_torque`], the same masses).
///
/// ```
/// use exosynth::dynamics::ground::KinematicWalk;
/// let k = KinematicWalk::new(None, &[1.0, -3.0], 3.0);
/// assert_eq!((k.held_peak_torque_nm, k.held_rms_torque_nm), (3.0, 5f64.sqrt()));
/// assert!(k.stride_length_mm.is_none());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct KinematicWalk {
    /// One turn's hip travel with the lower ankle pinned, mm.
    pub stride_length_mm: Option<f64>,
    /// Share of the cycle one ankle is within the contact tolerance of the lower.
    pub stance_share: Option<f64>,
    /// The hip's height excursion, mm.
    pub hip_vertical_excursion_mm: Option<f64>,
    /// Its speed, m/s.
    pub walking_speed_m_s: Option<f64>,
    /// Peak |shaft torque| at constant speed, frame held, N m.
    pub held_peak_torque_nm: f64,
    /// Its RMS, N m.
    pub held_rms_torque_nm: f64,
}

impl KinematicWalk {
    /// From the kinematic walk (where the design has one) and the held torque curve.
    /// `omega_rad_s` is the simulated crank speed (the kinematic speed is its stride per turn).
    pub fn new(
        walking: Option<&crate::dynamics::Walking>,
        held_torque_nm: &[f64],
        omega_rad_s: f64,
    ) -> Self {
        let n = held_torque_nm.len().max(1) as f64;
        KinematicWalk {
            stride_length_mm: walking.map(|w| w.stride_length_mm),
            stance_share: walking.map(|w| w.stance_share),
            hip_vertical_excursion_mm: walking.map(|w| w.hip_vertical_excursion_mm),
            walking_speed_m_s: walking
                .map(|w| w.stride_length_mm * 1e-3 * omega_rad_s / std::f64::consts::TAU),
            held_peak_torque_nm: held_torque_nm.iter().fold(0.0, |a, t| a.max(t.abs())),
            held_rms_torque_nm: (held_torque_nm.iter().map(|t| t * t).sum::<f64>() / n).sqrt(),
        }
    }
}
