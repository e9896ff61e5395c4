//! faer's sparse LU of the assembled standard-form two-point system; `U`'s diagonal is
//! checked here, since faer does not report singularity.

use super::standard::*;
use super::{CoupledReport, CoupledSolver, CoupledSystem};
use crate::error::{try_zeroed, value_error, CoreError, CoreResult};

/// Largest number of unknowns `(n + 1) d` handed to the sparse LU.
pub const SPARSE_LU_MAX_UNKNOWNS: usize = 4_000_000;

/// faer sparse LU (simplicial, natural column order, partial row pivoting) of the standard-form
/// system with the Dirichlet rows in place; `U`'s diagonal is checked here.
pub(super) fn sparse_lu(
    sys: &CoupledSystem,
    xa: &[f64],
    xb: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
    use faer::sparse::linalg::lu::simplicial::{
        factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch, SimplicialLu,
    };
    use faer::sparse::{SparseColMat, Triplet};

    let d = sys.dof;
    let n = sys.n_elements;
    let size = (n + 1) * d;
    if size > SPARSE_LU_MAX_UNKNOWNS {
        return Err(value_error(
            "method",
            format!(
                "the sparse LU is for moderate sizes ((n_elements + 1) * dof <= {SPARSE_LU_MAX_UNKNOWNS}, got {size}); use method='shooting'"
            ),
        ));
    }
    let rows = StandardRows::new(sys)?;
    let load = sys.assembled_load()?;
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::new();
    trip.try_reserve(3 * d * d * (n + 1))
        .map_err(|_| CoreError::Memory {
            bytes: 3 * d * d * (n + 1) * 24,
        })?;
    let mut rhs = try_zeroed(size)?;
    let scale = rows.max_norm();
    // Dirichlet rows scaled like the blocks, so that pivot sizes compare fairly.
    for i in 0..d {
        trip.push(Triplet::new(i, i, scale));
        trip.push(Triplet::new(n * d + i, n * d + i, scale));
        rhs[i] = scale * xa[i];
        rhs[n * d + i] = scale * xb[i];
    }
    for node in 1..n {
        let [a, dg, s] = rows.get(node);
        for p in 0..d {
            let r = node * d + p;
            if let Some(f) = &load {
                rhs[r] = f[r];
            }
            for q in 0..d {
                for (col_node, blk) in [(node - 1, a), (node, dg), (node + 1, s)] {
                    let v = blk[(p, q)];
                    if v != 0.0 {
                        trip.push(Triplet::new(r, col_node * d + q, v));
                    }
                }
            }
        }
    }
    let mat =
        SparseColMat::<usize, f64>::try_new_from_triplets(size, size, &trip).map_err(|_| {
            CoreError::Memory {
                bytes: trip.len() * 24,
            }
        })?;
    drop(trip);
    let ident: Vec<usize> = (0..size).collect();
    let col_perm = faer::perm::PermRef::new_checked(&ident, &ident, size);
    let mut row_perm = vec![0usize; size];
    let mut row_perm_inv = vec![0usize; size];
    let mut lu = SimplicialLu::<usize, f64>::new();
    let req = StackReq::any_of(&[
        factorize_simplicial_numeric_lu_scratch::<usize, f64>(size, size),
        faer::perm::permute_rows_in_place_scratch::<usize, f64>(size, 1),
    ]);
    let mut buf = MemBuffer::try_new(req).map_err(|_| CoreError::Memory { bytes: size * 64 })?;
    factorize_simplicial_numeric_lu(
        &mut row_perm,
        &mut row_perm_inv,
        &mut lu,
        mat.as_ref(),
        col_perm,
        MemStack::new(&mut buf),
    )
    .map_err(|e| match e {
        faer::sparse::linalg::LuError::SymbolicSingular { index } => CoreError::Singular {
            row: index / d,
            message: "the sparse LU found no pivot: the coupled two-point problem is singular on this horizon".into(),
        },
        faer::sparse::linalg::LuError::Generic(_) => CoreError::Memory { bytes: size * 64 },
    })?;
    // Pivots: faer does not report a singular matrix.
    let u = lu.u_factor_unsorted();
    let mut min_piv = f64::INFINITY;
    for j in 0..size {
        let rows = u.row_idx_of_col_raw(j);
        let vals = u.val_of_col(j);
        let diag = rows
            .iter()
            .zip(vals.iter())
            .find(|(r, _)| **r == j)
            .map_or(0.0, |(_, v)| v.abs());
        min_piv = min_piv.min(diag);
    }
    let ratio = min_piv / scale;
    if !(ratio > 16.0 * f64::EPSILON * (size as f64).sqrt()) {
        return Err(CoreError::Singular {
            row: 0,
            message: format!(
                "the sparse LU met a pivot of relative size {ratio:.3e}: the coupled two-point problem is singular (or numerically so) on this horizon"
            ),
        });
    }
    let rp = faer::perm::PermRef::new_checked(&row_perm, &row_perm_inv, size);
    let rhs_mat = faer::MatMut::from_column_major_slice_mut(&mut rhs, size, 1);
    lu.solve_in_place_with_conj(
        rp,
        col_perm,
        faer::Conj::No,
        rhs_mat,
        faer::Par::Seq,
        MemStack::new(&mut buf),
    );
    x.copy_from_slice(&rhs);
    // The Dirichlet rows hold exactly; keep the given values bit for bit.
    x[..d].copy_from_slice(xa);
    x[n * d..].copy_from_slice(xb);
    Ok(CoupledReport {
        solver: CoupledSolver::SparseLu,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: ratio,
        scaled_residual: f64::NAN,
        condition_estimate: f64::NAN,
    })
}
