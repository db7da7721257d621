//! The exoskeleton walking on the ground: forward dynamics with contact, as the paper's ADAMS
//! model (its section 5 and Table 1).
//!
//! Two legs hang from one upper frame that is free in the plane (x, y, pitch); one motor on the
//! frame turns both cranks half a turn apart and holds their speed (or, with a torque limit,
//! gives what it can and lets the crank lag). Each leg's foot is rigid with its tibia (the
//! mechanism has no ankle joint) and touches the ground at its heel and toe by the IMPACT
//! law; friction is Coulomb's, regularised. The equations are the reduced ones of
//! [`model`](self): the shape of each leg is fixed by its crank angle, so the free coordinates
//! are the frame's three and the crank, integrated by Dormand and Prince's adaptive 5(4) method
//! (`ode_solvers`).
//!
//! ```
//! use exosynth::dynamics::ground::{simulate, GroundSpec};
//! use exosynth::dynamics::{Drive, DynamicsSpec};
//! let d = exosynth::problem::paper_leg();
//! let (leg, at) = (d.linkage().unwrap(), d.topology.aligned().unwrap());
//! let drive = Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 };
//! let spec = GroundSpec { turns: 1, settle_turns: 0, ..GroundSpec::default() };
//! let sim = simulate(&leg, at, drive, &DynamicsSpec::default(), &spec, &mut |_| {}).unwrap();
//! assert!(sim.total_mass_kg > 2.0);
//! assert!(sim.energy.relative_residual() < 0.01);
//! ```

mod contact;
mod figures;
mod model;
mod spec;

pub use contact::{ContactForce, ContactLaw, step};

pub use figures::{EnergyBalance, GroundFigures, KinematicWalk};
pub use spec::{GroundSpec, Pitch, WalkLimits};

use super::mass::spanning_tree;
use super::torque::DualPoser;
use super::{Drive, DynamicsSpec, bodies};
use crate::linkage::{Aligned, CrankGrid, JointId, Linkage};
use model::{FrameMass, Model, Motor, Part, State};
use nalgebra::Vector2;
use std::f64::consts::TAU;

/// Why a design cannot be simulated (bad numbers are refused by [`GroundSpec::check`] first).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroundError {
    /// A key of the spec, and why.
    #[error("`{0}`: {1}")]
    Spec(&'static str, String),
    /// The design does not assemble over a full crank turn.
    #[error("the design does not assemble at crank angle {0:.1} deg")]
    Assembly(f64),
    /// The foot cannot be rigid with the tibia.
    #[error(
        "the knee and the ankle are not on one rigid link, so no foot can be fixed to the tibia"
    )]
    Foot,
    /// The integrator gave up.
    #[error("the integration stopped at {time_s:.4} s: {reason}")]
    Integration {
        /// Where.
        time_s: f64,
        /// What the integrator said.
        reason: String,
    },
}

/// One foot's ground force at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct FootForce {
    /// Upward, N.
    pub normal_n: f64,
    /// Forward, N.
    pub tangential_n: f64,
    /// The heel's share of the normal force, N (the toe has the rest).
    pub heel_normal_n: f64,
    /// The heel's and the toe's x on the ground, mm.
    pub heel_x_mm: f64,
    /// See `heel_x_mm`.
    pub toe_x_mm: f64,
}

/// The walk at one instant.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GroundSample {
    /// Time from the start, s.
    pub time_s: f64,
    /// The hip on the ground: x forward, y up, mm.
    pub hip_x_mm: f64,
    /// See `hip_x_mm`.
    pub hip_y_mm: f64,
    /// The frame's pitch, deg, positive leaning back (counter-clockwise with x forward).
    pub pitch_deg: f64,
    /// The right leg's crank angle, deg (the left leg's is 180 deg on).
    pub crank_deg: f64,
    /// The crank's speed in its turning direction, rad/s.
    pub crank_speed_rad_s: f64,
    /// The motor's torque on the shaft in the turning direction, N m.
    pub motor_torque_nm: f64,
    /// Its power, W.
    pub motor_power_w: f64,
    /// The torque that holds the frame level (pitch held), N m, positive leaning it back.
    pub pitch_torque_nm: f64,
    /// Right foot, left foot.
    pub feet: [FootForce; 2],
}

/// A simulated walk and what a designer reads from it.
pub struct Simulation {
    /// The numbers simulated.
    pub spec: GroundSpec,
    /// Everything that moves or is carried, kg.
    pub total_mass_kg: f64,
    /// Crank speed held, rad/s.
    pub omega_rad_s: f64,
    /// One crank turn at that speed, s.
    pub turn_s: f64,
    /// The recorded samples, every `output_step_s`.
    pub samples: Vec<GroundSample>,
    /// When and why the walk fell, if it did.
    pub fell: Option<(f64, String)>,
    /// The figures over the measured turns.
    pub figures: GroundFigures,
    /// Motor work against the energy it went into, over the whole run.
    pub energy: EnergyBalance,
    /// Right-hand-side evaluations, accepted and rejected steps.
    pub steps: (u64, u64, u64),
    model: Model,
    states: Vec<State>,
}

impl Simulation {
    /// Both legs' joints in the world at sample `k`, mm (right leg first).
    pub fn joints_at(&self, k: usize) -> [Vec<Vector2<f64>>; 2] {
        self.model.joints_world(&self.states[k])
    }

    /// Both legs' heel and toe in the world at sample `k`, mm.
    pub fn feet_at(&self, k: usize) -> [[Vector2<f64>; 2]; 2] {
        self.model.feet_world(&self.states[k])
    }

    /// The bars to draw: pairs of joints of one leg.
    pub fn bars(&self) -> Vec<(JointId, JointId)> {
        self.model.bars.clone()
    }

    /// The index of the first measured sample (after the settling turns).
    pub fn first_measured(&self) -> usize {
        let start = self.spec.settle_turns as f64 * self.turn_s;
        self.samples
            .iter()
            .position(|s| s.time_s >= start - 1e-9)
            .unwrap_or(self.samples.len())
    }
}

/// The walker for a design: its bodies, feet, frame, ground and motor.
fn build(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    dynamics: &DynamicsSpec,
    spec: &GroundSpec,
) -> Result<Model, GroundError> {
    spec.check().map_err(|(k, r)| GroundError::Spec(k, r))?;
    let grid = CrankGrid::uniform(360);
    let n_dyads = linkage.dyad_apexes().len();
    let mut shank = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, &phi) in grid.angles().iter().enumerate() {
        let p = linkage.pose_at(grid.dirs()[i]);
        if p.dyads[..n_dyads].iter().any(|d| d.margin < 0.0) {
            return Err(GroundError::Assembly(phi.to_degrees()));
        }
        let l = (p.joints[at.ankle] - p.joints[at.knee]).norm();
        shank = (shank.0.min(l), shank.1.max(l));
    }
    if !(shank.0 > 1e-6 && shank.1 - shank.0 <= 1e-6 * shank.1) {
        return Err(GroundError::Foot);
    }
    let len = shank.0;
    let bar_spec = DynamicsSpec {
        link_kg_per_m: spec.bar_kg_per_m,
        ..*dynamics
    };
    let mut model = Model::new(DualPoser::new(linkage));
    model.sign = drive.forward.sign();
    model.hip = at.hip;
    model.ankle = at.ankle;
    model.law = spec.law();
    model.gravity_m_s2 = dynamics.gravity_m_s2;
    let omega = spec.omega_rad_s.unwrap_or(drive.omega_rad_s);
    model.motor = Motor {
        speed_rad_s: omega * if drive.direction < 0 { -1.0 } else { 1.0 },
        max_torque_nm: spec.motor_max_torque_nm,
        gain_per_s: spec.speed_gain_per_s,
    };
    let carried = bodies(linkage, spec.wearer.then_some(at), &bar_spec);
    model.bars = carried
        .iter()
        .filter(|b| matches!(b.kind, super::BodyKind::Bar { .. }))
        .map(|b| (b.from, b.to))
        .collect();
    model.parts = carried
        .iter()
        .map(|b| Part {
            anchor: b.from,
            from: b.from,
            to: b.to,
            a: b.com,
            b: 0.0,
            mass_kg: b.mass_kg,
            inertia_kg_m2: b.inertia_kg_m2,
        })
        .collect();
    // the foot: a bar heel to toe on the sole line, rigid with the shank
    let foot_m = (spec.heel_mm + spec.toe_mm) * 1e-3;
    let foot_kg = spec.foot_mass_kg.unwrap_or(spec.bar_kg_per_m * foot_m);
    // mounted so that the sole is level where the ankle is lowest (mid-stance), unless the
    // spec turns it: psi is the shank's lean from the downward vertical there
    let psi = match spec.foot_angle_deg {
        Some(deg) => deg.to_radians(),
        None => {
            let low = (0..360)
                .map(|i| linkage.pose_at(grid.dirs()[i]))
                .min_by(|p, q| {
                    let y = |p: &crate::linkage::Pose| p.joints[at.ankle].y - p.joints[at.hip].y;
                    y(p).total_cmp(&y(q))
                });
            low.map_or(0.0, |p| {
                let u = p.joints[at.ankle] - p.joints[at.knee];
                (drive.forward.sign() * u.x).atan2(-u.y)
            })
        }
    };
    let (sin, cos) = psi.sin_cos();
    let on_sole = |along_mm: f64| Part {
        anchor: at.ankle,
        from: at.knee,
        to: at.ankle,
        a: (spec.sole_mm * cos + along_mm * sin) / len,
        b: (-spec.sole_mm * sin + along_mm * cos) / len,
        mass_kg: 0.0,
        inertia_kg_m2: 0.0,
    };
    if foot_kg > 0.0 {
        model.parts.push(Part {
            mass_kg: foot_kg,
            inertia_kg_m2: foot_kg * foot_m * foot_m / 12.0,
            ..on_sole((spec.toe_mm - spec.heel_mm) / 2.0)
        });
    }
    model.feet = [on_sole(-spec.heel_mm), on_sole(spec.toe_mm)];
    // the frame: its pivots' bars (both legs share them), its own mass and the payload
    let pose = linkage.pose_at_angle(0.0);
    let hip = pose.joints[at.hip];
    let in_frame = |j: JointId| {
        let v = pose.joints[j] - hip;
        Vector2::new(model.sign * v.x, v.y) * 1e-3
    };
    let fixed = linkage.links().first().cloned().unwrap_or_default();
    let dist = |a: JointId, b: JointId| (in_frame(a) - in_frame(b)).norm();
    for (a, b) in spanning_tree(&fixed, &dist) {
        let l = dist(a, b);
        let m = spec.bar_kg_per_m * l;
        if m > 0.0 {
            model.frame.push(FrameMass {
                at: (in_frame(a) + in_frame(b)) / 2.0,
                mass_kg: m,
                inertia_kg_m2: m * l * l / 12.0,
            });
        }
    }
    let at_hip = spec.frame_mass_kg + spec.payload_kg;
    if at_hip > 0.0 {
        model.frame.push(FrameMass {
            at: Vector2::zeros(),
            mass_kg: at_hip,
            inertia_kg_m2: 0.0,
        });
    }
    model.free = [true, true, spec.pitch == Pitch::Free];
    model.names = linkage.joint_names().to_vec();
    model.guard = (0..linkage.joint_count())
        .filter(|&j| j != at.ankle)
        .collect();
    Ok(model)
}

/// The integrator on one stretch of time: Dormand-Prince 5(4) with dense output every `dx`,
/// its stiffness test off (the contact is stiff by design and the step control keeps it
/// stable) and no practical cap on the steps.
pub(crate) fn solver<const N: usize, S: ode_solvers::System<f64, ode_solvers::SVector<f64, N>>>(
    system: S,
    (t0, t1): (f64, f64),
    dx: f64,
    y0: ode_solvers::SVector<f64, N>,
    rtol: f64,
) -> ode_solvers::Dopri5<f64, ode_solvers::SVector<f64, N>, S> {
    ode_solvers::Dopri5::from_param(
        system,
        t0,
        t1,
        dx,
        y0,
        rtol,
        rtol * 1e-3,
        0.9,
        0.04,
        0.2,
        10.0,
        t1 - t0,
        0.0,
        u32::MAX,
        u32::MAX,
        ode_solvers::OutputType::Dense,
    )
}

/// Simulates `linkage` walking on the ground: both legs on one frame, the right foot on the
/// ground at its lowest and the left in swing at the start (the frame level, the stance foot
/// still), `spec.settle_turns` turns not measured and then `spec.turns` measured.
/// `progress` hears each finished turn.
pub fn simulate(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    dynamics: &DynamicsSpec,
    spec: &GroundSpec,
    progress: &mut dyn FnMut(u32),
) -> Result<Simulation, GroundError> {
    let mut model = build(linkage, at, drive, dynamics, spec)?;
    let speed = model.motor.speed_rad_s;
    let omega = speed.abs();
    let turn_s = TAU / omega;
    let total_mass_kg = model.frame.iter().map(|f| f.mass_kg).sum::<f64>()
        + 2.0 * model.parts.iter().map(|p| p.mass_kg).sum::<f64>();
    let y0 = start(&model, speed);
    let per_turn = (turn_s / spec.output_step_s).round().max(1.0) as usize;
    let dx = turn_s / per_turn as f64;
    let mut states: Vec<State> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    let mut y = y0;
    let mut steps = (0u64, 0u64, 0u64);
    for k in 0..spec.settle_turns + spec.turns {
        let span = (k as f64 * turn_s, (k + 1) as f64 * turn_s);
        let mut s = solver(&mut model, span, dx, y, spec.tolerance);
        let stats = s.integrate().map_err(|e| GroundError::Integration {
            time_s: span.0,
            reason: e.to_string(),
        })?;
        steps.0 += u64::from(stats.num_eval);
        steps.1 += u64::from(stats.accepted_steps);
        steps.2 += u64::from(stats.rejected_steps);
        let skip = usize::from(k > 0);
        for (t, v) in s.x_out().iter().zip(s.y_out()).skip(skip) {
            times.push(*t);
            states.push(*v);
        }
        drop(s);
        let Some(last) = states.last() else { break };
        y = *last;
        progress(k + 1);
        if model.fell.is_some() {
            break;
        }
    }
    if let Some(bad) = states.iter().position(|s| s.iter().any(|v| !v.is_finite())) {
        return Err(GroundError::Integration {
            time_s: times[bad],
            reason: "the state left the finite numbers".into(),
        });
    }
    let direction = speed.signum();
    let samples: Vec<GroundSample> = states
        .iter()
        .zip(&times)
        .map(|(s, &t)| sample(&model, s, t, direction))
        .collect();
    let energy = match (states.first(), states.last()) {
        (Some(a), Some(b)) => balance(&model, a, b),
        _ => EnergyBalance::default(),
    };
    let weight_n = total_mass_kg * dynamics.gravity_m_s2;
    let mut sim = Simulation {
        spec: spec.clone(),
        total_mass_kg,
        omega_rad_s: omega,
        turn_s,
        samples,
        fell: model.fell.clone(),
        figures: GroundFigures::default(),
        energy,
        steps,
        model,
        states,
    };
    sim.figures = figures::measure(&sim, weight_n);
    Ok(sim)
}

/// The first state: the right leg at the crank angle where its foot is lowest, the frame
/// level with that foot's lower point on the ground and moving so that the point is still.
fn start(model: &Model, speed: f64) -> State {
    let grid = CrankGrid::uniform(360);
    let mut best = (f64::INFINITY, 0.0, Vector2::zeros());
    for &phi in grid.angles() {
        model.with_leg(phi, |joints| {
            for foot in &model.feet {
                let (pl, _) = Model::place(joints, foot);
                if pl.h.y < best.0 {
                    best = (pl.h.y, phi, pl.h1);
                }
            }
        });
    }
    let (low, phi, rate) = best;
    let mut y = State::zeros();
    y[1] = -low;
    y[3] = phi;
    y[4] = -rate.x * speed;
    y[5] = -rate.y * speed;
    y[7] = speed;
    y
}

fn sample(model: &Model, s: &State, t: f64, direction: f64) -> GroundSample {
    let e = model.evaluate(s);
    let feet_at = model.feet_world(s);
    let feet: [FootForce; 2] = std::array::from_fn(|leg| {
        let [heel, toe] = e.contact[leg];
        FootForce {
            normal_n: heel.normal_n + toe.normal_n,
            tangential_n: heel.tangential_n + toe.tangential_n,
            heel_normal_n: heel.normal_n,
            heel_x_mm: feet_at[leg][0].x,
            toe_x_mm: feet_at[leg][1].x,
        }
    });
    GroundSample {
        time_s: t,
        hip_x_mm: s[0] * 1e3,
        hip_y_mm: s[1] * 1e3,
        pitch_deg: s[2].to_degrees(),
        crank_deg: s[3].rem_euclid(TAU).to_degrees(),
        crank_speed_rad_s: s[7] * direction,
        motor_torque_nm: e.torque_nm * direction,
        motor_power_w: e.torque_nm * s[7],
        pitch_torque_nm: e.pitch_torque_nm,
        feet,
    }
}

fn balance(model: &Model, a: &State, b: &State) -> EnergyBalance {
    let (k0, p0, s0) = model.energy(a);
    let (k1, p1, s1) = model.energy(b);
    EnergyBalance {
        motor_work_j: b[8] - a[8],
        kinetic_change_j: k1 - k0,
        potential_change_j: p1 - p0,
        stored_change_j: s1 - s0,
        damping_j: b[9] - a[9],
        friction_j: b[10] - a[10],
    }
}

/// The shaft torque (both legs, in the turning direction) at constant crank speed with the
/// frame held still and off the ground, on a uniform grid of `n` crank angles: the inverse
/// dynamics of the same model, to set beside the walk's motor torque (and to check the model
/// against [`crate::dynamics::crank_torque`]).
///
/// ```
/// use exosynth::dynamics::ground::{held_torque, GroundSpec};
/// use exosynth::dynamics::{Drive, DynamicsSpec};
/// let d = exosynth::problem::paper_leg();
/// let (leg, at) = (d.linkage().unwrap(), d.topology.aligned().unwrap());
/// let drive = Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 };
/// let t = held_torque(&leg, at, drive, &DynamicsSpec::default(), &GroundSpec::default(), 90).unwrap();
/// assert_eq!(t.len(), 90);
/// ```
pub fn held_torque(
    linkage: &Linkage,
    at: Aligned,
    drive: Drive,
    dynamics: &DynamicsSpec,
    spec: &GroundSpec,
    n: usize,
) -> Result<Vec<f64>, GroundError> {
    let mut model = build(linkage, at, drive, dynamics, spec)?;
    model.free = [false; 3];
    let speed = model.motor.speed_rad_s;
    let grid = CrankGrid::uniform(n);
    Ok(grid
        .angles()
        .iter()
        .map(|&phi| {
            let mut s = State::zeros();
            s[1] = 10.0;
            s[3] = phi;
            s[7] = speed;
            model.evaluate(&s).torque_nm * speed.signum()
        })
        .collect())
}
