//! The coupled model on its mesh: the matrices, the conditions, the element blocks and the
//! standard-form residual.

use nalgebra::DMatrix;

use crate::assembly::Mesh;
use crate::error::{value_error, CoreError, CoreResult};

/// The model matrices (row-major, `d x d` each) on a uniform mesh.
#[derive(Debug, Clone, Copy)]
pub struct CoupledSystem<'a> {
    pub dof: usize,
    pub mass: &'a [f64],
    pub damping: &'a [f64],
    pub stiffness: &'a [f64],
    /// Start of the time window: `t1` of the documentation and of `Mesh::Uniform`.
    pub t0: f64,
    /// End of the time window: `t2` of the documentation.
    pub t1: f64,
    pub n_elements: usize,
}

/// The conditions of the coupled problem; each slice has `dof` entries.
#[derive(Debug, Clone, Copy)]
pub enum CoupledConditions<'a> {
    /// `x(t1) = start`, `x(t2) = end`.
    Boundary { start: &'a [f64], end: &'a [f64] },
    /// `x(t1) = value`, `x'(t1) = rate`.
    Initial { value: &'a [f64], rate: &'a [f64] },
}

/// Algorithm for two-point problems (initial value problems always march).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoupledMethod {
    /// Segmented marching.
    Auto,
    Shooting,
    /// Block Thomas, falling back to the sparse LU where block elimination is unsafe.
    BlockThomas,
    /// faer sparse LU with partial pivoting.
    SparseLu,
}

/// Which algorithm produced the nodal values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoupledSolver {
    Marching,
    Shooting,
    BlockThomas,
    SparseLu,
}

impl CoupledSolver {
    pub fn name(&self) -> &'static str {
        match self {
            CoupledSolver::Marching => "marching",
            CoupledSolver::Shooting => "shooting",
            CoupledSolver::BlockThomas => "block_thomas",
            CoupledSolver::SparseLu => "sparse_lu",
        }
    }
}

/// Diagnostics of one coupled solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledReport {
    pub solver: CoupledSolver,
    /// Block Thomas was asked for but judged unsafe, and the sparse LU ran instead.
    pub fell_back: bool,
    /// Shooting segments (0 for the other solvers).
    pub segments: usize,
    /// Smallest relative pivot met (reduced banded system, pivot blocks, or `U` of the LU);
    /// `inf` for marching.
    pub min_pivot_ratio: f64,
    /// `||b - A x||_inf / (||A||_inf ||x||_inf eps)` of the standard-form two-point system (NaN
    /// for initial value problems or when not computed).
    pub scaled_residual: f64,
}

impl<'a> CoupledSystem<'a> {
    pub fn validate(&self) -> CoreResult<()> {
        let d = self.dof;
        if d == 0 {
            return Err(value_error("mass", "must be at least 1 x 1"));
        }
        for (name, a) in [
            ("mass", self.mass),
            ("damping", self.damping),
            ("stiffness", self.stiffness),
        ] {
            if a.len() != d * d {
                return Err(CoreError::Shape {
                    argument: name,
                    expected: d * d,
                    got: a.len(),
                });
            }
            if let Some(i) = a.iter().position(|v| !v.is_finite()) {
                return Err(value_error(name, format!("entry {i} is not finite")));
            }
        }
        Mesh::Uniform {
            t1: self.t0,
            t2: self.t1,
            n_elements: self.n_elements,
        }
        .validate()
    }

    pub(super) fn h(&self) -> f64 {
        (self.t1 - self.t0) / self.n_elements as f64
    }

    pub(super) fn mat(&self, a: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.dof, self.dof, a)
    }

    /// `S = -(M/h + K h/6) - B/2` (also the upper block of the first row).
    pub(super) fn upper_block(&self) -> DMatrix<f64> {
        let h = self.h();
        -(self.mat(self.mass) / h
            + self.mat(self.stiffness) * (h / 6.0)
            + self.mat(self.damping) * 0.5)
    }

    /// `A = S + B`.
    pub(super) fn lower_block(&self) -> DMatrix<f64> {
        let h = self.h();
        -(self.mat(self.mass) / h + self.mat(self.stiffness) * (h / 6.0))
            + self.mat(self.damping) * 0.5
    }

    /// `D = 2M/h - 2Kh/3` (standard form only).
    pub(super) fn diagonal_block(&self) -> DMatrix<f64> {
        let h = self.h();
        self.mat(self.mass) * (2.0 / h) - self.mat(self.stiffness) * (2.0 * h / 3.0)
    }

    /// Exponential rates of the model: (fastest decay, fastest growth), from the eigenvalues of
    /// the state matrix `[[0, I], [-M^-1 K, -M^-1 B]]`.
    pub(super) fn rates(&self) -> CoreResult<(f64, f64)> {
        let d = self.dof;
        let lu = self.mat(self.mass).lu();
        let mk = lu
            .solve(&self.mat(self.stiffness))
            .ok_or_else(|| value_error("mass", "is singular"))?;
        let mb = lu
            .solve(&self.mat(self.damping))
            .ok_or_else(|| value_error("mass", "is singular"))?;
        let mut a = DMatrix::<f64>::zeros(2 * d, 2 * d);
        for i in 0..d {
            a[(i, d + i)] = 1.0;
            for j in 0..d {
                a[(d + i, j)] = -mk[(i, j)];
                a[(d + i, d + j)] = -mb[(i, j)];
            }
        }
        let ev = a.complex_eigenvalues();
        let decay = ev.iter().map(|z| (-z.re).max(0.0)).fold(0.0, f64::max);
        let grow = ev.iter().map(|z| z.re.max(0.0)).fold(0.0, f64::max);
        if !(decay.is_finite() && grow.is_finite()) {
            return Err(value_error(
                "damping",
                "the state matrix has non-finite eigenvalues",
            ));
        }
        Ok((decay, grow))
    }
}

pub(super) fn mat_vec(a: &DMatrix<f64>, v: &[f64]) -> Vec<f64> {
    let d = a.nrows();
    (0..d)
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * v[j]).sum())
        .collect()
}

pub(super) fn inf_norm(a: &DMatrix<f64>) -> f64 {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `||b - A x||_inf / (||A||_inf ||x||_inf eps)` of the standard-form two-point system.
pub fn scaled_residual(sys: &CoupledSystem, xa: &[f64], xb: &[f64], x: &[f64]) -> f64 {
    let d = sys.dof;
    let n = sys.n_elements;
    let (a, dg, s) = (sys.lower_block(), sys.diagonal_block(), sys.upper_block());
    let norm_a = (inf_norm(&a) + inf_norm(&dg) + inf_norm(&s)).max(1.0);
    let norm_x = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut res = 0.0f64;
    for i in 0..d {
        res = res
            .max((x[i] - xa[i]).abs())
            .max((x[n * d + i] - xb[i]).abs());
    }
    for node in 1..n {
        for p in 0..d {
            let mut r = 0.0;
            for q in 0..d {
                r += a[(p, q)] * x[(node - 1) * d + q]
                    + dg[(p, q)] * x[node * d + q]
                    + s[(p, q)] * x[(node + 1) * d + q];
            }
            res = res.max(r.abs());
        }
    }
    if norm_x == 0.0 {
        return if res == 0.0 { 0.0 } else { f64::INFINITY };
    }
    res / (norm_a * norm_x * f64::EPSILON)
}
