//! Many independent modal systems on one mesh (all modes of a model, or many parameter sets)
//! solved in one call, in parallel with rayon.

use rayon::prelude::*;

use crate::assembly::{gauss_points_per_element, LoadInputs, Mesh, ModalCoefficients, ModalSystem};
use crate::error::{value_error, CoreError, CoreResult};
use crate::modal_solver::{solve_modal_into, Conditions, Derivatives, SolveOptions, SolveReport};

/// One system of the batch: its coefficients and conditions.
#[derive(Debug, Clone, Copy)]
pub struct BatchItem {
    pub coef: ModalCoefficients,
    pub cond: Conditions,
}

/// Output buffers of a batch, each `n_systems * n_nodes` long, row-major by system.
pub struct BatchOutput<'a> {
    pub eta: &'a mut [f64],
    pub eta_dot: Option<&'a mut [f64]>,
    pub eta_ddot: Option<&'a mut [f64]>,
}

/// One system's slice of the outputs: index, eta, and the optional derivative rows.
type Work<'a> = (
    usize,
    &'a mut [f64],
    Option<&'a mut [f64]>,
    Option<&'a mut [f64]>,
);

/// Below this many nodes in total the batch runs on the calling thread.
const PARALLEL_THRESHOLD: usize = 20_000;

/// Loads formed from `w` inputs shared by every system ([`LoadInputs`]): `weights` holds each
/// system's `w` weights, row-major by system (`n_systems * w`).
#[derive(Clone, Copy)]
pub struct BatchInputs<'a> {
    pub gauss: &'a [&'a [f64]],
    pub nodal: Option<&'a [&'a [f64]]>,
    pub weights: &'a [f64],
}

/// Solve every item. Each system succeeds or fails on its own: the result vector holds one
/// entry per item, in order; a failed system leaves NaN in its rows. `loads` holds the nodal
/// values of every system's load (`n_systems * n_nodes`, row-major by system), `loads_gauss`
/// the values at the Gauss points ([`ModalSystem::with_gauss_load`]; `n_systems * n_elements
/// * (order + 1)`).
#[allow(clippy::too_many_arguments)]
pub fn solve_batch(
    items: &[BatchItem],
    mesh: Mesh,
    order: usize,
    loads: Option<&[f64]>,
    loads_gauss: Option<&[f64]>,
    inputs: Option<BatchInputs>,
    opts: &SolveOptions,
    out: BatchOutput,
    threads: Option<usize>,
) -> CoreResult<Vec<CoreResult<SolveReport>>> {
    mesh.validate()?;
    let n_nodes = mesh.n_nodes();
    let total = items
        .len()
        .checked_mul(n_nodes)
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    let want = |name: &'static str, len: usize| -> CoreResult<()> {
        if len != total {
            Err(CoreError::Shape {
                argument: name,
                expected: total,
                got: len,
            })
        } else {
            Ok(())
        }
    };
    want("eta", out.eta.len())?;
    if let Some(l) = loads {
        want("load", l.len())?;
    }
    let per_gauss = mesh.n_elements() * gauss_points_per_element(order.clamp(1, 3));
    if let Some(g) = loads_gauss {
        let expected = items
            .len()
            .checked_mul(per_gauss)
            .ok_or(CoreError::Memory { bytes: usize::MAX })?;
        if g.len() != expected {
            return Err(CoreError::Shape {
                argument: "load_gauss",
                expected,
                got: g.len(),
            });
        }
    }
    let w = inputs.map_or(0, |inp| inp.gauss.len());
    if let Some(inp) = inputs {
        if loads.is_some() || loads_gauss.is_some() {
            return Err(value_error(
                "load",
                "give the loads as values or as inputs, not both",
            ));
        }
        let expected = items
            .len()
            .checked_mul(w)
            .ok_or(CoreError::Memory { bytes: usize::MAX })?;
        if w == 0 {
            return Err(value_error(
                "load_inputs_gauss",
                "expected at least one input",
            ));
        }
        if inp.weights.len() != expected {
            return Err(CoreError::Shape {
                argument: "load_weights",
                expected,
                got: inp.weights.len(),
            });
        }
    }
    let derivs = opts.derivatives != Derivatives::None;
    if derivs {
        match (&out.eta_dot, &out.eta_ddot) {
            (Some(v), Some(a)) => {
                want("eta_dot", v.len())?;
                want("eta_ddot", a.len())?;
            }
            _ => {
                return Err(value_error(
                    "derivatives",
                    "output buffers for eta_dot and eta_ddot are missing",
                ))
            }
        }
    }
    if items.is_empty() {
        return Ok(Vec::new());
    }

    let sequential = threads == Some(1) || total < PARALLEL_THRESHOLD || items.len() == 1;
    // Systems run in parallel; inside one system, segments may too (same results either way)
    // while there are fewer systems than threads. With a system for every thread, each runs on
    // one: a loaded initial value problem then reads its load once ([`solve_modal_into`]).
    let pool = threads.unwrap_or_else(rayon::current_num_threads);
    let opts = &SolveOptions {
        parallel: opts.parallel && !sequential && items.len() < pool,
        ..*opts
    };
    let solve_one = |idx: usize, eta: &mut [f64], v: Option<&mut [f64]>, a: Option<&mut [f64]>| {
        let item = &items[idx];
        let load = loads.map(|l| &l[idx * n_nodes..(idx + 1) * n_nodes]);
        let gauss = loads_gauss.map(|g| &g[idx * per_gauss..(idx + 1) * per_gauss]);
        let from_inputs = inputs.map(|inp| LoadInputs {
            gauss: inp.gauss,
            nodal: inp.nodal,
            weights: &inp.weights[idx * w..(idx + 1) * w],
        });
        let result = ModalSystem::deferring_load_check(item.coef, mesh, load)
            .and_then(|sys| sys.with_order(order))
            .and_then(|sys| sys.with_gauss_load(gauss))
            .and_then(|sys| sys.with_load_inputs(from_inputs))
            .and_then(|sys| solve_modal_into(&sys, item.cond, opts, eta, v, a));
        result
    };
    let fail_fill = |eta: &mut [f64], v: Option<&mut [f64]>, a: Option<&mut [f64]>| {
        eta.fill(f64::NAN);
        if let Some(v) = v {
            v.fill(f64::NAN);
        }
        if let Some(a) = a {
            a.fill(f64::NAN);
        }
    };

    let BatchOutput {
        eta,
        eta_dot,
        eta_ddot,
    } = out;
    let count = items.len();
    let mut vs: Vec<Option<&mut [f64]>> = try_vec(count)?;
    match eta_dot {
        Some(v) if derivs => vs.extend(v.chunks_mut(n_nodes).map(Some)),
        _ => vs.extend((0..count).map(|_| None)),
    }
    let mut as_: Vec<Option<&mut [f64]>> = try_vec(count)?;
    match eta_ddot {
        Some(a) if derivs => as_.extend(a.chunks_mut(n_nodes).map(Some)),
        _ => as_.extend((0..count).map(|_| None)),
    }
    let mut work: Vec<Work> = try_vec(count)?;
    work.extend(
        eta.chunks_mut(n_nodes)
            .zip(vs.iter_mut().zip(as_.iter_mut()))
            .enumerate()
            .map(|(i, (e, (v, a)))| (i, e, v.take(), a.take())),
    );

    let run = |(idx, e, mut v, mut a): Work| {
        let r = solve_one(idx, e, v.as_deref_mut(), a.as_deref_mut());
        if r.is_err() {
            fail_fill(e, v, a);
        }
        r
    };

    run_work(work, sequential, threads, run)
}

/// An empty vector with room for `len` items, or `CoreError::Memory` instead of an abort.
pub(crate) fn try_vec<T>(len: usize) -> CoreResult<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| CoreError::Memory {
        bytes: len.saturating_mul(std::mem::size_of::<T>()),
    })?;
    Ok(v)
}

/// Map `run` over independent pieces of work, in order: on the calling thread when
/// `sequential`, else on rayon's pool, or on a pool of `threads` threads when given.
pub(crate) fn run_work<W: Send, R: Send>(
    work: Vec<W>,
    sequential: bool,
    threads: Option<usize>,
    run: impl Fn(W) -> R + Sync + Send,
) -> CoreResult<Vec<R>> {
    if sequential {
        return Ok(work.into_iter().map(run).collect());
    }
    match threads {
        None => Ok(work.into_par_iter().map(run).collect()),
        Some(t) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| value_error("threads", format!("cannot start a thread pool: {e}")))?;
            Ok(pool.install(|| work.into_par_iter().map(run).collect()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modal_solver::solve_modal;

    #[test]
    fn batch_equals_single_solves_and_isolates_failures() {
        let mesh = Mesh::Uniform {
            t1: 0.0,
            t2: 2.0,
            n_elements: 30_000,
        };
        let items: Vec<BatchItem> = (0..4)
            .map(|i| BatchItem {
                coef: ModalCoefficients {
                    mass: if i == 2 { -1.0 } else { 1.0 },
                    damping: 0.2 * i as f64,
                    stiffness: 3.0 + i as f64,
                },
                cond: Conditions::Boundary {
                    start: 1.0,
                    end: -0.5,
                },
            })
            .collect();
        let n = mesh.n_nodes();
        let mut eta = vec![0.0; 4 * n];
        let opts = SolveOptions {
            derivatives: Derivatives::None,
            ..SolveOptions::default()
        };
        let res = solve_batch(
            &items,
            mesh,
            1,
            None,
            None,
            None,
            &opts,
            BatchOutput {
                eta: &mut eta,
                eta_dot: None,
                eta_ddot: None,
            },
            Some(2),
        )
        .unwrap();
        assert!(res[2].is_err());
        assert!(eta[2 * n..3 * n].iter().all(|x| x.is_nan()));
        for i in [0usize, 1, 3] {
            let sys = ModalSystem::new(items[i].coef, mesh, None).unwrap();
            let single = solve_modal(&sys, items[i].cond, &opts).unwrap();
            assert_eq!(&eta[i * n..(i + 1) * n], &single.eta[..]);
        }
    }
}
