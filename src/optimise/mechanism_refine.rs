//! The SQP refinement of a topology file's leg design: the paper's leg's refinement
//! ([`super::sqp`], [`super::linearise`]) on any mechanism. The variables are the problem's
//! free dimensions, then the phase offset (rad); the design's values and its chain over dual
//! numbers come from the topology, and a step is kept only when the full score of
//! [`super::mechanism`] (metrics, constraints and any force limits) improves.

use super::linearise::{Chain, Row, chain_residuals, chain_rows};
use super::mechanism_cost::MechanismCost;
use super::refine::Dual;
use super::sqp::{Model, Sqp, sqp};
use crate::fit::{Constraints, Rank};
use crate::gait::Target;
use crate::linkage::{Aligned, Mechanism, Program};
use crate::problem::{Dimension, MechanismProblem};

/// A leg goal's design space as a refinement's [`Model`]: the full score of one start (its
/// modes and, timed as its full metrics found, its crank direction) gives the designs and
/// ranks them. A family's patients (`targets`, in order) share the dimensions and each has
/// its phase offset: their residuals and constraint rows are stacked, and a step is kept only
/// when the family's rank improves.
pub(super) struct MechanismModel<'a> {
    pub cost: &'a MechanismCost<'a>,
    pub targets: Vec<&'a Target>,
    pub constraints: Constraints,
    pub at: Aligned,
}

impl Model for MechanismModel<'_> {
    fn linearise(&self, x: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Row>) {
        let n = x.len();
        let nfree = n - self.targets.len();
        let direction = f64::from(self.cost.direction());
        let (mut r, mut jac, mut rows) = (Vec::new(), Vec::new(), Vec::new());
        for (k, t) in self.targets.iter().enumerate() {
            let mechanism = self.cost.design_for(x, k);
            let Ok(linkage) = mechanism.linkage() else {
                return (Vec::new(), Vec::new(), Vec::new());
            };
            let chain = Chain {
                linkage: &linkage,
                dual: dual_program(self.cost.problem(), &mechanism),
                at: self.at,
                forward: mechanism.forward,
            };
            let (rk, jk) = chain_residuals(&chain, t, nfree + k, x[nfree + k], direction, n);
            let roms = (t.hip_rom_deg(), t.knee_rom_deg());
            r.extend(rk);
            jac.extend(jk);
            rows.extend(chain_rows(&chain, &self.constraints, roms, n));
        }
        (r, jac, rows)
    }

    fn rank(&self, x: &[f64]) -> Rank {
        self.cost.rank(x)
    }
}

/// A design's chain over dual numbers whose variables 0.. are the problem's free dimensions,
/// in order (the modules are never free: the patient sets them).
fn dual_program(problem: &MechanismProblem, mechanism: &Mechanism) -> Program<Dual> {
    let mut k = 0;
    let values: Vec<Dual> = mechanism
        .values
        .iter()
        .zip(&problem.dimensions)
        .map(|(v, d)| match d {
            Dimension::Free { .. } => {
                k += 1;
                Dual::from_re(*v).derivative(k - 1)
            }
            Dimension::Fixed(_) => Dual::from_re(*v),
        })
        .collect();
    Program::compile(&problem.topology.steps(&values, &mechanism.modes))
}

/// Refines `x0` (free dimensions, then a phase offset per patient) by at most
/// `max_iterations` QPs.
pub(super) fn refine_mechanism(model: &MechanismModel, x0: &[f64], max_iterations: usize) -> Sqp {
    let mut bounds = model.cost.problem().free_bounds();
    let phase = (f64::NEG_INFINITY, f64::INFINITY);
    bounds.extend(std::iter::repeat_n(phase, model.targets.len()));
    sqp(model, x0, &bounds, max_iterations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{PARAMETERS, parse_mechanism_problem, parse_synthesis_problem};

    fn read(path: &str) -> String {
        std::fs::read_to_string(path).expect("a shipped problem")
    }

    /// The paper's leg twice: the coded leg's dual numbers ([`super::super::refine`]) and the
    /// paper-second topology file's, from two independent descriptions of the same chain.
    /// Their residuals, constraint rows and derivatives must agree, column by column by name.
    #[test]
    fn the_topology_files_linearisation_is_the_coded_legs() {
        let leg_path = "problems/leg-synthesis-offsets.toml";
        let leg = parse_synthesis_problem(leg_path, &read(leg_path)).expect("leg problem");
        let path = "problems/paper-second-synthesis.toml";
        let mech = parse_mechanism_problem(path, &read(path)).expect("mechanism problem");
        let target = leg.patient.target().expect("target");
        let sizes = leg.patient.patient().expect("sizes");
        let example = Mechanism::example(mech.topology.clone()).expect("example");
        let mut m = example.clone();
        mech.write_values(
            &example
                .values
                .iter()
                .zip(&mech.dimensions)
                .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
                .map(|(v, _)| *v)
                .collect::<Vec<_>>(),
            (sizes.thigh_mm, sizes.shank_mm),
            &mut m.values,
        );
        let named = m.named_values();
        let value = |n: &str| named.iter().find(|(k, _)| k == n).expect("a leg name").1;
        let mut all = [0.0; 11];
        for (slot, n) in all.iter_mut().zip(PARAMETERS) {
            *slot = value(n);
        }
        // the leg problem fixes offset_C: hold the design there
        all[9] = 0.0;
        let i_c = named
            .iter()
            .position(|(k, _)| k == "offset_C_deg")
            .expect("offset_C");
        m.values[i_c] = 0.0;
        let modes = &m.modes;
        let mode = |n: &str| modes[m.topology.modes.iter().position(|k| k == n).expect("mode")];
        let design = leg.design(
            &all,
            sizes.thigh_mm,
            sizes.shank_mm,
            mode("mode_B"),
            mode("mode_G"),
        );
        assert_eq!(design.mode_b, mode("mode_B"));
        let phase = 0.7;
        let mut x_leg: Vec<f64> = PARAMETERS
            .iter()
            .zip(&leg.dimensions)
            .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
            .map(|(n, _)| value(n))
            .collect();
        x_leg.push(phase);
        let free_names: Vec<&str> = named
            .iter()
            .zip(&mech.dimensions)
            .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
            .map(|((n, _), _)| n.as_str())
            .collect();
        let leg_names: Vec<&str> = PARAMETERS
            .iter()
            .zip(&leg.dimensions)
            .filter(|(_, d)| matches!(d, Dimension::Free { .. }))
            .map(|(n, _)| *n)
            .collect();
        // column of the mechanism's vector for each of the leg's
        let mut columns: Vec<usize> = leg_names
            .iter()
            .map(|n| free_names.iter().position(|k| k == n).expect("shared name"))
            .collect();
        columns.push(free_names.len());
        let c = leg.constraints;
        let roms = (target.hip_rom_deg(), target.knee_rom_deg());
        let (t, s) = (sizes.thigh_mm, sizes.shank_mm);
        let (r_leg, j_leg, rows_leg) = super::super::refine::leg_linearisation(
            &leg,
            &c,
            &target,
            &design,
            &x_leg,
            t,
            s,
            -1.0,
            &[],
        );
        let linkage = m.linkage().expect("builds");
        let chain = Chain {
            linkage: &linkage,
            dual: dual_program(&mech, &m),
            at: mech.topology.aligned().expect("a leg"),
            forward: m.forward,
        };
        let n = free_names.len() + 1;
        let rows = chain_rows(&chain, &c, roms, n);
        let (r, j) = chain_residuals(&chain, &target, n - 1, phase, -1.0, n);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
        assert!(rows.len() > 4 && rows.len() == rows_leg.len());
        assert_eq!(r.len(), 2 * target.phase.len());
        for (a, b) in r.iter().zip(&r_leg) {
            assert!(close(*a, *b), "residual {a} against the coded leg's {b}");
        }
        let mut compared = 0;
        for (row, row_leg) in j
            .iter()
            .zip(&j_leg)
            .chain(rows.iter().zip(&rows_leg).map(|(a, b)| (&a.grad, &b.grad)))
        {
            for (k, &col) in columns.iter().enumerate() {
                assert!(
                    close(row[col], row_leg[k]),
                    "d/d{k}: {} against {}",
                    row[col],
                    row_leg[k]
                );
                compared += 1;
            }
        }
        for (a, b) in rows.iter().zip(&rows_leg) {
            assert!(
                close(a.value, b.value),
                "row {} against {}",
                a.value,
                b.value
            );
        }
        assert!(compared > 1000);
    }
}
