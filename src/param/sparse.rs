//! The flattening's sparse factorisations: Cholesky for LSCM's normal equations and the
//! refinement's Laplacian preconditioner, LU for the mean-value map. Simplicial up to
//! [`PORTABLE_UNKNOWNS`], so that outputs do not depend on the CPU, unless `[param]
//! portable_solves` is off.
//!
//! faer picks a supernodal factorisation for factors dense enough to pay for it (from charts
//! of about 10k faces), and computes its dense blocks with matrix kernels it chooses at run
//! time by the CPU's instruction set: AVX-512, AVX2 with FMA, or scalar code. They sum in
//! different orders (the kernels' tiles, and which of them split the sum over two
//! accumulators, follow the register width), so the same mesh could get UVs that differ in
//! their last bits, and then atlases that differ, from one build machine to the next. The
//! simplicial factorisation and its triangular solves are plain scalar loops over the factor's
//! entries: the same operations in the same order on every CPU.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::lu::{LuSymbolicParams, NumericLu, factorize_symbolic_lu};
use faer::{Conj, MatMut, Par, Side};

/// Systems of up to this many unknowns are factorised simplicially (see the module docs):
/// LSCM on charts of up to 25k vertices (about 50k faces), Laplacians of up to 50k. Measured
/// against faer's own choice, LSCM alone on one curved patch: 10k faces 28 against 14 ms,
/// 20k faces 75 against 32 ms, 39k faces 192 against 67 ms; stanford-bunny's whole unwrap
/// (charts of up to 11k faces) within run-to-run noise, 1.9 % more instructions. Above it
/// the gap grows (320k faces: 6.7 against 1.0 s), and faer chooses: such charts' UVs are the
/// same run to run on one machine, not across CPU generations.
pub const PORTABLE_UNKNOWNS: usize = 50_000;

/// faer's choice between its simplicial and supernodal factorisations for `n` unknowns,
/// `portable` or not.
fn threshold(n: usize, portable: bool) -> SupernodalThreshold {
    if portable && n <= PORTABLE_UNKNOWNS {
        SupernodalThreshold::FORCE_SIMPLICIAL
    } else {
        SupernodalThreshold::AUTO
    }
}

/// Solves A·X = `rhs` in place for the square matrix `a` by sparse LU with partial pivoting
/// (`portable`: simplicial up to [`PORTABLE_UNKNOWNS`]);
/// `None` when `a` is singular (faer leaves a vanished pivot to make the solution infinite or
/// NaN) or the factors do not fit in memory.
pub(super) fn lu_solve(
    a: SparseColMatRef<'_, usize, f64>,
    mut rhs: MatMut<'_, f64>,
    portable: bool,
) -> Option<()> {
    let symbolic = factorize_symbolic_lu(
        a.symbolic(),
        LuSymbolicParams {
            supernodal_flop_ratio_threshold: threshold(a.nrows(), portable),
            ..Default::default()
        },
    )
    .ok()?;
    let mut numeric = NumericLu::new();
    let scratch = symbolic
        .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default())
        .or(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq));
    let mut buffer = MemBuffer::try_new(scratch).ok()?;
    let stack = MemStack::new(&mut buffer);
    let lu = symbolic
        .factorize_numeric_lu(&mut numeric, a, Par::Seq, stack, Default::default())
        .ok()?;
    lu.solve_in_place_with_conj(Conj::No, rhs.as_mut(), Par::Seq, stack);
    let finite = (0..rhs.ncols()).all(|c| (0..rhs.nrows()).all(|r| rhs[(r, c)].is_finite()));
    finite.then_some(())
}

/// A factorised symmetric positive definite matrix, L·Lᵀ with a fill-reducing (AMD) ordering.
pub(super) struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl Cholesky {
    /// Factorises the matrix whose lower triangle is `lower` (`portable`: simplicially up to
    /// [`PORTABLE_UNKNOWNS`]); `None` when it is not positive definite (a pivot that is not
    /// positive) or the factor does not fit in memory.
    pub fn new(lower: SparseColMatRef<'_, usize, f64>, portable: bool) -> Option<Cholesky> {
        let symbolic = factorize_symbolic_cholesky(
            lower.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: threshold(lower.nrows(), portable),
                ..Default::default()
            },
        )
        .ok()?;
        let mut values = Vec::new();
        values.try_reserve_exact(symbolic.len_val()).ok()?;
        values.resize(symbolic.len_val(), 0.0);
        let scratch = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        symbolic
            .factorize_numeric_llt(
                &mut values,
                lower,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut MemBuffer::try_new(scratch).ok()?),
                Default::default(),
            )
            .ok()?;
        Some(Cholesky { symbolic, values })
    }

    /// Overwrites each column of `rhs` with the solution x of A·x = that column.
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        let scratch = self
            .symbolic
            .solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq);
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut MemBuffer::new(scratch)),
        );
    }

    /// Whether the factorisation is the simplicial one.
    #[cfg(test)]
    pub fn is_simplicial(&self) -> bool {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Simplicial(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::prelude::*;
    use faer::sparse::{SparseColMat, SymbolicSparseColMat};

    /// The lower triangle of the graph Laplacian of a k×k grid of vertices triangulated as
    /// [`crate::mesh::primitives::patch`] does, plus the identity, column by column: the shape
    /// of the flattening's systems.
    fn grid(k: usize) -> SparseColMat<usize, f64> {
        let id = |i: usize, j: usize| j * k + i;
        let (mut col_ptr, mut row_idx, mut val) = (vec![0], Vec::new(), Vec::new());
        for j in 0..k {
            for i in 0..k {
                let (right, up) = (i + 1 < k, j + 1 < k);
                let degree = [i > 0, right, j > 0, up, right && up, i > 0 && j > 0]
                    .iter()
                    .filter(|&&b| b)
                    .count();
                row_idx.push(id(i, j));
                val.push(degree as f64 + 1.0);
                let lower = [
                    (right, i + 1, j),
                    (up, i, j + 1),
                    (right && up, i + 1, j + 1),
                ];
                // Rows ascending: (i + 1, j), then (i, j + 1), then (i + 1, j + 1).
                for (_, ni, nj) in lower.into_iter().filter(|e| e.0) {
                    row_idx.push(id(ni, nj));
                    val.push(-1.0);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let n = k * k;
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        SparseColMat::new(symbolic, val)
    }

    #[test]
    fn systems_faer_would_factor_supernodally_are_factored_simplicially_and_solved() {
        let a = grid(140);
        let n = a.nrows();
        assert!(n <= PORTABLE_UNKNOWNS);
        // faer's own choice for this system is the CPU-dependent one, so the forced choice
        // is what keeps it portable.
        let auto = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .unwrap();
        assert!(matches!(
            auto.raw(),
            faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Supernodal(_)
        ));
        let llt = Cholesky::new(a.as_ref(), true).unwrap();
        assert!(llt.is_simplicial());
        // Not portable: faer's choice.
        assert!(!Cholesky::new(a.as_ref(), false).unwrap().is_simplicial());
        // A x = b for a known x, through the whole matrix (both triangles).
        let x: Vec<f64> = (0..n)
            .map(|i| ((i * 37) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let mut b = vec![0.0; n];
        for j in 0..n {
            let col = a.as_ref();
            for (i, v) in col.row_idx_of_col(j).zip(col.val_of_col(j)) {
                b[i] += v * x[j];
                if i != j {
                    b[j] += v * x[i];
                }
            }
        }
        let mut rhs = Col::<f64>::from_fn(n, |i| b[i]);
        llt.solve_in_place(rhs.as_mat_mut());
        let err = (0..n).map(|i| (rhs[i] - x[i]).abs()).fold(0.0, f64::max);
        assert!(err < 1e-10, "largest error {err}");
    }

    #[test]
    fn lu_solves_an_unsymmetric_system_and_refuses_a_singular_one() {
        // The grid's Laplacian with each column's off-diagonal entries mirrored into the upper
        // triangle at half weight: unsymmetric, diagonally dominant.
        let low = grid(30);
        let n = low.nrows();
        let mut trip = Vec::new();
        for j in 0..n {
            for (i, &v) in low.row_idx_of_col(j).zip(low.val_of_col(j)) {
                trip.push(faer::sparse::Triplet::new(i, j, v));
                if i != j {
                    trip.push(faer::sparse::Triplet::new(j, i, 0.5 * v));
                }
            }
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip).unwrap();
        let x: Vec<f64> = (0..n).map(|i| ((i * 13) % 29) as f64 / 7.0 - 2.0).collect();
        let mut b = Mat::<f64>::zeros(n, 2);
        for (j, &xj) in x.iter().enumerate() {
            for (i, &v) in a.row_idx_of_col(j).zip(a.val_of_col(j)) {
                b[(i, 0)] += v * xj;
                b[(i, 1)] -= v * xj;
            }
        }
        lu_solve(a.as_ref(), b.as_mut(), true).unwrap();
        let err = (0..n)
            .map(|i| (b[(i, 0)] - x[i]).abs().max((b[(i, 1)] + x[i]).abs()))
            .fold(0.0, f64::max);
        assert!(err < 1e-10, "largest error {err}");
        let symbolic =
            SymbolicSparseColMat::new_checked(2, 2, vec![0, 2, 4], None, vec![0, 1, 0, 1]);
        // [[1, 2], [2, 4]]: rank one.
        let singular = SparseColMat::<usize, f64>::new(symbolic, vec![1.0, 2.0, 2.0, 4.0]);
        let mut rhs = Mat::<f64>::zeros(2, 1);
        assert!(lu_solve(singular.as_ref(), rhs.as_mut(), true).is_none());
    }

    #[test]
    fn an_indefinite_matrix_is_refused() {
        let symbolic = SymbolicSparseColMat::new_checked(2, 2, vec![0, 2, 3], None, vec![0, 1, 1]);
        // [[1, 2], [2, 1]]: eigenvalues 3 and -1.
        let a = SparseColMat::<usize, f64>::new(symbolic, vec![1.0, 2.0, 1.0]);
        assert!(Cholesky::new(a.as_ref(), true).is_none());
    }
}
