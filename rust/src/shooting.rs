//! Segmented marching (multiple shooting) for the modal system: the rows of the time mesh are
//! cut into segments; each segment's affine transfer map of the state `(eta_j, Delta_{j-1})`
//! comes from marching unit states through it; a small system joins the segments (the two
//! boundary values, or the initial state); a last march from each segment's start state writes
//! the nodal values.
//!
//! Why: the marches of different segments are independent, so they run interleaved on one core
//! (several chains in flight hide the latency of each step) and in parallel across cores; a
//! sequential Thomas sweep waits on one division per row. On uniform meshes without load every
//! full segment has the same transfer map, computed once, and the final march steps no row per
//! node: a block of nodes is a combination of two responses marched once ([`Basis`]). And for
//! two-point problems of oscillatory modes, Thomas back substitution amplifies the rounding made near each zero of
//! the near-pinned solution by `1 / (omega h)`; marching in the direction in which the modes
//! decay never amplifies rounding, and short segments keep the maps well conditioned.

// `v - v` is 0 for a finite v and NaN for inf or NaN: the finiteness checks fused into the
// passes accumulate it on purpose.
#![allow(clippy::eq_op)]

use rayon::prelude::*;

use crate::assembly::{Mesh, ModalSystem, NodalLoad, Row, UniformLoads};
use crate::banded::Banded;
use crate::compensated::{step_power, two_sum, Compensated};
use crate::envelope;
use crate::error::{CoreError, CoreResult};
use crate::modal_solver::{interior_residual, Derivatives, Recovery, UniformCentral};
use crate::report::{SolveReport, SolverKind};

/// Shortest segment worth a task, in rows.
const MIN_SEGMENT_ROWS: usize = 4096;
/// Most segments in one solve: enough for two cores x LANES chains; few enough that the
/// reduced system's rounding (it grows with the number of segments) stays near eps.
const MAX_SEGMENTS: usize = 64;
/// Largest decay exp(-rate L h) of a homogeneous solution across one segment, as a logarithm.
const SEGMENT_DECAY: f64 = 30.0;
/// Longest segment of a loaded initial value problem on a uniform mesh, in rows: the loads of
/// a group of LANES such segments, formed by its maps and kept for its final march when the
/// two follow each other ([`Starts::Chained`]), take 512 KB, and stay in cache (the core's L2
/// or the shared L3) between the two.
const CHAINED_SEGMENT_ROWS: usize = 4096;
/// Independent chains marched in lockstep on one core.
const LANES: usize = 16;

/// A row in marching orientation and `1 / upper` (`lower` and `upper` serve the residual).
#[derive(Clone, Copy)]
struct StepRow {
    gap: f64,
    sum: f64,
    load: f64,
    inv_upper: f64,
    lower: f64,
    upper: f64,
}

impl StepRow {
    fn of(r: Row, load: f64) -> Self {
        StepRow {
            gap: r.gap,
            sum: r.sum,
            load,
            inv_upper: 1.0 / r.upper,
            lower: r.lower,
            upper: r.upper,
        }
    }
    /// `|f - (S (x_next - x) - A (x - x_prev) + r x)|`, the residual of this row at stored
    /// values, written as [`interior_residual`] writes it (the same rounding).
    #[inline(always)]
    fn residual(&self, prev: f64, x: f64, next: f64) -> f64 {
        self.residual_with(self.load, prev, x, next)
    }
    /// [`Self::residual`] with the row's load `f` given (rows that share their coefficients).
    #[inline(always)]
    fn residual_with(&self, f: f64, prev: f64, x: f64, next: f64) -> f64 {
        (f - (self.upper * (next - x) - self.lower * (x - prev) + self.sum * x)).abs()
    }
}

/// What the final march saw of the values it wrote, gathered in the same pass: the largest
/// row residual, the largest magnitude, and whether every value is finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MarchStats {
    /// `max |f_i - (A x)_i|` over the interior rows 1..n-1 (NaN when not asked for).
    pub(crate) res_max: f64,
    /// `max |x_i|` over all nodes.
    pub(crate) x_max: f64,
    pub(crate) finite: bool,
}

/// `if a > b { a } else { b }`: compiles to one max instruction (the values are finite, or
/// the separate finiteness flag catches them).
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

trait RowSource: Sync {
    /// Every row is the same (uniform mesh, no load).
    const CONSTANT: bool;
    /// Every row has the same coefficients (uniform mesh); only the load may differ.
    const SHARED: bool;
    fn step_row(&self, j: usize) -> StepRow;
    /// The load of row `j`: `step_row(j).load`, without the rest of the row.
    #[inline(always)]
    fn row_load(&self, j: usize) -> f64 {
        self.step_row(j).load
    }
    /// `out[s] = row_load(j0 + s)`.
    #[inline(always)]
    fn load_run(&self, j0: usize, out: &mut [f64]) {
        for (s, o) in out.iter_mut().enumerate() {
            *o = self.row_load(j0 + s);
        }
    }
}

fn orient(r: Row, reversed: bool) -> Row {
    if reversed {
        r.reversed()
    } else {
        r
    }
}

/// Uniform mesh, no load: one row for all.
struct UniformRows(StepRow);

impl RowSource for UniformRows {
    const CONSTANT: bool = true;
    const SHARED: bool = true;
    #[inline(always)]
    fn step_row(&self, _j: usize) -> StepRow {
        self.0
    }
}

/// Any mesh and load: rows assembled on the fly.
struct GeneralRows<'a> {
    sys: &'a ModalSystem<'a>,
    n: usize,
    reversed: bool,
}

impl RowSource for GeneralRows<'_> {
    const CONSTANT: bool = false;
    const SHARED: bool = false;
    #[inline(always)]
    fn step_row(&self, j: usize) -> StepRow {
        let i = if self.reversed { self.n - j } else { j };
        let r = orient(self.sys.interior_row(i), self.reversed);
        StepRow::of(r, r.load)
    }
}

/// Uniform mesh with a load: the coefficients of one row for all (every row's are the same),
/// and each row's load ([`ModalSystem::interior_load`]) formed where it is read.
struct UniformLoadedRows<'a> {
    row: StepRow,
    loads: UniformLoads<'a>,
    n: usize,
    reversed: bool,
}

impl RowSource for UniformLoadedRows<'_> {
    const CONSTANT: bool = false;
    const SHARED: bool = true;
    #[inline(always)]
    fn step_row(&self, j: usize) -> StepRow {
        StepRow {
            load: self.row_load(j),
            ..self.row
        }
    }
    #[inline(always)]
    fn row_load(&self, j: usize) -> f64 {
        let i = if self.reversed { self.n - j } else { j };
        self.loads.row(i)
    }
    #[inline(always)]
    fn load_run(&self, j0: usize, out: &mut [f64]) {
        let i0 = if self.reversed { self.n - j0 } else { j0 };
        self.loads.run(i0, self.reversed, out);
    }
}

/// The row loads of a uniform mesh with a load, two elements or more.
fn uniform_loaded<'a>(sys: &ModalSystem<'a>) -> Option<UniformLoads<'a>> {
    sys.uniform_loads().filter(|_| sys.n_elements() >= 2)
}

/// March state as unevaluated sums `eta + eta_lo`, `delta + delta_lo`: every step uses the
/// full values and adds its increments error-free (two-sum), so the march obeys the discrete
/// equations to rounding however many rows it crosses.
#[derive(Clone, Copy, Default)]
struct Chain {
    eta: f64,
    eta_lo: f64,
    delta: f64,
    delta_lo: f64,
}

impl Chain {
    fn new(eta: f64, delta: f64) -> Self {
        Chain {
            eta,
            eta_lo: 0.0,
            delta,
            delta_lo: 0.0,
        }
    }
    /// Row j: Delta_j = Delta_{j-1} + (g Delta_{j-1} - r eta_j + f) / S; eta_{j+1} = eta_j + Delta_j.
    #[inline(always)]
    fn step(&mut self, row: &StepRow, load: bool) {
        let f = if load { row.load } else { 0.0 };
        let inc = (row.gap * (self.delta + self.delta_lo) - row.sum * (self.eta + self.eta_lo) + f)
            * row.inv_upper;
        let (d, e) = two_sum(self.delta, inc);
        self.delta = d;
        self.delta_lo += e;
        let (x, e2) = two_sum(self.eta, d);
        self.eta = x;
        self.eta_lo += e2 + self.delta_lo;
    }
    #[inline(always)]
    fn value(&self) -> (f64, f64) {
        (self.eta + self.eta_lo, self.delta + self.delta_lo)
    }
}

/// Affine map of one segment: X_end = T X_start + p.
#[derive(Clone, Copy, Debug)]
struct Map {
    t: [[f64; 2]; 2],
    p: [f64; 2],
}

fn segment_map<R: RowSource>(rows: &R, from: usize, to: usize, load: bool) -> Map {
    let (mut u, mut v, mut w) = (
        Chain::new(1.0, 0.0),
        Chain::new(0.0, 1.0),
        Chain::new(0.0, 0.0),
    );
    for j in from..to {
        let row = rows.step_row(j);
        u.step(&row, false);
        v.step(&row, false);
        if load {
            w.step(&row, true);
        }
    }
    let (ue, ud) = u.value();
    let (ve, vd) = v.value();
    let (we, wd) = w.value();
    Map {
        t: [[ue, ve], [ud, vd]],
        p: [we, wd],
    }
}

/// [`segment_map`] of the segments `b[l]..b[l + 1]` (at most LANES), with their load: the
/// load responses marched in lockstep over the segments' common length, and the linear part
/// once for all of them there (their rows share the coefficients, so every segment's linear
/// part is the same march); the rest of each segment alone. The same steps, the same values.
/// For rows that share their coefficients. With `keep` (at least the common length long) the
/// lanes' loads of the common steps are left there, for a final march that follows
/// ([`Lockstep::march`]). `linear`: the linear part's chains after some number of steps, from
/// an earlier group ([`LinearPart`]), used when that is the common length. Returns the maps and
/// the linear part's chains after the common steps.
#[inline(always)]
fn lockstep_maps<R: RowSource>(
    rows: &R,
    b: &[usize],
    mut keep: Option<&mut [[f64; LANES]]>,
    linear: Option<&LinearPart>,
) -> (Vec<Map>, LinearPart) {
    let lanes = b.len() - 1;
    let common = b.windows(2).map(|w| w[1] - w[0]).min().unwrap_or(0);
    let row = rows.step_row(b[0]);
    let known = linear.filter(|p| p.steps == common);
    let (mut u, mut v) = match known {
        Some(p) => (p.u, p.v),
        None => (Chain::new(1.0, 0.0), Chain::new(0.0, 1.0)),
    };
    let mut w = Lanes::new(0.0, 0.0);
    let mut local = [[0.0f64; LANES]; SUB_BLOCK];
    if let Some(kept) = keep.as_deref_mut() {
        // Every lane's loads of the common steps first, one lane's run after another.
        gather_loads(rows, &b[..lanes], 0, &mut kept[..common]);
    }
    let mut k = 0;
    while k < common {
        let count = SUB_BLOCK.min(common - k);
        let f = match keep.as_deref_mut() {
            Some(kept) => &mut kept[k..k + count],
            None => {
                gather_loads(rows, &b[..lanes], k, &mut local[..count]);
                &mut local[..count]
            }
        };
        if known.is_some() {
            for fs in f.iter() {
                w.step(&row, fs);
            }
        } else {
            for fs in f.iter() {
                u.step(&row, false);
                v.step(&row, false);
                w.step(&row, fs);
            }
        }
        k += count;
    }
    let maps = (0..lanes)
        .map(|l| {
            let (mut u, mut v, mut w) = (u, v, w.chain(l));
            for j in b[l] + common..b[l + 1] {
                let row = rows.step_row(j);
                u.step(&row, false);
                v.step(&row, false);
                w.step(&row, true);
            }
            let ((ue, ud), (ve, vd), (we, wd)) = (u.value(), v.value(), w.value());
            Map {
                t: [[ue, ve], [ud, vd]],
                p: [we, wd],
            }
        })
        .collect();
    let steps = common;
    (maps, LinearPart { steps, u, v })
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lockstep_maps_avx2<R: RowSource>(
    rows: &R,
    b: &[usize],
    keep: Option<&mut [[f64; LANES]]>,
    linear: Option<&LinearPart>,
) -> (Vec<Map>, LinearPart) {
    lockstep_maps(rows, b, keep, linear)
}

fn lockstep_maps_dispatch<R: RowSource>(
    rows: &R,
    b: &[usize],
    keep: Option<&mut [[f64; LANES]]>,
    linear: Option<&LinearPart>,
) -> (Vec<Map>, LinearPart) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { lockstep_maps_avx2(rows, b, keep, linear) };
        }
    }
    lockstep_maps(rows, b, keep, linear)
}

/// The chains of the linear part of a group's maps ([`lockstep_maps`]) after `steps` shared
/// rows: the next group of segments as long starts from them, as its own march would give the
/// same values (the same steps of the same row).
struct LinearPart {
    steps: usize,
    u: Chain,
    v: Chain,
}

/// Linear part of the map of rows `from..to` without load, marched with compensated
/// chains and kept as `hi + lo` (row-major 2 x 2).
fn linear_map<R: RowSource>(rows: &R, from: usize, to: usize) -> Vec<Compensated> {
    let (mut u, mut v) = (Chain::new(1.0, 0.0), Chain::new(0.0, 1.0));
    for j in from..to {
        let row = rows.step_row(j);
        u.step(&row, false);
        v.step(&row, false);
    }
    let c = |hi: f64, lo: f64| {
        let (hi, lo) = two_sum(hi, lo);
        Compensated { hi, lo }
    };
    vec![
        c(u.eta, u.eta_lo),
        c(v.eta, v.eta_lo),
        c(u.delta, u.delta_lo),
        c(v.delta, v.delta_lo),
    ]
}

/// Map of `len` identical rows without load, from a march 16 times shorter
/// ([`step_power`]).
fn shared_map<R: RowSource>(rows: &R, len: usize) -> Map {
    let m = step_power(len, 2, |steps| linear_map(rows, 0, steps));
    Map {
        t: [[m[0].value(), m[1].value()], [m[2].value(), m[3].value()]],
        p: [0.0, 0.0],
    }
}

/// One segment of the final march: start state and where its nodes go.
struct Task<'a> {
    from: usize,
    to: usize,
    x0: (f64, f64),
    /// Physical output slots of nodes from+1 ..= to, in marching order (reversed when the
    /// orientation is).
    out: &'a mut [f64],
    reversed: bool,
    /// Physical index of the node in `out[0]` (and in `dv[0]`, `da[0]`).
    base: usize,
    /// Filled by the march: residual of rows from+2 ..= to-2 and magnitude of nodes
    /// from+1 ..= to-1 (the rest need nodes other tasks write, or that are overwritten).
    res_max: f64,
    x_max: f64,
    /// `sum (x - x)` over the nodes written: zero exactly when all are finite.
    nonfinite: f64,
    /// Velocity and acceleration slots of the same nodes when the march recovers them
    /// (empty otherwise); it fills nodes from+2 ..= to-1, whose neighbours it writes.
    dv: &'a mut [f64],
    da: &'a mut [f64],
    /// As `nonfinite`, for the recovered derivatives.
    der_nonfinite: f64,
    /// Marching-order index of the next node whose derivatives are due (from 1).
    derived: usize,
}

/// What a derivative recovery fused with the march needs: the formulas of the uniform mesh
/// and, for a loaded system, the nodal loads its accelerations take.
#[derive(Clone, Copy, Default)]
struct Central<'a> {
    uc: UniformCentral,
    load: Option<NodalLoad<'a>>,
}

/// Steps of the lockstep march between two derivative passes: a block of every lane's values
/// (16 x 1024 x 8 bytes) stays in the core's cache until its derivatives are taken.
const DERIVATIVE_BLOCK: usize = 1024;

/// Velocity and acceleration of the task's nodes in marching order `derived .. upto` (each
/// has both neighbours written), from the stored values: one contiguous physical run.
#[inline(always)]
fn derive(t: &mut Task, upto: usize, c: &Central) {
    let (j0, j1) = (t.derived, upto);
    if j1 <= j0 {
        return;
    }
    let len = t.out.len();
    let (p0, p1) = if t.reversed {
        (len - j1, len - j0)
    } else {
        (j0, j1)
    };
    let values = t.out[p0 - 1..=p1].windows(3);
    let slots = t.dv[p0..p1].iter_mut().zip(&mut t.da[p0..p1]);
    match c.load {
        None => {
            for (w, (v, a)) in values.zip(slots) {
                let (vi, ai) = c.uc.at(w[0], w[1], w[2]);
                *v = vi;
                *a = ai;
            }
        }
        Some(NodalLoad::Values(f)) => {
            let f = &f[t.base + p0..t.base + p1];
            for ((w, (v, a)), &fi) in values.zip(slots).zip(f) {
                let (vi, ai) = c.uc.at_loaded(w[0], w[1], w[2], fi);
                *v = vi;
                *a = ai;
            }
        }
        Some(f) => {
            // The nodal loads formed from the inputs a block at a time, in one pass first.
            let mut loads = [0.0f64; DERIVATIVE_BLOCK];
            let mut pairs = values.zip(slots);
            for b0 in (p0..p1).step_by(DERIVATIVE_BLOCK) {
                let loads = &mut loads[..DERIVATIVE_BLOCK.min(p1 - b0)];
                f.run(t.base + b0, loads);
                // the block's loads first: zip stops on them without taking a node beyond
                for (&fi, (w, (v, a))) in loads.iter().zip(pairs.by_ref()) {
                    let (vi, ai) = c.uc.at_loaded(w[0], w[1], w[2], fi);
                    *v = vi;
                    *a = ai;
                }
            }
        }
    }
    // Finiteness in a pass of its own over the run just written (in cache), with independent
    // sums: the loops above carry no dependence from node to node.
    t.der_nonfinite += nonfinite_sum(&t.dv[p0..p1]) + nonfinite_sum(&t.da[p0..p1]);
    t.derived = j1;
}

/// `acc[i % 8] = op(acc[i % 8], xs[i])` from `init`: eight independent accumulators, so that
/// the loop carries no dependence from value to value and vectorises.
#[inline(always)]
fn fold8(xs: &[f64], init: f64, op: impl Fn(f64, f64) -> f64) -> [f64; 8] {
    let mut acc = [init; 8];
    let chunks = xs.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a = op(*a, x);
        }
    }
    for (a, &x) in acc.iter_mut().zip(rest) {
        *a = op(*a, x);
    }
    acc
}

/// `sum (x - x)` over `xs`: 0 when every value is finite, else NaN (in any order of summation).
#[inline(always)]
fn nonfinite_sum(xs: &[f64]) -> f64 {
    fold8(xs, 0.0, |a, x| a + (x - x)).iter().sum()
}

#[inline(always)]
fn write(out: &mut [f64], reversed: bool, k: usize, value: f64) {
    if reversed {
        let len = out.len();
        out[len - 1 - k] = value;
    } else {
        out[k] = value;
    }
}

/// Steps whose nodes a lockstep march holds before copying them out (16 KiB).
const SUB_BLOCK: usize = 128;

/// `dst.copy_from_slice(src)` with non-temporal stores where the destination is aligned to 16
/// bytes: values that are not read back soon go to memory without first loading their cache
/// lines. The caller issues the store fence before the values are read by another thread.
#[inline(always)]
fn stream_copy(dst: &mut [f64], src: &[f64]) {
    assert_eq!(dst.len(), src.len());
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_loadu_pd, _mm_stream_pd};
        let head = dst.as_ptr().align_offset(16).min(dst.len());
        dst[..head].copy_from_slice(&src[..head]);
        let pairs = (dst.len() - head) / 2;
        for i in 0..pairs {
            let at = head + 2 * i;
            // SAFETY: at + 2 <= len for both slices; dst + at is 16-byte aligned (head).
            unsafe { _mm_stream_pd(dst.as_mut_ptr().add(at), _mm_loadu_pd(src.as_ptr().add(at))) };
        }
        let tail = head + 2 * pairs;
        dst[tail..].copy_from_slice(&src[tail..]);
    }
    #[cfg(not(target_arch = "x86_64"))]
    dst.copy_from_slice(src);
}

/// [`Chain`]s of LANES independent marches, structure of arrays: one step of all of them
/// vectorises.
#[derive(Clone, Copy, Default)]
struct Lanes {
    eta: [f64; LANES],
    eta_lo: [f64; LANES],
    delta: [f64; LANES],
    delta_lo: [f64; LANES],
}

impl Lanes {
    fn new(eta: f64, delta: f64) -> Self {
        Lanes {
            eta: [eta; LANES],
            delta: [delta; LANES],
            ..Lanes::default()
        }
    }
    /// [`Chain::step`] of every lane with the shared coefficients of `row`, each lane's load
    /// `f[l]` added as the chain adds it (a zero load gives `Chain::step(row, false)`).
    #[inline(always)]
    fn step(&mut self, row: &StepRow, f: &[f64; LANES]) {
        for l in 0..LANES {
            let mut inc = row.gap * (self.delta[l] + self.delta_lo[l])
                - row.sum * (self.eta[l] + self.eta_lo[l]);
            inc += f[l];
            let inc = inc * row.inv_upper;
            let (dn, err) = two_sum(self.delta[l], inc);
            self.delta[l] = dn;
            self.delta_lo[l] += err;
            let (xn, err2) = two_sum(self.eta[l], dn);
            self.eta[l] = xn;
            self.eta_lo[l] += err2 + self.delta_lo[l];
        }
    }
    fn chain(&self, l: usize) -> Chain {
        Chain {
            eta: self.eta[l],
            eta_lo: self.eta_lo[l],
            delta: self.delta[l],
            delta_lo: self.delta_lo[l],
        }
    }
}

/// `f[s][l]`: the load of step `k + s` of lane `l`, whose steps start at row `from[l]`
/// (lanes beyond `from.len()` keep theirs: they march and write nothing). Lane after lane, so
/// that each input is read in order from one place at a time, not from every lane's at once.
#[inline(always)]
fn gather_loads<R: RowSource>(rows: &R, from: &[usize], k: usize, f: &mut [[f64; LANES]]) {
    let mut run = [0.0f64; SUB_BLOCK];
    for (l, &j0) in from.iter().enumerate() {
        for (c, fs) in f.chunks_mut(SUB_BLOCK).enumerate() {
            let run = &mut run[..fs.len()];
            rows.load_run(j0 + k + c * SUB_BLOCK, run);
            for (s, &x) in fs.iter_mut().zip(run.iter()) {
                s[l] = x;
            }
        }
    }
}

/// Compensated state of the lanes of a shared-coefficient march ([`Lanes`]), with the lanes'
/// statistics of the nodes written so far (as the row-by-row march keeps them).
#[derive(Clone, Copy, Default)]
struct Lockstep {
    lanes: Lanes,
    /// The last two nodes written.
    p1: [f64; LANES],
    p2: [f64; LANES],
    rmax: [f64; LANES],
    xmax: [f64; LANES],
    nf: [f64; LANES],
}

impl Lockstep {
    /// Steps `k0..k1` of every lane with the coefficients of `row`, shared by every row, and
    /// each row's own load from `rows`. The nodes of [`SUB_BLOCK`] steps are held
    /// in a small buffer; their statistics are taken there, across the lanes, and then they
    /// are copied to each task's contiguous run. Lanes beyond `tasks` march too and write
    /// nothing. `kept` holds the loads of the steps when the maps just marched them
    /// ([`lockstep_maps`]), else they are gathered from `rows`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn march<R: RowSource, const RES: bool>(
        &mut self,
        row: &StepRow,
        rows: &R,
        tasks: &mut [Task],
        (k0, k1): (usize, usize),
        stream: bool,
        kept: Option<&[[f64; LANES]]>,
    ) {
        let mut ch = self.lanes;
        let mut held = [[0.0f64; LANES]; SUB_BLOCK];
        let mut f = [[0.0f64; LANES]; SUB_BLOCK];
        let mut from = [0usize; LANES];
        for (fr, t) in from.iter_mut().zip(tasks.iter()) {
            *fr = t.from;
        }
        let from = &from[..tasks.len()];
        let mut k = k0;
        while k < k1 {
            let count = SUB_BLOCK.min(k1 - k);
            let f: &[[f64; LANES]] = match kept {
                Some(kept) => &kept[k..k + count],
                None => {
                    gather_loads(rows, from, k, &mut f[..count]);
                    &f[..count]
                }
            };
            for (nodes, fs) in held.iter_mut().zip(f) {
                ch.step(row, fs);
                for l in 0..LANES {
                    nodes[l] = ch.eta[l] + ch.eta_lo[l];
                }
            }
            // Steps 0 and 1 have no row of the task centred behind them.
            let first = 2usize.saturating_sub(k).min(count);
            self.take_stats::<false>(row, &held[..first], &f[..first]);
            self.take_stats::<RES>(row, &held[first..count], &f[first..count]);
            for (l, t) in tasks.iter_mut().enumerate() {
                // The lane's nodes in physical order, then to the task's run.
                let mut col = [0.0f64; SUB_BLOCK];
                let col = &mut col[..count];
                let held = held[..count].iter().map(|nodes| nodes[l]);
                if t.reversed {
                    col.iter_mut().rev().zip(held).for_each(|(o, x)| *o = x);
                } else {
                    col.iter_mut().zip(held).for_each(|(o, x)| *o = x);
                }
                let len = t.out.len();
                let run = if t.reversed {
                    &mut t.out[len - k - count..len - k]
                } else {
                    &mut t.out[k..k + count]
                };
                if stream {
                    stream_copy(run, col);
                } else {
                    run.copy_from_slice(col);
                }
            }
            k += count;
        }
        self.lanes = ch;
    }

    /// The statistics of the held nodes, in marching order, as the row-by-row march takes
    /// them: with `RES` the residual of the row centred one node back, with its load from `f`.
    #[inline(always)]
    fn take_stats<const RES: bool>(
        &mut self,
        row: &StepRow,
        held: &[[f64; LANES]],
        f: &[[f64; LANES]],
    ) {
        let Lockstep {
            mut p1,
            mut p2,
            mut rmax,
            mut xmax,
            mut nf,
            ..
        } = *self;
        for (s, nodes) in held.iter().enumerate() {
            for l in 0..LANES {
                let x = nodes[l];
                if RES {
                    rmax[l] = fmax(rmax[l], row.residual_with(f[s][l], p2[l], p1[l], x));
                }
                xmax[l] = fmax(xmax[l], x.abs());
                nf[l] += x - x;
                p2[l] = p1[l];
                p1[l] = x;
            }
        }
        (self.p1, self.p2, self.rmax, self.xmax, self.nf) = (p1, p2, rmax, xmax, nf);
    }
}

/// Rows of one block of the basis march ([`Basis`]): its two unit responses, as `hi + lo`,
/// take 32 KiB.
const BASIS_ROWS: usize = 1024;

/// The nodes of a block of up to [`BASIS_ROWS`] identical rows without load marched from the
/// unit states `(1, 0)` and `(0, 1)`, and the block's map. Such a march is linear in its
/// start state: each block of a task's nodes is the combination of the two responses with the
/// block's start state as weights, and the next block's start state is the map applied to
/// it, in compensated arithmetic. No lane marches row by row.
///
/// Rounding: the responses and the start states are `hi + lo` (the compensated march's
/// precision). A node is `E u_s + D w_s` formed from them with the two leading products and
/// their sum error-free and the cross terms rounded (the products of two `lo` parts dropped):
/// within O(eps^2) of the node before it is rounded once, as the row-by-row march rounds its
/// state to a node.
struct Basis {
    /// Rows of the block: [`BASIS_ROWS`], or fewer when every task is shorter.
    rows: usize,
    u: [f64; BASIS_ROWS],
    u_lo: [f64; BASIS_ROWS],
    w: [f64; BASIS_ROWS],
    w_lo: [f64; BASIS_ROWS],
    /// Map of the block, row-major: `[[u_eta, w_eta], [u_delta, w_delta]]`.
    t: [Compensated; 4],
}

impl Basis {
    /// The block of `row` for tasks of at most `longest` rows.
    fn of(row: &StepRow, longest: usize) -> Self {
        let rows = longest.clamp(1, BASIS_ROWS);
        let (mut a, mut b) = (Chain::new(1.0, 0.0), Chain::new(0.0, 1.0));
        let (mut u, mut w) = ([0.0f64; BASIS_ROWS], [0.0f64; BASIS_ROWS]);
        let (mut u_lo, mut w_lo) = ([0.0f64; BASIS_ROWS], [0.0f64; BASIS_ROWS]);
        for s in 0..rows {
            a.step(row, false);
            b.step(row, false);
            (u[s], u_lo[s]) = two_sum(a.eta, a.eta_lo);
            (w[s], w_lo[s]) = two_sum(b.eta, b.eta_lo);
        }
        let c = |hi: f64, lo: f64| {
            let (hi, lo) = two_sum(hi, lo);
            Compensated { hi, lo }
        };
        Basis {
            rows,
            u,
            u_lo,
            w,
            w_lo,
            t: [
                c(a.eta, a.eta_lo),
                c(b.eta, b.eta_lo),
                c(a.delta, a.delta_lo),
                c(b.delta, b.delta_lo),
            ],
        }
    }

    /// The start state of the next block from this block's.
    #[inline(always)]
    fn advance(&self, e: Compensated, d: Compensated) -> (Compensated, Compensated) {
        let t = &self.t;
        (t[0].mul(e).plus(t[1].mul(d)), t[2].mul(e).plus(t[3].mul(d)))
    }
}

/// `max |x|` over `xs` (0 when empty), with independent maxima.
#[inline(always)]
fn abs_max(xs: &[f64]) -> f64 {
    fold8(xs, 0.0, |a, x| fmax(a, x.abs()))
        .iter()
        .fold(0.0, |m, &a| fmax(m, a))
}

/// Largest residual of `row` at the rows centred on `xs[1..len - 1]` (0 when there are none),
/// with independent maxima.
#[inline(always)]
fn residual_max(row: &StepRow, xs: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let rows = xs.len().saturating_sub(2);
    let mut s = 0;
    while s + 8 <= rows {
        let w = &xs[s..s + 10];
        for (i, a) in acc.iter_mut().enumerate() {
            *a = fmax(*a, row.residual(w[i], w[i + 1], w[i + 2]));
        }
        s += 8;
    }
    for (a, w) in acc.iter_mut().zip(xs[s..].windows(3)) {
        *a = fmax(*a, row.residual(w[0], w[1], w[2]));
    }
    acc.iter().fold(0.0, |m, &a| fmax(m, a))
}

/// The final march of one task on a uniform mesh without load, block by block from `basis`,
/// with the statistics of [`march_group`]: the residual of rows from+2 ..= to-2, the
/// magnitude of nodes from+1 ..= to-1, the finiteness of all; with `DER` the derivatives of
/// each block's nodes while they are in cache.
#[inline(always)]
fn march_basis<const RES: bool, const DER: bool>(
    row: &StepRow,
    basis: &Basis,
    t: &mut Task,
    uc: &Central,
) {
    let len = t.to - t.from;
    let (mut e, mut d) = (Compensated::new(t.x0.0), Compensated::new(t.x0.1));
    // The block's nodes behind the two before it (marching order).
    let mut buf = [0.0f64; BASIS_ROWS + 2];
    let mut col = [0.0f64; BASIS_ROWS];
    let (mut rmax, mut xmax, mut nf) = (0.0f64, 0.0f64, 0.0f64);
    let mut k0 = 0;
    while k0 < len {
        let m = basis.rows.min(len - k0);
        let (eh, el, dh, dl) = (e.hi, e.lo, d.hi, d.lo);
        let terms = basis
            .u
            .iter()
            .zip(&basis.u_lo)
            .zip(basis.w.iter().zip(&basis.w_lo));
        for (x, ((&u, &ul), (&w, &wl))) in buf[2..m + 2].iter_mut().zip(terms) {
            // The two leading products and their sum error-free, the small terms after.
            let p = eh * u;
            let q = dh * w;
            let (s, se) = two_sum(p, q);
            let tail = se + eh.mul_add(u, -p) + dh.mul_add(w, -q);
            *x = s + (tail + (eh * ul + dh * wl + (el * u + dl * w)));
        }
        // Steps k0 + s with k0 + s <= len - 2 count in the magnitude, and from step 2 on in
        // the residual (of the row centred one step back).
        let counted = m.min((len - 1).saturating_sub(k0));
        xmax = fmax(xmax, abs_max(&buf[2..counted + 2]));
        if RES {
            let first = 2usize.saturating_sub(k0).min(counted);
            rmax = fmax(rmax, residual_max(row, &buf[first..counted + 2]));
        }
        nf += nonfinite_sum(&buf[2..m + 2]);
        let out_len = t.out.len();
        let (run, nodes) = if t.reversed {
            for (o, &x) in col[..m].iter_mut().rev().zip(&buf[2..m + 2]) {
                *o = x;
            }
            (&mut t.out[out_len - k0 - m..out_len - k0], &col[..m])
        } else {
            (&mut t.out[k0..k0 + m], &buf[2..m + 2])
        };
        // Without derivatives nothing reads the nodes back soon: they are streamed.
        if DER {
            run.copy_from_slice(nodes);
            derive(t, k0 + m - 1, uc);
        } else {
            stream_copy(run, nodes);
        }
        (buf[0], buf[1]) = (buf[m], buf[m + 1]);
        k0 += m;
        if k0 < len {
            (e, d) = basis.advance(e, d);
        }
    }
    t.res_max = rmax;
    t.x_max = xmax;
    t.nonfinite = nf;
}

/// March up to LANES tasks: without load on a uniform mesh each from the group's [`Basis`]
/// ([`march_basis`]); else in lockstep, then the longer ones alone. With `RES` the
/// residual of each row is taken at the stored values as they are written; with `DER` (rows
/// that share their coefficients only) the velocity and acceleration of each node once its
/// successor is known. `kept`: the loads of the common steps, from the group's maps
/// ([`lockstep_maps`]; shared coefficients only).
#[inline(always)]
fn march_group<R: RowSource, const RES: bool, const DER: bool>(
    rows: &R,
    tasks: &mut [Task],
    load: bool,
    uc: Central<'_>,
    kept: Option<&[[f64; LANES]]>,
) {
    if R::CONSTANT {
        // Every task's nodes from the two responses of one block of the shared row.
        let row = rows.step_row(tasks[0].from);
        let longest = tasks.iter().map(|t| t.to - t.from).max().unwrap_or(0);
        let basis = Basis::of(&row, longest);
        for t in tasks.iter_mut() {
            march_basis::<RES, DER>(&row, &basis, t, &uc);
        }
        #[cfg(target_arch = "x86_64")]
        if !DER {
            // SAFETY: a store fence has no preconditions (as below).
            unsafe { std::arch::x86_64::_mm_sfence() };
        }
        return;
    }
    let lanes = tasks.len();
    let common = tasks.iter().map(|t| t.to - t.from).min().unwrap_or(0);
    // Lockstep steps stop one short of the shortest task: the last node of a task and the row
    // that needs it are done in the per-lane tails, where their bounds are checked.
    let stop = common.saturating_sub(1);
    let (mut rmax, mut xmax, mut nf) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
    // Stored values of the two previous nodes of each lane.
    let (mut p1, mut p2) = ([0.0f64; LANES], [0.0f64; LANES]);
    let mut chains = [Chain::default(); LANES];
    if R::SHARED {
        // Structure of arrays over the lanes, shared coefficients: the step vectorises.
        // Missing lanes of a short group repeat its last and write nothing.
        let row = rows.step_row(tasks[0].from);
        let mut ls = Lockstep::default();
        for l in 0..LANES {
            let t = &tasks[l.min(lanes - 1)];
            (ls.lanes.eta[l], ls.lanes.delta[l]) = t.x0;
        }
        // In blocks, so that the derivatives of a block's nodes are taken while its values
        // are in cache, one task's contiguous run at a time.
        let mut k0 = 0;
        while k0 < stop {
            let k1 = (k0 + DERIVATIVE_BLOCK).min(stop);
            // Without derivatives nothing reads the nodes back soon: they are streamed.
            ls.march::<R, RES>(&row, rows, tasks, (k0, k1), !DER, kept);
            if DER {
                for t in tasks.iter_mut() {
                    derive(t, k1 - 1, &uc);
                }
            }
            k0 = k1;
        }
        #[cfg(target_arch = "x86_64")]
        if !DER {
            // SAFETY: a store fence has no preconditions; it orders the streamed stores
            // before every later store (the other threads read the nodes after this group).
            unsafe { std::arch::x86_64::_mm_sfence() };
        }
        for l in 0..lanes {
            chains[l] = ls.lanes.chain(l);
            (p1[l], p2[l]) = (ls.p1[l], ls.p2[l]);
            (rmax[l], xmax[l], nf[l]) = (ls.rmax[l], ls.xmax[l], ls.nf[l]);
        }
    } else {
        for (c, t) in chains.iter_mut().zip(tasks.iter()) {
            *c = Chain::new(t.x0.0, t.x0.1);
        }
        for k in 0..stop {
            for l in 0..lanes {
                let r = rows.step_row(tasks[l].from + k);
                chains[l].step(&r, load);
                let x = chains[l].eta + chains[l].eta_lo;
                if RES && k >= 2 {
                    rmax[l] = fmax(rmax[l], r.residual(p2[l], p1[l], x));
                }
                xmax[l] = fmax(xmax[l], x.abs());
                nf[l] += x - x;
                p2[l] = p1[l];
                p1[l] = x;
                write(tasks[l].out, tasks[l].reversed, k, x);
            }
        }
    }
    for l in 0..lanes {
        let t = &mut tasks[l];
        let len = t.to - t.from;
        for k in stop..len {
            let r = rows.step_row(t.from + k);
            chains[l].step(&r, load);
            let x = chains[l].eta + chains[l].eta_lo;
            if k + 2 <= len {
                if RES && k >= 2 {
                    rmax[l] = fmax(rmax[l], r.residual(p2[l], p1[l], x));
                }
                xmax[l] = fmax(xmax[l], x.abs());
            }
            nf[l] += x - x;
            p2[l] = p1[l];
            p1[l] = x;
            write(t.out, t.reversed, k, x);
        }
        if DER && R::SHARED {
            derive(t, len.saturating_sub(1), &uc);
        }
        t.res_max = rmax[l];
        t.x_max = xmax[l];
        t.nonfinite = nf[l];
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn march_group_avx2<R: RowSource, const RES: bool, const DER: bool>(
    rows: &R,
    tasks: &mut [Task],
    load: bool,
    uc: Central<'_>,
    kept: Option<&[[f64; LANES]]>,
) {
    march_group::<R, RES, DER>(rows, tasks, load, uc, kept)
}

fn march_group_dispatch<R: RowSource, const RES: bool, const DER: bool>(
    rows: &R,
    tasks: &mut [Task],
    load: bool,
    uc: Central<'_>,
    kept: Option<&[[f64; LANES]]>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { march_group_avx2::<R, RES, DER>(rows, tasks, load, uc, kept) };
            return;
        }
    }
    march_group::<R, RES, DER>(rows, tasks, load, uc, kept)
}

/// March every group of LANES tasks; with `chained` (the first task's start state) one
/// group after another, each group's start states composed from its maps, marched just
/// before ([`Starts::Chained`]).
fn run_tasks<R: RowSource, const RES: bool, const DER: bool>(
    rows: &R,
    tasks: &mut [Task],
    load: bool,
    parallel: bool,
    uc: Central<'_>,
    chained: Option<(f64, f64)>,
) -> CoreResult<()> {
    if let Some(mut x) = chained {
        let mut b: Vec<usize> = Vec::with_capacity(LANES + 1);
        // The loads of a group's common steps, marched by its maps and read by its march.
        let mut kept: Vec<[f64; LANES]> = Vec::new();
        let keep = R::SHARED && load;
        // The first group's linear part serves every group as long (all but a short last one).
        let mut linear: Option<LinearPart> = None;
        for g in tasks.chunks_mut(LANES) {
            b.clear();
            b.extend(g.iter().map(|t| t.from));
            b.push(g[g.len() - 1].to);
            let maps = if keep {
                let common = g.iter().map(|t| t.to - t.from).min().unwrap_or(0);
                kept.resize(common, [0.0; LANES]);
                if g.len() < LANES {
                    kept.fill([0.0; LANES]); // the lanes beyond the group's load nothing
                }
                let (maps, part) =
                    lockstep_maps_dispatch(rows, &b, Some(&mut kept), linear.as_ref());
                linear.get_or_insert(part);
                maps
            } else {
                maps_of(rows, &b, load, R::CONSTANT, false) // as the two passes form them
            };
            check_maps(&maps)?;
            for (t, m) in g.iter_mut().zip(&maps) {
                t.x0 = x;
                x = advance(m, x)?;
            }
            let kept = if keep { Some(&kept[..]) } else { None };
            march_group_dispatch::<R, RES, DER>(rows, g, load, uc, kept);
        }
        return Ok(());
    }
    // Tasks of equal length sit together so that a group shares its rows' trip count.
    if parallel && tasks.len() > LANES {
        tasks
            .par_chunks_mut(LANES)
            .for_each(|g| march_group_dispatch::<R, RES, DER>(rows, g, load, uc, None));
    } else {
        for g in tasks.chunks_mut(LANES) {
            march_group_dispatch::<R, RES, DER>(rows, g, load, uc, None);
        }
    }
    Ok(())
}

/// Segment boundaries b_0 = first < ... < b_K = n for the rows first..n-1.
/// The segmentation depends only on the problem, never on the threads, so that results are
/// identical however many threads run them.
///
/// With `chained` (a loaded initial value problem on a uniform mesh) the segments are at most
/// [`CHAINED_SEGMENT_ROWS`] long, however many that makes: the start states are composed
/// forwards, one segment after another, and no reduced system is solved.
fn segment_bounds(sys: &ModalSystem, first: usize, chained: bool) -> Vec<usize> {
    let n = sys.n_elements();
    let rows = n.saturating_sub(first);
    let c = sys.coef;
    let h = sys.mesh.horizon() / n as f64;
    // Fastest decay rate of the homogeneous solutions (marching runs the decaying way).
    let a = c.damping.abs() / (2.0 * c.mass);
    let disc = a * a - c.stiffness / c.mass;
    let rate = if disc > 0.0 { a + disc.sqrt() } else { a };
    let by_decay = if rate > 0.0 {
        ((SEGMENT_DECAY / (rate * h)) as usize).max(64)
    } else {
        usize::MAX
    };
    let want = (rows / MIN_SEGMENT_ROWS).clamp(1, MAX_SEGMENTS);
    let mut len = rows.div_ceil(want).max(1).min(by_decay);
    if rows.div_ceil(len) > MAX_SEGMENTS * 16 {
        len = rows.div_ceil(MAX_SEGMENTS * 16);
    }
    if chained {
        len = len.min(CHAINED_SEGMENT_ROWS);
    }
    // Whole groups of LANES segments keep every lane busy.
    let count = rows.div_ceil(len);
    if count > LANES {
        len = rows.div_ceil(count.div_ceil(LANES) * LANES).max(1);
    }
    let k = rows.div_ceil(len).max(1);
    (0..=k).map(|i| (first + i * len).min(n)).collect()
}

/// Transfer maps of every segment.
fn maps_of<R: RowSource>(
    rows: &R,
    bounds: &[usize],
    load: bool,
    shared: bool,
    parallel: bool,
) -> Vec<Map> {
    let k = bounds.len() - 1;
    if shared {
        // Uniform mesh without load: all full segments share one map; the last may be shorter.
        let full = shared_map(rows, bounds[1] - bounds[0]);
        let last_len = bounds[k] - bounds[k - 1];
        let last = if last_len == bounds[1] - bounds[0] {
            full
        } else {
            shared_map(rows, last_len)
        };
        let mut v = vec![full; k];
        v[k - 1] = last;
        return v;
    }
    if R::SHARED && load {
        // Shared coefficients with a load: LANES segments' maps marched in lockstep; one after
        // another, the first group's linear part serves the groups as long.
        let groups: Vec<&[usize]> = (0..k)
            .step_by(LANES)
            .map(|s| &bounds[s..=(s + LANES).min(k)])
            .collect();
        if parallel {
            let maps: Vec<Vec<Map>> = groups
                .par_iter()
                .map(|b| lockstep_maps_dispatch(rows, b, None, None).0)
                .collect();
            return maps.concat();
        }
        let mut linear: Option<LinearPart> = None;
        let mut maps = Vec::with_capacity(k);
        for b in groups {
            let (m, part) = lockstep_maps_dispatch(rows, b, None, linear.as_ref());
            linear.get_or_insert(part);
            maps.extend(m);
        }
        return maps;
    }
    if parallel {
        (0..k)
            .into_par_iter()
            .map(|s| segment_map(rows, bounds[s], bounds[s + 1], load))
            .collect()
    } else {
        (0..k)
            .map(|s| segment_map(rows, bounds[s], bounds[s + 1], load))
            .collect()
    }
}

fn check_maps(maps: &[Map]) -> CoreResult<()> {
    if maps.iter().any(|m| {
        m.t.iter()
            .flatten()
            .chain(m.p.iter())
            .any(|x| !x.is_finite())
    }) {
        return Err(CoreError::Overflow {
            message: "a segment transfer map overflowed float64".into(),
        });
    }
    Ok(())
}

/// The disjoint physical ranges of `x` that the segments write, in segment order: segment s
/// owns oriented nodes b_s+1 ..= b_{s+1} (physical n - j for oriented j when reversed).
fn segment_pieces<'a>(x: &'a mut [f64], bounds: &[usize], reversed: bool) -> Vec<&'a mut [f64]> {
    let n = x.len() - 1;
    let k = bounds.len() - 1;
    let mut pieces: Vec<&mut [f64]> = Vec::with_capacity(k);
    if reversed {
        let (_, mut rest) = x.split_at_mut(n - bounds[k]);
        for s in (0..k).rev() {
            let (piece, tail) = rest.split_at_mut(bounds[s + 1] - bounds[s]);
            pieces.push(piece);
            rest = tail;
        }
        pieces.reverse();
    } else {
        let (_, mut rest) = x.split_at_mut(bounds[0] + 1);
        for s in 0..k {
            let (piece, tail) = rest.split_at_mut(bounds[s + 1] - bounds[s]);
            pieces.push(piece);
            rest = tail;
        }
    }
    pieces
}

/// Velocity and acceleration buffers the march fills as it writes the nodal values (central
/// differences on a uniform mesh, with the nodal load in the acceleration of a loaded system;
/// see [`UniformCentral`]).
pub(crate) struct MarchDerivatives<'a> {
    pub(crate) v: &'a mut [f64],
    pub(crate) a: &'a mut [f64],
}

/// The start states of the final march's segments.
#[derive(Clone, Copy)]
enum Starts<'a> {
    /// Every segment's, known ahead (from the reduced system, or composed from all maps).
    Known(&'a [(f64, f64)]),
    /// The first segment's: an initial value problem with shared row coefficients, whose
    /// groups of LANES segments are taken one after another, each group's maps marched just
    /// before its final march and its start states composed from them on the way. The load
    /// values are read from memory once: the final march takes the loads the group's maps
    /// formed. The same steps, loads, maps and compositions as [`Starts::Known`] with every map
    /// ahead.
    Chained((f64, f64)),
}

/// The state after segment map `m` from state `x`, or an overflow error.
fn advance(m: &Map, x: (f64, f64)) -> CoreResult<(f64, f64)> {
    let y = (
        m.t[0][0] * x.0 + m.t[0][1] * x.1 + m.p[0],
        m.t[1][0] * x.0 + m.t[1][1] * x.1 + m.p[1],
    );
    if !(y.0.is_finite() && y.1.is_finite()) {
        return Err(CoreError::Overflow {
            message: "the initial value solution overflows float64".into(),
        });
    }
    Ok(y)
}

/// Final march of every segment from its start state, writing nodes b_k+1 ..= b_{k+1}, and
/// with `der` their derivatives (all but the two end nodes of each segment). Returns the
/// per-task statistics combined (partial: see [`Task`]) and, with `der`, whether every
/// derivative written is finite; with [`Starts::Chained`] the error of an overflowing map or
/// start state instead (the segments before it written).
#[allow(clippy::too_many_arguments)]
fn final_march<R: RowSource>(
    rows: &R,
    bounds: &[usize],
    starts: Starts<'_>,
    eta: &mut [f64],
    reversed: bool,
    load: bool,
    parallel: bool,
    residual: bool,
    der: Option<(&mut MarchDerivatives, Central<'_>)>,
) -> CoreResult<(MarchStats, bool)> {
    let k = bounds.len() - 1;
    let n = eta.len() - 1;
    let outs = segment_pieces(eta, bounds, reversed);
    let fused = der.is_some();
    let (dvs, das, uc) = match der {
        Some((d, uc)) => (
            segment_pieces(d.v, bounds, reversed),
            segment_pieces(d.a, bounds, reversed),
            uc,
        ),
        None => (Vec::new(), Vec::new(), Central::default()),
    };
    let mut dvs = dvs.into_iter();
    let mut das = das.into_iter();
    let mut tasks: Vec<Task> = Vec::with_capacity(k);
    for (s, out) in outs.into_iter().enumerate() {
        tasks.push(Task {
            from: bounds[s],
            to: bounds[s + 1],
            x0: match starts {
                Starts::Known(x) => x[s],
                Starts::Chained(_) => (0.0, 0.0),
            },
            out,
            reversed,
            base: if reversed {
                n - bounds[s + 1]
            } else {
                bounds[s] + 1
            },
            res_max: 0.0,
            x_max: 0.0,
            nonfinite: 0.0,
            dv: dvs.next().unwrap_or_default(),
            da: das.next().unwrap_or_default(),
            der_nonfinite: 0.0,
            derived: 1,
        });
    }
    let chained = match starts {
        Starts::Known(_) => None,
        Starts::Chained(x) => Some(x),
    };
    match (residual, fused) {
        (true, true) => run_tasks::<R, true, true>(rows, &mut tasks, load, parallel, uc, chained),
        (true, false) => run_tasks::<R, true, false>(rows, &mut tasks, load, parallel, uc, chained),
        (false, true) => run_tasks::<R, false, true>(rows, &mut tasks, load, parallel, uc, chained),
        (false, false) => {
            run_tasks::<R, false, false>(rows, &mut tasks, load, parallel, uc, chained)
        }
    }?;
    let stats = tasks.iter().fold(
        MarchStats {
            res_max: if residual { 0.0 } else { f64::NAN },
            x_max: 0.0,
            finite: true,
        },
        |acc, t| MarchStats {
            res_max: fmax(acc.res_max, t.res_max),
            x_max: fmax(acc.x_max, t.x_max),
            finite: acc.finite && t.nonfinite == 0.0,
        },
    );
    Ok((stats, tasks.iter().all(|t| t.der_nonfinite == 0.0)))
}

/// The derivatives the march could not recover, from the stored values with the recovery's own
/// formulas: oriented nodes 0, 1, n - 1, n and the two end nodes of every segment. O(segments)
/// work. Returns whether they are finite.
fn complete_derivatives(
    sys: &ModalSystem,
    bounds: &[usize],
    rate: Option<f64>,
    eta: &[f64],
    der: &mut MarchDerivatives,
    node: impl Fn(usize) -> usize,
) -> bool {
    let n = sys.n_elements();
    let rec = Recovery::new(sys, Derivatives::Central, rate, eta);
    let mut finite = true;
    let mut one = |j: usize| {
        let i = node(j);
        finite &= rec.chunk(i, eta, &mut der.v[i..=i], &mut der.a[i..=i]);
    };
    for j in [0, 1, n - 1, n] {
        one(j);
    }
    for w in bounds.windows(2) {
        one(w[0] + 1);
        one(w[1]);
    }
    finite
}

/// Complete the march's statistics with what it left out: rows b_s, b_s + 1 and b_{s+1} - 1
/// of every segment (they need nodes written by the neighbouring segment, or set after the
/// march) and the nodes b_s (and 0, 1), all read back from `eta`. `node` maps marching to
/// physical indices. O(segments) work.
fn complete_stats(
    sys: &ModalSystem,
    bounds: &[usize],
    eta: &[f64],
    node: impl Fn(usize) -> usize,
    mut stats: MarchStats,
    residual: bool,
) -> MarchStats {
    let n = sys.n_elements();
    let k = bounds.len() - 1;
    let mut look = |j: usize| {
        let x = eta[node(j)];
        stats.x_max = fmax(stats.x_max, x.abs());
        stats.finite &= x.is_finite();
    };
    look(0);
    look(1);
    for &b in &bounds[1..] {
        look(b);
    }
    if residual {
        for s in 0..k {
            for j in [bounds[s], bounds[s] + 1, bounds[s + 1].saturating_sub(1)] {
                if (1..n).contains(&j) {
                    stats.res_max = fmax(stats.res_max, interior_residual(sys, node(j), eta));
                }
            }
        }
    }
    stats
}

/// Every row of the march is the same: uniform mesh, no load, two elements or more.
fn shared_rows(sys: &ModalSystem) -> bool {
    matches!(sys.mesh, Mesh::Uniform { .. }) && !sys.has_load() && sys.n_elements() >= 2
}

/// What the march recovers with the nodal values when asked: the derivatives' formulas when
/// the rows share their coefficients, and the nodal loads of a loaded system's accelerations
/// (else the caller recovers them in a pass of its own).
fn fused_central<'a>(
    sys: &ModalSystem<'a>,
    der: &Option<&mut MarchDerivatives>,
) -> Option<Central<'a>> {
    if der.is_none() {
        return None;
    }
    let uc = UniformCentral::of(sys)?;
    if shared_rows(sys) {
        Some(Central { uc, load: None })
    } else if uniform_loaded(sys).is_some() {
        // the accelerations need the nodal loads (a solve that recovers them has them)
        sys.nodal_load().map(|f| Central { uc, load: Some(f) })
    } else {
        None
    }
}

/// Row sources for a system, by kind, handed to `body`.
macro_rules! dispatch_rows {
    ($sys:expr, $reversed:expr, |$rows:ident, $shared:ident| $body:expr) => {{
        if shared_rows($sys) {
            let r = orient($sys.interior_row(1), $reversed);
            let $rows = UniformRows(StepRow::of(r, 0.0));
            let $shared = true;
            $body
        } else if let Some(loads) = uniform_loaded($sys) {
            let r = orient($sys.interior_row(1), $reversed);
            let $rows = UniformLoadedRows {
                row: StepRow::of(r, 0.0),
                loads,
                n: $sys.n_elements(),
                reversed: $reversed,
            };
            let $shared = false;
            $body
        } else {
            let $rows = GeneralRows {
                sys: $sys,
                n: $sys.n_elements(),
                reversed: $reversed,
            };
            let $shared = false;
            $body
        }
    }};
}

/// What a segmented solve returns: its report, the statistics of the march, and whether the
/// derivatives asked for were recovered by it (`Some(all finite)`) or are left to the caller.
pub(crate) type Segmented = (SolveReport, MarchStats, Option<bool>);

/// The two-point problem `eta(t1) = start`, `eta(t2) = end` by segmented marching. With
/// `residual` the statistics carry the interior rows' largest residual, computed as the
/// nodes are written; with `der` the march may recover the central derivatives too.
pub(crate) fn solve_boundary_segmented(
    sys: &ModalSystem,
    start: f64,
    end: f64,
    eta: &mut [f64],
    mut der: Option<&mut MarchDerivatives>,
    parallel: bool,
    residual: bool,
) -> CoreResult<Segmented> {
    let n = sys.n_elements();
    let reversed = sys.coef.damping < 0.0;
    let node = |j: usize| if reversed { n - j } else { j };
    let (near, far) = if reversed { (end, start) } else { (start, end) };
    let load = sys.has_load();
    if n == 1 {
        eta[node(0)] = near;
        eta[node(1)] = far;
        let stats = complete_stats(sys, &[1], eta, node, empty_stats(residual), residual);
        return Ok((report(1.0), stats, None));
    }
    let bounds = segment_bounds(sys, 1, false);
    let k = bounds.len() - 1;
    let maps = dispatch_rows!(sys, reversed, |rows, shared| maps_of(
        &rows, &bounds, load, shared, parallel
    ));
    check_maps(&maps)?;

    // Reduced system: unknowns X_s = 2^{e_s} Y_s, s = 0..K (2 each), solved for Y (see
    // [`envelope`]); rows BC0, segments, BCN.
    let e = reduced_exponents(sys, &bounds, &maps, reversed, load);
    let size = 2 * (k + 1);
    let mut a = Banded::zeros(size, 2, 2)?;
    let mut rhs = vec![0.0; size];
    a.set(0, 0, 1.0); // eta_0 = eta_1 - Delta_0 = near (e_0 = 0)
    a.set(0, 1, -1.0);
    rhs[0] = near;
    for (s, m) in maps.iter().enumerate() {
        // X_{s+1} - T X_s = p  ->  Y_{s+1} - 2^{e_s - e_{s+1}} T Y_s = 2^{-e_{s+1}} p
        let down = e[s] - e[s + 1];
        for i in 0..2 {
            let r = 1 + 2 * s + i;
            a.set(r, 2 * s, -envelope::times_pow2(m.t[i][0], down));
            a.set(r, 2 * s + 1, -envelope::times_pow2(m.t[i][1], down));
            a.set(r, 2 * s + 2 + i, 1.0);
            rhs[r] = envelope::times_pow2(m.p[i], -e[s + 1]);
        }
    }
    a.set(size - 1, 2 * k, 1.0);
    rhs[size - 1] = envelope::times_pow2(far, -e[k]);
    a.solve_in_place(&mut rhs)?;
    for (s, &es) in e.iter().enumerate() {
        rhs[2 * s] = envelope::times_pow2(rhs[2 * s], es);
        rhs[2 * s + 1] = envelope::times_pow2(rhs[2 * s + 1], es);
    }

    let c = sys.coef;
    let oscillatory = c.damping * c.damping < 4.0 * c.mass * c.stiffness;
    // Real characteristic roots: the near-pinned solution has no zero, the problem is never
    // singular; the indicator below is for oscillatory modes.
    let condition = if oscillatory {
        condition_indicator(sys, &bounds, &maps)?
    } else {
        1.0
    };
    let starts: Vec<(f64, f64)> = (0..k).map(|s| (rhs[2 * s], rhs[2 * s + 1])).collect();
    eta[node(0)] = near;
    eta[node(1)] = starts[0].0;
    let central = fused_central(sys, &der);
    let fused = central.and_then(|uc| der.as_deref_mut().map(|d| (d, uc)));
    let (stats, der_finite) = dispatch_rows!(sys, reversed, |rows, _shared| final_march(
        &rows,
        &bounds,
        Starts::Known(&starts),
        eta,
        reversed,
        load,
        parallel,
        residual,
        fused
    ))?;
    eta[node(n)] = far;
    let stats = complete_stats(sys, &bounds, eta, node, stats, residual);
    let filled = match (central, der) {
        (Some(_), Some(d)) => {
            Some(der_finite & complete_derivatives(sys, &bounds, None, eta, d, node))
        }
        _ => None,
    };
    Ok((report(condition), stats, filled))
}

/// Exponents of the reduced system's scales: the slowest homogeneous solution of the mode in
/// marching orientation, `e^{mu t}`, and each segment's load response.
fn reduced_exponents(
    sys: &ModalSystem,
    bounds: &[usize],
    maps: &[Map],
    reversed: bool,
    load: bool,
) -> Vec<i64> {
    let n = sys.n_elements();
    let c = sys.coef;
    let a = c.damping.abs() / (2.0 * c.mass);
    let disc = a * a - c.stiffness / c.mass;
    let mu = if disc > 0.0 { -(a - disc.sqrt()) } else { -a };
    let time = |j: usize| sys.mesh.node(if reversed { n - j } else { j });
    let spans: Vec<f64> = bounds
        .windows(2)
        .map(|w| (time(w[1]) - time(w[0])).abs())
        .collect();
    let sizes: Vec<f64> = if load {
        maps.iter()
            .map(|m| m.p[0].abs().max(m.p[1].abs()))
            .collect()
    } else {
        Vec::new()
    };
    envelope::exponents(mu, &spans, &sizes)
}

fn empty_stats(residual: bool) -> MarchStats {
    MarchStats {
        res_max: if residual { 0.0 } else { f64::NAN },
        x_max: 0.0,
        finite: true,
    }
}

/// The initial value problem by segmented marching: the start states of the segments follow
/// from the initial state through the transfer maps.
pub(crate) fn solve_initial_segmented(
    sys: &ModalSystem,
    value: f64,
    rate: f64,
    eta: &mut [f64],
    mut der: Option<&mut MarchDerivatives>,
    parallel: bool,
    residual: bool,
) -> CoreResult<Segmented> {
    let n = sys.n_elements();
    let load = sys.has_load();
    let (s0, r0, f0) = sys.first_row();
    let d0 = (f0 - sys.coef.mass * rate - r0 * value) / s0;
    let (e1, e1_lo) = two_sum(value, d0);
    eta[0] = value;
    eta[1] = e1 + e1_lo;
    if n == 1 {
        let stats = complete_stats(sys, &[1], eta, |j| j, empty_stats(residual), residual);
        return Ok((marching_report(), stats, None));
    }
    // A loaded march on a uniform mesh: short segments, whose maps are marched group by group
    // just before the group's final march when the segments run on this thread alone.
    let chained = uniform_loaded(sys).is_some();
    let bounds = segment_bounds(sys, 1, chained);
    let x = (e1 + e1_lo, d0);
    let one_pass = chained && !parallel;
    let mut starts = Vec::new();
    if !one_pass {
        let maps = dispatch_rows!(sys, false, |rows, shared| maps_of(
            &rows, &bounds, load, shared, parallel
        ));
        starts.reserve(maps.len());
        let mut x = x;
        // Group by group, as the one pass meets them: the same error whichever runs.
        for group in maps.chunks(LANES) {
            check_maps(group)?;
            for m in group {
                starts.push(x);
                x = advance(m, x)?;
            }
        }
    }
    let starts = if one_pass {
        Starts::Chained(x)
    } else {
        Starts::Known(&starts)
    };
    let central = fused_central(sys, &der);
    let fused = central.and_then(|uc| der.as_deref_mut().map(|d| (d, uc)));
    let (stats, der_finite) = dispatch_rows!(sys, false, |rows, _shared| final_march(
        &rows, &bounds, starts, eta, false, load, parallel, residual, fused
    ))?;
    let stats = complete_stats(sys, &bounds, eta, |j| j, stats, residual);
    let filled = match (central, der) {
        (Some(_), Some(d)) => {
            Some(der_finite & complete_derivatives(sys, &bounds, Some(rate), eta, d, |j| j))
        }
        _ => None,
    };
    Ok((marching_report(), stats, filled))
}

/// Near-singularity of the two-point problem: the near-pinned homogeneous solution u
/// (eta_0 = 0, Delta_0 = 1) with its decay envelope removed; nu = |u(t2)| h omega_d is
/// |sin(omega_d T)| on a uniform mesh and vanishes at a singular horizon.
fn condition_indicator(sys: &ModalSystem, bounds: &[usize], maps: &[Map]) -> CoreResult<f64> {
    let n = sys.n_elements();
    let m = sys.coef.mass;
    let alpha = sys.coef.damping.abs() / (2.0 * m);
    let omega_d = (sys.coef.stiffness / m - alpha * alpha).max(0.0).sqrt();
    let h_mean = sys.mesh.horizon() / n as f64;
    let mut x = [1.0f64, 1.0];
    for (s, mp) in maps.iter().enumerate() {
        let span = h_mean * (bounds[s + 1] - bounds[s]) as f64;
        let grow = (alpha * span).exp();
        x = [
            grow * (mp.t[0][0] * x[0] + mp.t[0][1] * x[1]),
            grow * (mp.t[1][0] * x[0] + mp.t[1][1] * x[1]),
        ];
    }
    let nu = (x[0] * (alpha * h_mean).exp()).abs() * h_mean * omega_d.max(1.0 / sys.mesh.horizon());
    let condition = if nu >= 1.0 { 1.0 } else { 1.0 / nu };
    if !condition.is_finite() || nu < 16.0 * f64::EPSILON {
        return Err(CoreError::Singular {
            row: n - 1,
            message: "the horizon makes the two-point problem singular (omega_d (t2 - t1) a multiple of pi)".into(),
        });
    }
    Ok(condition)
}

fn report(condition: f64) -> SolveReport {
    SolveReport {
        solver: SolverKind::Shooting,
        from_end: false,
        interchanges: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
        condition_estimate: condition,
    }
}

fn marching_report() -> SolveReport {
    SolveReport {
        solver: SolverKind::Marching,
        from_end: false,
        interchanges: 0,
        min_pivot_ratio: f64::INFINITY,
        scaled_residual: f64::NAN,
        condition_estimate: f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::ModalCoefficients;

    fn sys(n: usize) -> ModalSystem<'static> {
        ModalSystem::new(
            ModalCoefficients {
                mass: 1.0,
                damping: 1.0061,
                stiffness: 7.4789,
            },
            Mesh::Uniform {
                t1: 0.0,
                t2: 5.0,
                n_elements: n,
            },
            None,
        )
        .unwrap()
    }

    #[test]
    fn parallel_and_sequential_agree_bitwise() {
        let s = sys(300_000);
        let mut a = vec![0.0; 300_001];
        let mut b = vec![0.0; 300_001];
        let sa = solve_boundary_segmented(&s, 1.0, 0.2, &mut a, None, true, true).unwrap();
        let sb = solve_boundary_segmented(&s, 1.0, 0.2, &mut b, None, false, true).unwrap();
        assert_eq!(a, b);
        // Debug output is exact for f64 and, unlike ==, equal for two NaN residuals.
        assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
        let sa = solve_initial_segmented(&s, 1.0, 0.2, &mut a, None, true, true).unwrap();
        let sb = solve_initial_segmented(&s, 1.0, 0.2, &mut b, None, false, true).unwrap();
        assert_eq!(a, b);
        // Debug output is exact for f64 and, unlike ==, equal for two NaN residuals.
        assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
    }

    #[test]
    fn streamed_copies_equal_plain_copies_at_every_alignment() {
        let src: Vec<f64> = (0..40).map(|i| i as f64 * 0.5 - 3.0).collect();
        for start in 0..4 {
            for len in 0..24 {
                let mut dst = vec![f64::NAN; 32];
                stream_copy(&mut dst[start..start + len], &src[..len]);
                assert_eq!(&dst[start..start + len], &src[..len]);
                let outside = dst[..start].iter().chain(&dst[start + len..]);
                assert!(outside.into_iter().all(|x| x.is_nan()));
            }
        }
    }

    /// A loaded system's rows with the row-by-row path forced (not shared): the march each
    /// lockstep path must reproduce.
    struct RowByRow<'a>(UniformLoadedRows<'a>);

    impl RowSource for RowByRow<'_> {
        const CONSTANT: bool = false;
        const SHARED: bool = false;
        fn step_row(&self, j: usize) -> StepRow {
            self.0.step_row(j)
        }
    }

    fn loaded_values(n: usize, q: usize) -> (Vec<f64>, Vec<f64>) {
        let f = |t: f64| (3.1 * t).sin() + 0.3 * (11.0 * t).cos() + 0.1;
        let h = 5.0 / n as f64;
        let nodal = (0..=n).map(|i| f(i as f64 * h)).collect();
        let gauss = (0..n * q)
            .map(|g| f(((g / q) as f64 + (g % q) as f64 / q as f64 + 0.25) * h))
            .collect();
        (nodal, gauss)
    }

    /// `sys(n)`'s coefficients on its mesh with the nodal load `nodal`, elements of `order`,
    /// and with `gauss` the load at their Gauss points.
    fn loaded_sys<'a>(
        n: usize,
        order: usize,
        nodal: &'a [f64],
        gauss: Option<&'a [f64]>,
    ) -> ModalSystem<'a> {
        let base = sys(n);
        ModalSystem::new(base.coef, base.mesh, Some(nodal))
            .and_then(|s| s.with_order(order))
            .and_then(|s| s.with_gauss_load(gauss))
            .unwrap()
    }

    /// Identical rows without load through the row-by-row march (neither constant nor
    /// shared): the march the basis march must reproduce.
    struct RowByRowConstant(StepRow);

    impl RowSource for RowByRowConstant {
        const CONSTANT: bool = false;
        const SHARED: bool = false;
        fn step_row(&self, _j: usize) -> StepRow {
            self.0
        }
    }

    #[test]
    fn the_basis_march_equals_the_row_by_row_march_to_rounding() {
        // An oscillating mode (the paper's), an undamped one and an overdamped one whose fast
        // solution decays e^-12.8 over a block; orders 1-3; both orientations; segments of
        // 1 to 3 rows, of a block and one row either side, of one and two blocks exactly, and
        // longer than several blocks; and a group of tasks all shorter than a block (a shorter
        // basis).
        let eps = f64::EPSILON;
        let cases: [(usize, &[usize]); 2] = [
            (
                20_000,
                &[1, 2, 4, 7, 1030, 2053, 3078, 4102, 6150, 9000, 9001, 20_000],
            ),
            (1_000, &[1, 2, 4, 7, 300, 1_000]),
        ];
        for (n, bounds) in cases {
            for (damping, stiffness) in [(1.0061, 7.4789), (0.0, 7.4789), (50.0, 7.4789)] {
                for order in 1..=3 {
                    let base = sys(n);
                    let mut coef = base.coef;
                    (coef.damping, coef.stiffness) = (damping, stiffness);
                    let s = ModalSystem::new(coef, base.mesh, None)
                        .and_then(|s| s.with_order(order))
                        .unwrap();
                    for reversed in [false, true] {
                        let row = StepRow::of(orient(s.interior_row(1), reversed), 0.0);
                        let starts: Vec<(f64, f64)> = (0..bounds.len() - 1)
                            .map(|i| (1.0 - 0.3 * i as f64, 1e-3 * (i as f64 - 4.0)))
                            .collect();
                        for residual in [false, true] {
                            let march = |basis: bool, eta: &mut [f64]| {
                                let starts = Starts::Known(&starts);
                                if basis {
                                    let rows = UniformRows(row);
                                    final_march(
                                        &rows, bounds, starts, eta, reversed, false, true,
                                        residual, None,
                                    )
                                } else {
                                    let rows = RowByRowConstant(row);
                                    final_march(
                                        &rows, bounds, starts, eta, reversed, false, false,
                                        residual, None,
                                    )
                                }
                                .unwrap()
                                .0
                            };
                            let (mut a, mut b) = (vec![0.0; n + 1], vec![0.0; n + 1]);
                            let sa = march(true, &mut a);
                            let sb = march(false, &mut b);
                            // A node is E u + D w formed in twice the precision and rounded
                            // once, as the chain rounds its state; the start states composed
                            // block by block differ from the chain's by a few eps of the state
                            // (measured: at most 5.5 eps, marching the growing way).
                            let tol = 16.0 * eps * sb.x_max;
                            let worst = a
                                .iter()
                                .zip(&b)
                                .map(|(x, y)| (x - y).abs())
                                .fold(0.0, f64::max);
                            assert!(worst <= tol, "{worst:e} > {tol:e} ({damping}, {order})");
                            assert!(sa.finite && sb.finite);
                            // The statistics are those of the values written, over each task's
                            // own nodes from+1 ..= to-1 and rows from+2 ..= to-2 (the others
                            // need nodes of other tasks): recomputed here, bit for bit.
                            let at = |j: usize| if reversed { a[n - j] } else { a[j] };
                            let (mut xm, mut rm) = (0.0f64, 0.0f64);
                            for w in bounds.windows(2) {
                                for j in w[0] + 1..w[1] {
                                    xm = xm.max(at(j).abs());
                                }
                                for j in w[0] + 2..w[1].saturating_sub(1) {
                                    rm = rm.max(row.residual(at(j - 1), at(j), at(j + 1)));
                                }
                            }
                            assert_eq!(sa.x_max.to_bits(), xm.to_bits());
                            assert_eq!(
                                sa.res_max.to_bits(),
                                if residual { rm } else { 0.0 }.to_bits()
                            );
                            // With derivatives: the same values, and every node inside a segment
                            // derived from them.
                            let uc = UniformCentral::of(&s).unwrap();
                            let mut c = vec![0.0; n + 1];
                            let (mut v, mut acc) = (vec![f64::NAN; n + 1], vec![f64::NAN; n + 1]);
                            let mut d = MarchDerivatives {
                                v: &mut v,
                                a: &mut acc,
                            };
                            let sc = final_march(
                                &UniformRows(row),
                                bounds,
                                Starts::Known(&starts),
                                &mut c,
                                reversed,
                                false,
                                true,
                                residual,
                                Some((&mut d, Central { uc, load: None })),
                            )
                            .unwrap();
                            assert_eq!(a, c);
                            assert_eq!(format!("{sa:?}"), format!("{:?}", sc.0));
                            assert!(sc.1);
                            for w in bounds.windows(2) {
                                for j in w[0] + 2..w[1] {
                                    let i = if reversed { n - j } else { j };
                                    let (vi, ai) = uc.at(c[i - 1], c[i], c[i + 1]);
                                    assert_eq!((v[i], acc[i]), (vi, ai), "node {i}");
                                }
                            }
                        }
                    }
                }
            }
        }
        // A start state that overflows part way: not finite, as the row-by-row march finds.
        let n = 20_000;
        let row = StepRow::of(sys(n).interior_row(1), 0.0);
        let bounds = [1, 3000, n];
        let starts = [(1e307, 1e306), (0.0, 0.0)];
        let mut eta = vec![0.0; n + 1];
        let (st, _) = final_march(
            &UniformRows(row),
            &bounds,
            Starts::Known(&starts),
            &mut eta,
            false,
            false,
            true,
            true,
            None,
        )
        .unwrap();
        assert!(!st.finite);
    }

    #[test]
    fn uniform_loads_are_the_interior_loads() {
        for order in 1..=3 {
            let n = 37;
            let (nodal, gauss) = loaded_values(n, order + 1);
            for with_gauss in [false, true] {
                let s = loaded_sys(n, order, &nodal, with_gauss.then_some(&gauss[..]));
                let loads = s.uniform_loads().unwrap();
                for i in 1..n {
                    assert_eq!(loads.row(i).to_bits(), s.interior_load(i).to_bits());
                }
                // Runs of rows, forwards and backwards, as the lockstep gathers them.
                let mut run = vec![0.0; 9];
                loads.run(3, false, &mut run);
                for (j, x) in run.iter().enumerate() {
                    assert_eq!(x.to_bits(), s.interior_load(3 + j).to_bits());
                }
                loads.run(n - 2, true, &mut run);
                for (j, x) in run.iter().enumerate() {
                    assert_eq!(x.to_bits(), s.interior_load(n - 2 - j).to_bits());
                }
            }
        }
        assert!(sys(5).uniform_loads().is_none());
    }

    #[test]
    fn uniform_loads_from_inputs_are_the_interior_loads() {
        // Loads formed from two inputs (a ground input's z and z'), orders 1-3: runs across
        // several blocks of the run (and a partial one), forwards and backwards, and the
        // lane-by-lane gather of a group's loads, against the rows one at a time.
        let n = 3000;
        for order in 1..=3 {
            let q = crate::assembly::gauss_points_per_element(order);
            let (_, ga) = loaded_values(n, q);
            let gb: Vec<f64> = ga.iter().map(|x| 0.3 * x * x - 0.7).collect();
            let planes: [&[f64]; 2] = [&ga, &gb];
            let weights = [1.5e5, -800.0];
            let base = sys(n);
            let s = ModalSystem::new(base.coef, base.mesh, None)
                .and_then(|s| s.with_order(order))
                .and_then(|s| {
                    s.with_load_inputs(Some(crate::assembly::LoadInputs {
                        gauss: &planes,
                        nodal: None,
                        weights: &weights,
                    }))
                })
                .unwrap();
            let loads = s.uniform_loads().unwrap();
            for i in 1..n {
                assert_eq!(loads.row(i).to_bits(), s.interior_load(i).to_bits());
            }
            for len in [1, 127, 128, 129, 300, 2997] {
                let mut run = vec![0.0; len];
                loads.run(2, false, &mut run);
                for (j, x) in run.iter().enumerate() {
                    assert_eq!(
                        x.to_bits(),
                        s.interior_load(2 + j).to_bits(),
                        "{order} {len}"
                    );
                }
                loads.run(n - 2, true, &mut run);
                for (j, x) in run.iter().enumerate() {
                    assert_eq!(
                        x.to_bits(),
                        s.interior_load(n - 2 - j).to_bits(),
                        "{order} {len}"
                    );
                }
            }
            for reversed in [false, true] {
                let rows = UniformLoadedRows {
                    row: StepRow::of(orient(s.interior_row(1), reversed), 0.0),
                    loads,
                    n,
                    reversed,
                };
                let from = [1, 60, 61, 1800];
                let mut f = vec![[0.0f64; LANES]; 1100];
                gather_loads(&rows, &from, 0, &mut f);
                for (l, &j0) in from.iter().enumerate() {
                    for (k, fs) in f.iter().enumerate() {
                        assert_eq!(fs[l].to_bits(), rows.step_row(j0 + k).load.to_bits());
                    }
                }
            }
        }
    }

    #[test]
    fn loaded_lockstep_equals_the_row_by_row_march() {
        // Segments of unequal length (tails), groups of fewer than LANES, both orientations,
        // orders 1-3, nodal and Gauss-point loads.
        let n = 20_000;
        for order in 1..=3 {
            let (nodal, gauss) = loaded_values(n, order + 1);
            for with_gauss in [false, true] {
                let s = loaded_sys(n, order, &nodal, with_gauss.then_some(&gauss[..]));
                for reversed in [false, true] {
                    check_loaded_lockstep(&s, n, reversed);
                }
            }
        }
    }

    fn check_loaded_lockstep(s: &ModalSystem, n: usize, reversed: bool) {
        let rows = || UniformLoadedRows {
            row: StepRow::of(orient(s.interior_row(1), reversed), 0.0),
            loads: s.uniform_loads().unwrap(),
            n,
            reversed,
        };
        for count in [1usize, 5, 16, 23] {
            let mut bounds: Vec<usize> = (0..=count).map(|i| 1 + i * (n - 1) / count).collect();
            bounds[count] = n;
            if count > 2 {
                bounds[1] += 7; // one segment longer, one shorter
            }
            let shared = maps_of(&rows(), &bounds, true, false, true);
            let single = maps_of(&RowByRow(rows()), &bounds, true, false, false);
            assert_eq!(format!("{shared:?}"), format!("{single:?}"));
            let starts: Vec<(f64, f64)> = shared.iter().map(|m| (m.p[0], m.t[1][1])).collect();
            for residual in [false, true] {
                let (mut a, mut b) = (vec![0.0; n + 1], vec![0.0; n + 1]);
                let sa = final_march(
                    &rows(),
                    &bounds,
                    Starts::Known(&starts),
                    &mut a,
                    reversed,
                    true,
                    true,
                    residual,
                    None,
                );
                let sb = final_march(
                    &RowByRow(rows()),
                    &bounds,
                    Starts::Known(&starts),
                    &mut b,
                    reversed,
                    true,
                    false,
                    residual,
                    None,
                );
                assert_eq!(a, b);
                assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
            }
        }
    }

    #[test]
    fn a_loaded_initial_value_march_in_one_pass_equals_the_two_pass_march() {
        // Loaded initial value problems on uniform meshes: one pass over the groups (the
        // segments on this thread) against every map first (in parallel), with and without
        // the residual and the derivatives; groups of LANES and a short last group.
        for (n, order) in [(200_003usize, 1usize), (70_001, 3), (5_000, 2)] {
            let (nodal, gauss) = loaded_values(n, order + 1);
            for with_gauss in [false, true] {
                let s = loaded_sys(n, order, &nodal, with_gauss.then_some(&gauss[..]));
                let b = segment_bounds(&s, 1, true);
                assert!(b.windows(2).all(|w| w[1] - w[0] <= CHAINED_SEGMENT_ROWS));
                if n > 100_000 {
                    assert!(b.len() - 1 > 2 * LANES, "{} segments", b.len() - 1);
                }
                for residual in [false, true] {
                    for derivs in [false, true] {
                        let run = |parallel: bool| {
                            let mut eta = vec![0.0; n + 1];
                            let (mut v, mut a) = (vec![0.0; n + 1], vec![0.0; n + 1]);
                            let mut d = MarchDerivatives {
                                v: &mut v,
                                a: &mut a,
                            };
                            let der = if derivs { Some(&mut d) } else { None };
                            let r = solve_initial_segmented(
                                &s, 0.3, -1.1, &mut eta, der, parallel, residual,
                            )
                            .unwrap();
                            (eta, v, a, format!("{r:?}"))
                        };
                        let (one, two) = (run(false), run(true));
                        assert!(one.0.iter().all(|x| x.is_finite()));
                        assert_eq!(one, two, "n {n} order {order} residual {residual}");
                    }
                }
            }
        }
        // A growing mode whose solution overflows part way: the same error either way.
        let n = 200_003;
        let (nodal, gauss) = loaded_values(n, 2);
        let mut coef = sys(n).coef;
        coef.damping = -400.0;
        let s = ModalSystem::new(coef, sys(n).mesh, Some(&nodal))
            .and_then(|s| s.with_gauss_load(Some(&gauss[..])))
            .unwrap();
        let errors: Vec<String> = [false, true]
            .map(|parallel| {
                let mut eta = vec![0.0; n + 1];
                let r = solve_initial_segmented(&s, 0.3, -1.1, &mut eta, None, parallel, true);
                format!("{:?}", r.err())
            })
            .to_vec();
        assert!(errors[0].contains("overflows"), "{}", errors[0]);
        assert_eq!(errors[0], errors[1]);
    }

    #[test]
    fn a_loaded_march_of_many_short_segments_stays_on_the_one_chain_march() {
        // A loaded initial value problem cut into the short segments of a one-pass march
        // against the same rows marched as one compensated chain. The segments differ from it
        // only at their K starts: each is the previous one carried through a map whose entries
        // are rounded once, in a few plain float operations, so the starts drift from the one
        // chain by at most about K * 8 eps of the solution's size (the damped mode does not
        // amplify it).
        let n = 400_000;
        let (nodal, gauss) = loaded_values(n, 2);
        let s = loaded_sys(n, 1, &nodal, Some(&gauss));
        let (value, rate) = (0.3, -1.1);
        let mut eta = vec![0.0; n + 1];
        solve_initial_segmented(&s, value, rate, &mut eta, None, false, false).unwrap();
        let k = segment_bounds(&s, 1, true).len() - 1;
        assert!(k >= 90, "{k} segments");
        // The one chain: the segmented march's first two nodes, then every row in turn.
        let rows = UniformLoadedRows {
            row: StepRow::of(s.interior_row(1), 0.0),
            loads: s.uniform_loads().unwrap(),
            n,
            reversed: false,
        };
        let (s0, r0, f0) = s.first_row();
        let d0 = (f0 - s.coef.mass * rate - r0 * value) / s0;
        let (e1, e1_lo) = two_sum(value, d0);
        let mut one = vec![value, e1 + e1_lo];
        let mut chain = Chain::new(e1 + e1_lo, d0);
        for j in 1..n {
            chain.step(&rows.step_row(j), true);
            one.push(chain.eta + chain.eta_lo);
        }
        let size = one.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let drift = eta
            .iter()
            .zip(&one)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let bound = k as f64 * 8.0 * f64::EPSILON * size;
        assert!(drift <= bound, "drift {drift:e} > {bound:e} ({k} segments)");
    }

    #[test]
    #[ignore = "timing probe: cargo test --release -- --ignored --nocapture"]
    fn timing_probe() {
        let n = 10_000_000;
        let s = sys(n);
        let mut a = vec![0.0; n + 1];
        let bounds = segment_bounds(&s, 1, false);
        eprintln!("segments {}", bounds.len() - 1);
        for parallel in [true, false] {
            for residual in [true, false] {
                let mut best = f64::MAX;
                for _ in 0..15 {
                    let t = std::time::Instant::now();
                    solve_initial_segmented(&s, 1.0, 0.0, &mut a, None, parallel, residual)
                        .unwrap();
                    best = best.min(t.elapsed().as_secs_f64());
                }
                eprintln!(
                    "parallel {parallel} residual {residual}: {:.2} ms",
                    best * 1e3
                );
            }
        }
        let mut best = f64::MAX;
        for _ in 0..15 {
            let t = std::time::Instant::now();
            dispatch_rows!(&s, false, |rows, shared| maps_of(
                &rows, &bounds, false, shared, true
            ));
            best = best.min(t.elapsed().as_secs_f64());
        }
        eprintln!("maps: {:.2} ms", best * 1e3);
        let mut best = f64::MAX;
        for _ in 0..15 {
            let t = std::time::Instant::now();
            a.iter_mut().enumerate().for_each(|(i, x)| *x = i as f64);
            best = best.min(t.elapsed().as_secs_f64());
        }
        eprintln!("plain write: {:.2} ms", best * 1e3);
    }
}
