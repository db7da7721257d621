//! A linkage simulated over a set of crank angles.

use super::{DyadSolution, JointLanes, LANES, Linkage, PoseLanes};
use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;

/// Crank angles with their cosines and sines computed once, so a cycle costs no trigonometry.
///
/// ```
/// use exosynth::linkage::CrankGrid;
/// let g = CrankGrid::uniform(4);
/// assert_eq!(g.len(), 4);
/// assert!((g.angles()[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CrankGrid {
    angles: Vec<f64>,
    dirs: Vec<Vector2<f64>>,
}

impl CrankGrid {
    /// `n` equally spaced angles over one turn, starting at 0.
    ///
    /// ```
    /// use exosynth::linkage::CrankGrid;
    /// assert_eq!(CrankGrid::uniform(360).angles()[90].to_degrees().round(), 90.0);
    /// ```
    pub fn uniform(n: usize) -> Self {
        Self::from_angles((0..n).map(|i| TAU * i as f64 / n as f64).collect())
    }

    /// Any angles, in radians.
    ///
    /// ```
    /// use exosynth::linkage::CrankGrid;
    /// let g = CrankGrid::from_angles(vec![0.0, 1.0]);
    /// assert!((g.dirs()[1].x - 1f64.cos()).abs() < 1e-15);
    /// ```
    pub fn from_angles(angles: Vec<f64>) -> Self {
        let dirs = angles
            .iter()
            .map(|a| {
                let (s, c) = a.sin_cos();
                Vector2::new(c, s)
            })
            .collect();
        Self { angles, dirs }
    }

    /// Number of angles.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::CrankGrid::uniform(7).len(), 7);
    /// ```
    pub fn len(&self) -> usize {
        self.angles.len()
    }

    /// True when there are no angles.
    ///
    /// ```
    /// assert!(exosynth::linkage::CrankGrid::uniform(0).is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.angles.is_empty()
    }

    /// The angles in radians.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::CrankGrid::uniform(2).angles()[0], 0.0);
    /// ```
    pub fn angles(&self) -> &[f64] {
        &self.angles
    }

    /// `(cos, sin)` of each angle.
    ///
    /// ```
    /// assert_eq!(exosynth::linkage::CrankGrid::uniform(2).dirs()[0].x, 1.0);
    /// ```
    pub fn dirs(&self) -> &[Vector2<f64>] {
        &self.dirs
    }
}

/// Every joint and every dyad solution at each angle of a [`CrankGrid`].
///
/// The buffers are reused by [`Linkage::simulate_into`], so an optimiser that evaluates many
/// designs allocates once.
///
/// ```
/// use exosynth::linkage::{CrankGrid};
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// let cycle = leg.simulate(&CrankGrid::uniform(360));
/// assert_eq!(cycle.len(), 360);
/// let m = leg.joint("M").unwrap();
/// assert!(cycle.joint(0, m).y < -700.0); // the ankle hangs below the hip
/// ```
#[derive(Debug, Clone, Default)]
pub struct Cycle {
    n_joints: usize,
    n_dyads: usize,
    joints: Vec<Point2<f64>>,
    dyads: Vec<DyadSolution>,
}

impl Cycle {
    /// Number of poses.
    ///
    /// ```
    /// use exosynth::linkage::Cycle;
    /// assert_eq!(Cycle::default().len(), 0);
    /// ```
    pub fn len(&self) -> usize {
        self.joints.len().checked_div(self.n_joints).unwrap_or(0)
    }

    /// True when there are no poses.
    ///
    /// ```
    /// assert!(exosynth::linkage::Cycle::default().is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Joint `joint` at pose `sample`.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// let c = leg.simulate(&CrankGrid::uniform(8));
    /// assert_eq!(c.joint(3, 0), nalgebra::Point2::origin()); // A is the hip
    /// ```
    #[inline]
    pub fn joint(&self, sample: usize, joint: usize) -> Point2<f64> {
        self.joints[sample * self.n_joints + joint]
    }

    /// All joints of pose `sample`, in step order.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert_eq!(leg.simulate(&CrankGrid::uniform(8)).pose(0).len(), 8);
    /// ```
    pub fn pose(&self, sample: usize) -> &[Point2<f64>] {
        &self.joints[sample * self.n_joints..(sample + 1) * self.n_joints]
    }

    /// Dyad `k` (in solve order) at pose `sample`.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert!(leg.simulate(&CrankGrid::uniform(8)).dyad(0, 1).margin > 0.0);
    /// ```
    #[inline]
    pub fn dyad(&self, sample: usize, k: usize) -> DyadSolution {
        self.dyads[sample * self.n_dyads + k]
    }

    /// Every dyad's solution at pose `sample`, in solve order.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert_eq!(leg.simulate(&CrankGrid::uniform(8)).dyads(0).len(), 2);
    /// ```
    pub fn dyads(&self, sample: usize) -> &[DyadSolution] {
        &self.dyads[sample * self.n_dyads..(sample + 1) * self.n_dyads]
    }

    /// Number of dyads per pose.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert_eq!(leg.simulate(&CrankGrid::uniform(8)).dyad_count(), 2);
    /// ```
    pub fn dyad_count(&self) -> usize {
        self.n_dyads
    }

    /// The smallest margin of any dyad at pose `sample`, mm.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert!(leg.simulate(&CrankGrid::uniform(8)).margin(0) > 0.0);
    /// ```
    pub fn margin(&self, sample: usize) -> f64 {
        self.dyads(sample)
            .iter()
            .fold(f64::INFINITY, |m, d| m.min(d.margin))
    }
}

impl Linkage {
    /// Simulates the linkage at every angle of `grid`.
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert_eq!(leg.simulate(&CrankGrid::uniform(50)).len(), 50);
    /// ```
    pub fn simulate(&self, grid: &CrankGrid) -> Cycle {
        let mut cycle = Cycle::default();
        self.simulate_into(grid, &mut cycle);
        cycle
    }

    /// Simulates into an existing [`Cycle`], reusing its buffers (no allocation once they are
    /// large enough).
    ///
    /// ```
    /// use exosynth::linkage::{CrankGrid, Cycle};
    /// let leg = exosynth::problem::paper_leg().linkage().unwrap();
    /// let grid = CrankGrid::uniform(50);
    /// let mut cycle = Cycle::default();
    /// leg.simulate_into(&grid, &mut cycle);
    /// leg.simulate_into(&grid, &mut cycle);
    /// assert_eq!(cycle.len(), 50);
    /// ```
    pub fn simulate_into(&self, grid: &CrankGrid, cycle: &mut Cycle) {
        let (nj, nd, n) = (self.joint_count(), self.dyad_apexes().len(), grid.len());
        cycle.n_joints = nj;
        cycle.n_dyads = nd;
        cycle.joints.resize(n * nj, Point2::origin());
        cycle.dyads.resize(
            n * nd,
            DyadSolution {
                apex: Point2::origin(),
                margin: 0.0,
                cos_apex: 0.0,
            },
        );
        // LANES angles at a time (see [`Linkage::pose_lanes`]: the same numbers as one pose at a
        // time, with the latency of one pose's divisions and square roots shared).
        let mut poses = PoseLanes::new();
        for (b, block) in grid.dirs().chunks(LANES).enumerate() {
            self.pose_lanes(&JointLanes::from_fn(block.len(), |l| block[l]), &mut poses);
            for l in 0..block.len() {
                let i = b * LANES + l;
                for (j, out) in cycle.joints[i * nj..(i + 1) * nj].iter_mut().enumerate() {
                    *out = poses.joints[j].at(l);
                }
                let apexes = self.dyad_apexes();
                for (k, out) in cycle.dyads[i * nd..(i + 1) * nd].iter_mut().enumerate() {
                    *out = DyadSolution {
                        apex: poses.joints[apexes[k]].at(l),
                        margin: poses.dyads[k].margin[l],
                        cos_apex: poses.dyads[k].cos_apex[l],
                    };
                }
            }
        }
    }
}
