//! Sparse symmetric positive definite systems behind the project's own types (faer inside).
//!
//! [`SpdSolver`] factors a matrix given as triplets and keeps the symbolic factorization (AMD
//! ordering and elimination tree, 40-60% of the cost) for the next matrix with the same pattern.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Par, Side};

const SUPERNODAL: SupernodalThreshold = SupernodalThreshold::AUTO;
use thiserror::Error;

/// Why a linear solve failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LinalgError {
    /// The matrix is not positive definite: the problem is underdetermined or degenerate
    /// (e.g. a region made of zero-area triangles).
    #[error("the linear system is singular or not positive definite ({0})")]
    NotPositiveDefinite(String),
    /// The matrix could not be built (out of memory or bad indices).
    #[error("could not build the sparse matrix ({0})")]
    Build(String),
}

/// Symmetric matrix assembled from triplets; duplicate entries are summed. Only entries with
/// `row >= col` (the lower triangle) are used.
#[derive(Debug, Clone, Default)]
pub struct SymmetricBuilder {
    n: usize,
    entries: Vec<Triplet<usize, usize, f64>>,
}

impl SymmetricBuilder {
    /// An empty `n x n` matrix.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            entries: Vec::new(),
        }
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Adds `v` at `(i, j)` and `(j, i)` (once on the diagonal).
    pub fn add_sym(&mut self, i: usize, j: usize, v: f64) {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        self.entries.push(Triplet::new(r, c, v));
    }

    /// Adds the 2x2 pattern of an edge term `w (x_i - x_j)^2`.
    pub fn add_edge(&mut self, i: usize, j: usize, w: f64) {
        self.add_sym(i, i, w);
        self.add_sym(j, j, w);
        self.add_sym(i, j, -w);
    }

    fn build(&self) -> Result<SparseColMat<usize, f64>, LinalgError> {
        SparseColMat::try_new_from_triplets(self.n, self.n, &self.entries)
            .map_err(|e| LinalgError::Build(format!("{e:?}")))
    }
}

/// A factored SPD matrix, solving `A x = b`.
#[derive(Debug)]
pub struct Factor {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
    n: usize,
}

impl Factor {
    /// Solves for one right-hand side.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = faer::Mat::<f64>::from_fn(self.n, 1, |i, _| b[i]);
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            faer::Conj::No,
            x.as_mut(),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        (0..self.n).map(|i| x[(i, 0)]).collect()
    }
}

/// Column pointers and row indices of a pattern, with its symbolic factorization.
type CachedSymbolic = (Vec<usize>, Vec<usize>, Arc<SymbolicCholesky<usize>>);

/// Factors SPD matrices, reusing the symbolic factorization while the pattern is unchanged.
#[derive(Debug, Default)]
pub struct SpdSolver {
    cached: Option<CachedSymbolic>,
    /// How many numeric factorizations reused a cached symbolic one (for tests and benchmarks).
    pub symbolic_reuses: usize,
}

impl SpdSolver {
    /// Factors the lower triangle of the builder's matrix (sequential, AMD ordering; simplicial
    /// or supernodal as faer's flop heuristic picks).
    pub fn factor(&mut self, a: &SymmetricBuilder) -> Result<Factor, LinalgError> {
        let m = a.build()?;
        let sym = m.symbolic();
        let (cp, ri) = (sym.col_ptr(), sym.row_idx());
        let symbolic = match &self.cached {
            Some((c, r, s)) if c.as_slice() == cp && r.as_slice() == ri => {
                self.symbolic_reuses += 1;
                s.clone()
            }
            _ => {
                let params = CholeskySymbolicParams {
                    supernodal_flop_ratio_threshold: SUPERNODAL,
                    ..Default::default()
                };
                let s =
                    factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params)
                        .map_err(|e| LinalgError::Build(format!("{e:?}")))?;
                let s = Arc::new(s);
                self.cached = Some((cp.to_vec(), ri.to_vec(), s.clone()));
                s
            }
        };
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                m.as_ref(),
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| LinalgError::NotPositiveDefinite(format!("{e:?}")))?;
        Ok(Factor {
            symbolic,
            values,
            n: a.n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_path_laplacian_and_reuses_symbolic() {
        let n = 50;
        let mut a = SymmetricBuilder::new(n);
        for i in 0..n - 1 {
            a.add_edge(i, i + 1, 1.0);
        }
        a.add_sym(0, 0, 1.0); // Dirichlet-like anchor makes it SPD
        let mut s = SpdSolver::default();
        let f = s.factor(&a).expect("spd");
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let x = f.solve(&b);
        // Residual of A x = b.
        for i in 0..n {
            let mut ax = if i == 0 { 2.0 * x[0] - x[1] } else { 0.0 };
            if i > 0 && i < n - 1 {
                ax = 2.0 * x[i] - x[i - 1] - x[i + 1];
            }
            if i == n - 1 {
                ax = x[i] - x[i - 1];
            }
            assert!((ax - b[i]).abs() < 1e-9, "{i}");
        }
        s.factor(&a).expect("again");
        assert_eq!(s.symbolic_reuses, 1);
    }

    #[test]
    fn singular_matrix_is_an_error() {
        let mut a = SymmetricBuilder::new(3);
        a.add_edge(0, 1, 1.0);
        a.add_edge(1, 2, 1.0);
        assert!(matches!(
            SpdSolver::default().factor(&a),
            Err(LinalgError::NotPositiveDefinite(_))
        ));
    }
}
