//! The ground contact law: ADAMS's IMPACT function in the normal direction and a regularised
//! Coulomb friction along the ground, per contact point, in N, mm and s as the paper's Table 1
//! states them.

/// ADAMS's STEP function: `h0` up to `x0`, `h1` from `x1`, and between them the cubic
/// `h0 + (h1 - h0) s^2 (3 - 2 s)` with `s = (x - x0) / (x1 - x0)`, smooth in value and slope.
///
/// ```
/// use exosynth::dynamics::ground::step;
/// assert_eq!(step(-1.0, 0.0, 0.0, 0.1, 400.0), 0.0);
/// assert_eq!(step(0.05, 0.0, 0.0, 0.1, 400.0), 200.0);
/// assert_eq!(step(0.2, 0.0, 0.0, 0.1, 400.0), 400.0);
/// ```
pub fn step(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> f64 {
    if x <= x0 {
        h0
    } else if x >= x1 {
        h1
    } else {
        let s = (x - x0) / (x1 - x0);
        h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s)
    }
}

/// The contact law of one point against level ground (the paper's Table 1).
///
/// Penetrating by `d` mm while moving up at `v` mm/s, the ground pushes back with
/// `k d^e - step(d, 0, 0, penetration, c) v`, never pulling: the IMPACT form,
/// whose damping ramps in over the first `penetration` mm so the force starts from 0. Along the
/// ground, friction opposes the slip velocity `u`: `-mu F_n sign(u) step(|u|, 0, 0, v_s, 1)`,
/// Coulomb's law regularised below the slip velocity `v_s`.
///
/// ```
/// use exosynth::dynamics::ground::ContactLaw;
/// let law = ContactLaw::paper();
/// // 0.1 mm deep, at rest: only the spring, 1200 * 0.1^1.2 N
/// let f = law.force(-0.1, 0.0, 0.0);
/// assert!((f.normal_n - 1200.0 * 0.1f64.powf(1.2)).abs() < 1e-9);
/// // sliding fast: the whole Coulomb force, against the slip
/// let f = law.force(-0.1, 100.0, 0.0);
/// assert!((f.tangential_n + 0.4 * f.normal_n).abs() < 1e-12);
/// // above the ground, nothing
/// assert_eq!(law.force(0.5, 10.0, -10.0).normal_n, 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// `k`, N/mm^e.
    pub stiffness_n_per_mm: f64,
    /// `e`, >= 1.
    pub exponent: f64,
    /// `c`, the full damping, N s/mm.
    pub damping_n_s_per_mm: f64,
    /// The depth at which the damping is full, mm.
    pub penetration_mm: f64,
    /// Coulomb's coefficient.
    pub friction: f64,
    /// Below this slip speed friction is regularised, mm/s.
    pub slip_velocity_mm_s: f64,
}

/// One point's contact: the forces on it and the power its contact takes out of the motion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// Upward force, N (>= 0).
    pub normal_n: f64,
    /// Force along the ground (+x forward), N.
    pub tangential_n: f64,
    /// The spring part `k d^e`, N (0 off the ground).
    pub spring_n: f64,
    /// Power dissipated in the normal direction (damping, and the spring's work lost when the
    /// law would pull and is cut at 0), W, >= 0.
    pub normal_loss_w: f64,
    /// Power dissipated by friction, W, >= 0.
    pub friction_loss_w: f64,
}

impl ContactLaw {
    /// The paper's Table 1: 1200 N/mm, exponent 1.2, damping 400 N s/mm in full at 0.1 mm,
    /// friction 0.4; the slip velocity, which the table does not give, 1 mm/s.
    pub fn paper() -> ContactLaw {
        ContactLaw {
            stiffness_n_per_mm: 1200.0,
            exponent: 1.2,
            damping_n_s_per_mm: 400.0,
            penetration_mm: 0.1,
            friction: 0.4,
            slip_velocity_mm_s: 1.0,
        }
    }

    /// The force on a point at height `y_mm` over the ground moving at `(vx, vy)` mm/s.
    pub fn force(&self, y_mm: f64, vx_mm_s: f64, vy_mm_s: f64) -> ContactForce {
        let depth = -y_mm;
        if depth <= 0.0 {
            return ContactForce::default();
        }
        let spring_n = self.stiffness_n_per_mm * depth.powf(self.exponent);
        let c = step(
            depth,
            0.0,
            0.0,
            self.penetration_mm,
            self.damping_n_s_per_mm,
        );
        let normal_n = (spring_n - c * vy_mm_s).max(0.0);
        let slip = step(vx_mm_s.abs(), 0.0, 0.0, self.slip_velocity_mm_s, 1.0);
        let tangential_n = -self.friction * normal_n * slip * vx_mm_s.signum();
        ContactForce {
            normal_n,
            tangential_n,
            spring_n,
            // (spring - normal) * vy: the damping's c vy^2, or the spring's k d^e vy when cut
            normal_loss_w: (spring_n - normal_n) * vy_mm_s * 1e-3,
            friction_loss_w: -tangential_n * vx_mm_s * 1e-3,
        }
    }

    /// The spring's stored energy at a depth, J: `k d^(e+1) / (e + 1)` (N mm -> J).
    pub fn stored_j(&self, y_mm: f64) -> f64 {
        let depth = (-y_mm).max(0.0);
        self.stiffness_n_per_mm * depth.powf(self.exponent + 1.0) / (self.exponent + 1.0) * 1e-3
    }

    /// The depth at which the spring alone carries `load_n`, mm: `(W / k)^(1/e)`, where a body
    /// resting on the point settles.
    ///
    /// ```
    /// use exosynth::dynamics::ground::ContactLaw;
    /// let law = ContactLaw::paper();
    /// let d = law.static_depth_mm(50.0);
    /// assert!((law.force(-d, 0.0, 0.0).normal_n - 50.0).abs() < 1e-9);
    /// ```
    pub fn static_depth_mm(&self, load_n: f64) -> f64 {
        (load_n.max(0.0) / self.stiffness_n_per_mm).powf(1.0 / self.exponent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ode_solvers::{System, Vector2};

    /// A 5 kg point mass on one contact point, under gravity.
    struct Drop(ContactLaw);

    impl System<f64, Vector2<f64>> for Drop {
        fn system(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
            let f = self.0.force(y[0] * 1e3, 0.0, y[1] * 1e3);
            dy[0] = y[1];
            dy[1] = f.normal_n / 5.0 - 9.81;
        }
    }

    #[test]
    fn a_dropped_mass_settles_at_the_depth_the_spring_carries_its_weight() {
        let law = ContactLaw::paper();
        // by hand: 5 kg * 9.81 = 49.05 N; (49.05 / 1200)^(1/1.2) = exp(ln(0.040875) / 1.2)
        // = exp(-3.19724 / 1.2) = exp(-2.66437) = 0.069644 mm
        let by_hand = (49.05f64 / 1200.0).powf(1.0 / 1.2);
        assert!((by_hand - 0.069644).abs() < 1e-6, "{by_hand}");
        // dropped from 20 mm; the damping makes it creep in (about c / k = 0.36 s near the
        // rest depth), so it is given 5 s
        let mut s =
            super::super::solver(Drop(law), (0.0, 5.0), 1e-3, Vector2::new(0.02, 0.0), 1e-8);
        s.integrate().unwrap();
        let end = s.y_out().last().unwrap();
        let depth_mm = -end[0] * 1e3;
        assert!(
            (depth_mm - by_hand).abs() < 1e-3 * by_hand,
            "{depth_mm} mm against {by_hand} mm"
        );
        // at rest against the 0.63 m/s it lands with (the explicit method dithers its stiff
        // mode at the stability bound: some 1e-5 m/s)
        assert!(end[1].abs() < 1e-4, "still moving at {} m/s", end[1]);
    }

    #[test]
    fn the_law_never_pulls_and_its_losses_are_never_negative() {
        let law = ContactLaw::paper();
        for depth in [0.001, 0.05, 0.1, 0.5] {
            for vy in [-500.0, -1.0, 0.0, 1.0, 500.0] {
                for vx in [-10.0, -0.5, 0.0, 0.5, 10.0] {
                    let f = law.force(-depth, vx, vy);
                    assert!(f.normal_n >= 0.0);
                    assert!(f.normal_loss_w >= -1e-12 && f.friction_loss_w >= -1e-12);
                    assert!(f.tangential_n.abs() <= law.friction * f.normal_n + 1e-12);
                }
            }
        }
        // separating fast from a shallow depth: the damping would pull, the law gives 0
        assert_eq!(law.force(-0.01, 0.0, 1000.0).normal_n, 0.0);
    }
}
