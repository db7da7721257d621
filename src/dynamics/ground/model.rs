//! The walker's equations of motion, reduced to the coordinates that are free: the frame's
//! position and pitch `(x, y, theta)` and the crank angle `phi` (each leg's shape is fixed by
//! its crank angle, the left leg's being `phi + pi`).
//!
//! Every body's centre is `X + R(theta) h(phi)` with `h` the body's place in the frame (from
//! the same second-order-dual kinematics the torque analysis uses: `h, dh/dphi, d2h/dphi2`), so
//! its Jacobian columns are `e_x, e_y, R J h, R h'` and its velocity-product acceleration
//! `-theta'^2 R h + 2 theta' phi' J R h' + phi'^2 R h''` (`J` the quarter turn). The principle of
//! virtual work then gives `M(q) q'' = Q(q, q') + e_phi tau`, a 4 x 4 symmetric system.

use super::contact::{ContactForce, ContactLaw};
use crate::dynamics::torque::{DualPoser, angle_rates};
use crate::linkage::JointId;
use nalgebra::{Matrix4, Vector2, Vector4};
use num_dual::Dual2_64;
use std::cell::RefCell;
use std::f64::consts::PI;

/// The state: x, y (m), pitch (rad), crank angle (rad), their rates, and three running
/// integrals: the motor's work and the energy the ground's damping and friction took (J).
pub(crate) type State = ode_solvers::SVector<f64, 11>;

/// A body of a leg: its centre at `joints[anchor] + a (to - from) + b perp(to - from)` (perp
/// the vector turned a quarter towards the walking direction in the human frame), its angle
/// that of `to - from`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Part {
    pub anchor: JointId,
    pub from: JointId,
    pub to: JointId,
    pub a: f64,
    pub b: f64,
    pub mass_kg: f64,
    pub inertia_kg_m2: f64,
}

/// A mass fixed to the frame, at `at` (m) from the hip in the frame's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FrameMass {
    pub at: Vector2<f64>,
    pub mass_kg: f64,
    pub inertia_kg_m2: f64,
}

/// How the crank is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Motor {
    /// Crank speed held, rad/s, signed with the crank angle.
    pub speed_rad_s: f64,
    /// The most torque the motor gives, N m (none: it always holds the speed).
    pub max_torque_nm: Option<f64>,
    /// The speed loop's gain, 1/s: the crank's acceleration asked for per rad/s of lag.
    pub gain_per_s: f64,
}

/// What one evaluation of the equations gives besides the accelerations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Eval {
    pub acc: [f64; 4],
    /// The motor's torque about the crank angle, N m.
    pub torque_nm: f64,
    /// The torque that holds the frame's pitch where it is held, N m (0 where it is free).
    pub pitch_torque_nm: f64,
    /// Per leg (right, left), per contact point (heel, toe).
    pub contact: [[ContactForce; 2]; 2],
}

/// The walker: both legs' bodies and contact points, the frame, the ground and the motor.
pub(crate) struct Model {
    poser: RefCell<DualPoser>,
    /// +1 or -1: the linkage frame's x in the human frame.
    pub sign: f64,
    pub hip: JointId,
    pub ankle: JointId,
    pub parts: Vec<Part>,
    /// The exoskeleton's bars, as joint pairs, for drawing.
    pub bars: Vec<(JointId, JointId)>,
    /// Heel and toe, as parts without mass.
    pub feet: [Part; 2],
    pub frame: Vec<FrameMass>,
    pub law: ContactLaw,
    pub gravity_m_s2: f64,
    pub motor: Motor,
    /// Which of the frame's `(x, y, theta)` are free; a held one keeps its value (the whole
    /// frame held: the check against inverse dynamics; the pitch held: a wearer or a harness
    /// keeps the frame level).
    pub free: [bool; 3],
    /// Joints that must not touch the ground (all but the ankle).
    pub guard: Vec<JointId>,
    /// The joints' names, for the reason of a fall.
    pub names: Vec<String>,
    /// When and why the walk fell, once it has (set while integrating).
    pub fell: Option<(f64, String)>,
}

/// A point of a leg in the frame, m: value, first and second derivative in the crank angle.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Placed {
    pub h: Vector2<f64>,
    pub h1: Vector2<f64>,
    pub h2: Vector2<f64>,
}

fn rot(theta: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = theta.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

fn quarter(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

impl Model {
    pub(crate) fn new(poser: DualPoser) -> Self {
        Model {
            poser: RefCell::new(poser),
            sign: 1.0,
            hip: 0,
            ankle: 0,
            parts: Vec::new(),
            bars: Vec::new(),
            feet: [Part {
                anchor: 0,
                from: 0,
                to: 0,
                a: 0.0,
                b: 0.0,
                mass_kg: 0.0,
                inertia_kg_m2: 0.0,
            }; 2],
            frame: Vec::new(),
            law: ContactLaw::paper(),
            gravity_m_s2: 9.81,
            motor: Motor {
                speed_rad_s: 3.0,
                max_torque_nm: None,
                gain_per_s: 50.0,
            },
            free: [true; 3],
            guard: Vec::new(),
            names: Vec::new(),
            fell: None,
        }
    }

    /// Calls `f` with one leg's joints at crank angle `phi`, in the human frame relative to
    /// the hip, mm, in second-order duals of the crank angle.
    pub(crate) fn with_leg<T>(&self, phi: f64, f: impl FnOnce(&[Vector2<Dual2_64>]) -> T) -> T {
        let mut poser = self.poser.borrow_mut();
        let joints = poser.pose(phi);
        let hip = joints[self.hip];
        let s = Dual2_64::from_re(self.sign);
        let mut human = [Vector2::new(Dual2_64::from_re(0.0), Dual2_64::from_re(0.0));
            crate::linkage::MAX_JOINTS];
        for (h, j) in human.iter_mut().zip(joints) {
            *h = Vector2::new((j.x - hip.x) * s, j.y - hip.y);
        }
        f(&human[..joints.len()])
    }

    /// Where a part's centre is, m, with its crank-angle derivatives, and its angle's rates.
    pub(crate) fn place(joints: &[Vector2<Dual2_64>], p: &Part) -> (Placed, (f64, f64)) {
        let v = joints[p.to] - joints[p.from];
        let (a, b) = (Dual2_64::from_re(p.a), Dual2_64::from_re(p.b));
        let o = joints[p.anchor];
        let cx = o.x + v.x * a - v.y * b;
        let cy = o.y + v.y * a + v.x * b;
        let placed = Placed {
            h: Vector2::new(cx.re, cy.re) * 1e-3,
            h1: Vector2::new(cx.v1, cy.v1) * 1e-3,
            h2: Vector2::new(cx.v2, cy.v2) * 1e-3,
        };
        let rates = if p.inertia_kg_m2 > 0.0 {
            angle_rates(v.x, v.y)
        } else {
            (0.0, 0.0)
        };
        (placed, rates)
    }

    /// The mass matrix, the generalised forces less the velocity products, and the contact.
    fn assemble(&self, s: &State) -> (Matrix4<f64>, Vector4<f64>, [[ContactForce; 2]; 2]) {
        let (theta, phi) = (s[2], s[3]);
        let (vel, dtheta, dphi) = (Vector2::new(s[4], s[5]), s[6], s[7]);
        let g = self.gravity_m_s2;
        let mut m = Matrix4::<f64>::zeros();
        let mut q = Vector4::<f64>::zeros();
        let add = |mass: f64,
                   inertia: f64,
                   pl: &Placed,
                   rates: (f64, f64),
                   m: &mut Matrix4<f64>,
                   q: &mut Vector4<f64>| {
            let rh = rot(theta, pl.h);
            let at = quarter(rh);
            let b = rot(theta, pl.h1);
            let bias = -dtheta * dtheta * rh
                + 2.0 * dtheta * dphi * quarter(b)
                + dphi * dphi * rot(theta, pl.h2);
            let cols = [Vector2::new(1.0, 0.0), Vector2::new(0.0, 1.0), at, b];
            let force = Vector2::new(0.0, -mass * g) - mass * bias;
            for i in 0..4 {
                for j in 0..4 {
                    m[(i, j)] += mass * cols[i].dot(&cols[j]);
                }
                q[i] += cols[i].dot(&force);
            }
            if inertia > 0.0 {
                let (d1, d2) = rates;
                m[(2, 2)] += inertia;
                m[(2, 3)] += inertia * d1;
                m[(3, 2)] += inertia * d1;
                m[(3, 3)] += inertia * d1 * d1;
                q[2] -= inertia * d2 * dphi * dphi;
                q[3] -= inertia * d1 * d2 * dphi * dphi;
            }
        };
        for f in &self.frame {
            let pl = Placed {
                h: f.at,
                h1: Vector2::zeros(),
                h2: Vector2::zeros(),
            };
            add(f.mass_kg, f.inertia_kg_m2, &pl, (0.0, 0.0), &mut m, &mut q);
        }
        let mut contact = [[ContactForce::default(); 2]; 2];
        for (leg, forces) in contact.iter_mut().enumerate() {
            let phi_leg = phi + leg as f64 * PI;
            let feet = self.with_leg(phi_leg, |joints| {
                for p in &self.parts {
                    let (pl, rates) = Model::place(joints, p);
                    add(p.mass_kg, p.inertia_kg_m2, &pl, rates, &mut m, &mut q);
                }
                [
                    Model::place(joints, &self.feet[0]).0,
                    Model::place(joints, &self.feet[1]).0,
                ]
            });
            for (pl, out) in feet.iter().zip(forces.iter_mut()) {
                let rh = rot(theta, pl.h);
                let b = rot(theta, pl.h1);
                let y = s[1] + rh.y;
                let v = vel + dtheta * quarter(rh) + dphi * b;
                let f = self.law.force(y * 1e3, v.x * 1e3, v.y * 1e3);
                let force = Vector2::new(f.tangential_n, f.normal_n);
                q[0] += force.x;
                q[1] += force.y;
                q[2] += quarter(rh).dot(&force);
                q[3] += b.dot(&force);
                *out = f;
            }
        }
        (m, q, contact)
    }

    /// The accelerations, the motor's torque and the contact at a state.
    pub(crate) fn evaluate(&self, s: &State) -> Eval {
        let (m, q, contact) = self.assemble(s);
        let want = self.motor.gain_per_s * (self.motor.speed_rad_s - s[7]);
        // a held coordinate's row becomes "its acceleration is 0", the crank's "it is `want`"
        // while the motor holds the speed; what the held rows then miss is what holds them
        let solve = |crank: Option<f64>, tau: f64| {
            let (mut a, mut r) = (m, q);
            for i in 0..3 {
                if !self.free[i] {
                    a.set_row(i, &Vector4::ith(i, 1.0).transpose());
                    r[i] = 0.0;
                }
            }
            match crank {
                Some(acc) => {
                    a.set_row(3, &Vector4::ith(3, 1.0).transpose());
                    r[3] = acc;
                }
                None => r[3] += tau,
            }
            a.lu().solve(&r).unwrap_or(Vector4::zeros())
        };
        let held_speed = solve(Some(want), 0.0);
        let need = (m * held_speed - q)[3];
        let (acc, torque_nm) = match self.motor.max_torque_nm {
            Some(limit) if need.abs() > limit => {
                let tau = need.clamp(-limit, limit);
                (solve(None, tau), tau)
            }
            _ => (held_speed, need),
        };
        let mut out = [0.0; 4];
        out.copy_from_slice(acc.as_slice());
        Eval {
            acc: out,
            torque_nm,
            pitch_torque_nm: if self.free[2] { 0.0 } else { (m * acc - q)[2] },
            contact,
        }
    }

    /// Kinetic and gravitational potential energy at a state, and the ground springs' store, J.
    pub(crate) fn energy(&self, s: &State) -> (f64, f64, f64) {
        let (m, _, _) = self.assemble(s);
        let v = Vector4::new(s[4], s[5], s[6], s[7]);
        let kinetic = 0.5 * v.dot(&(m * v));
        let g = self.gravity_m_s2;
        let mut potential = 0.0;
        for f in &self.frame {
            potential += f.mass_kg * g * (s[1] + rot(s[2], f.at).y);
        }
        let mut stored = 0.0;
        for leg in 0..2 {
            self.with_leg(s[3] + leg as f64 * PI, |joints| {
                for p in &self.parts {
                    let (pl, _) = Model::place(joints, p);
                    potential += p.mass_kg * g * (s[1] + rot(s[2], pl.h).y);
                }
                for foot in &self.feet {
                    let (pl, _) = Model::place(joints, foot);
                    stored += self.law.stored_j((s[1] + rot(s[2], pl.h).y) * 1e3);
                }
            });
        }
        (kinetic, potential, stored)
    }

    /// Both legs' joints in the world, mm, at a state (right leg first).
    pub(crate) fn joints_world(&self, s: &State) -> [Vec<Vector2<f64>>; 2] {
        let world = |phi: f64| {
            self.with_leg(phi, |joints| {
                joints
                    .iter()
                    .map(|j| {
                        let h = Vector2::new(j.x.re, j.y.re) * 1e-3;
                        (Vector2::new(s[0], s[1]) + rot(s[2], h)) * 1e3
                    })
                    .collect::<Vec<_>>()
            })
        };
        [world(s[3]), world(s[3] + PI)]
    }

    /// Both legs' heel and toe in the world, mm.
    pub(crate) fn feet_world(&self, s: &State) -> [[Vector2<f64>; 2]; 2] {
        let leg = |phi: f64| {
            self.with_leg(phi, |joints| {
                self.feet.map(|f| {
                    let (pl, _) = Model::place(joints, &f);
                    (Vector2::new(s[0], s[1]) + rot(s[2], pl.h)) * 1e3
                })
            })
        };
        [leg(s[3]), leg(s[3] + PI)]
    }

    /// Why the walker has fallen at a state, if it has.
    pub(crate) fn fallen(&self, s: &State) -> Option<String> {
        if s[2].abs() > 45f64.to_radians() {
            return Some(format!("the frame pitched to {:.1} deg", s[2].to_degrees()));
        }
        let legs = self.joints_world(s);
        for (leg, joints) in legs.iter().enumerate() {
            for &j in &self.guard {
                if joints[j].y < 0.0 {
                    let side = if leg == 0 { "right" } else { "left" };
                    let name = self.names.get(j).map_or("?", String::as_str);
                    return Some(format!(
                        "joint {name} of the {side} leg touched the ground ({:.0} mm below it)",
                        -joints[j].y
                    ));
                }
            }
        }
        None
    }
}

impl ode_solvers::System<f64, State> for &mut Model {
    fn system(&self, _t: f64, y: &State, dy: &mut State) {
        let e = self.evaluate(y);
        for i in 0..4 {
            dy[i] = y[i + 4];
            dy[i + 4] = e.acc[i];
        }
        dy[8] = e.torque_nm * y[7];
        dy[9] = e.contact.iter().flatten().map(|c| c.normal_loss_w).sum();
        dy[10] = e.contact.iter().flatten().map(|c| c.friction_loss_w).sum();
    }

    // stop at the first output sample where the walk has fallen
    fn solout(&mut self, t: f64, y: &State, _dy: &State) -> bool {
        if self.fell.is_none() {
            self.fell = self.fallen(y).map(|why| (t, why));
        }
        self.fell.is_some()
    }
}
