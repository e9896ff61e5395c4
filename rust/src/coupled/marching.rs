//! Marching the difference-form block rows: the step matrices, the fixed-width and dynamic
//! kernels, and the initial value problem.

use nalgebra::DMatrix;

use super::system::*;
use crate::compensated::Compensated;
use crate::error::{value_error, CoreResult};

/// Row-major `d x d` products used in the O(n) loops.
pub(super) struct Stepper {
    pub(super) d: usize,
    /// `P = S^-1 B`
    pub(super) p: Vec<f64>,
    /// `Q = S^-1 K h`
    pub(super) q: Vec<f64>,
    /// `W = S^-1 M` (first row: `Delta_0 = -W v0 + Q x0 / 2`)
    pub(super) w: Vec<f64>,
}

pub(super) fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// `min |U_jj| / max |U_jj|` of an LU factor (0 for a singular block).
pub(super) fn pivot_ratio(u: &DMatrix<f64>) -> f64 {
    let d = u.nrows().min(u.ncols());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for j in 0..d {
        let v = u[(j, j)].abs();
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi > 0.0 && lo.is_finite() {
        lo / hi
    } else {
        0.0
    }
}

impl Stepper {
    pub(super) fn new(sys: &CoupledSystem) -> CoreResult<Self> {
        let h = sys.h();
        let s = sys.upper_block();
        let lu = s.lu();
        let ratio = pivot_ratio(&lu.u());
        if !(ratio > 1e3 * f64::EPSILON) {
            return Err(value_error(
                "n_elements",
                "the block S = -(M/h + K h/6) - B/2 of the element system is singular: refine the mesh (damping or stiffness too large for the element length)",
            ));
        }
        let solve = |m: DMatrix<f64>| -> CoreResult<Vec<f64>> {
            lu.solve(&m)
                .map(|x| row_major(&x))
                .ok_or_else(|| value_error("n_elements", "the block S is singular"))
        };
        let p = solve(sys.mat(sys.damping))?;
        let q = solve(sys.mat(sys.stiffness) * h)?;
        let w = solve(sys.mat(sys.mass))?;
        Ok(Stepper {
            d: sys.dof,
            p,
            q,
            w,
        })
    }

    /// `Delta_0` of the initial value problem.
    pub(super) fn first_increment(&self, x0: &[f64], v0: &[f64]) -> Vec<f64> {
        let d = self.d;
        (0..d)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..d {
                    s += -self.w[i * d + j] * v0[j] + 0.5 * self.q[i * d + j] * x0[j];
                }
                s
            })
            .collect()
    }
}

/// The block width, constant for the fixed-size instances.
pub(super) trait Width: Copy + Send + Sync {
    fn get(self) -> usize;
}
#[derive(Clone, Copy)]
pub(super) struct Fixed<const D: usize>;
impl<const D: usize> Width for Fixed<D> {
    #[inline(always)]
    fn get(self) -> usize {
        D
    }
}
#[derive(Clone, Copy)]
pub(super) struct Dynamic(usize);
impl Width for Dynamic {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// State at node j: `x_j` and `Delta_{j-1}`, compensated.
pub(super) struct BlockState {
    pub(super) x: Vec<Compensated>,
    pub(super) delta: Vec<Compensated>,
    pub(super) inc: Vec<f64>,
}

impl BlockState {
    pub(super) fn new(x: &[f64], delta: &[f64]) -> Self {
        BlockState {
            x: x.iter().map(|&v| Compensated::new(v)).collect(),
            delta: delta.iter().map(|&v| Compensated::new(v)).collect(),
            inc: vec![0.0; x.len()],
        }
    }
}

/// March `steps` rows from `st`; node values after each row go to `out` (row-major, `d` each)
/// when given.
#[inline(never)]
pub(super) fn march<W: Width>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    steps: usize,
    mut out: Option<&mut [f64]>,
) {
    let d = w.get();
    let (p, q) = (&stp.p[..d * d], &stp.q[..d * d]);
    let (x, delta, inc) = (&mut st.x[..d], &mut st.delta[..d], &mut st.inc[..d]);
    for s in 0..steps {
        for i in 0..d {
            let mut acc = 0.0;
            for j in 0..d {
                acc += p[i * d + j] * delta[j].value() + q[i * d + j] * x[j].value();
            }
            inc[i] = acc;
        }
        for i in 0..d {
            delta[i].add(inc[i]);
            x[i].add_compensated(delta[i]);
        }
        if let Some(o) = out.as_deref_mut() {
            let row = &mut o[s * d..(s + 1) * d];
            for i in 0..d {
                row[i] = x[i].hi;
            }
        }
    }
}

pub(super) fn march_any(stp: &Stepper, st: &mut BlockState, steps: usize, out: Option<&mut [f64]>) {
    match stp.d {
        1 => march(Fixed::<1>, stp, st, steps, out),
        2 => march(Fixed::<2>, stp, st, steps, out),
        3 => march(Fixed::<3>, stp, st, steps, out),
        4 => march(Fixed::<4>, stp, st, steps, out),
        5 => march(Fixed::<5>, stp, st, steps, out),
        6 => march(Fixed::<6>, stp, st, steps, out),
        d => march(Dynamic(d), stp, st, steps, out),
    }
}

pub(super) fn march_initial(
    sys: &CoupledSystem,
    x0: &[f64],
    v0: &[f64],
    x: &mut [f64],
) -> CoreResult<CoupledReport> {
    let d = sys.dof;
    let stp = Stepper::new(sys)?;
    let d0 = stp.first_increment(x0, v0);
    let x1: Vec<f64> = (0..d).map(|i| x0[i]).collect();
    // State at node 0 with the first increment applied below: x_1 = x_0 + Delta_0.
    let mut st = BlockState::new(&x1, &d0);
    x[..d].copy_from_slice(x0);
    for i in 0..d {
        st.x[i].add_compensated(st.delta[i]);
        x[d + i] = st.x[i].hi;
    }
    if sys.n_elements > 1 {
        march_any(&stp, &mut st, sys.n_elements - 1, Some(&mut x[2 * d..]));
    }
    Ok(CoupledReport {
        solver: CoupledSolver::Marching,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
    })
}
