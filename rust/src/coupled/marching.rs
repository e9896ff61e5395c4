//! Marching the difference-form block rows: the step matrices, the fixed-width and dynamic
//! kernels, and the initial value problem.

use nalgebra::DMatrix;

use super::system::*;
use super::{CoupledReport, CoupledSolver, CoupledSystem};
use crate::compensated::Compensated;
use crate::error::{try_zeroed, value_error, CoreError, CoreResult};

/// The difference-form rows prepared for marching: `P`, `Q` shared (uniform mesh) or per row,
/// the load terms `g_i = S_i^-1 f_i`, and the first row of the initial value problem,
/// `Delta_0 = -W_0 v_0 + Q_0 x_0 + g_0`.
pub(super) struct Stepper {
    d: usize,
    shared: bool,
    /// Shared: `d * d`; per row: `(n + 1) d^2`, row `i` at `i d^2` (rows `1..n`).
    p: Vec<f64>,
    q: Vec<f64>,
    /// `(n + 1) d` when loaded.
    pub(super) g: Option<Vec<f64>>,
    w0: Vec<f64>,
    q0: Vec<f64>,
}

fn singular_s() -> CoreError {
    value_error(
        "n_elements",
        "the block S = -(M/h + K h/6) - B/2 of the element system is singular: refine the mesh (damping or stiffness too large for the element length)",
    )
}

/// LU of `S` with the pivot check, and `S^-1 X` as row-major.
struct SFactor {
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    inv: Vec<f64>,
}

impl SFactor {
    fn new(s: DMatrix<f64>) -> CoreResult<Self> {
        let lu = s.lu();
        let ratio = pivot_ratio(&lu.u());
        if !(ratio > 1e3 * f64::EPSILON) {
            return Err(singular_s());
        }
        let inv = lu.try_inverse().ok_or_else(singular_s)?;
        Ok(SFactor {
            lu,
            inv: row_major(&inv),
        })
    }
    fn solve(&self, m: &DMatrix<f64>) -> CoreResult<Vec<f64>> {
        self.lu
            .solve(m)
            .map(|x| row_major(&x))
            .ok_or_else(singular_s)
    }
}

impl Stepper {
    pub(super) fn new(sys: &CoupledSystem) -> CoreResult<Self> {
        let d = sys.dof;
        let n = sys.n_elements;
        let dd = d * d;
        let mut load = sys.assembled_load()?;
        let e1 = sys.element_blocks(sys.element_length(1))?;
        let (s0, r0) = sys.first_row(&e1);
        let f0 = SFactor::new(s0)?;
        let w0 = f0.solve(&sys.mat(sys.mass))?;
        if let Some(f) = load.as_mut() {
            let mut g = vec![0.0; d];
            add_mat_vec(&mut g, &f0.inv, &f[..d], 1.0);
            f[..d].copy_from_slice(&g);
        }
        let shared = sys.is_uniform();
        let (p, q, q0);
        if shared {
            let row = sys.diff_row(&e1, &e1);
            let fs = SFactor::new(row.upper)?;
            if sys.order == 1 {
                // The linear uniform rows: P = S^-1 B, Q = S^-1 K h, Q_0 = Q / 2.
                let h = sys.h();
                p = fs.solve(&sys.mat(sys.damping))?;
                q = fs.solve(&(sys.mat(sys.stiffness) * h))?;
                q0 = q.iter().map(|v| 0.5 * v).collect();
            } else {
                p = fs.solve(&row.gap)?;
                q = fs.solve(&(-row.sum))?;
                q0 = f0.solve(&(-r0))?;
            }
            if let Some(f) = load.as_mut() {
                let mut g = vec![0.0; d];
                for i in 1..n {
                    g.fill(0.0);
                    add_mat_vec(&mut g, &fs.inv, &f[i * d..(i + 1) * d], 1.0);
                    f[i * d..(i + 1) * d].copy_from_slice(&g);
                }
            }
        } else {
            q0 = f0.solve(&(-r0))?;
            let mut pp = try_zeroed((n + 1).saturating_mul(dd))?;
            let mut qq = try_zeroed((n + 1).saturating_mul(dd))?;
            let mut prev: Option<ElementBlocks> = None;
            let mut g = vec![0.0; d];
            // The factor of the previous row and its element lengths: equal lengths reuse it.
            let mut last: Option<(u64, u64, SFactor)> = None;
            sys.for_each_element(|e, er| {
                if let Some(el) = prev.as_ref() {
                    let i = e - 1;
                    let same = matches!(&last, Some((a, b, _)) if *a == el.h.to_bits() && *b == er.h.to_bits());
                    if same {
                        pp.copy_within((i - 1) * dd..i * dd, i * dd);
                        qq.copy_within((i - 1) * dd..i * dd, i * dd);
                    } else {
                        let row = sys.diff_row(el, er);
                        let fs = SFactor::new(row.upper)?;
                        pp[i * dd..(i + 1) * dd].copy_from_slice(&fs.solve(&row.gap)?);
                        qq[i * dd..(i + 1) * dd].copy_from_slice(&fs.solve(&(-row.sum))?);
                        last = Some((el.h.to_bits(), er.h.to_bits(), fs));
                    }
                    if let (Some(f), Some((_, _, fs))) = (load.as_mut(), last.as_ref()) {
                        g.fill(0.0);
                        add_mat_vec(&mut g, &fs.inv, &f[i * d..(i + 1) * d], 1.0);
                        f[i * d..(i + 1) * d].copy_from_slice(&g);
                    }
                }
                if prev.as_ref().is_none_or(|p| p.h.to_bits() != er.h.to_bits()) {
                    prev = Some(er.clone());
                }
                Ok(())
            })?;
            p = pp;
            q = qq;
        }
        Ok(Stepper {
            d,
            shared,
            p,
            q,
            g: load,
            w0,
            q0,
        })
    }

    /// `Delta_0` of the initial value problem.
    fn first_increment(&self, x0: &[f64], v0: &[f64]) -> Vec<f64> {
        let d = self.d;
        (0..d)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..d {
                    s += -self.w0[i * d + j] * v0[j] + self.q0[i * d + j] * x0[j];
                }
                if let Some(g) = &self.g {
                    s += g[i];
                }
                s
            })
            .collect()
    }
}

/// The block width, constant for the fixed-size instances.
trait Width: Copy + Send + Sync {
    fn get(self) -> usize;
}
#[derive(Clone, Copy)]
struct Fixed<const D: usize>;
impl<const D: usize> Width for Fixed<D> {
    #[inline(always)]
    fn get(self) -> usize {
        D
    }
}
#[derive(Clone, Copy)]
struct Dynamic(usize);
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
    inc: Vec<f64>,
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

/// March `steps` rows from `st` (the state at node `row0`, so rows `row0..row0 + steps`); node
/// values after each row go to `out` (row-major, `d` each) when given. `LOAD`: add the load
/// terms `g`; `SHARED`: one `P`, `Q` for every row.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn march<W: Width, const SHARED: bool, const LOAD: bool>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    mut out: Option<&mut [f64]>,
) {
    let d = w.get();
    let dd = d * d;
    let (x, delta, inc) = (&mut st.x[..d], &mut st.delta[..d], &mut st.inc[..d]);
    let g: &[f64] = if LOAD {
        stp.g.as_deref().unwrap_or(&[])
    } else {
        &[]
    };
    for s in 0..steps {
        let r = row0 + s;
        let (p, q) = if SHARED {
            (&stp.p[..dd], &stp.q[..dd])
        } else {
            (&stp.p[r * dd..(r + 1) * dd], &stp.q[r * dd..(r + 1) * dd])
        };
        for i in 0..d {
            let mut acc = 0.0;
            for j in 0..d {
                acc += p[i * d + j] * delta[j].value() + q[i * d + j] * x[j].value();
            }
            if LOAD {
                acc += g[r * d + i];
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

fn march_width<W: Width>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
    load: bool,
) {
    match (stp.shared, load && stp.g.is_some()) {
        (true, false) => march::<W, true, false>(w, stp, st, row0, steps, out),
        (true, true) => march::<W, true, true>(w, stp, st, row0, steps, out),
        (false, false) => march::<W, false, false>(w, stp, st, row0, steps, out),
        (false, true) => march::<W, false, true>(w, stp, st, row0, steps, out),
    }
}

/// March with (`load = true`) or without the load terms.
pub(super) fn march_any(
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
    load: bool,
) {
    match stp.d {
        1 => march_width(Fixed::<1>, stp, st, row0, steps, out, load),
        2 => march_width(Fixed::<2>, stp, st, row0, steps, out, load),
        3 => march_width(Fixed::<3>, stp, st, row0, steps, out, load),
        4 => march_width(Fixed::<4>, stp, st, row0, steps, out, load),
        5 => march_width(Fixed::<5>, stp, st, row0, steps, out, load),
        6 => march_width(Fixed::<6>, stp, st, row0, steps, out, load),
        7 => march_width(Fixed::<7>, stp, st, row0, steps, out, load),
        8 => march_width(Fixed::<8>, stp, st, row0, steps, out, load),
        9 => march_width(Fixed::<9>, stp, st, row0, steps, out, load),
        10 => march_width(Fixed::<10>, stp, st, row0, steps, out, load),
        d => march_width(Dynamic(d), stp, st, row0, steps, out, load),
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
    // State at node 0 with the first increment applied below: x_1 = x_0 + Delta_0.
    let mut st = BlockState::new(x0, &d0);
    x[..d].copy_from_slice(x0);
    for i in 0..d {
        st.x[i].add_compensated(st.delta[i]);
        x[d + i] = st.x[i].hi;
    }
    if sys.n_elements > 1 {
        march_any(
            &stp,
            &mut st,
            1,
            sys.n_elements - 1,
            Some(&mut x[2 * d..]),
            true,
        );
    }
    Ok(CoupledReport {
        solver: CoupledSolver::Marching,
        fell_back: false,
        segments: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
        condition_estimate: f64::NAN,
    })
}
