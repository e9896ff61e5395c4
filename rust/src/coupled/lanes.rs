//! Marching a uniform-mesh coupled system in many segments side by side.
//!
//! One row of the march is a chain of dependent compensated additions: marched alone, a node
//! costs the latency of that chain. On a uniform mesh without load every row is the same `P`,
//! `Q`, so [`LANES`] segments can march in lockstep, their states stored lane by lane (the
//! arithmetic of a step vectorises across lanes and the chains overlap), and the groups of
//! lanes run on rayon's pool. A segment's start state is the previous one's carried through
//! the transfer map of a segment (the same for all, found from a march of 1/16 of a segment
//! and four compensated squarings, [`step_power`]). Each row is stepped with exactly the operations of
//! [`super::marching`]'s kernel.
//!
//! A loaded march ([`march_loaded`]) is linear in its state: the lanes march every segment's
//! particular response (from the zero state, with the segment's own load terms, formed ahead
//! in vectors across the lanes with the row kernel's operations), then lay each segment's
//! homogeneous response to its true start state over it, marched without load. The start
//! states chain through the same transfer map. Each segment's load is read once. (An earlier
//! design read it twice, a march for each segment's end state and then a second loaded
//! march from the true start states: at 1e7 elements, order 3, that took 954 ms against 467
//! ms for the row-by-row march.)

use rayon::prelude::*;

use super::load::Values;
use super::marching::{march_any, BlockState, Stepper, Taps};
use crate::compensated::{step_power, two_sum, Compensated};
use crate::error::{CoreError, CoreResult};

/// Segments marched in lockstep on one core.
const LANES: usize = 8;
/// Segments of one march: two groups of lanes (one per core of a two-core machine; more
/// cores take more groups only if this grows). Fixed, so that the answer does not depend on
/// the threads.
const SEGMENTS: usize = 2 * LANES;
/// Fewest rows per segment worth the start-state chain.
const MIN_SEGMENT_ROWS: usize = 4096;

/// Whether the lockstep march serves `rows` rows of `stp` as one initial value march: a
/// uniform mesh, no load, and enough rows.
pub(super) fn worth_it(stp: &Stepper, rows: usize) -> bool {
    stp.shared && !stp.loaded() && rows >= SEGMENTS * MIN_SEGMENT_ROWS
}

/// One segment: its first row, its state there, and where its nodes go (`steps * d` values,
/// or none).
struct Task<'o> {
    row0: usize,
    state: BlockState,
    out: Option<&'o mut [f64]>,
    /// Add the nodes to `out` instead of writing them (a homogeneous response laid over a
    /// particular one, [`march_loaded`]).
    add: bool,
}

/// March every task `steps` rows, with the load terms when `load` (each task its own rows'),
/// groups of [`LANES`] in parallel when `parallel`.
fn run(stp: &Stepper, tasks: &mut [Task], steps: usize, parallel: bool, load: bool) {
    let group = |g: &mut [Task]| match stp.d {
        1 => dispatch::<1>(stp, g, steps, load),
        2 => dispatch::<2>(stp, g, steps, load),
        3 => dispatch::<3>(stp, g, steps, load),
        4 => dispatch::<4>(stp, g, steps, load),
        5 => dispatch::<5>(stp, g, steps, load),
        6 => dispatch::<6>(stp, g, steps, load),
        7 => dispatch::<7>(stp, g, steps, load),
        8 => dispatch::<8>(stp, g, steps, load),
        9 => dispatch::<9>(stp, g, steps, load),
        10 => dispatch::<10>(stp, g, steps, load),
        _ => {
            for t in g.iter_mut() {
                march_into(
                    stp,
                    &mut t.state,
                    t.row0,
                    steps,
                    t.out.as_deref_mut(),
                    t.add,
                    load,
                );
                t.row0 += steps;
            }
        }
    };
    if parallel && tasks.len() > LANES {
        tasks.par_chunks_mut(LANES).for_each(group);
    } else {
        tasks.chunks_mut(LANES).for_each(group);
    }
}

/// [`march_any`] (with the load terms when `load`), the nodes written to `out` or (`add`)
/// added to it.
fn march_into(
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
    add: bool,
    load: bool,
) {
    match out {
        Some(o) if add => {
            let mut own = vec![0.0; o.len()];
            march_any(stp, st, row0, steps, Some(&mut own), load);
            for (a, b) in o.iter_mut().zip(&own) {
                *a += b;
            }
        }
        o => march_any(stp, st, row0, steps, o, load),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lockstep_avx2<const D: usize, const LOAD: bool>(
    stp: &Stepper,
    tasks: &mut [Task],
    steps: usize,
) {
    lockstep::<D, LOAD>(stp, tasks, steps)
}

/// [`lockstep`] compiled for AVX2 where the CPU has it (the same operations, wider vectors).
fn dispatch<const D: usize>(stp: &Stepper, tasks: &mut [Task], steps: usize, load: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe {
                if load {
                    lockstep_avx2::<D, true>(stp, tasks, steps)
                } else {
                    lockstep_avx2::<D, false>(stp, tasks, steps)
                }
            };
            return;
        }
    }
    if load {
        lockstep::<D, true>(stp, tasks, steps)
    } else {
        lockstep::<D, false>(stp, tasks, steps)
    }
}

/// Up to [`LANES`] tasks of width `D` marched `steps` rows in lockstep: per row and lane the
/// operations of the row-by-row kernel, in its order, with (`LOAD`) each lane's own rows'
/// load terms, formed [`CHUNK`] rows ahead with the row kernel's operations ([`LaneLoads`]).
/// Missing lanes repeat the last task (without load) and write nothing.
#[inline(always)]
fn lockstep<const D: usize, const LOAD: bool>(stp: &Stepper, tasks: &mut [Task], steps: usize) {
    // One P, Q for every row, and a load given as taps (`worth_it`, `loaded_worth_it`).
    debug_assert!(stp.shared && (!LOAD || stp.taps().is_some()));
    let lanes = tasks.len();
    let mut p = [[0.0f64; D]; D];
    let mut q = [[0.0f64; D]; D];
    for i in 0..D {
        for j in 0..D {
            p[i][j] = stp.p[i * D + j];
            q[i][j] = stp.q[i * D + j];
        }
    }
    let (mut xh, mut xl) = ([[0.0f64; LANES]; D], [[0.0f64; LANES]; D]);
    let (mut dh, mut dl) = ([[0.0f64; LANES]; D], [[0.0f64; LANES]; D]);
    for l in 0..LANES {
        let st = &tasks[l.min(lanes - 1)].state;
        for i in 0..D {
            xh[i][l] = st.x[i].hi;
            xl[i][l] = st.x[i].lo;
            dh[i][l] = st.delta[i].hi;
            dl[i][l] = st.delta[i].lo;
        }
    }
    let taps = if LOAD { stp.taps() } else { None };
    let mut loads = taps.map(LaneLoads::<D>::new);
    let row0: Vec<usize> = tasks.iter().map(|t| t.row0).collect();
    let add = tasks[0].add;
    let mut outs: Vec<Option<&mut [f64]>> =
        tasks.iter_mut().map(|t| t.out.as_deref_mut()).collect();
    let mut inc = [[0.0f64; LANES]; D];
    let mut c0 = 0;
    while c0 < steps {
        let len = steps.min(c0 + CHUNK) - c0;
        if let (Some(t), Some(ll)) = (taps, loads.as_mut()) {
            ll.fill(t, &row0, c0, len);
        }
        for s in c0..c0 + len {
            let mut xv = [[0.0f64; LANES]; D];
            let mut dv = [[0.0f64; LANES]; D];
            for j in 0..D {
                for l in 0..LANES {
                    xv[j][l] = xh[j][l] + xl[j][l];
                    dv[j][l] = dh[j][l] + dl[j][l];
                }
            }
            for i in 0..D {
                let mut acc = [0.0f64; LANES];
                for j in 0..D {
                    for l in 0..LANES {
                        acc[l] += p[i][j] * dv[j][l] + q[i][j] * xv[j][l];
                    }
                }
                if let Some(ll) = loads.as_ref() {
                    let gi = &ll.g[s - c0][i];
                    for l in 0..LANES {
                        acc[l] += gi[l];
                    }
                }
                inc[i] = acc;
            }
            for i in 0..D {
                for l in 0..LANES {
                    // delta.add(inc), then x.add_compensated(delta) (see `Compensated`).
                    let (s1, e1) = two_sum(dh[i][l], inc[i][l]);
                    let t1 = dl[i][l] + e1;
                    let h1 = s1 + t1;
                    dl[i][l] = t1 - (h1 - s1);
                    dh[i][l] = h1;
                    let (s2, e2) = two_sum(xh[i][l], h1);
                    let t2 = xl[i][l] + e2;
                    let h2 = s2 + t2;
                    xl[i][l] = t2 - (h2 - s2) + dl[i][l];
                    xh[i][l] = h2;
                }
            }
            for (l, o) in outs.iter_mut().enumerate() {
                if let Some(o) = o.as_deref_mut() {
                    let row = &mut o[s * D..(s + 1) * D];
                    if add {
                        for i in 0..D {
                            row[i] += xh[i][l];
                        }
                    } else {
                        for i in 0..D {
                            row[i] = xh[i][l];
                        }
                    }
                }
            }
        }
        c0 += len;
    }
    drop(outs);
    for (l, t) in tasks.iter_mut().enumerate() {
        for i in 0..D {
            t.state.x[i] = Compensated {
                hi: xh[i][l],
                lo: xl[i][l],
            };
            t.state.delta[i] = Compensated {
                hi: dh[i][l],
                lo: dl[i][l],
            };
        }
        t.row0 += steps;
    }
}

/// Rows of a loaded lockstep march whose load terms are formed ahead, out of its chain.
const CHUNK: usize = 64;

/// The load terms of up to [`CHUNK`] rows of [`LANES`] segments, formed lane by lane (in
/// vectors across the lanes) with the row kernel's operations (`marching::tap_row`: per
/// coordinate two partial sums over the even and the odd values of a row's window, added at
/// the end), so that each lane's terms are the row-by-row march's.
struct LaneLoads<const D: usize> {
    /// The chunk's load values lane by lane, `vals[point * width + j][lane]` from the chunk's
    /// first point.
    vals: Vec<[f64; LANES]>,
    /// `g[row][i][lane]`.
    g: Vec<[[f64; LANES]; D]>,
    /// The taps' weights by columns: `cols[m * D + i]`, `m = tap * width + j`.
    cols: Vec<f64>,
    /// The least tap offset (points from a row's own).
    lo_off: isize,
    span: usize,
}

impl<const D: usize> LaneLoads<D> {
    fn new(t: &Taps) -> Self {
        LaneLoads {
            vals: vec![[0.0; LANES]; t.window_points(CHUNK) * t.width],
            g: vec![[[0.0; LANES]; D]; CHUNK],
            cols: t.columns(D),
            lo_off: t.offset_range().0,
            span: t.offsets.len() * t.width,
        }
    }

    /// The load terms of rows `row0[l] + c0 ..` (`len` of them) of every lane `l`.
    #[inline(always)]
    fn fill(&mut self, t: &Taps, row0: &[usize], c0: usize, len: usize) {
        let tw = t.width;
        let points = t.window_points(len);
        for (l, &r0) in row0.iter().enumerate() {
            let first = (((r0 + c0) * t.stride) as isize + self.lo_off) as usize;
            match t.values {
                Values::Rows(v) => {
                    let src = &v[first * tw..(first + points) * tw];
                    for (dst, &x) in self.vals.iter_mut().zip(src) {
                        dst[l] = x;
                    }
                }
                Values::Planes(p) => {
                    for (j, plane) in p.iter().enumerate().take(tw) {
                        let src = &plane[first..first + points];
                        for (k, &x) in src.iter().enumerate() {
                            self.vals[k * tw + j][l] = x;
                        }
                    }
                }
            }
        }
        let span = self.span;
        let pairs = span / 2;
        let step = t.stride * tw;
        for r in 0..len {
            let v = &self.vals[r * step..][..span];
            let (mut even, mut odd) = ([[0.0f64; LANES]; D], [[0.0f64; LANES]; D]);
            for m in 0..pairs {
                let (va, vb) = (&v[2 * m], &v[2 * m + 1]);
                let (ca, cb) = (
                    &self.cols[2 * m * D..][..D],
                    &self.cols[(2 * m + 1) * D..][..D],
                );
                for i in 0..D {
                    for l in 0..LANES {
                        even[i][l] += ca[i] * va[l];
                        odd[i][l] += cb[i] * vb[l];
                    }
                }
            }
            if span % 2 == 1 {
                let (vm, cm) = (&v[span - 1], &self.cols[(span - 1) * D..][..D]);
                for i in 0..D {
                    for l in 0..LANES {
                        even[i][l] += cm[i] * vm[l];
                    }
                }
            }
            let g = &mut self.g[r];
            for i in 0..D {
                for l in 0..LANES {
                    g[i][l] = even[i][l] + odd[i][l];
                }
            }
        }
    }
}

/// A `2d x 2d` linear map of states `(x, Delta)`, row-major, entries as `hi + lo`.
type Map = Vec<Compensated>;

/// The map of `len` rows without load, from the unit states marched side by side over a
/// run 16 times shorter ([`step_power`]).
fn transfer_map(stp: &Stepper, len: usize, parallel: bool) -> Map {
    let d = stp.d;
    let m = 2 * d;
    let marched = |steps: usize| -> Map {
        let mut tasks: Vec<Task> = (0..m)
            .map(|c| {
                let mut e = vec![0.0; m];
                e[c] = 1.0;
                Task {
                    row0: 1,
                    state: BlockState::new(&e[..d], &e[d..]),
                    out: None,
                    add: false,
                }
            })
            .collect();
        run(stp, &mut tasks, steps, parallel, false);
        let mut t = vec![Compensated::new(0.0); m * m];
        for (c, task) in tasks.iter().enumerate() {
            for i in 0..d {
                t[i * m + c] = task.state.x[i];
                t[(d + i) * m + c] = task.state.delta[i];
            }
        }
        t
    };
    step_power(len, m, marched)
}

/// The `tail` rows past the equal segments: the last task's march continued into `rest`
/// (written, or added with `add`), with the load terms when `load`.
fn continue_last(
    stp: &Stepper,
    tasks: &mut [Task],
    tail: usize,
    rest: &mut [f64],
    add: bool,
    load: bool,
) {
    if tail == 0 {
        return;
    }
    if let Some(last) = tasks.last_mut() {
        march_into(stp, &mut last.state, last.row0, tail, Some(rest), add, load);
    }
}

/// `T s` for a state `s`, in compensated arithmetic.
fn advance(t: &Map, s: &BlockState, d: usize) -> BlockState {
    let m = 2 * d;
    let entry = |st: &BlockState, i: usize| if i < d { st.x[i] } else { st.delta[i - d] };
    let mut out: Vec<Compensated> = (0..m)
        .map(|i| {
            let mut acc = Compensated::new(0.0);
            for j in 0..m {
                acc = acc.plus(t[i * m + j].mul(entry(s, j)));
            }
            acc
        })
        .collect();
    let delta = out.split_off(d);
    BlockState::from_compensated(out, delta)
}

/// An overflow of the initial value solution, in `what`.
fn overflow(what: &str) -> CoreError {
    CoreError::Overflow {
        message: format!("the initial value solution overflows float64 ({what})"),
    }
}

/// Rows `1..=rows` of the initial value problem without load from `st` (the state at node 1),
/// the nodes `2..=rows + 1` written to `out` (`rows * d` values).
pub(super) fn march_initial(
    stp: &Stepper,
    st: BlockState,
    rows: usize,
    out: &mut [f64],
    parallel: bool,
) -> CoreResult<()> {
    let d = stp.d;
    let len = rows / SEGMENTS;
    let tail = rows - len * SEGMENTS;
    let t = transfer_map(stp, len, parallel);
    if t.iter().any(|v| !v.hi.is_finite()) {
        return Err(overflow("a segment transfer map"));
    }
    let mut starts = Vec::with_capacity(SEGMENTS);
    starts.push(st);
    for k in 1..SEGMENTS {
        let next = advance(&t, &starts[k - 1], d);
        if next.x.iter().chain(&next.delta).any(|v| !v.hi.is_finite()) {
            return Err(overflow("a segment start state"));
        }
        starts.push(next);
    }
    let (body, rest) = out.split_at_mut(SEGMENTS * len * d);
    let mut tasks: Vec<Task> = starts
        .into_iter()
        .zip(body.chunks_mut(len * d))
        .enumerate()
        .map(|(k, (state, o))| Task {
            row0: 1 + k * len,
            state,
            out: Some(o),
            add: false,
        })
        .collect();
    run(stp, &mut tasks, len, parallel, false);
    // The last rows continue the last segment's march.
    continue_last(stp, &mut tasks, tail, rest, false, false);
    Ok(())
}

/// Whether the lockstep lanes serve `rows` loaded rows of `stp` as one initial value march: a
/// uniform mesh, its load as taps, enough rows, and a width the lanes have a kernel for.
pub(super) fn loaded_worth_it(stp: &Stepper, rows: usize) -> bool {
    stp.shared && stp.taps().is_some() && rows >= SEGMENTS * MIN_SEGMENT_ROWS && stp.d <= 10
}

/// Rows `1..=rows` of a loaded initial value problem from `st` (the state at node 1), the nodes
/// `2..=rows + 1` written to `out` (`rows * d` values), in [`SEGMENTS`] segments side by side.
///
/// The march is linear in its state. Each segment after the first is its particular response
/// (marched with the load from the zero state; the first from `st`), all in lockstep; then the
/// homogeneous response to its true start state is laid over it, marched without load by the
/// same lanes. The start states follow from the particular end states: `s_(k+1) = p_k + T s_k`,
/// `T` the transfer map of a segment without load. The answer differs from the row-by-row
/// march by the rounding of those sums (about a unit in the last place of the larger part).
pub(super) fn march_loaded(
    stp: &Stepper,
    st: BlockState,
    rows: usize,
    out: &mut [f64],
    parallel: bool,
) -> CoreResult<()> {
    let d = stp.d;
    let len = rows / SEGMENTS;
    let tail = rows - len * SEGMENTS;
    let zero = vec![0.0; d];
    let (body, rest) = out.split_at_mut(SEGMENTS * len * d);
    let mut first = Some(st);
    let mut tasks: Vec<Task> = body
        .chunks_mut(len * d)
        .enumerate()
        .map(|(k, o)| Task {
            row0: 1 + k * len,
            state: first
                .take()
                .unwrap_or_else(|| BlockState::new(&zero, &zero)),
            out: Some(o),
            add: false,
        })
        .collect();
    run(stp, &mut tasks, len, parallel, true);
    // The last rows continue the last segment's particular march.
    continue_last(stp, &mut tasks, tail, &mut *rest, false, true);
    let t = transfer_map(stp, len, parallel);
    if t.iter().any(|v| !v.hi.is_finite()) {
        return Err(overflow("a segment transfer map"));
    }
    // The true start states of segments 1.. (the first segment's end is its true end).
    let mut starts: Vec<BlockState> = Vec::with_capacity(SEGMENTS - 1);
    for k in 1..SEGMENTS {
        let end = &tasks[k - 1].state;
        let next = if k == 1 {
            BlockState::from_compensated(end.x.clone(), end.delta.clone())
        } else {
            let carried = advance(&t, &starts[k - 2], d);
            let sum = |a: &[Compensated], b: &[Compensated]| -> Vec<Compensated> {
                a.iter().zip(b).map(|(u, v)| u.plus(*v)).collect()
            };
            BlockState::from_compensated(sum(&end.x, &carried.x), sum(&end.delta, &carried.delta))
        };
        if next.x.iter().chain(&next.delta).any(|v| !v.hi.is_finite()) {
            return Err(overflow("a segment start state"));
        }
        starts.push(next);
    }
    let mut homogeneous: Vec<Task> = tasks
        .into_iter()
        .skip(1)
        .zip(starts)
        .map(|(task, state)| Task {
            row0: task.row0 - len,
            state,
            out: task.out,
            add: true,
        })
        .collect();
    run(stp, &mut homogeneous, len, parallel, false);
    continue_last(stp, &mut homogeneous, tail, rest, true, false);
    Ok(())
}

/// The map of `len` unloaded rows, rounded: row-major `2d x 2d`, column `c` the image of unit
/// state `e_c` (the form of the shooting's maps).
pub(super) fn rounded_map(stp: &Stepper, len: usize, parallel: bool) -> Vec<f64> {
    transfer_map(stp, len, parallel)
        .iter()
        .map(|v| v.value())
        .collect()
}

/// Unloaded segments of equal length `steps`, each from its start state `(x, Delta)` at its
/// first row, marched side by side: `segments` holds `(first row, start, output)`.
pub(super) fn march_segments(
    stp: &Stepper,
    segments: Vec<(usize, &[f64], &mut [f64])>,
    steps: usize,
    parallel: bool,
) {
    let d = stp.d;
    let mut tasks: Vec<Task> = segments
        .into_iter()
        .map(|(row0, s, out)| Task {
            row0,
            state: BlockState::new(&s[..d], &s[d..]),
            out: Some(out),
            add: false,
        })
        .collect();
    run(stp, &mut tasks, steps, parallel, false);
}
