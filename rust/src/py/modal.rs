//! `solve_modal` and `solve_modal_batch`: the same keyword-only arguments in the same order.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use super::errors::{guarded, slice, zeros};
use super::pool::detach;
use super::types::{
    modal_conditions, node_slice, ArrayConditions, Conditions, Mesh, ModalReport, Options,
};
use crate::assembly::{ModalCoefficients, ModalSystem};
use crate::batch::{solve_batch, BatchInputs, BatchItem, BatchOutput};
use crate::error::CoreError;
use crate::modal_solver::{solve_modal_into, Derivatives};

type Arr<'py> = Bound<'py, PyArray1<f64>>;
/// `(eta, eta_dot, eta_ddot, report)`; the derivatives are `None` for `Derivatives.NONE`.
type ModalOut<'py> = (Arr<'py>, Option<Arr<'py>>, Option<Arr<'py>>, ModalReport);
/// As [`ModalOut`], flat `n_systems * n_nodes`, with one report or exception per system.
type BatchOut<'py> = (
    Arr<'py>,
    Option<Arr<'py>>,
    Option<Arr<'py>>,
    Bound<'py, PyList>,
);

fn outputs<'py>(
    py: Python<'py>,
    n: usize,
    derivatives: bool,
) -> PyResult<(Arr<'py>, Option<Arr<'py>>, Option<Arr<'py>>)> {
    Ok(if derivatives {
        (zeros(py, n)?, Some(zeros(py, n)?), Some(zeros(py, n)?))
    } else {
        (zeros(py, n)?, None, None)
    })
}

pub(super) fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match threads {
        Some(t) if t > 1 => pool_of(t),
        _ => Ok(None),
    }
}

/// A rayon pool of exactly `t` threads.
pub(super) fn pool_of(t: usize) -> PyResult<Option<rayon::ThreadPool>> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(t)
        .build()
        .map(Some)
        .map_err(|e| PyValueError::new_err(format!("threads: cannot start a thread pool: {e}")))
}

fn optional_slice<'a>(
    name: &str,
    a: &'a Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Option<&'a [f64]>> {
    a.as_ref().map(|x| slice(name, x)).transpose()
}

/// One modal equation `mass eta'' + damping eta' + omega2 eta = load(t)`; see
/// `tractor_fem.solve_modal`.
#[pyfunction]
#[pyo3(signature = (*, mass, damping, omega2, mesh, conditions, load, order, options, load_gauss=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve_modal<'py>(
    py: Python<'py>,
    mass: f64,
    damping: f64,
    omega2: f64,
    mesh: &Bound<'py, Mesh>,
    conditions: &Bound<'py, Conditions>,
    load: Option<PyReadonlyArray1<'py, f64>>,
    order: usize,
    options: &Bound<'py, Options>,
    load_gauss: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<ModalOut<'py>> {
    guarded("solve_modal", || {
        let (mesh, options) = (mesh.get(), options.get());
        let cond = conditions.get().core();
        let opts = options.core();
        let pool = pool(options.threads())?;
        let nodes = mesh.readonly_nodes(py)?;
        let core_mesh = mesh.core(node_slice(&nodes)?)?;
        let coef = ModalCoefficients {
            mass,
            damping,
            stiffness: omega2,
        };
        let sys =
            ModalSystem::deferring_load_check(coef, core_mesh, optional_slice("load", &load)?)?
                .with_order(order)?
                .with_gauss_load(optional_slice("load_gauss", &load_gauss)?)?;
        let n = core_mesh.n_nodes();
        let (eta, v, acc) = outputs(py, n, opts.derivatives != Derivatives::None)?;
        // SAFETY: the arrays were just created here and are not visible to Python yet, so no one
        // else reads or writes them while the GIL is released.
        let (eta_s, mut v_s, mut acc_s) = unsafe {
            (
                eta.as_slice_mut()?,
                v.as_ref().map(|x| x.as_slice_mut()).transpose()?,
                acc.as_ref().map(|x| x.as_slice_mut()).transpose()?,
            )
        };
        let report = detach(py, || -> Result<_, CoreError> {
            let mut run = || {
                solve_modal_into(
                    &sys,
                    cond,
                    &opts,
                    eta_s,
                    v_s.as_deref_mut(),
                    acc_s.as_deref_mut(),
                )
            };
            match &pool {
                Some(p) => p.install(run),
                None => run(),
            }
        })?;
        Ok((eta, v, acc, ModalReport::from(&report)))
    })
}

/// Many modal equations on one mesh, in parallel; arrays of one value per system, the outputs
/// flat (`n_systems * n_nodes`, row-major by system) and one `ModalReport` or exception per
/// system. See `tractor_fem.solve_modal_batch`. The loads may instead be formed from `w`
/// inputs shared by every system: `load_inputs_gauss` (`w` arrays of `n_elements * (order +
/// 1)` Gauss-point values), `load_inputs_nodal` (`w` arrays of `n_nodes` values, for the
/// accelerations) and `load_weights` (`n_systems * w`, row-major by system).
#[pyfunction]
#[pyo3(signature = (*, mass, damping, omega2, mesh, conditions, load, order, options, load_gauss=None, load_inputs_gauss=None, load_inputs_nodal=None, load_weights=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve_modal_batch<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray1<'py, f64>,
    damping: PyReadonlyArray1<'py, f64>,
    omega2: PyReadonlyArray1<'py, f64>,
    mesh: &Bound<'py, Mesh>,
    conditions: &Bound<'py, ArrayConditions>,
    load: Option<PyReadonlyArray1<'py, f64>>,
    order: usize,
    options: &Bound<'py, Options>,
    load_gauss: Option<PyReadonlyArray1<'py, f64>>,
    load_inputs_gauss: Option<Vec<PyReadonlyArray1<'py, f64>>>,
    load_inputs_nodal: Option<Vec<PyReadonlyArray1<'py, f64>>>,
    load_weights: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<BatchOut<'py>> {
    guarded("solve_modal_batch", || {
        let (mesh, options, conditions) = (mesh.get(), options.get(), conditions.get());
        let opts = options.core();
        let (first, second) = conditions.readonly(py)?;
        let (m, c, k, aa, bb) = (
            slice("mass", &mass)?,
            slice("damping", &damping)?,
            slice("omega2", &omega2)?,
            slice("conditions.first", &first)?,
            slice("conditions.second", &second)?,
        );
        let count = m.len();
        for (name, len) in [
            ("damping", c.len()),
            ("omega2", k.len()),
            ("conditions.first", aa.len()),
            ("conditions.second", bb.len()),
        ] {
            if len != count {
                return Err(CoreError::Shape {
                    argument: name,
                    expected: count,
                    got: len,
                }
                .into());
            }
        }
        let mut items = Vec::new();
        items
            .try_reserve_exact(count)
            .map_err(|_| CoreError::Memory {
                bytes: count.saturating_mul(std::mem::size_of::<BatchItem>()),
            })?;
        for i in 0..count {
            items.push(BatchItem {
                coef: ModalCoefficients {
                    mass: m[i],
                    damping: c[i],
                    stiffness: k[i],
                },
                cond: modal_conditions(conditions.kind(), aa[i], bb[i]),
            });
        }
        let nodes = mesh.readonly_nodes(py)?;
        let core_mesh = mesh.core(node_slice(&nodes)?)?;
        core_mesh.validate()?;
        let total = count
            .checked_mul(core_mesh.n_nodes())
            .ok_or(CoreError::Memory { bytes: usize::MAX })?;
        let (eta, v, acc) = outputs(py, total, opts.derivatives != Derivatives::None)?;
        // SAFETY: as in `solve_modal`: fresh arrays, invisible to Python until returned.
        let (eta_s, v_s, acc_s) = unsafe {
            (
                eta.as_slice_mut()?,
                v.as_ref().map(|x| x.as_slice_mut()).transpose()?,
                acc.as_ref().map(|x| x.as_slice_mut()).transpose()?,
            )
        };
        let load_slice = optional_slice("load", &load)?;
        let gauss_slice = optional_slice("load_gauss", &load_gauss)?;
        let gauss_planes: Vec<&[f64]> = load_inputs_gauss
            .iter()
            .flatten()
            .map(|a| slice("load_inputs_gauss", a))
            .collect::<PyResult<_>>()?;
        let nodal_planes: Vec<&[f64]> = load_inputs_nodal
            .iter()
            .flatten()
            .map(|a| slice("load_inputs_nodal", a))
            .collect::<PyResult<_>>()?;
        let weights = optional_slice("load_weights", &load_weights)?;
        let inputs = match (load_inputs_gauss.is_some(), weights) {
            (true, Some(weights)) => Some(BatchInputs {
                gauss: &gauss_planes,
                nodal: load_inputs_nodal.is_some().then_some(&nodal_planes[..]),
                weights,
            }),
            (false, None) if load_inputs_nodal.is_none() => None,
            _ => return Err(PyValueError::new_err(
                "load_inputs_gauss, load_weights: give both (load_inputs_nodal with them), or none",
            )),
        };
        let results = detach(py, || {
            solve_batch(
                &items,
                core_mesh,
                order,
                load_slice,
                gauss_slice,
                inputs,
                &opts,
                BatchOutput {
                    eta: eta_s,
                    eta_dot: v_s,
                    eta_ddot: acc_s,
                },
                options.threads(),
            )
        })?;
        let reports = PyList::empty(py);
        for r in results {
            match r {
                Ok(rep) => reports.append(ModalReport::from(&rep))?,
                Err(e) => reports.append(PyErr::from(e).into_value(py))?,
            }
        }
        Ok((eta, v, acc, reports))
    })
}
