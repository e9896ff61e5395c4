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
//! A load would need each segment's load response first, a second march that reads the load
//! again: measured at 1e7 elements (paper model, ground input) that costs more than it saves
//! (order 3, Gauss-point load: 954 ms against 467 ms row by row), so loaded systems march
//! row by row, in two halves at once ([`super::marching`]): the second half's particular
//! response beside the first, then its homogeneous response laid over it by these lanes
//! ([`march_free`] with `add`).

use rayon::prelude::*;

use super::marching::{march_any, BlockState, Stepper};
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
    /// particular one, [`super::marching`]'s split loaded march).
    add: bool,
}

/// March every task `steps` rows without load, groups of [`LANES`] in parallel when
/// `parallel`.
fn run(stp: &Stepper, tasks: &mut [Task], steps: usize, parallel: bool) {
    let group = |g: &mut [Task]| match stp.d {
        1 => dispatch::<1>(stp, g, steps),
        2 => dispatch::<2>(stp, g, steps),
        3 => dispatch::<3>(stp, g, steps),
        4 => dispatch::<4>(stp, g, steps),
        5 => dispatch::<5>(stp, g, steps),
        6 => dispatch::<6>(stp, g, steps),
        7 => dispatch::<7>(stp, g, steps),
        8 => dispatch::<8>(stp, g, steps),
        9 => dispatch::<9>(stp, g, steps),
        10 => dispatch::<10>(stp, g, steps),
        _ => {
            for t in g.iter_mut() {
                march_into(
                    stp,
                    &mut t.state,
                    t.row0,
                    steps,
                    t.out.as_deref_mut(),
                    t.add,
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

/// [`march_any`] without load, the nodes written to `out` or (`add`) added to it.
fn march_into(
    stp: &Stepper,
    st: &mut BlockState,
    row0: usize,
    steps: usize,
    out: Option<&mut [f64]>,
    add: bool,
) {
    match out {
        Some(o) if add => {
            let mut own = vec![0.0; o.len()];
            march_any(stp, st, row0, steps, Some(&mut own), false);
            for (a, b) in o.iter_mut().zip(&own) {
                *a += b;
            }
        }
        o => march_any(stp, st, row0, steps, o, false),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lockstep_avx2<const D: usize>(stp: &Stepper, tasks: &mut [Task], steps: usize) {
    lockstep::<D>(stp, tasks, steps)
}

/// [`lockstep`] compiled for AVX2 where the CPU has it (the same operations, wider vectors).
fn dispatch<const D: usize>(stp: &Stepper, tasks: &mut [Task], steps: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { lockstep_avx2::<D>(stp, tasks, steps) };
            return;
        }
    }
    lockstep::<D>(stp, tasks, steps)
}

/// Up to [`LANES`] tasks of width `D` marched `steps` rows in lockstep: per row and lane the
/// operations of the row-by-row kernel, in its order. Missing lanes repeat lane 0 and write
/// nothing.
#[inline(always)]
fn lockstep<const D: usize>(stp: &Stepper, tasks: &mut [Task], steps: usize) {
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
    let add = tasks[0].add;
    let mut outs: Vec<Option<&mut [f64]>> =
        tasks.iter_mut().map(|t| t.out.as_deref_mut()).collect();
    let mut inc = [[0.0f64; LANES]; D];
    for s in 0..steps {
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
        run(stp, &mut tasks, steps, parallel);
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

/// Rows `1..=rows` of the initial value problem from `st` (the state at node 1), the nodes
/// `2..=rows + 1` written to `out` (`rows * d` values).
pub(super) fn march_initial(
    stp: &Stepper,
    st: BlockState,
    rows: usize,
    out: &mut [f64],
    parallel: bool,
) -> CoreResult<()> {
    march_free(stp, st, 1, rows, out, parallel, false)
}

/// Rows `row0..row0 + rows` without load from `st` (the state at node `row0`), the nodes
/// after each row written to `out` or (`add`) added to it (`rows * d` values).
pub(super) fn march_free(
    stp: &Stepper,
    st: BlockState,
    row0: usize,
    rows: usize,
    out: &mut [f64],
    parallel: bool,
    add: bool,
) -> CoreResult<()> {
    let d = stp.d;
    let len = rows / SEGMENTS;
    let tail = rows - len * SEGMENTS;
    let t = transfer_map(stp, len, parallel);
    let overflow = |what: &str| CoreError::Overflow {
        message: format!("the initial value solution overflows float64 ({what})"),
    };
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
            row0: row0 + k * len,
            state,
            out: Some(o),
            add,
        })
        .collect();
    run(stp, &mut tasks, len, parallel);
    if tail > 0 {
        // The last rows continue the last segment's march.
        if let Some(last) = tasks.last_mut() {
            march_into(stp, &mut last.state, last.row0, tail, Some(rest), add);
        }
    }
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
    run(stp, &mut tasks, steps, parallel);
}
