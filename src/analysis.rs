//! `exosynth analyse`: one leg design over a full crank turn, in each of its assembly modes.

use crate::linkage::leg::{LegCurves, LegDesign, ModeSummary, analyse_modes, joints};
use crate::linkage::{CrankGrid, Cycle};
use crate::problem::{LegProblem, ProblemError};
use std::path::Path;

/// The analysis of one leg design file.
///
/// ```
/// use exosynth::analysis::analyse_leg;
/// use exosynth::problem::parse_leg_problem;
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let p = parse_leg_problem("paper-leg.toml", &text).unwrap();
/// let a = analyse_leg("paper-leg.toml", p, 360).unwrap();
/// assert!(a.modes[a.chosen].wearable);
/// ```
#[derive(Debug, Clone)]
pub struct LegAnalysis {
    /// The problem as parsed.
    pub problem: LegProblem,
    /// All four assembly modes, in the order (+,+), (+,-), (-,+), (-,-).
    pub modes: Vec<ModeSummary>,
    /// Index in `modes` of the mode whose curves follow: the file's modes where it gives
    /// them, else the wearable one.
    pub chosen: usize,
    /// The design in the chosen modes.
    pub design: LegDesign,
    /// The crank angles of the curves.
    pub grid: CrankGrid,
    /// The chosen mode simulated on `grid`.
    pub cycle: Cycle,
    /// Link angles and flexion of the chosen mode.
    pub curves: LegCurves,
}

fn lock_description(m: &ModeSummary) -> String {
    let dyad = ["B", "G"].get(m.turn.margin.dyad).copied().unwrap_or("?");
    format!(
        "mode_B {:+} mode_G {:+} locks (worst at crank {:.2} deg, where dyad {dyad} misses by {:.3} mm)",
        m.mode_b.as_int(),
        m.mode_g.as_int(),
        m.turn.margin.crank_rad.to_degrees(),
        -m.turn.margin.value,
    )
}

/// Analyses every assembly mode on `samples` crank angles and picks the mode to report.
///
/// Refuses (as bad input, naming `file`) a design that assembles in no mode over a full turn,
/// and a file whose own modes lock; the message says where each mode locks.
///
/// ```
/// use exosynth::analysis::analyse_leg;
/// use exosynth::problem::parse_leg_problem;
/// let text = std::fs::read_to_string("problems/paper-leg.toml").unwrap();
/// let mut p = parse_leg_problem("paper-leg.toml", &text).unwrap();
/// p.design.de = 200.0; // a crank far too long for the dyads
/// let err = analyse_leg("paper-leg.toml", p, 360).unwrap_err();
/// assert!(err.to_string().contains("assembles in no mode"));
/// ```
pub fn analyse_leg(
    file: impl AsRef<Path>,
    problem: LegProblem,
    samples: usize,
) -> Result<LegAnalysis, ProblemError> {
    let file = file.as_ref();
    let modes = analyse_modes(&problem.design, samples)
        .map_err(|e| ProblemError::new(file, None, None, e.to_string()))?;
    if !modes.iter().any(|m| m.turn.assembles()) {
        let locks: Vec<String> = modes.iter().map(lock_description).collect();
        return Err(ProblemError::new(
            file,
            None,
            None,
            format!(
                "the design assembles in no mode over a full turn: {}",
                locks.join("; ")
            ),
        ));
    }
    let given =
        |m: &ModeSummary| m.mode_b == problem.design.mode_b && m.mode_g == problem.design.mode_g;
    let chosen = if problem.modes_given {
        let i = modes.iter().position(given).unwrap_or(0);
        if !modes[i].turn.assembles() {
            return Err(ProblemError::new(
                file,
                None,
                Some("mode_B"),
                format!(
                    "the file's assembly modes do not assemble over a full turn: {}",
                    lock_description(&modes[i])
                ),
            ));
        }
        i
    } else {
        modes
            .iter()
            .position(|m| m.wearable)
            .or_else(|| modes.iter().position(|m| m.turn.assembles()))
            .unwrap_or(0)
    };
    let design = problem
        .design
        .with_modes(modes[chosen].mode_b, modes[chosen].mode_g);
    let linkage = design
        .linkage()
        .map_err(|e| ProblemError::new(file, None, None, e.to_string()))?;
    debug_assert_eq!(linkage.joint_names(), joints::NAMES);
    let grid = CrankGrid::uniform(samples);
    let cycle = linkage.simulate(&grid);
    let curves = LegCurves::new(&design, &cycle);
    Ok(LegAnalysis {
        problem,
        modes,
        chosen,
        design,
        grid,
        cycle,
        curves,
    })
}
