//! The quadratic programs of the local refinements, handed to clarabel as it reads them: the
//! upper triangle of P and the rows of A built straight into compressed columns (no dense
//! matrix per iteration), and one set of settings for every QP of a run.
//!
//! Exact zeros are left out, as clarabel's own conversion from dense rows does, so that the
//! solver sees the same matrices entry for entry and the refinements' results stay bit for
//! bit what they were.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder};

/// The settings of every QP: quiet, at most 200 interior-point iterations.
pub(super) fn settings() -> Option<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .ok()
}

/// The rows of `A z + s = b` (s in the cones), one at a time.
///
/// ```ignore
/// let mut a = Rows::new(3);
/// a.push(&[(0, 1.0), (2, -1.0)], 0.5);
/// assert_eq!(a.len(), 1);
/// ```
#[derive(Debug, Default)]
pub(super) struct Rows {
    ncols: usize,
    /// Where each row's entries start in `cols`/`vals`, and one past the last.
    starts: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    /// The right-hand side.
    pub b: Vec<f64>,
}

impl Rows {
    /// No rows yet, over `ncols` variables.
    pub(super) fn new(ncols: usize) -> Self {
        Rows {
            ncols,
            starts: vec![0],
            ..Default::default()
        }
    }

    /// Rows so far.
    pub(super) fn len(&self) -> usize {
        self.b.len()
    }

    /// Appends a row from its (column, value) entries, columns distinct; returns its index.
    pub(super) fn push(&mut self, entries: &[(usize, f64)], b: f64) -> usize {
        let mut sorted: [(usize, f64); 4] = [(0, 0.0); 4];
        debug_assert!(entries.len() <= sorted.len());
        let n = entries.len().min(sorted.len());
        sorted[..n].copy_from_slice(&entries[..n]);
        sorted[..n].sort_by_key(|e| e.0);
        for &(c, v) in &sorted[..n] {
            if v != 0.0 {
                self.cols.push(c);
                self.vals.push(v);
            }
        }
        self.finish(b)
    }

    /// Appends a row given densely over its leading columns (`line` may be shorter than the
    /// row, the rest zero) and then `tail` entries past them; returns its index.
    pub(super) fn push_leading(&mut self, line: &[f64], tail: &[(usize, f64)], b: f64) -> usize {
        debug_assert!(tail.iter().all(|&(c, _)| c >= line.len() && c < self.ncols));
        for (c, &v) in line.iter().enumerate() {
            if v != 0.0 {
                self.cols.push(c);
                self.vals.push(v);
            }
        }
        for &(c, v) in tail {
            if v != 0.0 {
                self.cols.push(c);
                self.vals.push(v);
            }
        }
        self.finish(b)
    }

    /// Appends a row given densely over every column; returns its index.
    pub(super) fn push_dense(&mut self, line: &[f64], b: f64) -> usize {
        debug_assert_eq!(line.len(), self.ncols);
        for (c, &v) in line.iter().enumerate() {
            if v != 0.0 {
                self.cols.push(c);
                self.vals.push(v);
            }
        }
        self.finish(b)
    }

    fn finish(&mut self, b: f64) -> usize {
        self.starts.push(self.cols.len());
        self.b.push(b);
        self.b.len() - 1
    }

    /// The (column, value) entries of row `i`.
    pub(super) fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (a, e) = (self.starts[i], self.starts[i + 1]);
        self.cols[a..e]
            .iter()
            .copied()
            .zip(self.vals[a..e].iter().copied())
    }

    /// A, compressed by columns.
    pub(super) fn csc(&self) -> CscMatrix<f64> {
        let mut rows = Vec::with_capacity(self.cols.len());
        for i in 0..self.len() {
            rows.extend(std::iter::repeat_n(i, self.starts[i + 1] - self.starts[i]));
        }
        CscMatrix::new_from_triplets(
            self.len(),
            self.ncols,
            rows,
            self.cols.clone(),
            self.vals.clone(),
        )
    }
}

/// The upper triangle of the `nx` by `nx` matrix whose leading block is `p` (zeros elsewhere),
/// compressed by columns: what clarabel reads of P.
pub(super) fn upper_triangle(p: &[Vec<f64>], nx: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(nx + 1);
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    colptr.push(0);
    for c in 0..nx {
        for (r, row) in p.iter().enumerate().take(c + 1) {
            let v = row.get(c).copied().unwrap_or(0.0);
            if v != 0.0 {
                rowval.push(r);
                nzval.push(v);
            }
        }
        colptr.push(nzval.len());
    }
    CscMatrix::new(nx, nx, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::algebra::TriangularMatrixChecks as _;

    /// The direct build equals clarabel's own conversion of the dense rows (A), and of the
    /// upper triangle of the dense matrix (P), entry for entry.
    #[test]
    fn direct_matrices_equal_clarabels_dense_conversion() {
        let dense = [
            vec![1.0, 0.0, -2.0, 0.0],
            vec![0.0, 0.0, 0.0, 0.0],
            vec![0.5, 3.0, 0.0, -1.0],
        ];
        let mut rows = Rows::new(4);
        rows.push_dense(&dense[0], 1.0);
        rows.push(&[], 0.0);
        rows.push(&[(3, -1.0), (0, 0.5), (1, 3.0)], 2.0);
        let direct = rows.csc();
        let reference = CscMatrix::from(&dense);
        assert_eq!(
            (&direct.colptr, &direct.rowval, &direct.nzval),
            (&reference.colptr, &reference.rowval, &reference.nzval)
        );
        assert_eq!(
            rows.row(2).collect::<Vec<_>>(),
            [(0, 0.5), (1, 3.0), (3, -1.0)]
        );
        // an asymmetric block: only the upper entries count
        let p = vec![vec![2.0, 1.0], vec![1.0000001, 3.0]];
        let full = [
            vec![2.0, 1.0, 0.0],
            vec![1.0000001, 3.0, 0.0],
            vec![0.0, 0.0, 0.0],
        ];
        let up = upper_triangle(&p, 3);
        let reference = CscMatrix::from(&full).to_triu();
        assert_eq!(
            (&up.colptr, &up.rowval, &up.nzval),
            (&reference.colptr, &reference.rowval, &reference.nzval)
        );
        assert!(up.is_triu());
    }
}
