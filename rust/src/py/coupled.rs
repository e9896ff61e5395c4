//! `solve_coupled` and `solve_coupled_batch`: the same keyword-only arguments in the same order.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use super::errors::{guarded, slice};
use super::types::{ArrayConditions, ConditionKind, CoupledOptions, CoupledReport, Mesh};
use crate::coupled::{CoupledConditions, CoupledItem, CoupledSystem};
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

/// The validated coupled model on the (uniform) mesh, borrowing the matrices' data.
fn system<'a>(
    mass: &'a PyReadonlyArray2<'_, f64>,
    damping: &'a PyReadonlyArray2<'_, f64>,
    stiffness: &'a PyReadonlyArray2<'_, f64>,
    mesh: &Mesh,
) -> PyResult<CoupledSystem<'a>> {
    if !mesh.is_uniform() {
        return Err(PyValueError::new_err(
            "nodes: the coupled solvers need a uniform mesh (give t_span and n_elements)",
        ));
    }
    let sys = CoupledSystem {
        dof: mass.shape()[0],
        mass: matrix("mass", mass)?,
        damping: matrix("damping", damping)?,
        stiffness: matrix("stiffness", stiffness)?,
        t0: mesh.t1(),
        t1: mesh.t2(),
        n_elements: mesh.n_elements(),
    };
    sys.validate()?;
    Ok(sys)
}

/// `M x'' + B x' + K x = 0` (`dof x dof` matrices) on a uniform mesh; returns the flat
/// `(n_elements + 1) * dof` nodal values (row-major by node) and the report.
#[pyfunction]
#[pyo3(signature = (*, mass, damping, stiffness, mesh, conditions, options))]
pub fn solve_coupled<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray2<'py, f64>,
    damping: PyReadonlyArray2<'py, f64>,
    stiffness: PyReadonlyArray2<'py, f64>,
    mesh: &Bound<'py, Mesh>,
    conditions: &Bound<'py, ArrayConditions>,
    options: &Bound<'py, CoupledOptions>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, CoupledReport)> {
    guarded("solve_coupled", || {
        let (options, conds) = (options.get(), conditions.get());
        let sys = system(&mass, &damping, &stiffness, mesh.get())?;
        let (first, second) = conds.readonly(py)?;
        let cond = coupled_conditions(
            conds.kind(),
            slice("conditions.first", &first)?,
            slice("conditions.second", &second)?,
        );
        let (method, residual) = (options.core_method(), options.check_residual());
        let (x, report) =
            py.detach(|| crate::coupled::solve_coupled(&sys, cond, method, residual))?;
        Ok((x.into_pyarray(py), CoupledReport::from(&report)))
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
        let sys = system(&mass, &damping, &stiffness, mesh.get())?;
        let dof = sys.dof;
        let (first, second) = conds.readonly(py)?;
        let (fa, fb) = (
            slice("conditions.first", &first)?,
            slice("conditions.second", &second)?,
        );
        if fa.len() % dof != 0 || fb.len() != fa.len() {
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
        let (x, results) = py.detach(|| -> Result<_, CoreError> {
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
