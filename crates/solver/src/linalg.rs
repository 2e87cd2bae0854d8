//! Sparse symmetric positive definite systems behind the project's own types (faer inside).
//!
//! [`SpdSolver`] factors a matrix given as triplets and keeps the symbolic factorizations (ordering
//! and elimination tree) of its recent patterns for the next matrix with one of them. A new pattern is ordered by
//! AMD (as costly as the numeric factorization on our meshes), or by an elimination order the
//! caller carries over from a related system ([`SpdSolver::factor_anchored`]), which skips AMD.

use std::sync::{Arc, OnceLock};

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::{triangular_solve, SupernodalThreshold};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, Triplet};
use faer::{Par, Side};

/// faer picks the supernodal factorization above a flops-per-nonzero ratio; half its default
/// ratio leaves the sparser field system simplicial at 20k triangles (it is slower supernodal
/// there); from about 100k triangles it is supernodal with either ratio. Below [`SMALL`]
/// unknowns faer's default ratio is kept.
const SUPERNODAL: SupernodalThreshold = SupernodalThreshold(0.5);

/// Systems smaller than this keep faer's default supernodal threshold.
const SMALL: usize = 6000;

/// Which numeric factorization a solver uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
enum Kind {
    /// As faer's flop heuristic picks (with [`SUPERNODAL`] above [`SMALL`] unknowns).
    #[default]
    Auto,
    /// Always simplicial ([`SpdSolver::for_solves`]).
    Simplicial,
}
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

    /// An empty `n x n` matrix with room for `entries` entries.
    pub fn with_capacity(n: usize, entries: usize) -> Self {
        Self {
            n,
            entries: Vec::with_capacity(entries),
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

    /// Compressed lower-triangular columns with duplicates summed (a counting sort by column,
    /// then by row within each column: linear in the number of entries, unlike a general sort).
    #[cfg(test)]
    fn build(&self) -> Result<SparseColMat<usize, f64>, LinalgError> {
        Ok(self.build_with_slots()?.0)
    }

    /// `SymmetricBuilder::build` (tests), and the slot of each entry in the compressed values, so the
    /// same sequence of entries with other values can be assembled without sorting. Duplicates
    /// are summed in entry order either way (the same rounding).
    fn build_with_slots(&self) -> Result<(SparseColMat<usize, f64>, Vec<u32>), LinalgError> {
        let n = self.n;
        if let Some(t) = self
            .entries
            .iter()
            .find(|t| t.row >= n || t.col >= n || t.row < t.col)
        {
            return Err(LinalgError::Build(format!(
                "entry ({}, {}) outside the lower triangle of a {n} x {n} matrix",
                t.row, t.col
            )));
        }
        let mut start = vec![0usize; n + 1];
        for t in &self.entries {
            start[t.col + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        // Entries bucketed by column, in entry order.
        let mut next = start.clone();
        let mut by_col = vec![0u32; self.entries.len()];
        for (k, t) in self.entries.iter().enumerate() {
            by_col[next[t.col]] = k as u32;
            next[t.col] += 1;
        }
        let mut slots = vec![0u32; self.entries.len()];
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(self.entries.len());
        let mut values = Vec::with_capacity(self.entries.len());
        col_ptr.push(0);
        for c in 0..n {
            let col = &mut by_col[start[c]..start[c + 1]];
            // Stable: equal rows keep entry order.
            col.sort_by_key(|&k| self.entries[k as usize].row);
            for &k in col.iter() {
                let t = &self.entries[k as usize];
                if row_idx.len() > col_ptr[c] && row_idx.last() == Some(&t.row) {
                    if let Some(last) = values.last_mut() {
                        *last += t.val;
                    }
                } else {
                    row_idx.push(t.row);
                    values.push(t.val);
                }
                slots[k as usize] = (values.len() - 1) as u32;
            }
            col_ptr.push(row_idx.len());
        }
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        Ok((SparseColMat::new(symbolic, values), slots))
    }
}

/// A compressed matrix's pattern with the slot of each builder entry: a builder with the same
/// sequence of (row, column) entries is assembled into it without sorting.
#[derive(Debug)]
struct Assembly {
    n: usize,
    positions: Vec<(u32, u32)>,
    slots: Vec<u32>,
    symbolic: SymbolicSparseColMat<usize>,
}

impl Assembly {
    /// The builder's matrix: by the stored slots when its entries sit where the stored ones did,
    /// else built anew (and stored).
    fn assemble(
        cached: &mut Option<Assembly>,
        a: &SymmetricBuilder,
    ) -> Result<SparseColMat<usize, f64>, LinalgError> {
        if let Some(asm) = cached.as_ref() {
            let same = asm.n == a.n
                && asm.positions.len() == a.entries.len()
                && asm
                    .positions
                    .iter()
                    .zip(&a.entries)
                    .all(|(&(r, c), t)| r as usize == t.row && c as usize == t.col);
            if same {
                let mut values = vec![0.0f64; asm.symbolic.row_idx().len()];
                let mut seen = vec![false; values.len()];
                for (t, &s) in a.entries.iter().zip(&asm.slots) {
                    let s = s as usize;
                    if seen[s] {
                        values[s] += t.val;
                    } else {
                        values[s] = t.val;
                        seen[s] = true;
                    }
                }
                return Ok(SparseColMat::new(asm.symbolic.clone(), values));
            }
        }
        let (m, slots) = a.build_with_slots()?;
        *cached = Some(Assembly {
            n: a.n,
            positions: a
                .entries
                .iter()
                .map(|t| (t.row as u32, t.col as u32))
                .collect(),
            slots,
            symbolic: m
                .symbolic()
                .to_owned()
                .map_err(|e| LinalgError::Build(format!("{e:?}")))?,
        });
        Ok(m)
    }
}

/// A factored SPD matrix, solving `A x = b`.
#[derive(Debug)]
pub struct Factor {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
    n: usize,
    /// A simplicial factor's elimination tree (see [`Factor::lower`]), built when first asked.
    parent: OnceLock<Vec<u32>>,
}

impl Factor {
    /// Position of each unknown in the elimination order (the fill-reducing permutation's
    /// inverse), for carrying the order over to a related system.
    pub fn elimination_positions(&self) -> Vec<u32> {
        elimination_positions(&self.symbolic, self.n)
    }

    /// The number of entries of the factor (its fill).
    pub fn fill(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Solves in place for the columns of `x` (`mem` from [`Factor::scratch`] for at least as
    /// many columns).
    fn solve_in_place(&self, x: faer::MatMut<'_, f64>, mem: &mut MemBuffer) {
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            faer::Conj::No,
            x,
            Par::Seq,
            MemStack::new(mem),
        );
    }

    /// Scratch for solving `cols` columns at once.
    fn scratch(&self, cols: usize) -> MemBuffer {
        MemBuffer::new(
            self.symbolic
                .solve_in_place_scratch::<f64>(cols.max(1), Par::Seq),
        )
    }

    /// Solves for one right-hand side.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = faer::Mat::<f64>::from_fn(self.n, 1, |i, _| b[i]);
        self.solve_in_place(x.as_mut(), &mut self.scratch(1));
        (0..self.n).map(|i| x[(i, 0)]).collect()
    }

    /// The number of unknowns.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The lower triangle of a simplicial factor, for solves split into their forward and
    /// backward halves and forward solves of sparse right-hand sides; `None` for a supernodal
    /// one ([`SpdSolver::for_solves`] factors are always simplicial).
    pub(crate) fn lower(&self) -> Option<Lower<'_>> {
        let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() else {
            return None;
        };
        let l = SparseColMatRef::new(s.factor(), &self.values);
        let parent = self.parent.get_or_init(|| {
            // A column's parent in the elimination tree: its first row below the diagonal.
            (0..self.n)
                .map(|j| {
                    l.row_idx_of_col(j)
                        .filter(|&i| i > j)
                        .min()
                        .map_or(NO_PARENT, |i| i as u32)
                })
                .collect()
        });
        let (fwd, inv) = match self.symbolic.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (Some(f), Some(i))
            }
            None => (None, None),
        };
        Some(Lower {
            l,
            fwd,
            inv,
            parent,
        })
    }
}

/// A root of the elimination tree.
const NO_PARENT: u32 = u32::MAX;

/// `L` of a simplicial factor `A = P^T L L^T P` (see [`Factor::lower`]). Vectors in the
/// elimination order ("eliminated") are `P x`: entry `k` is unknown `fwd[k]`'s.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lower<'a> {
    l: SparseColMatRef<'a, usize, f64>,
    fwd: Option<&'a [usize]>,
    inv: Option<&'a [usize]>,
    parent: &'a [u32],
}

/// A sparse vector in elimination order, positions ascending.
#[derive(Debug, Clone, Default)]
pub(crate) struct SparseVec {
    pub idx: Vec<u32>,
    pub val: Vec<f64>,
}

impl SparseVec {
    /// The dot product with a dense vector.
    pub fn dot(&self, x: &[f64]) -> f64 {
        self.idx
            .iter()
            .zip(&self.val)
            .map(|(&i, v)| v * x[i as usize])
            .sum()
    }

    /// `x += a self`.
    pub fn axpy(&self, a: f64, x: &mut [f64]) {
        for (&i, v) in self.idx.iter().zip(&self.val) {
            x[i as usize] += a * v;
        }
    }
}

/// Work memory of [`Lower::forward_sparse`]: a dense vector left all zero between calls and
/// the elimination-tree marks.
#[derive(Debug, Default)]
pub(crate) struct SparseWork {
    x: Vec<f64>,
    mark: Vec<bool>,
    reach: Vec<u32>,
}

impl SparseWork {
    /// The dense values of the last [`Lower::forward_sparse`] (zero off its result), until
    /// [`SparseWork::clear`].
    pub fn dense(&self) -> &[f64] {
        &self.x
    }

    /// Zeroes what the last forward solve left.
    pub fn clear(&mut self) {
        for &j in &self.reach {
            self.x[j as usize] = 0.0;
            self.mark[j as usize] = false;
        }
        self.reach.clear();
    }
}

impl Lower<'_> {
    /// The number of unknowns.
    pub fn dim(&self) -> usize {
        self.parent.len()
    }

    /// Unknown `i`'s position in the elimination order.
    fn position(&self, i: usize) -> usize {
        self.inv.map_or(i, |inv| inv[i])
    }

    /// `P b` for each column of `b`, as the columns of a matrix.
    pub fn eliminated(&self, b: &[Vec<f64>]) -> faer::Mat<f64> {
        let n = self.dim();
        match self.fwd {
            Some(fwd) => faer::Mat::from_fn(n, b.len(), |k, c| b[c][fwd[k]]),
            None => faer::Mat::from_fn(n, b.len(), |k, c| b[c][k]),
        }
    }

    /// Column `c` of `x` back in the unknowns' order (`P^T x`).
    pub fn unknowns(&self, x: faer::MatRef<'_, f64>, c: usize) -> Vec<f64> {
        (0..self.dim()).map(|i| x[(self.position(i), c)]).collect()
    }

    /// `x <- L^-1 x` for each column (eliminated order).
    pub fn forward(&self, x: faer::MatMut<'_, f64>) {
        triangular_solve::solve_lower_triangular_in_place(self.l, faer::Conj::No, x, Par::Seq);
    }

    /// `x <- L^-T x` for each column (eliminated order).
    pub fn backward(&self, x: faer::MatMut<'_, f64>) {
        triangular_solve::solve_lower_triangular_transpose_in_place(
            self.l,
            faer::Conj::No,
            x,
            Par::Seq,
        );
    }

    /// `L^-1 P c` for a sparse `c` (`(unknown, value)`; out of range ones are ignored),
    /// computed on the elimination-tree ancestors of its entries only (the result's pattern),
    /// with the dense forward solve's arithmetic (the same values to the bit). Also returns
    /// the multiply-adds it took. `work` keeps the dense result until cleared.
    pub fn forward_sparse(&self, c: &[(u32, f64)], work: &mut SparseWork) -> (SparseVec, usize) {
        let n = self.dim();
        if work.x.len() != n {
            *work = SparseWork {
                x: vec![0.0; n],
                mark: vec![false; n],
                reach: Vec::new(),
            };
        }
        work.clear();
        for &(i, v) in c {
            if i as usize >= n {
                continue;
            }
            let mut j = self.position(i as usize);
            work.x[j] += v;
            while !work.mark[j] {
                work.mark[j] = true;
                work.reach.push(j as u32);
                match self.parent[j] {
                    NO_PARENT => break,
                    p => j = p as usize,
                }
            }
        }
        work.reach.sort_unstable();
        let mut flops = 0;
        for &j in &work.reach {
            let j = j as usize;
            let mut col = self.l.row_idx_of_col(j).zip(self.l.val_of_col(j));
            let Some((_, d)) = col.next() else {
                continue;
            };
            let xj = work.x[j] * d.recip();
            work.x[j] = xj;
            for (i, l) in col {
                work.x[i] -= l * xj;
                flops += 1;
            }
        }
        let val = work.reach.iter().map(|&j| work.x[j as usize]).collect();
        (
            SparseVec {
                idx: work.reach.clone(),
                val,
            },
            flops,
        )
    }
}

/// Column pointers and row indices of a pattern, with its symbolic factorization, whether its
/// order is a function of the matrix and the region alone (AMD, or the region's order: not an
/// order carried from earlier solves), and the scratch its numeric factorization needs (a pure
/// function of the symbolic factorization, but a walk over its supernodes: 2.4% of a 7k
/// design's re-solve).
type CachedSymbolic = (
    Vec<usize>,
    Vec<usize>,
    Arc<SymbolicCholesky<usize>>,
    bool,
    StackReq,
);

/// Scratch memory kept between numeric factorizations, grown as needed.
#[derive(Default)]
struct Scratch {
    buffer: Option<(MemBuffer, StackReq)>,
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let bytes = self.buffer.as_ref().map_or(0, |(_, r)| r.size_bytes());
        write!(f, "Scratch({bytes} bytes)")
    }
}

impl Scratch {
    /// At least `req`'s memory (the kept buffer when it is large and aligned enough).
    fn get(&mut self, req: StackReq) -> &mut MemBuffer {
        let fits = |have: &StackReq| {
            have.size_bytes() >= req.size_bytes() && have.align_bytes() >= req.align_bytes()
        };
        let want = match self.buffer.take() {
            Some((mem, have)) if fits(&have) => return &mut self.buffer.insert((mem, have)).0,
            Some((_, have)) => have.or(req),
            None => req,
        };
        &mut self.buffer.insert((MemBuffer::new(want), want)).0
    }
}

/// How many recent patterns' symbolic factorizations a solver keeps (an undo, a redo or a
/// stroke drawn back finds its pattern there).
const SYMBOLIC_KEPT: usize = 4;

/// Factors SPD matrices, reusing the symbolic factorization of a recent pattern.
#[derive(Debug, Default)]
pub struct SpdSolver {
    /// The symbolic factorizations of the last [`SYMBOLIC_KEPT`] patterns, the latest first.
    cached: std::collections::VecDeque<CachedSymbolic>,
    assembly: Option<Assembly>,
    /// Elimination position of each anchor in the last new pattern ([`SpdSolver::factor_anchored`]).
    anchor_pos: Vec<u32>,
    /// Size of the factor of the last AMD ordering: a carried order that fills more than
    /// [`CARRIED_FILL`] times as much is dropped for a new AMD ordering.
    amd_fill: Option<usize>,
    /// How many numeric factorizations reused a cached symbolic one (for tests and benchmarks).
    pub symbolic_reuses: usize,
    /// How many new patterns were ordered by AMD (the rest by a carried order).
    pub amd_orderings: usize,
    /// Whether a new pattern may be ordered by the carried order ([`SpdSolver::set_carry`]).
    carry: bool,
    /// Simplicial, supernodal or either.
    kind: Kind,
    /// The region's own elimination order ([`SpdSolver::set_region_order`]).
    region_order: Option<Arc<RegionOrder>>,
    /// The numeric factorization's scratch, kept.
    scratch: Scratch,
}

/// How much more fill than AMD's last a carried order may have.
const CARRIED_FILL: f64 = 1.25;

/// How much more fill per unknown than the region's own factor a system ordered by the
/// region's order may have (else AMD orders it).
const REGION_FILL: f64 = 1.5;

/// The elimination order of a region's own system, which orders the systems of the meshes
/// that strokes inserted into it ([`SpdSolver::set_region_order`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionOrder {
    /// Elimination position per anchor (region vertex or face; `u32::MAX`: none).
    pub positions: Vec<u32>,
    /// Entries of the region's factor per unknown.
    pub fill_per_unknown: f64,
}

impl RegionOrder {
    /// The order of `factor`, whose unknowns stand for `anchors` (one per unknown; the
    /// identity when empty) among `count` anchors.
    pub fn of(factor: &Factor, anchors: &[u32], count: usize) -> Self {
        let mut positions = vec![u32::MAX; count];
        for (i, p) in factor.elimination_positions().into_iter().enumerate() {
            let a = anchors.get(i).copied().unwrap_or(i as u32) as usize;
            if let Some(slot) = positions.get_mut(a) {
                *slot = p;
            }
        }
        Self {
            positions,
            fill_per_unknown: factor.fill() as f64 / factor.n.max(1) as f64,
        }
    }
}

impl SpdSolver {
    /// A solver for factorizations that are solved with many times: always simplicial, whose
    /// triangular solves are faster on our meshes (20k-triangle region: 0.5 ms instead of
    /// 0.73 for the cotan Laplacian, 0.7 instead of 1.3 for the field's) though its
    /// factorization is slower.
    pub fn for_solves() -> Self {
        Self {
            kind: Kind::Simplicial,
            ..Self::default()
        }
    }

    /// The solver for the u and v systems (cotan Laplacians with merged strokes): the
    /// factorization faer's flop heuristic picks, natively as in wasm32. (Natively, always
    /// supernodal was about 9% faster below 6k unknowns, but a different factorization rounds
    /// differently: the CLI's replay of a page's design then missed the page's export by up to
    /// 1e-10 of the model's size on a design of three patches.)
    pub fn for_parameterization() -> Self {
        Self::default()
    }

    /// Factors the lower triangle of the builder's matrix (sequential, AMD ordering; simplicial
    /// or supernodal as faer's flop heuristic picks).
    pub fn factor(&mut self, a: &SymmetricBuilder) -> Result<Factor, LinalgError> {
        self.factor_anchored(a, &[])
    }

    /// Lets new patterns be ordered by the carried order (see [`SpdSolver::factor_anchored`]),
    /// or not (the default: every factorization is then ordered by AMD, a function of the matrix
    /// alone, so the result does not depend on what was solved before, to the last bit).
    pub fn set_carry(&mut self, on: bool) {
        self.carry = on;
    }

    /// Orders new patterns, while carrying is off, by the region's own order: each anchored
    /// unknown at its anchor's position, an unanchored one just after its latest anchored
    /// neighbour; AMD when that fills more than [`REGION_FILL`] times the region's factor per
    /// unknown. That order is a function of the matrix and the region only, so results still
    /// replay to the bit, and it saves the AMD ordering (a quarter of a committed solve).
    pub fn set_region_order(&mut self, order: Option<Arc<RegionOrder>>) {
        let same = match (&self.region_order, &order) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        };
        if !same {
            // What was ordered by AMD for lack of the order is not what would be ordered now.
            self.cached.clear();
            self.region_order = order;
        }
    }

    /// As [`SpdSolver::factor`], for a sequence of related systems whose unknowns carry
    /// `anchors` (one per unknown, `u32::MAX` for none: e.g. the region vertex or face an
    /// unknown stands for). With [`SpdSolver::set_carry`] on, a new pattern is eliminated in the
    /// order the previous one gave the same anchors (an unanchored unknown just after its latest
    /// anchored neighbour) instead of a new AMD ordering, which costs as much as the numeric
    /// factorization on our meshes; when that order fills much more than AMD did last, AMD
    /// orders it again. A carried order changes the result only by rounding, but it depends on
    /// the solver's history: for live previews, not for results that must replay bit for bit.
    pub fn factor_anchored(
        &mut self,
        a: &SymmetricBuilder,
        anchors: &[u32],
    ) -> Result<Factor, LinalgError> {
        if !anchors.is_empty() && anchors.len() != a.n {
            return Err(LinalgError::Build(format!(
                "{} anchors for {} unknowns",
                anchors.len(),
                a.n
            )));
        }
        let m = Assembly::assemble(&mut self.assembly, a)?;
        let sym = m.symbolic();
        let (cp, ri) = (sym.col_ptr(), sym.row_idx());
        let hit = self.cached.iter().position(|(c, r, _, own, _)| {
            c.as_slice() == cp && r.as_slice() == ri && (*own || self.carry)
        });
        let (symbolic, req) = match hit.and_then(|i| self.cached.remove(i)) {
            Some(entry) => {
                self.symbolic_reuses += 1;
                let s = (entry.2.clone(), entry.4);
                self.cached.push_front(entry);
                s
            }
            None => {
                let mut chosen = None;
                let can_carry = self.carry && !self.anchor_pos.is_empty() && !anchors.is_empty();
                if let (true, Some(fill)) = (can_carry, self.amd_fill) {
                    let key = carried_key(&self.anchor_pos, a.n, cp, ri, anchors);
                    let s = symbolic_cholesky(sym, Some(&key), self.kind)?;
                    if s.len_val() as f64 <= CARRIED_FILL * fill as f64 {
                        chosen = Some(s);
                    }
                }
                let mut own = !self.carry;
                if let (false, false, Some(order)) =
                    (self.carry, anchors.is_empty(), self.region_order.as_ref())
                {
                    let key = carried_key(&order.positions, a.n, cp, ri, anchors);
                    let s = symbolic_cholesky(sym, Some(&key), self.kind)?;
                    if s.len_val() as f64 <= REGION_FILL * order.fill_per_unknown * a.n as f64 {
                        chosen = Some(s);
                    }
                }
                let amd = chosen.is_none();
                // Without the region's order, AMD is what a committed solve would order too.
                own |= amd && self.region_order.is_none();
                let s = match chosen {
                    Some(s) => s,
                    None => {
                        let s = symbolic_cholesky(sym, None, self.kind)?;
                        self.amd_fill = Some(s.len_val());
                        self.amd_orderings += 1;
                        s
                    }
                };
                if !anchors.is_empty() {
                    self.record_anchors(&s, anchors);
                }
                let req = s.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
                let s = Arc::new(s);
                self.cached
                    .push_front((cp.to_vec(), ri.to_vec(), s.clone(), own, req));
                self.cached.truncate(SYMBOLIC_KEPT);
                (s, req)
            }
        };
        let mut values = vec![0.0; symbolic.len_val()];
        let mem = self.scratch.get(req);
        symbolic
            .factorize_numeric_llt(
                &mut values,
                m.as_ref(),
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(mem),
                Default::default(),
            )
            .map_err(|e| LinalgError::NotPositiveDefinite(format!("{e:?}")))?;
        Ok(Factor {
            symbolic,
            values,
            n: a.n,
            parent: OnceLock::new(),
        })
    }

    fn record_anchors(&mut self, s: &SymbolicCholesky<usize>, anchors: &[u32]) {
        let size = anchors
            .iter()
            .filter(|&&a| a != u32::MAX)
            .map(|&a| a as usize + 1)
            .max()
            .unwrap_or(0);
        self.anchor_pos.clear();
        self.anchor_pos.resize(size, u32::MAX);
        for (&a, &p) in anchors.iter().zip(&elimination_positions(s, anchors.len())) {
            if let Some(slot) = self.anchor_pos.get_mut(a as usize) {
                *slot = if *slot == u32::MAX { p } else { (*slot).max(p) };
            }
        }
    }
}

/// Elimination keys from anchor positions (`positions` per anchor, `u32::MAX` for none): an
/// anchored unknown at its anchor's position, another just after its latest anchored neighbour.
fn carried_key(
    positions: &[u32],
    n: usize,
    cp: &[usize],
    ri: &[usize],
    anchors: &[u32],
) -> Vec<u64> {
    let known = |i: usize| {
        positions
            .get(anchors[i] as usize)
            .copied()
            .filter(|&p| p != u32::MAX)
    };
    let mut key: Vec<u64> = (0..n)
        .map(|i| known(i).map_or(u64::MAX, |p| 2 * u64::from(p)))
        .collect();
    let mut after = vec![None::<u64>; n];
    for c in 0..n {
        for &r in &ri[cp[c]..cp[c + 1]] {
            if r == c {
                continue;
            }
            for (x, y) in [(r, c), (c, r)] {
                if known(x).is_none() {
                    if let Some(p) = known(y) {
                        let k = 2 * u64::from(p) + 1;
                        after[x] = Some(after[x].map_or(k, |a| a.max(k)));
                    }
                }
            }
        }
    }
    for (k, a) in key.iter_mut().zip(after) {
        if let Some(a) = a {
            *k = a;
        }
    }
    key
}

/// Position of each of the `n` unknowns in a symbolic factorization's elimination order.
fn elimination_positions(s: &SymbolicCholesky<usize>, n: usize) -> Vec<u32> {
    match s.perm() {
        Some(p) => p.arrays().1.iter().map(|&i| i as u32).collect(),
        None => (0..n as u32).collect(),
    }
}

/// The symbolic factorization of a lower-triangular pattern: AMD, or the order of `key`
/// (smallest first, ties by index).
fn symbolic_cholesky(
    sym: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
    key: Option<&[u64]>,
    kind: Kind,
) -> Result<SymbolicCholesky<usize>, LinalgError> {
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: match kind {
            Kind::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
            Kind::Auto if sym.nrows() < SMALL => SupernodalThreshold::default(),
            Kind::Auto => SUPERNODAL,
        },
        ..Default::default()
    };
    match key {
        Some(key) => {
            let n = key.len();
            let mut fwd: Vec<usize> = (0..n).collect();
            fwd.sort_unstable_by_key(|&i| (key[i], i));
            let mut inv = vec![0usize; n];
            for (k, &i) in fwd.iter().enumerate() {
                inv[i] = k;
            }
            let perm = faer::perm::PermRef::new_checked(&fwd, &inv, n);
            factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Custom(perm), params)
        }
        None => factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params),
    }
    .map_err(|e| LinalgError::Build(format!("{e:?}")))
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
        let b: Vec<f64> = (0..n).map(|i| libm::sin(i as f64)).collect();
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

    /// A 2D grid Laplacian with one anchored corner, and a right-hand side.
    fn grid_system(k: usize) -> (SymmetricBuilder, Vec<f64>) {
        let n = k * k;
        let mut a = SymmetricBuilder::new(n);
        for r in 0..k {
            for c in 0..k {
                let i = r * k + c;
                if c + 1 < k {
                    a.add_edge(i, i + 1, 1.0 + 0.1 * r as f64);
                }
                if r + 1 < k {
                    a.add_edge(i, i + k, 1.0 + 0.05 * c as f64);
                }
            }
        }
        a.add_sym(0, 0, 1.0);
        (a, (0..n).map(|i| ((i * 7) % 11) as f64 - 5.0).collect())
    }

    #[test]
    fn a_grid_laplacian_with_many_duplicate_entries_is_solved() {
        let (a, b) = grid_system(20);
        let x = SpdSolver::default().factor(&a).expect("spd").solve(&b);
        // A x from the triplets themselves (each stands for itself and its mirror).
        let mut ax = vec![0.0; a.dim()];
        for t in &a.entries {
            ax[t.row] += t.val * x[t.col];
            if t.row != t.col {
                ax[t.col] += t.val * x[t.row];
            }
        }
        let worst = ax
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn duplicates_are_summed_zeros_kept_and_bad_entries_refused() {
        let mut a = SymmetricBuilder::new(3);
        a.add_sym(1, 0, 0.5);
        a.add_sym(0, 1, 0.5);
        a.add_sym(2, 0, 0.0);
        for i in 0..3 {
            a.add_sym(i, i, 2.0);
        }
        let m = a.build().expect("valid");
        let (cp, ri) = (m.symbolic().col_ptr(), m.symbolic().row_idx());
        assert_eq!(cp, &[0, 3, 4, 5]);
        assert_eq!(ri, &[0, 1, 2, 1, 2]);
        assert_eq!(m.val(), &[2.0, 1.0, 0.0, 2.0, 2.0]);
        let mut bad = SymmetricBuilder::new(2);
        bad.add_sym(5, 0, 1.0);
        assert!(matches!(bad.build(), Err(LinalgError::Build(_))));
    }

    #[test]
    fn a_changed_pattern_is_ordered_as_the_previous_one_and_solved_exactly() {
        let mut s = SpdSolver::default();
        s.set_carry(true);
        let (a, _) = grid_system(16);
        let anchors: Vec<u32> = (0..a.dim() as u32).collect();
        s.factor_anchored(&a, &anchors).expect("spd");
        assert_eq!(s.amd_orderings, 1);
        // The same grid with one unknown more, tied to two neighbours (a new pattern): ordered by
        // the carried order, and solved as exactly as with AMD.
        let (mut b, mut rhs) = grid_system(16);
        let extra = b.dim();
        let mut grown = SymmetricBuilder::new(extra + 1);
        grown.entries = std::mem::take(&mut b.entries);
        grown.add_edge(extra, 5, 1.0);
        grown.add_edge(extra, 21, 0.5);
        rhs.push(1.0);
        let mut anchors2 = anchors.clone();
        anchors2.push(u32::MAX);
        let carried = s.factor_anchored(&grown, &anchors2).expect("spd");
        assert_eq!((s.amd_orderings, s.symbolic_reuses), (1, 0));
        let amd = SpdSolver::default().factor(&grown).expect("spd");
        let (x, y) = (carried.solve(&rhs), amd.solve(&rhs));
        let worst = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
        // The new unknown goes just after the later of its anchored neighbours.
        let pos = carried.elimination_positions();
        assert_eq!(pos[extra], pos[5].max(pos[21]) + 1);
        assert!(matches!(
            s.factor_anchored(&grown, &anchors),
            Err(LinalgError::Build(_))
        ));
        // Without carrying, the carried symbolic factorization is not reused: AMD orders the
        // pattern, and the factor is AMD's to the last bit.
        s.set_carry(false);
        let again = s.factor_anchored(&grown, &anchors2).expect("spd");
        assert_eq!(s.amd_orderings, 2);
        assert_eq!(again.elimination_positions(), amd.elimination_positions());
        assert_eq!(again.solve(&rhs), y);
    }

    #[test]
    fn recent_patterns_keep_their_symbolic_factorization() {
        let mut s = SpdSolver::default();
        let systems: Vec<(SymmetricBuilder, Vec<f64>)> = (4..10).map(grid_system).collect();
        let fresh: Vec<Vec<f64>> = systems
            .iter()
            .map(|(a, b)| SpdSolver::default().factor(a).expect("spd").solve(b))
            .collect();
        // Three patterns, then the first again (an undo): its symbolic factorization is reused,
        // and the solution is a fresh factorization's to the last bit.
        for (a, b) in &systems[..3] {
            s.factor(a).expect("spd").solve(b);
        }
        assert_eq!((s.amd_orderings, s.symbolic_reuses), (3, 0));
        assert_eq!(
            s.factor(&systems[0].0).expect("spd").solve(&systems[0].1),
            fresh[0]
        );
        assert_eq!((s.amd_orderings, s.symbolic_reuses), (3, 1));
        // Once SYMBOLIC_KEPT newer patterns came, the oldest is ordered anew.
        for (a, _) in &systems[2..] {
            s.factor(a).expect("spd");
        }
        let before = s.amd_orderings;
        assert_eq!(
            s.factor(&systems[1].0).expect("spd").solve(&systems[1].1),
            fresh[1]
        );
        assert_eq!(s.amd_orderings, before + 1);
    }

    #[test]
    fn the_same_entries_with_other_values_are_assembled_by_the_stored_slots() {
        let (a, _) = grid_system(9);
        let mut cached = None;
        let first = Assembly::assemble(&mut cached, &a).expect("valid");
        assert_eq!(first.val(), a.build().expect("valid").val());
        let mut b = a.clone();
        for (k, t) in b.entries.iter_mut().enumerate() {
            t.val *= 1.0 + (k % 7) as f64 * 0.25;
        }
        let by_slots = Assembly::assemble(&mut cached, &b).expect("valid");
        let fresh = b.build().expect("valid");
        assert_eq!(by_slots.symbolic().col_ptr(), fresh.symbolic().col_ptr());
        assert_eq!(by_slots.symbolic().row_idx(), fresh.symbolic().row_idx());
        assert_eq!(by_slots.val(), fresh.val());
        // Another pattern is built anew.
        let mut c = b.clone();
        c.add_sym(80, 0, 0.5);
        let other = Assembly::assemble(&mut cached, &c).expect("valid");
        assert_eq!(other.val().len(), fresh.val().len() + 1);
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

    #[test]
    fn split_and_sparse_solves_match_the_full_solve() {
        let (a, b) = grid_system(30);
        let f = SpdSolver::for_solves().factor(&a).expect("spd");
        let l = f.lower().expect("simplicial");
        let n = f.dim();
        // Forward then backward halves, in the elimination order and back.
        let mut w = l.eliminated(std::slice::from_ref(&b));
        l.forward(w.as_mut());
        let forward: Vec<f64> = (0..n).map(|k| w[(k, 0)]).collect();
        l.backward(w.as_mut());
        assert_eq!(l.unknowns(w.as_ref(), 0), f.solve(&b));
        // A sparse right-hand side: the dense forward solve's values to the bit, zero off
        // the returned positions, which ascend.
        let c = [(17u32, 1.0), (400, -2.5), (899, 0.25), (5000, 9.0)];
        let mut dense = vec![0.0; n];
        for &(i, v) in &c[..3] {
            dense[i as usize] += v;
        }
        let mut w = l.eliminated(&[dense]);
        l.forward(w.as_mut());
        let mut work = SparseWork::default();
        let (y, flops) = l.forward_sparse(&c, &mut work);
        assert!(flops > 0 && y.idx.len() < n / 2, "{} of {n}", y.idx.len());
        assert!(y.idx.windows(2).all(|p| p[0] < p[1]));
        let mut got = vec![0.0; n];
        for (&i, &v) in y.idx.iter().zip(&y.val) {
            got[i as usize] = v;
        }
        for k in 0..n {
            assert_eq!(got[k].to_bits(), w[(k, 0)].to_bits(), "position {k}");
            assert_eq!(work.dense()[k].to_bits(), w[(k, 0)].to_bits());
        }
        work.clear();
        assert!(work.dense().iter().all(|&x| x == 0.0));
        // Dots and updates against a dense vector.
        let d = y.dot(&forward);
        let want: f64 = (0..n).map(|k| got[k] * forward[k]).sum();
        assert!((d - want).abs() <= 1e-12 * want.abs().max(1.0));
        let mut x = forward.clone();
        y.axpy(2.0, &mut x);
        for k in 0..n {
            assert_eq!(x[k], forward[k] + 2.0 * got[k]);
        }
    }
}
