//! The crank torque at constant crank speed: inverse dynamics of the one-degree-of-freedom
//! chain by the principle of virtual work,
//!
//! `tau(phi) = sum_i [ m_i (a_i - g) . dp_i/dphi + I_i alpha_i dpsi_i/dphi ] - F_ext . dp_M/dphi`,
//!
//! with every position differentiated twice with respect to the crank angle by second-order
//! duals through the same kinematics the search runs: at constant speed `omega`,
//! `a = omega^2 d2p/dphi2` and `alpha = omega^2 d2psi/dphi2`. Since the geometry alone gives
//! those derivatives, the inertia part at any other speed is this one times the squared ratio.

use super::mass::Body;
use crate::linkage::{CrankGrid, DyadSolution, JointId, Linkage, MAX_JOINTS, Program, Step};
use nalgebra::Point2;
use num_dual::{Dual2_64, DualNum};

/// The crank torque over a turn, in its parts, N m, positive in the direction of rotation.
///
/// ```
/// use exosynth::dynamics::{bodies, crank_torque, DynamicsSpec};
/// use exosynth::linkage::{Aligned, CrankGrid};
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// let spec = DynamicsSpec::default();
/// let t = crank_torque(&leg, &bodies(&leg, Some(exosynth::problem::paper_leg().topology.aligned().unwrap()), &spec), &CrankGrid::uniform(360), 3.0, 9.81, None);
/// // gravity does no net work over a turn
/// let work: f64 = t.gravity_nm.iter().sum::<f64>() * std::f64::consts::TAU / 360.0;
/// assert!(work.abs() < 1e-6 * t.summary().peak_crank_torque_nm);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueCurve {
    /// The crank angles, rad.
    pub crank_rad: Vec<f64>,
    /// Crank speed the inertia part is for, rad/s.
    pub omega_rad_s: f64,
    /// Holding the masses up: `sum m g dy/dphi`.
    pub gravity_nm: Vec<f64>,
    /// Accelerating them: `sum m a . dp/dphi + I alpha dpsi/dphi`.
    pub inertia_nm: Vec<f64>,
    /// Against the external load at the ankle: `-F . dp_M/dphi`.
    pub load_nm: Vec<f64>,
    /// The chain's inertia about the crank, `J(phi) = sum m |dp/dphi|^2 + I (dpsi/dphi)^2`,
    /// kg m^2: what an angular acceleration of the crank costs (`J phi''`), which a crank on a
    /// schedule has and a crank at constant speed does not.
    pub inertia_kg_m2: Vec<f64>,
}

/// A torque curve's figures for a motor (one crank, or the shaft of both legs).
///
/// ```
/// use exosynth::dynamics::TorqueCurve;
/// let t = TorqueCurve { crank_rad: vec![0.0, 1.0], omega_rad_s: 2.0,
///     gravity_nm: vec![1.0, -3.0], inertia_nm: vec![0.0, 0.0], load_nm: vec![0.0, 0.0],
///     inertia_kg_m2: vec![0.0, 0.0] };
/// let s = t.summary();
/// assert_eq!((s.peak_crank_torque_nm, s.peak_at_crank_deg), (3.0, 1f64.to_degrees()));
/// assert_eq!((s.peak_crank_power_w, s.min_crank_power_w), (2.0, -6.0));
/// assert!((s.rms_crank_torque_nm - 5f64.sqrt()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TorqueSummary {
    /// Crank speed, rad/s.
    pub omega_rad_s: f64,
    /// Largest |torque|, N m.
    pub peak_crank_torque_nm: f64,
    /// The crank angle of that peak, deg.
    pub peak_at_crank_deg: f64,
    /// Root mean square over the turn, N m.
    pub rms_crank_torque_nm: f64,
    /// Largest power into the crank, W.
    pub peak_crank_power_w: f64,
    /// Most negative power (the crank is driven back: regenerative), W.
    pub min_crank_power_w: f64,
    /// Largest |gravity part|, N m.
    pub gravity_peak_crank_torque_nm: f64,
    /// Largest |inertia part|, N m.
    pub inertia_peak_crank_torque_nm: f64,
}

impl TorqueCurve {
    /// The total torque at sample `i`.
    pub fn total(&self, i: usize) -> f64 {
        self.gravity_nm[i] + self.inertia_nm[i] + self.load_nm[i]
    }

    /// The totals over the turn.
    pub fn totals(&self) -> Vec<f64> {
        (0..self.crank_rad.len()).map(|i| self.total(i)).collect()
    }

    /// The same motion at another crank speed: inertia scales with its square.
    ///
    /// ```
    /// use exosynth::dynamics::TorqueCurve;
    /// let t = TorqueCurve { crank_rad: vec![0.0], omega_rad_s: 2.0,
    ///     gravity_nm: vec![1.0], inertia_nm: vec![0.5], load_nm: vec![0.0], inertia_kg_m2: vec![0.1] };
    /// assert_eq!(t.at_speed(4.0).inertia_nm, vec![2.0]);
    /// ```
    pub fn at_speed(&self, omega_rad_s: f64) -> TorqueCurve {
        let scale = (omega_rad_s / self.omega_rad_s).powi(2);
        TorqueCurve {
            omega_rad_s,
            inertia_nm: self.inertia_nm.iter().map(|t| t * scale).collect(),
            ..self.clone()
        }
    }

    /// The shaft that drives two such legs half a turn apart (the paper's drive):
    /// `tau(phi) + tau(phi + pi)`. `other` is the other leg's curve on the same grid (a leg
    /// under a stance load differs from its twin by the load's timing); pass `self` otherwise.
    /// Needs an even uniform grid; `None` otherwise.
    ///
    /// ```
    /// use exosynth::dynamics::TorqueCurve;
    /// let t = TorqueCurve { crank_rad: vec![0.0, 1.0, 2.0, 3.0], omega_rad_s: 1.0,
    ///     gravity_nm: vec![1.0, 2.0, 3.0, 4.0], inertia_nm: vec![0.0; 4], load_nm: vec![0.0; 4],
    ///     inertia_kg_m2: vec![0.0; 4] };
    /// assert_eq!(t.shaft(&t).unwrap().gravity_nm, vec![4.0, 6.0, 4.0, 6.0]);
    /// ```
    pub fn shaft(&self, other: &TorqueCurve) -> Option<TorqueCurve> {
        let n = self.crank_rad.len();
        if n == 0 || n % 2 == 1 || other.crank_rad.len() != n {
            return None;
        }
        let half = |v: &[f64], w: &[f64]| (0..n).map(|i| v[i] + w[(i + n / 2) % n]).collect();
        Some(TorqueCurve {
            crank_rad: self.crank_rad.clone(),
            omega_rad_s: self.omega_rad_s,
            gravity_nm: half(&self.gravity_nm, &other.gravity_nm),
            inertia_nm: half(&self.inertia_nm, &other.inertia_nm),
            load_nm: half(&self.load_nm, &other.load_nm),
            inertia_kg_m2: half(&self.inertia_kg_m2, &other.inertia_kg_m2),
        })
    }

    /// Peak, RMS, power and the gravity and inertia peaks.
    pub fn summary(&self) -> TorqueSummary {
        let mut s = summarise(
            self.omega_rad_s,
            &self.crank_rad,
            |i| self.total(i),
            |_| self.omega_rad_s,
        );
        for (g, a) in self.gravity_nm.iter().zip(&self.inertia_nm) {
            s.gravity_peak_crank_torque_nm = s.gravity_peak_crank_torque_nm.max(g.abs());
            s.inertia_peak_crank_torque_nm = s.inertia_peak_crank_torque_nm.max(a.abs());
        }
        s
    }
}

/// Peak |torque| and its crank angle, RMS and the power's extremes over samples `i` at crank
/// angles `crank_rad[i]`, torque `torque(i)` and crank speed `speed(i)`; the parts' peaks 0.
fn summarise(
    omega_rad_s: f64,
    crank_rad: &[f64],
    torque: impl Fn(usize) -> f64,
    speed: impl Fn(usize) -> f64,
) -> TorqueSummary {
    let n = crank_rad.len().max(1) as f64;
    let mut s = TorqueSummary {
        omega_rad_s,
        peak_crank_torque_nm: 0.0,
        peak_at_crank_deg: 0.0,
        rms_crank_torque_nm: 0.0,
        peak_crank_power_w: f64::NEG_INFINITY,
        min_crank_power_w: f64::INFINITY,
        gravity_peak_crank_torque_nm: 0.0,
        inertia_peak_crank_torque_nm: 0.0,
    };
    let mut sum_sq = 0.0;
    for (i, &phi) in crank_rad.iter().enumerate() {
        let t = torque(i);
        if t.abs() > s.peak_crank_torque_nm {
            s.peak_crank_torque_nm = t.abs();
            s.peak_at_crank_deg = phi.to_degrees();
        }
        sum_sq += t * t;
        let power = t * speed(i);
        s.peak_crank_power_w = s.peak_crank_power_w.max(power);
        s.min_crank_power_w = s.min_crank_power_w.min(power);
    }
    if crank_rad.is_empty() {
        (s.peak_crank_power_w, s.min_crank_power_w) = (0.0, 0.0);
    }
    s.rms_crank_torque_nm = (sum_sq / n).sqrt();
    s
}

/// A torque curve driven on a crank schedule, sampled uniformly in time over one gait cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledTorque {
    /// Time from the cycle's start, s.
    pub time_s: Vec<f64>,
    /// The crank angle, rad.
    pub crank_rad: Vec<f64>,
    /// The crank's speed, rad/s (> 0: in its turning direction).
    pub crank_speed_rad_s: Vec<f64>,
    /// The crank's angular acceleration in its turning direction, rad/s^2.
    pub crank_acceleration_rad_s2: Vec<f64>,
    /// The torque in the turning direction, N m.
    pub torque_nm: Vec<f64>,
    /// The mean crank speed, rad/s.
    pub omega_rad_s: f64,
}

impl ScheduledTorque {
    /// Peak and RMS torque over time, and power at the local crank speed. The gravity and
    /// inertia peaks are left 0: on a schedule the parts no longer separate by speed.
    pub fn summary(&self) -> TorqueSummary {
        summarise(
            self.omega_rad_s,
            &self.crank_rad,
            |i| self.torque_nm[i],
            |i| self.crank_speed_rad_s[i],
        )
    }
}

impl TorqueCurve {
    /// This curve (on a uniform grid, in the turning direction, at mean speed `omega_rad_s`)
    /// with the crank on `schedule`: at gait phase `p` the crank is at
    /// `offset_rad + direction * 2 pi * u(p)`, turning at `omega * u'(p)` and accelerating at
    /// `omega^2 * u''(p) / (2 pi)`. One degree of freedom, so the torque in the turning direction is
    ///
    /// `tau = G(phi) + L(phi) + u'^2 * I(phi) + J(phi) * omega^2 * u''/(2 pi)`,
    ///
    /// with `I` the constant-speed inertia part (it scales with the speed squared) and `J`
    /// the chain's inertia about the crank; each is interpolated linearly between the
    /// grid's angles. `samples` instants of the cycle; `None` for an empty curve.
    ///
    /// ```
    /// use exosynth::dynamics::{Body, crank_torque};
    /// use exosynth::gait::CrankSchedule;
    /// use exosynth::linkage::{CrankGrid, LinkageBuilder};
    /// use nalgebra::Point2;
    /// // a 200 mm, 1 kg bar as the crank, without gravity: only J phi'' is left, with
    /// // J = m L^2 / 3 about its end
    /// let l = LinkageBuilder::new().fixed("O", Point2::origin()).unwrap()
    ///     .crank("P", "O", 200.0, 0.0).unwrap().build().unwrap();
    /// let t = crank_torque(&l, &[Body::bar(1, 0, 1, 0.2, 5.0)], &CrankGrid::uniform(360), 3.0, 0.0, None);
    /// let s = CrankSchedule { cos: vec![0.0], sin: vec![0.03] };
    /// let on = t.on_schedule(&s, 0.0, 1, 100).unwrap();
    /// let j = 1.0 * 0.2f64.powi(2) / 3.0;
    /// for k in [0, 17, 60] {
    ///     assert!((on.torque_nm[k] - j * on.crank_acceleration_rad_s2[k]).abs() < 1e-9);
    /// }
    /// ```
    pub fn on_schedule(
        &self,
        schedule: &crate::gait::CrankSchedule,
        offset_rad: f64,
        direction: i8,
        samples: usize,
    ) -> Option<ScheduledTorque> {
        let n = self.crank_rad.len();
        if n == 0 || samples == 0 {
            return None;
        }
        let dir = if direction < 0 { -1.0 } else { 1.0 };
        let w = self.omega_rad_s;
        let period_s = std::f64::consts::TAU / w;
        let at = |v: &[f64], phi: f64| {
            let x = phi.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU * n as f64;
            let i = (x.floor() as usize).min(n - 1);
            let f = x - i as f64;
            v[i] * (1.0 - f) + v[(i + 1) % n] * f
        };
        let mut out = ScheduledTorque {
            time_s: Vec::with_capacity(samples),
            crank_rad: Vec::with_capacity(samples),
            crank_speed_rad_s: Vec::with_capacity(samples),
            crank_acceleration_rad_s2: Vec::with_capacity(samples),
            torque_nm: Vec::with_capacity(samples),
            omega_rad_s: w,
        };
        for k in 0..samples {
            let p = k as f64 / samples as f64;
            let phi = offset_rad + dir * std::f64::consts::TAU * schedule.crank_fraction(p);
            let speed = schedule.speed_ratio(p);
            let accel = w * w * schedule.acceleration_ratio(p);
            let tau = at(&self.gravity_nm, phi)
                + at(&self.load_nm, phi)
                + speed * speed * at(&self.inertia_nm, phi)
                + at(&self.inertia_kg_m2, phi) * accel;
            out.time_s.push(p * period_s);
            out.crank_rad.push(phi.rem_euclid(std::f64::consts::TAU));
            out.crank_speed_rad_s.push(w * speed);
            out.crank_acceleration_rad_s2.push(accel);
            out.torque_nm.push(tau);
        }
        Some(out)
    }
}

/// A step in second-order duals: the same numbers, held constant.
fn lifted(step: &Step) -> Step<Dual2_64> {
    let c = Dual2_64::from_re;
    match *step {
        Step::Fixed { at } => Step::Fixed {
            at: Point2::new(c(at.x), c(at.y)),
        },
        Step::Crank {
            pivot,
            length,
            phase_rad,
        } => Step::Crank {
            pivot,
            length: c(length),
            phase_rad: c(phase_rad),
        },
        Step::Dyad {
            p,
            q,
            r_p,
            r_q,
            mode,
        } => Step::Dyad {
            p,
            q,
            r_p: c(r_p),
            r_q: c(r_q),
            mode,
        },
        Step::OnLink {
            origin,
            toward,
            distance,
            angle_rad,
        } => Step::OnLink {
            origin,
            toward,
            distance: c(distance),
            angle_rad: c(angle_rad),
        },
    }
}

/// Solves the linkage in second-order duals of the crank angle: each joint's position and its
/// first and second derivatives, mm, mm/rad, mm/rad^2. The program is compiled once per call
/// of [`crank_torque`]; a pose is then allocation-free.
pub(crate) struct DualPoser {
    program: Program<Dual2_64>,
    joints: [Point2<Dual2_64>; MAX_JOINTS],
    dyads: [DyadSolution<Dual2_64>; MAX_JOINTS],
}

impl DualPoser {
    pub(crate) fn new(linkage: &Linkage) -> Self {
        let steps: Vec<Step<Dual2_64>> = linkage.steps().iter().map(lifted).collect();
        let zero = Dual2_64::from_re(0.0);
        DualPoser {
            program: Program::compile(&steps),
            joints: [Point2::new(zero, zero); MAX_JOINTS],
            dyads: [DyadSolution {
                apex: Point2::new(zero, zero),
                margin: zero,
                cos_apex: zero,
            }; MAX_JOINTS],
        }
    }

    /// The joints at crank angle `phi`.
    pub(crate) fn pose(&mut self, phi: f64) -> &[Point2<Dual2_64>] {
        let (sin, cos) = Dual2_64::new(phi, 1.0, 0.0).sin_cos();
        self.program.pose(
            nalgebra::Vector2::new(cos, sin),
            &mut self.joints,
            &mut self.dyads,
        );
        &self.joints
    }
}

/// The first and second derivatives of the angle of the vector `(x, y)`, from its own:
/// `psi' = (x y' - y x') / r^2` and its derivative (num-dual's atan2 divides by x, which
/// vanishes where the vector is vertical).
pub(crate) fn angle_rates(x: Dual2_64, y: Dual2_64) -> (f64, f64) {
    let r2 = x.re * x.re + y.re * y.re;
    let n = x.re * y.v1 - y.re * x.v1;
    let dn = x.re * y.v2 - y.re * x.v2;
    let dr2 = 2.0 * (x.re * x.v1 + y.re * y.v1);
    (n / r2, (dn * r2 - n * dr2) / (r2 * r2))
}

/// The crank torque of `linkage` carrying `bodies` at constant crank speed `omega_rad_s` on
/// the angles of `grid`, with gravity `gravity_m_s2` along -y. `load` is an upward force at a
/// joint (the stance ankle), N, per sample of the grid.
///
/// ```
/// use exosynth::dynamics::{Body, crank_torque};
/// use exosynth::linkage::{CrankGrid, LinkageBuilder};
/// use nalgebra::Point2;
/// // a pendulum: one 200 mm bar as the crank, 1 kg
/// let l = LinkageBuilder::new().fixed("O", Point2::origin()).unwrap()
///     .crank("P", "O", 200.0, 0.0).unwrap().build().unwrap();
/// let rod = Body::bar(1, 0, 1, 0.2, 5.0);
/// let t = crank_torque(&l, &[rod], &CrankGrid::uniform(8), 3.0, 9.81, None);
/// // holding it level takes m g L/2; at constant speed its inertia needs no torque
/// assert!((t.total(0) - 1.0 * 9.81 * 0.1).abs() < 1e-12 && t.inertia_nm[3].abs() < 1e-12);
/// ```
pub fn crank_torque(
    linkage: &Linkage,
    bodies: &[Body],
    grid: &CrankGrid,
    omega_rad_s: f64,
    gravity_m_s2: f64,
    load: Option<(JointId, &[f64])>,
) -> TorqueCurve {
    let mut poser = DualPoser::new(linkage);
    let w2 = omega_rad_s * omega_rad_s;
    let n = grid.len();
    let (mut gravity_nm, mut inertia_nm, mut load_nm, mut inertia_kg_m2) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (i, &phi) in grid.angles().iter().enumerate() {
        let joints = poser.pose(phi);
        let (mut g, mut a, mut j) = (0.0, 0.0, 0.0);
        for b in bodies {
            let (p, q) = (joints[b.from], joints[b.to]);
            let cx = p.x + (q.x - p.x) * b.com;
            let cy = p.y + (q.y - p.y) * b.com;
            // mm -> m
            let (dx, dy) = (cx.v1 * 1e-3, cy.v1 * 1e-3);
            let (ddx, ddy) = (cx.v2 * 1e-3, cy.v2 * 1e-3);
            g += b.mass_kg * gravity_m_s2 * dy;
            a += b.mass_kg * w2 * (ddx * dx + ddy * dy);
            j += b.mass_kg * (dx * dx + dy * dy);
            if b.inertia_kg_m2 > 0.0 {
                let (d1, d2) = angle_rates(q.x - p.x, q.y - p.y);
                a += b.inertia_kg_m2 * w2 * d2 * d1;
                j += b.inertia_kg_m2 * d1 * d1;
            }
        }
        gravity_nm.push(g);
        inertia_nm.push(a);
        inertia_kg_m2.push(j);
        load_nm.push(match load {
            Some((j, force)) => -force.get(i).copied().unwrap_or(0.0) * joints[j].y.v1 * 1e-3,
            None => 0.0,
        });
    }
    TorqueCurve {
        crank_rad: grid.angles().to_vec(),
        omega_rad_s,
        gravity_nm,
        inertia_nm,
        load_nm,
        inertia_kg_m2,
    }
}
