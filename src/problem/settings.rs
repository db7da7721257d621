//! The search's tunable numbers in one value: a problem file's optional `[search]` table, each
//! field defaulting to what the shipped results were made with, validated once when the file
//! is read and recorded whole in every manifest.json, so that a result says every number that
//! made it. The model is clarabel's `DefaultSettings`: one plain struct, serde, defaults.

use serde::{Deserialize, Serialize};

/// How the search spends its budget, from the global stage's differential evolution to the
/// family search's rounds. Every field has a default; a problem file's `[search]` table
/// changes any of them.
///
/// ```
/// use exosynth::problem::SearchSettings;
/// let s = SearchSettings::default();
/// assert_eq!((s.population_per_dimension, s.polish_iterations), (5, 400));
/// assert!(s.validate().is_ok());
/// let bad = SearchSettings { sampling_slack: -1.0, ..s };
/// assert_eq!(bad.validate().unwrap_err().0, "sampling_slack");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SearchSettings {
    /// Each differential-evolution restart's population, per searched variable.
    pub population_per_dimension: usize,
    /// The smallest population of a restart.
    pub min_population: usize,
    /// A wave of restarts whose restarts would get fewer generations than this is not begun.
    pub min_generations: u64,
    /// A restart stops when its best improved by at most the tolerance over this many
    /// generations.
    pub stagnation_generations: usize,
    /// A leg goal's stagnation tolerance, in rank-key units (mm of path RMS, or deg + mm of
    /// shortfall).
    pub stagnation_tolerance: f64,
    /// A point goal's stagnation tolerance (its sums of squares are tiny).
    pub point_stagnation_tolerance: f64,
    /// Members of each restart's final population scored with the full metrics.
    pub candidates_per_run: usize,
    /// How far the global stage tightens the constraints (deg and mm, as each is), because
    /// its 50 samples miss the extremes the full turn's 360 find.
    pub sampling_slack: f64,
    /// Two designs closer than this fraction of the bounds' diagonal (in the unit box) are
    /// one design: the kept list and the refined starts skip the second.
    pub distinct: f64,
    /// Distinct best designs, by each score, that the SQP refines and Nelder-Mead polishes.
    pub polished: usize,
    /// Nelder-Mead iterations per polish.
    pub polish_iterations: u64,
    /// SQP iterations per refinement of one design.
    pub refine_iterations: usize,
    /// Crank angles of the forces while the global stage searches (a force limit declared).
    pub force_search_samples: usize,
    /// Crank angles of the forces of a full score.
    pub force_samples: usize,
    /// Rounds of the family search's settle-and-polish of its best devices.
    pub family_rounds: u64,
    /// The family search's devices refined by the block-sparse device SQP.
    pub device_refined: usize,
    /// SQP iterations per device refinement.
    pub device_iterations: usize,
    /// Evaluations of each patient's inner search of a device's settings.
    pub inner_evaluations: u64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            population_per_dimension: 5,
            min_population: 20,
            min_generations: 40,
            stagnation_generations: 30,
            stagnation_tolerance: 0.01,
            point_stagnation_tolerance: 1e-12,
            candidates_per_run: 4,
            sampling_slack: 0.03,
            distinct: 0.05,
            polished: 4,
            polish_iterations: 400,
            refine_iterations: 40,
            force_search_samples: 90,
            force_samples: 360,
            family_rounds: 2,
            device_refined: 2,
            device_iterations: 30,
            inner_evaluations: 3000,
        }
    }
}

impl SearchSettings {
    /// Checks every field; a refusal names the field and says why.
    ///
    /// ```
    /// use exosynth::problem::SearchSettings;
    /// let odd = SearchSettings { force_samples: 91, ..Default::default() };
    /// let (field, why) = odd.validate().unwrap_err();
    /// assert_eq!(field, "force_samples");
    /// assert!(why.contains("even"));
    /// ```
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let whole = |name: &'static str, v: u64, least: u64| {
            if v < least {
                Err((name, format!("must be a whole number >= {least}, got {v}")))
            } else {
                Ok(())
            }
        };
        let number = |name: &'static str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err((name, format!("must be a number in [{lo}, {hi}], got {v}")))
            }
        };
        let even = |name: &'static str, v: usize| {
            if v >= 2 && v.is_multiple_of(2) {
                Ok(())
            } else {
                Err((name, format!("must be an even whole number >= 2, got {v}")))
            }
        };
        whole(
            "population_per_dimension",
            self.population_per_dimension as u64,
            1,
        )?;
        whole("min_population", self.min_population as u64, 4)?;
        whole("min_generations", self.min_generations, 1)?;
        whole(
            "stagnation_generations",
            self.stagnation_generations as u64,
            1,
        )?;
        number("stagnation_tolerance", self.stagnation_tolerance, 0.0, 1e6)?;
        number(
            "point_stagnation_tolerance",
            self.point_stagnation_tolerance,
            0.0,
            1e6,
        )?;
        whole("candidates_per_run", self.candidates_per_run as u64, 1)?;
        number("sampling_slack", self.sampling_slack, 0.0, 10.0)?;
        number("distinct", self.distinct, 0.0, 1.0)?;
        whole("polished", self.polished as u64, 0)?;
        whole("polish_iterations", self.polish_iterations, 1)?;
        whole("refine_iterations", self.refine_iterations as u64, 1)?;
        even("force_search_samples", self.force_search_samples)?;
        even("force_samples", self.force_samples)?;
        whole("family_rounds", self.family_rounds, 1)?;
        whole("device_refined", self.device_refined as u64, 0)?;
        whole("device_iterations", self.device_iterations as u64, 1)?;
        whole("inner_evaluations", self.inner_evaluations, 1)?;
        Ok(())
    }
}
