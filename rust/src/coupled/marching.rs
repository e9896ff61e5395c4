//! Marching the difference-form block rows: the step matrices, the fixed-width and dynamic
//! kernels, and the initial value problem.

use nalgebra::DMatrix;

use super::load::Values;
use super::system::*;
use super::{CoupledLoad, CoupledReport, CoupledSolver, CoupledSystem};
use crate::compensated::Compensated;
use crate::error::{try_zeroed, value_error, CoreError, CoreResult};

/// The difference-form rows prepared for marching: `P`, `Q` shared (uniform mesh) or per row,
/// the load terms `g_i = S_i^-1 f_i`, and the first row of the initial value problem,
/// `Delta_0 = -W_0 v_0 + Q_0 x_0 + g_0`.
pub(super) struct Stepper<'a> {
    pub(super) d: usize,
    pub(super) shared: bool,
    /// Shared: `d * d`; per row: `(n + 1) d^2`, row `i` at `i d^2` (rows `1..n`).
    pub(super) p: Vec<f64>,
    pub(super) q: Vec<f64>,
    /// The load terms of rows `1..n`.
    load: RowLoad<'a>,
    /// The load term of the first row, `S_0^-1 f_0` (zero without load).
    g0: Vec<f64>,
    w0: Vec<f64>,
    q0: Vec<f64>,
}

/// The load terms `g_i` of the rows `1..n`.
enum RowLoad<'a> {
    None,
    /// Formed beforehand, `(n + 1) d` (row `i` at `i d`): the per-row factors of explicit nodes.
    Rows(Vec<f64>),
    /// Formed in the march from the given load values: on a uniform mesh `g_i` is one fixed
    /// combination of the values of the two elements that meet at node `i`, so no assembled
    /// load is stored and the values are read once, in the march.
    Taps(Taps<'a>),
}

/// One tap before `S^-1` is applied: an offset in load points and its `d x d` block.
type Tap = (isize, Vec<f64>);

/// `g_i = sum_t W_t v[i stride + offset_t]`, each `W_t` a `d x width` block (row-major,
/// `S^-1` and the load map applied) and `v` the load values, `width` per point.
pub(super) struct Taps<'a> {
    pub(super) values: Values<'a>,
    pub(super) width: usize,
    pub(super) stride: usize,
    pub(super) offsets: Vec<isize>,
    pub(super) w: Vec<f64>,
}

impl<'a> Taps<'a> {
    /// The taps of `sys`'s load on its uniform mesh with element `el` and row factor `s_inv`.
    ///
    /// An element's condensed end loads are `f_0 = sum_p F0_p v_p`, `f_1 = sum_p F1_p v_p` over
    /// its load points `p` (see [`CoupledSystem::element_loads`]); row `i` gathers `f_1` of
    /// element `i` and `f_0` of element `i + 1`.
    fn new(
        sys: &CoupledSystem<'a>,
        load: CoupledLoad<'a>,
        el: &ElementBlocks,
        s_inv: &[f64],
    ) -> Self {
        let d = sys.dof;
        let h = el.h;
        let block = |l: usize, c0: f64, c: &[f64; 2]| el.load_block(d, l, c0, c);
        let values = load.values();
        let (stride, raw): (usize, Vec<Tap>) = match load {
            CoupledLoad::Nodal(_) => {
                let mq = &el.mq;
                let ca = [h * mq[0][0], h * mq[1][0]];
                let cb = [h * mq[0][1], h * mq[1][1]];
                // f_0 = A0 v_a + B0 v_b, f_1 = A1 v_a + B1 v_b.
                let (a0, b0) = (block(0, -h / 3.0, &ca), block(0, -h / 6.0, &cb));
                let (a1, b1) = (block(1, -h / 6.0, &ca), block(1, -h / 3.0, &cb));
                let mid: Vec<f64> = b1.iter().zip(&a0).map(|(x, y)| x + y).collect();
                (1, vec![(-1, a1), (0, mid), (1, b0)])
            }
            CoupledLoad::Gauss(_) | CoupledLoad::GaussInputs(_) => {
                let np = el.load_points.len();
                let mut raw = Vec::with_capacity(2 * np);
                for (p, &(s, w, phi)) in el.load_points.iter().enumerate() {
                    let c = [h * w * phi[0], h * w * phi[1]];
                    raw.push((p as isize - np as isize, block(1, -h * w * s, &c)));
                }
                for (p, &(s, w, phi)) in el.load_points.iter().enumerate() {
                    let c = [h * w * phi[0], h * w * phi[1]];
                    raw.push((p as isize, block(0, -h * w * (1.0 - s), &c)));
                }
                (np, raw)
            }
        };
        let width = sys.load_width();
        let mut w = Vec::with_capacity(raw.len() * d * width);
        let mut offsets = Vec::with_capacity(raw.len());
        for (off, m) in raw {
            // S^-1 m, then times the load map.
            sys.push_mapped(s_inv, &m, &mut w);
            offsets.push(off);
        }
        // TapChunk::fill reads a row's taps as one window.
        debug_assert!(offsets.windows(2).all(|p| p[1] == p[0] + 1));
        Taps {
            values,
            width,
            stride,
            offsets,
            w,
        }
    }

    /// The least and the greatest tap offset (points from a row's own).
    pub(super) fn offset_range(&self) -> (isize, isize) {
        let lo = self.offsets.iter().copied().min().unwrap_or(0);
        let hi = self.offsets.iter().copied().max().unwrap_or(0);
        (lo, hi)
    }

    /// The load points that `rows` consecutive rows read, from the first one's lowest.
    pub(super) fn window_points(&self, rows: usize) -> usize {
        let (lo, hi) = self.offset_range();
        rows.saturating_sub(1) * self.stride + (hi - lo) as usize + 1
    }

    /// The weights by columns for `d` coordinates: `columns[(k * width + j) * d + i] = w_kij`.
    pub(super) fn columns(&self, d: usize) -> Vec<f64> {
        let (tw, block) = (self.width, d * self.width);
        let mut columns = vec![0.0; self.w.len()];
        for (k, wk) in self.w.chunks_exact(block).enumerate() {
            for i in 0..d {
                for j in 0..tw {
                    columns[k * block + j * d + i] = wk[i * tw + j];
                }
            }
        }
        columns
    }
}

/// The refusal of a singular `S`, naming the mesh's argument (`n_elements` or `nodes`).
fn singular_s(key: &'static str) -> CoreError {
    value_error(
        key,
        "the block S = -(M/h + K h/6) - B/2 of the element system is singular: damping or stiffness too large for the \
         element length (refine the mesh), or an element so short that M/h is beyond float64 (merge its nodes)",
    )
}

/// LU of `S` with the pivot check, and `S^-1 X` as row-major.
struct SFactor {
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    inv: Vec<f64>,
    key: &'static str,
}

impl SFactor {
    fn new(s: DMatrix<f64>, key: &'static str) -> CoreResult<Self> {
        let lu = s.lu();
        let ratio = pivot_ratio(&lu.u());
        if !(ratio > 1e3 * f64::EPSILON) {
            return Err(singular_s(key));
        }
        let inv = lu.try_inverse().ok_or_else(|| singular_s(key))?;
        Ok(SFactor {
            lu,
            inv: row_major(&inv),
            key,
        })
    }
    fn solve(&self, m: &DMatrix<f64>) -> CoreResult<Vec<f64>> {
        self.lu
            .solve(m)
            .map(|x| row_major(&x))
            .ok_or_else(|| singular_s(self.key))
    }
}

impl<'a> Stepper<'a> {
    pub(super) fn new(sys: &CoupledSystem<'a>) -> CoreResult<Self> {
        let d = sys.dof;
        let n = sys.n_elements;
        let dd = d * d;
        let e1 = sys.element_blocks(sys.element_length(1))?;
        let (s0, r0) = sys.first_row(&e1);
        // the argument that set the mesh, for the refusal of a singular S
        let key = if sys.is_uniform() {
            "n_elements"
        } else {
            "nodes"
        };
        let f0 = SFactor::new(s0, key)?;
        let w0 = f0.solve(&sys.mat(sys.mass))?;
        let mut g0 = vec![0.0; d];
        if sys.load.is_some() {
            let (mut l0, mut l1) = (vec![0.0; d], vec![0.0; d]);
            sys.element_loads(1, &e1, &mut l0, &mut l1);
            add_mat_vec(&mut g0, &f0.inv, &l0, 1.0);
        }
        let shared = sys.is_uniform();
        let (p, q, q0, load);
        if shared {
            let row = sys.diff_row(&e1, &e1);
            let fs = SFactor::new(row.upper, key)?;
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
            load = match sys.load {
                Some(l) if n > 1 => RowLoad::Taps(Taps::new(sys, l, &e1, &fs.inv)),
                _ => RowLoad::None,
            };
        } else {
            q0 = f0.solve(&(-r0))?;
            let mut f = sys.assembled_load()?;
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
                        let fs = SFactor::new(row.upper, key)?;
                        pp[i * dd..(i + 1) * dd].copy_from_slice(&fs.solve(&row.gap)?);
                        qq[i * dd..(i + 1) * dd].copy_from_slice(&fs.solve(&(-row.sum))?);
                        last = Some((el.h.to_bits(), er.h.to_bits(), fs));
                    }
                    if let (Some(f), Some((_, _, fs))) = (f.as_mut(), last.as_ref()) {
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
            load = f.map_or(RowLoad::None, RowLoad::Rows);
        }
        Ok(Stepper {
            d,
            shared,
            p,
            q,
            load,
            g0,
            w0,
            q0,
        })
    }

    /// Whether the rows carry load terms.
    pub(super) fn loaded(&self) -> bool {
        !matches!(self.load, RowLoad::None)
    }

    /// The load terms as taps (a loaded uniform mesh), else None.
    pub(super) fn taps(&self) -> Option<&Taps<'a>> {
        match &self.load {
            RowLoad::Taps(t) => Some(t),
            _ => None,
        }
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
                s + self.g0[i]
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
    /// A state carried as compensated values (`x`, `delta` of equal length).
    pub(super) fn from_compensated(x: Vec<Compensated>, delta: Vec<Compensated>) -> Self {
        let inc = vec![0.0; x.len()];
        BlockState { x, delta, inc }
    }
}

/// The load kinds of the kernel: none, formed rows, taps.
const NO_LOAD: u8 = 0;
const ROWS: u8 = 1;
const TAPS: u8 = 2;

/// March `steps` rows from `st` (the state at node `row0`, so rows `row0..row0 + steps`); node
/// values after each row go to `out` (row-major, `d` each) when given. `LOAD`: which load terms
/// to add ([`NO_LOAD`], [`ROWS`], [`TAPS`]); `SHARED`: one `P`, `Q` for every row.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn march<W: Width, const SHARED: bool, const LOAD: u8>(
    w: W,
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
) {
    let d = w.get();
    if d > HELD {
        let (x, delta, inc) = (&mut st.x[..d], &mut st.delta[..d], &mut st.inc[..d]);
        march_rows::<W, SHARED, LOAD>(w, stp, x, delta, inc, row0, steps, out);
        return;
    }
    // The state in local arrays of a width known at compile time: registers, not a load and a
    // store through the heap at every row of the chain.
    let zero = Compensated::new(0.0);
    let (mut x, mut delta, mut inc) = ([zero; HELD], [zero; HELD], [0.0; HELD]);
    x[..d].copy_from_slice(&st.x[..d]);
    delta[..d].copy_from_slice(&st.delta[..d]);
    march_rows::<W, SHARED, LOAD>(
        w,
        stp,
        &mut x[..d],
        &mut delta[..d],
        &mut inc[..d],
        row0,
        steps,
        out,
    );
    st.x[..d].copy_from_slice(&x[..d]);
    st.delta[..d].copy_from_slice(&delta[..d]);
}

/// Widths whose march state is held in local arrays.
const HELD: usize = 10;

/// The rows of [`march`] from the state `x`, `delta` (`d` values each; `inc` scratch).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn march_rows<W: Width, const SHARED: bool, const LOAD: u8>(
    w: W,
    stp: &Stepper,
    x: &mut [Compensated],
    delta: &mut [Compensated],
    inc: &mut [f64],
    row0: usize,
    steps: usize,
    mut out: Option<&mut [f64]>,
) {
    let d = w.get();
    let dd = d * d;
    let rows: &[f64] = match &stp.load {
        RowLoad::Rows(g) if LOAD == ROWS => g,
        _ => &[],
    };
    let taps: Option<&Taps> = match &stp.load {
        RowLoad::Taps(t) if LOAD == TAPS => Some(t),
        _ => None,
    };
    let mut chunk = taps.map(|t| TapChunk::new(t, d));
    let mut c0 = 0;
    while c0 < steps {
        let len = steps.min(c0 + TAP_CHUNK) - c0;
        if let (Some(t), Some(c)) = (taps, chunk.as_mut()) {
            c.fill(t, w, row0 + c0, len);
        }
        for s in c0..c0 + len {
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
                if LOAD == ROWS {
                    acc += rows[r * d + i];
                }
                inc[i] = acc;
            }
            if let Some(c) = chunk.as_ref() {
                c.add_row(s - c0, inc);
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
        c0 += len;
    }
}

/// Rows of a tapped march whose load terms are formed ahead, out of the march's chain.
const TAP_CHUNK: usize = 256;

/// The load terms of up to [`TAP_CHUNK`] rows of a tapped march: per row and coordinate,
/// `sum_k sum_j w_kij v_j` over its taps `k` (in the order [`tap_row`] adds them).
/// The load does not depend on the state, so the march adds one term per coordinate and row
/// instead of carrying a sum over the taps in its chain of dependent steps.
struct TapChunk {
    /// The chunk's load values side by side, from its first point.
    values: Vec<f64>,
    /// `sums[row * d + i]`.
    sums: Vec<f64>,
    /// The taps' weights by columns: `columns[(k * width + j) * d + i] = w_kij`.
    columns: Vec<f64>,
    /// The least tap offset (points from a row's own).
    lo_off: isize,
}

impl TapChunk {
    fn new(t: &Taps, d: usize) -> Self {
        Self {
            values: vec![0.0; t.window_points(TAP_CHUNK) * t.width],
            sums: vec![0.0; TAP_CHUNK * d],
            columns: t.columns(d),
            lo_off: t.offset_range().0,
        }
    }

    /// The load terms of the `len` rows from row `r0`, `w` coordinates each. The taps' offsets
    /// are consecutive (as [`Taps::new`] makes them; asserted in debug builds), so a row reads one window of
    /// `taps * width` values, in the order of the weights' columns.
    #[inline(always)]
    fn fill<W: Width>(&mut self, t: &Taps, w: W, r0: usize, len: usize) {
        let (d, tw) = (w.get(), t.width);
        let lo = (r0 * t.stride) as isize + self.lo_off;
        let points = t.window_points(len);
        let vals = &mut self.values[..points * tw];
        t.values.gather(lo as usize, points, tw, vals);
        let span = t.offsets.len() * tw;
        let cols = &self.columns[..span * d];
        for (row, out) in self.sums.chunks_exact_mut(d).take(len).enumerate() {
            tap_row(w, out, &vals[row * t.stride * tw..][..span], cols);
        }
    }

    /// `inc += ` the load term of row `row` of the chunk.
    #[inline(always)]
    fn add_row(&self, row: usize, inc: &mut [f64]) {
        let d = inc.len();
        let sk = &self.sums[row * d..][..d];
        for i in 0..d {
            inc[i] += sk[i];
        }
    }
}

/// `out_i = sum_m cols[m d + i] v_m`, the `d` sums advancing together over `m`: in order from 0
/// for widths above [`HELD`]; below, as two partial sums over the even and the odd `m` (two
/// chains of additions instead of one), added at the end.
#[inline(always)]
fn tap_row<W: Width>(w: W, out: &mut [f64], v: &[f64], cols: &[f64]) {
    let d = w.get();
    if d > HELD {
        let out = &mut out[..d];
        out.fill(0.0);
        for (col, &vm) in cols.chunks_exact(d).zip(v) {
            for i in 0..d {
                out[i] += col[i] * vm;
            }
        }
        return;
    }
    // In registers (local arrays of a width known at compile time), stored once.
    let (mut even, mut odd) = ([0.0; HELD], [0.0; HELD]);
    let pairs = cols.chunks_exact(2 * d).zip(v.chunks_exact(2));
    for (col, vm) in pairs {
        for i in 0..d {
            even[i] += col[i] * vm[0];
            odd[i] += col[d + i] * vm[1];
        }
    }
    let m = v.len().min(cols.len() / d);
    if m % 2 == 1 {
        let (col, vm) = (&cols[(m - 1) * d..m * d], v[m - 1]);
        for i in 0..d {
            even[i] += col[i] * vm;
        }
    }
    for i in 0..d {
        out[i] = even[i] + odd[i];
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
    let kind = match (&stp.load, load) {
        (RowLoad::Rows(_), true) => ROWS,
        (RowLoad::Taps(_), true) => TAPS,
        _ => NO_LOAD,
    };
    match (stp.shared, kind) {
        (true, ROWS) => march::<W, true, ROWS>(w, stp, st, row0, steps, out),
        (true, TAPS) => march::<W, true, TAPS>(w, stp, st, row0, steps, out),
        (true, _) => march::<W, true, NO_LOAD>(w, stp, st, row0, steps, out),
        (false, ROWS) => march::<W, false, ROWS>(w, stp, st, row0, steps, out),
        (false, TAPS) => march::<W, false, TAPS>(w, stp, st, row0, steps, out),
        (false, _) => march::<W, false, NO_LOAD>(w, stp, st, row0, steps, out),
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

/// The initial value problem: marched row by row, or on a uniform mesh with many rows in
/// segments side by side ([`super::lanes`]; `parallel`: the segment groups on rayon's pool).
pub(super) fn march_initial(
    sys: &CoupledSystem,
    x0: &[f64],
    v0: &[f64],
    x: &mut [f64],
    parallel: bool,
) -> CoreResult<CoupledReport> {
    march_initial_with(sys, x0, v0, x, parallel, true)
}

/// [`march_initial`], with the lockstep segments allowed or not (`lanes`).
pub(super) fn march_initial_with(
    sys: &CoupledSystem,
    x0: &[f64],
    v0: &[f64],
    x: &mut [f64],
    parallel: bool,
    lanes: bool,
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
    let rows = sys.n_elements.saturating_sub(1);
    if lanes && super::lanes::worth_it(&stp, rows) {
        super::lanes::march_initial(&stp, st, rows, &mut x[2 * d..], parallel)?;
    } else if lanes && super::lanes::loaded_worth_it(&stp, rows) {
        super::lanes::march_loaded(&stp, st, rows, &mut x[2 * d..], parallel)?;
    } else if rows > 0 {
        march_any(&stp, &mut st, 1, rows, Some(&mut x[2 * d..]), true);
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
