//! Point targets, the path-synthesis literature's benchmark: the traced point of a plain
//! mechanism should pass through given points at given crank angles. The objective is the sum
//! of squared distances; the constraints are that every dyad assembles at every point and,
//! where asked, Grashof's condition on four lengths.

use super::Rank;
use crate::linkage::{DyadSolution, JointId, Linkage, MAX_JOINTS};
use nalgebra::{Point2, Vector2};

/// A point target prepared for scoring.
///
/// ```
/// use exosynth::fit::PointTarget;
/// use nalgebra::Point2;
/// let t = PointTarget::prescribed(vec![Point2::new(1.0, 0.0)], vec![0.0]);
/// assert_eq!(t.len(), 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PointTarget {
    points: Vec<Point2<f64>>,
    /// Crank angle of each point before the start angle is added, rad.
    angles: Vec<f64>,
    /// Four length indices whose Grashof condition must hold.
    grashof: Option<[usize; 4]>,
}

/// What a design scores against a [`PointTarget`].
///
/// ```
/// let s = exosynth::fit::PointScore { sum_sq: 0.5, violation: 0.0 };
/// assert!(s.rank() < exosynth::fit::PointScore { sum_sq: 0.1, violation: 1.0 }.rank());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointScore {
    /// Sum over the points of the squared distance of the traced point, in the topology's
    /// units squared.
    pub sum_sq: f64,
    /// Total shortfall: failed assembly (by how much, summed over points and dyads) and the
    /// Grashof excess.
    pub violation: f64,
}

impl PointScore {
    /// Its rank by the feasibility rules.
    ///
    /// ```
    /// let s = exosynth::fit::PointScore { sum_sq: 0.5, violation: 0.0 };
    /// assert_eq!(s.rank().objective, 0.5);
    /// ```
    pub fn rank(&self) -> Rank {
        Rank::new(self.sum_sq, self.violation)
    }
}

impl PointTarget {
    /// Points reached at the given crank angles (rad).
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::prescribed(vec![nalgebra::Point2::origin(); 2], vec![0.1, 0.2]);
    /// assert_eq!(t.angles(1.0), vec![1.1, 1.2]); // a prescribed timing has no start to search
    /// ```
    pub fn prescribed(points: Vec<Point2<f64>>, angles: Vec<f64>) -> Self {
        PointTarget {
            points,
            angles,
            grashof: None,
        }
    }

    /// Points reached at equal crank steps of `step_rad`, the first at a start angle the
    /// search chooses.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::uniform(vec![nalgebra::Point2::origin(); 3], 0.5);
    /// assert_eq!(t.angles(0.25), vec![0.25, 0.75, 1.25]);
    /// ```
    pub fn uniform(points: Vec<Point2<f64>>, step_rad: f64) -> Self {
        let angles = (0..points.len()).map(|i| i as f64 * step_rad).collect();
        PointTarget {
            points,
            angles,
            grashof: None,
        }
    }

    /// The same target with Grashof's condition on four lengths (indices into a design's
    /// values).
    ///
    /// ```
    /// use exosynth::fit::PointTarget;
    /// use exosynth::linkage::LinkageBuilder;
    /// let l = LinkageBuilder::new().fixed("O", nalgebra::Point2::origin()).unwrap()
    ///     .crank("P", "O", 2.0, 0.0).unwrap().build().unwrap();
    /// let t = PointTarget::prescribed(vec![nalgebra::Point2::new(2.0, 0.0)], vec![0.0])
    ///     .with_grashof([0, 1, 2, 3]);
    /// // links 1, 4, 3, 3.5 miss Grashof's condition by nothing; 1, 5, 2, 2 by 2
    /// assert_eq!(t.score(&l, 1, &[1.0, 4.0, 3.0, 3.5], 0.0).violation, 0.0);
    /// assert_eq!(t.score(&l, 1, &[1.0, 5.0, 2.0, 2.0], 0.0).violation, 2.0);
    /// ```
    pub fn with_grashof(mut self, lengths: [usize; 4]) -> Self {
        self.grashof = Some(lengths);
        self
    }

    /// Number of points.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// assert_eq!(PointTarget::uniform(vec![nalgebra::Point2::origin(); 4], 0.1).len(), 4);
    /// ```
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no points.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// assert!(PointTarget::uniform(vec![], 0.1).is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let p = nalgebra::Point2::new(1.0, 2.0);
    /// assert_eq!(PointTarget::uniform(vec![p], 0.1).points(), &[p]);
    /// ```
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// The crank angle of each point for start angle `start_rad`.
    ///
    /// ```
    /// # use exosynth::fit::PointTarget;
    /// let t = PointTarget::uniform(vec![nalgebra::Point2::origin(); 2], 1.0);
    /// assert_eq!(t.angles(0.5), vec![0.5, 1.5]);
    /// ```
    pub fn angles(&self, start_rad: f64) -> Vec<f64> {
        self.angles.iter().map(|a| a + start_rad).collect()
    }

    /// How far four lengths miss Grashof's condition: shortest + longest minus the other two
    /// (zero or less when it holds).
    ///
    /// ```
    /// use exosynth::fit::PointTarget;
    /// assert_eq!(PointTarget::grashof_excess([1.0, 4.0, 3.0, 3.5]), -1.5);
    /// ```
    pub fn grashof_excess(l: [f64; 4]) -> f64 {
        let mut s = l;
        s.sort_by(f64::total_cmp);
        s[0] + s[3] - s[1] - s[2]
    }

    /// Scores a linkage whose point `trace` should meet the points, the first at crank
    /// angle `start_rad` plus its own; `values` are the design's (for the Grashof check). No
    /// allocation.
    ///
    /// ```
    /// use exosynth::fit::PointTarget;
    /// use exosynth::linkage::LinkageBuilder;
    /// use nalgebra::Point2;
    /// let l = LinkageBuilder::new().fixed("O", Point2::origin()).unwrap()
    ///     .crank("P", "O", 2.0, 0.0).unwrap().build().unwrap();
    /// // the crank pin at 0 and 90 deg: (2, 0) and (0, 2); targets 0.1 off each
    /// let t = PointTarget::prescribed(vec![Point2::new(2.1, 0.0), Point2::new(0.0, 1.9)],
    ///                                 vec![0.0, std::f64::consts::FRAC_PI_2]);
    /// let s = t.score(&l, 1, &[], 0.0);
    /// assert!((s.sum_sq - 0.02).abs() < 1e-12 && s.violation == 0.0);
    /// ```
    pub fn score(
        &self,
        linkage: &Linkage,
        trace: JointId,
        values: &[f64],
        start_rad: f64,
    ) -> PointScore {
        let mut joints = [Point2::origin(); MAX_JOINTS];
        let mut dyads = [DyadSolution::UNSOLVED; MAX_JOINTS];
        let n_dyads = linkage.dyad_apexes().len();
        let (mut sum_sq, mut locked) = (0.0, 0.0);
        for (p, a) in self.points.iter().zip(&self.angles) {
            let (s, c) = (a + start_rad).sin_cos();
            linkage.pose(Vector2::new(c, s), &mut joints, &mut dyads);
            sum_sq += (joints[trace] - p).norm_squared();
            for d in &dyads[..n_dyads] {
                locked += (-d.margin).max(0.0);
            }
        }
        let grashof = match self.grashof {
            Some([a, b, c, d]) => {
                let v = |i: usize| values.get(i).copied().unwrap_or(0.0);
                PointTarget::grashof_excess([v(a), v(b), v(c), v(d)]).max(0.0)
            }
            None => 0.0,
        };
        let violation = locked + grashof;
        PointScore {
            sum_sq: if sum_sq.is_finite() { sum_sq } else { 1e6 },
            violation: if violation.is_finite() {
                violation
            } else {
                1e6
            },
        }
    }
}
