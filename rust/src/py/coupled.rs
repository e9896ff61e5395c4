//! `solve_coupled` and `solve_coupled_batch`: the same keyword-only arguments in the same order.

use numpy::{
    IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use super::errors::{guarded, slice, zeros};
use super::pool::detach;
use super::types::{
    node_slice, ArrayConditions, ConditionKind, CoupledOptions, CoupledReport, Mesh,
};
use crate::coupled::{CoupledConditions, CoupledItem, CoupledLoad, CoupledRates, CoupledSystem};
use crate::error::{try_zeroed, CoreError};

fn coupled_conditions<'a>(
    kind: ConditionKind,
    first: &'a [f64],
    second: &'a [f64],
) -> CoupledConditions<'a> {
    match kind {
        ConditionKind::Boundary => CoupledConditions::Boundary {
            start: first,
            end: second,
        },
        ConditionKind::Initial => CoupledConditions::Initial {
            value: first,
            rate: second,
        },
    }
}

fn matrix<'a>(name: &str, a: &'a PyReadonlyArray2<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name}: must be a C-contiguous float64 array")))
}

/// The validated coupled model on the mesh (uniform, or the `nodes` borrowed from it), of
/// degree-1 elements without load, borrowing the matrices' data.
fn system<'a>(
    mass: &'a PyReadonlyArray2<'_, f64>,
    damping: &'a PyReadonlyArray2<'_, f64>,
    stiffness: &'a PyReadonlyArray2<'_, f64>,
    mesh: &Mesh,
    nodes: Option<&'a [f64]>,
) -> PyResult<CoupledSystem<'a>> {
    if let Some(t) = nodes {
        if t.len() != mesh.n_elements().saturating_add(1) {
            return Err(CoreError::Shape {
                argument: "nodes",
                expected: mesh.n_elements().saturating_add(1),
                got: t.len(),
            }
            .into());
        }
    }
    let mut sys = CoupledSystem::uniform(
        mass.shape()[0],
        (
            matrix("mass", mass)?,
            matrix("damping", damping)?,
            matrix("stiffness", stiffness)?,
        ),
        (mesh.t1(), mesh.t2()),
        mesh.n_elements(),
    );
    sys.nodes = nodes;
    sys.validate()?;
    Ok(sys)
}

fn coupled_load<'a>(load: Option<&'a [f64]>, load_kind: &str) -> PyResult<Option<CoupledLoad<'a>>> {
    match (load, load_kind) {
        (_, k) if k != "nodal" && k != "gauss" => Err(PyValueError::new_err(format!(
            "load_kind: expected 'nodal' or 'gauss', got {k:?}"
        ))),
        (None, _) => Ok(None),
        (Some(v), "nodal") => Ok(Some(CoupledLoad::Nodal(v))),
        (Some(v), _) => Ok(Some(CoupledLoad::Gauss(v))),
    }
}

fn coupled_rates(rates: &str) -> PyResult<Option<CoupledRates>> {
    match rates {
        "none" => Ok(None),
        "central" => Ok(Some(CoupledRates::Central)),
        "flux" => Ok(Some(CoupledRates::Flux)),
        other => Err(PyValueError::new_err(format!(
            "rates: expected 'none', 'central' or 'flux', got {other:?}"
        ))),
    }
}

fn optional<'a>(
    name: &str,
    a: &'a Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Option<&'a [f64]>> {
    a.as_ref().map(|a| slice(name, a)).transpose()
}

/// `M x'' + B x' + K x = f(t)` (`dof x dof` matrices) on the mesh, elements of degree `order`
/// (1, 2 or 3), with an optional flat load (`load_kind` "nodal": `(n_elements + 1) * dof`
/// values; "gauss": `n_elements * (order + 1) * dof` values at the Gauss-Legendre points of
/// every element; with `load_map`, a flat row-major `dof x w` matrix `W`, the values are `w`
/// inputs per point and the load is `W u`; or, with `load_kind` "gauss", the inputs at the Gauss
/// points as `load_inputs`, one array per column of `W`, instead of `load`). Returns the flat
/// `(n_elements + 1) * dof` nodal values (row-major by node), the report, and with `rates` "central" or "flux" the flat velocities and accelerations (the
/// latter `M^-1 (f - B v - K x)` with the nodal force `force`, or `W u` from the inputs at the
/// nodes `force_inputs` (one array of `n_elements + 1` values per column of `W`), else the
/// nodal load or zero).
#[pyfunction]
#[pyo3(signature = (*, mass, damping, stiffness, mesh, conditions, options, order=1, load=None, load_kind="nodal", rates="none", force=None, load_map=None, load_inputs=None, force_inputs=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn solve_coupled<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray2<'py, f64>,
    damping: PyReadonlyArray2<'py, f64>,
    stiffness: PyReadonlyArray2<'py, f64>,
    mesh: &Bound<'py, Mesh>,
    conditions: &Bound<'py, ArrayConditions>,
    options: &Bound<'py, CoupledOptions>,
    order: usize,
    load: Option<PyReadonlyArray1<'py, f64>>,
    load_kind: &str,
    rates: &str,
    force: Option<PyReadonlyArray1<'py, f64>>,
    load_map: Option<PyReadonlyArray1<'py, f64>>,
    load_inputs: Option<Vec<PyReadonlyArray1<'py, f64>>>,
    force_inputs: Option<Vec<PyReadonlyArray1<'py, f64>>>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    CoupledReport,
    Option<Bound<'py, PyArray1<f64>>>,
    Option<Bound<'py, PyArray1<f64>>>,
)> {
    guarded("solve_coupled", || {
        let (options, conds) = (options.get(), conditions.get());
        let rates = coupled_rates(rates)?;
        let nodes_ro = mesh.get().readonly_nodes(py)?;
        let mut sys = system(
            &mass,
            &damping,
            &stiffness,
            mesh.get(),
            node_slice(&nodes_ro)?,
        )?;
        sys.order = order;
        let planes: Vec<&[f64]> = load_inputs
            .iter()
            .flatten()
            .map(|a| slice("load_inputs", a))
            .collect::<PyResult<_>>()?;
        sys.load = match (load_inputs.is_some(), load.is_some()) {
            (true, true) => {
                return Err(PyValueError::new_err(
                    "load, load_inputs: give one of them, not both",
                ))
            }
            (true, false) if load_kind != "gauss" => {
                return Err(PyValueError::new_err(format!(
                    "load_kind: load_inputs are Gauss-point inputs ('gauss'), got {load_kind:?}"
                )))
            }
            (true, false) => Some(CoupledLoad::GaussInputs(&planes)),
            _ => coupled_load(optional("load", &load)?, load_kind)?,
        };
        sys.load_map = optional("load_map", &load_map)?;
        // The load is validated by the solve itself, with the GIL released.
        let force_planes: Vec<&[f64]> = force_inputs
            .iter()
            .flatten()
            .map(|a| slice("force_inputs", a))
            .collect::<PyResult<_>>()?;
        let force = match (optional("force", &force)?, force_inputs.is_some()) {
            (Some(_), true) => {
                return Err(PyValueError::new_err(
                    "force, force_inputs: give one of them, not both",
                ))
            }
            (Some(f), false) => Some(crate::coupled::NodalForce::Values(f)),
            (None, true) => Some(crate::coupled::NodalForce::Inputs(&force_planes)),
            (None, false) => None,
        };
        if rates.is_some() {
            crate::coupled::check_force(&sys, force)?;
        }
        let (first, second) = conds.readonly(py)?;
        let cond = coupled_conditions(
            conds.kind(),
            slice("conditions.first", &first)?,
            slice("conditions.second", &second)?,
        );
        let (method, residual) = (options.core_method(), options.check_residual());
        let threads = options.threads();
        let pool = super::modal::pool(threads)?;
        // The outputs are NumPy's own arrays (its allocator asks for huge pages on large
        // arrays: far fewer page faults on first write than fresh vectors).
        let total = (sys.n_elements + 1).saturating_mul(sys.dof);
        let x_arr = zeros(py, total)?;
        let (v_arr, a_arr) = match rates {
            None => (None, None),
            Some(_) => (Some(zeros(py, total)?), Some(zeros(py, total)?)),
        };
        // SAFETY: the arrays were just created here and are not visible to Python yet, so no one
        // else reads or writes them while the GIL is released.
        let (x, v, a) = unsafe {
            (
                x_arr.as_slice_mut()?,
                v_arr.as_ref().map(|x| x.as_slice_mut()).transpose()?,
                a_arr.as_ref().map(|x| x.as_slice_mut()).transpose()?,
            )
        };
        // `threads = 1`: a pool of one, so that the segments of the march stay on one thread.
        let pool = match threads {
            Some(1) => super::modal::pool_of(1)?,
            _ => pool,
        };
        let report = detach(py, || -> Result<_, CoreError> {
            let parallel = threads != Some(1);
            let run = || -> Result<_, CoreError> {
                // With the rates recovered, their finiteness shows the solution's (see
                // `solve_coupled_into_with`): no scan of the nodes of its own.
                let scan = rates.is_none() || v.is_none();
                let report =
                    crate::coupled::solve_coupled_into_with(&sys, cond, method, residual, x, scan)?;
                if let (Some(r), Some(v)) = (rates, v) {
                    let x = &*x;
                    let recovered = crate::coupled::recover_rates_of_valid(
                        &sys, cond, r, x, force, v, a, parallel,
                    );
                    if recovered.is_err() && !scan {
                        crate::coupled::check_solution(&sys, cond, x)?;
                    }
                    recovered?;
                }
                Ok(report)
            };
            match &pool {
                Some(p) => p.install(run),
                None => run(),
            }
        })?;
        Ok((x_arr, CoupledReport::from(&report), v_arr, a_arr))
    })
}

/// Many condition sets (`conditions.first`, `.second`: flat `count * dof`, row-major by set) for
/// one coupled model, in parallel; returns the flat `count * (n_elements + 1) * dof` values and
/// one `CoupledReport` or exception per set.
#[pyfunction]
#[pyo3(signature = (*, mass, damping, stiffness, mesh, conditions, options))]
pub fn solve_coupled_batch<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray2<'py, f64>,
    damping: PyReadonlyArray2<'py, f64>,
    stiffness: PyReadonlyArray2<'py, f64>,
    mesh: &Bound<'py, Mesh>,
    conditions: &Bound<'py, ArrayConditions>,
    options: &Bound<'py, CoupledOptions>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyList>)> {
    guarded("solve_coupled_batch", || {
        let (options, conds) = (options.get(), conditions.get());
        let nodes_ro = mesh.get().readonly_nodes(py)?;
        let sys = system(
            &mass,
            &damping,
            &stiffness,
            mesh.get(),
            node_slice(&nodes_ro)?,
        )?;
        let dof = sys.dof;
        let (first, second) = conds.readonly(py)?;
        let (fa, fb) = (
            slice("conditions.first", &first)?,
            slice("conditions.second", &second)?,
        );
        if fa.len() % dof != 0 {
            return Err(CoreError::Value {
                argument: "conditions.first",
                message: format!(
                    "length {} is not a whole number of condition sets of {dof} coordinates",
                    fa.len()
                ),
            }
            .into());
        }
        if fb.len() != fa.len() {
            return Err(CoreError::Shape {
                argument: "conditions.second",
                expected: fa.len(),
                got: fb.len(),
            }
            .into());
        }
        let count = fa.len() / dof;
        let mut items = Vec::new();
        items
            .try_reserve_exact(count)
            .map_err(|_| CoreError::Memory {
                bytes: count.saturating_mul(std::mem::size_of::<CoupledItem>()),
            })?;
        for i in 0..count {
            items.push(CoupledItem {
                cond: coupled_conditions(
                    conds.kind(),
                    &fa[i * dof..(i + 1) * dof],
                    &fb[i * dof..(i + 1) * dof],
                ),
            });
        }
        let total = count
            .checked_mul((sys.n_elements + 1).saturating_mul(dof))
            .ok_or(CoreError::Memory { bytes: usize::MAX })?;
        let (method, residual) = (options.core_method(), options.check_residual());
        let (x, results) = detach(py, || -> Result<_, CoreError> {
            let mut x = try_zeroed(total)?;
            let r = crate::coupled::solve_coupled_batch(
                &sys,
                &items,
                method,
                residual,
                &mut x,
                options.threads(),
            )?;
            Ok((x, r))
        })?;
        let reports = PyList::empty(py);
        for r in results {
            match r {
                Ok(rep) => reports.append(CoupledReport::from(&rep))?,
                Err(e) => reports.append(PyErr::from(e).into_value(py))?,
            }
        }
        Ok((x.into_pyarray(py), reports))
    })
}
