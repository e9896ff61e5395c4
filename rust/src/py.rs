//! Python bindings: the only file that touches pyo3 and numpy. The Python package validates and
//! normalises arguments first; everything is checked again here, and errors come back as the
//! exception family of `tractor_fem.errors`.

use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::assembly::{element_matrix, Mesh, ModalCoefficients, ModalSystem};
use crate::batch::{solve_batch, BatchItem, BatchOutput};
use crate::error::{try_zeroed, CoreError};
use crate::modal_solver::{
    solve_modal_into, BoundaryMethod, Conditions, Derivatives, Pivoting, SolveOptions, SolveReport,
};
use crate::tridiagonal;

fn errors_class(py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
    Ok(py.import("tractor_fem.errors")?.getattr(name)?.unbind())
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        let message = e.to_string();
        match e {
            CoreError::Shape { .. } | CoreError::Value { .. } => PyValueError::new_err(message),
            CoreError::Memory { .. } => PyMemoryError::new_err(message),
            CoreError::Singular { .. } => {
                Python::attach(|py| match errors_class(py, "SingularSystemError") {
                    Ok(cls) => PyErr::from_value(
                        cls.bind(py)
                            .call1((message,))
                            .unwrap_or_else(|err| err.into_value(py).into_bound(py).into_any()),
                    ),
                    Err(err) => err,
                })
            }
            CoreError::Overflow { .. } => {
                Python::attach(|py| match errors_class(py, "SolutionOverflowError") {
                    Ok(cls) => PyErr::from_value(
                        cls.bind(py)
                            .call1((message,))
                            .unwrap_or_else(|err| err.into_value(py).into_bound(py).into_any()),
                    ),
                    Err(err) => err,
                })
            }
        }
    }
}

fn parse_conditions(kind: &str, a: f64, b: f64) -> PyResult<Conditions> {
    match kind {
        "boundary" => Ok(Conditions::Boundary { start: a, end: b }),
        "initial" => Ok(Conditions::Initial { value: a, rate: b }),
        _ => Err(PyValueError::new_err(format!(
            "kind: expected 'boundary' or 'initial', got {kind:?}"
        ))),
    }
}

fn parse_options(
    method: &str,
    pivoting: &str,
    derivatives: &str,
    residual: bool,
) -> PyResult<SolveOptions> {
    let method = match method {
        "auto" => BoundaryMethod::Auto,
        "elimination" => BoundaryMethod::Elimination,
        "shooting" => BoundaryMethod::Shooting,
        _ => {
            return Err(PyValueError::new_err(format!(
                "method: expected 'auto', 'elimination' or 'shooting', got {method:?}"
            )))
        }
    };
    let pivoting = match pivoting {
        "auto" => Pivoting::Auto,
        "never" => Pivoting::Never,
        _ => {
            return Err(PyValueError::new_err(format!(
                "pivoting: expected 'auto' or 'never', got {pivoting:?}"
            )))
        }
    };
    let derivatives = match derivatives {
        "none" => Derivatives::None,
        "forward" => Derivatives::Forward,
        "central" => Derivatives::Central,
        "flux" => Derivatives::Flux,
        _ => {
            return Err(PyValueError::new_err(format!(
                "derivatives: expected 'none', 'forward', 'central' or 'flux', got {derivatives:?}"
            )))
        }
    };
    Ok(SolveOptions {
        method,
        pivoting,
        derivatives,
        residual,
        parallel: true,
    })
}

fn mesh_from<'a>(
    t0: f64,
    t1: f64,
    n_elements: usize,
    nodes: Option<&'a [f64]>,
) -> PyResult<Mesh<'a>> {
    let mesh = match nodes {
        Some(t) if t.len() != n_elements.saturating_add(1) => {
            return Err(CoreError::Shape {
                argument: "nodes",
                expected: n_elements.saturating_add(1),
                got: t.len(),
            }
            .into())
        }
        Some(t) => Mesh::Nodes(t),
        None => Mesh::Uniform { t0, t1, n_elements },
    };
    mesh.validate()?;
    Ok(mesh)
}

fn report_dict<'py>(py: Python<'py>, r: &SolveReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("solver", r.solver.name())?;
    d.set_item("from_end", r.from_end)?;
    d.set_item("interchanges", r.interchanges)?;
    d.set_item("min_pivot_ratio", r.min_pivot_ratio)?;
    d.set_item("scaled_residual", r.scaled_residual)?;
    d.set_item("condition_estimate", r.condition_estimate)?;
    Ok(d)
}

/// Output arrays allocated by NumPy (whose allocator asks the kernel for huge pages on large
/// arrays: first-touch page faults would otherwise cost more than the solve).
fn outputs<'py>(py: Python<'py>, n: usize, derivatives: bool) -> PyResult<Triple<'py>> {
    let make = || PyArray1::<f64>::zeros(py, n, false);
    Ok(if derivatives {
        (make(), Some(make()), Some(make()))
    } else {
        (make(), None, None)
    })
}

fn slice<'a>(name: &str, a: &'a PyReadonlyArray1<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name}: must be a contiguous float64 array")))
}

type Triple<'py> = (
    Bound<'py, PyArray1<f64>>,
    Option<Bound<'py, PyArray1<f64>>>,
    Option<Bound<'py, PyArray1<f64>>>,
);

/// One modal equation; see `tractor_fem.solve_modal` for the meaning of the arguments.
#[pyfunction]
#[pyo3(signature = (mass, damping, stiffness, t0, t1, n_elements, nodes, kind, a, b, load, method, pivoting, derivatives, residual, threads=None, order=1, load_gauss=None))]
#[allow(clippy::too_many_arguments)]
fn solve_modal<'py>(
    py: Python<'py>,
    mass: f64,
    damping: f64,
    stiffness: f64,
    t0: f64,
    t1: f64,
    n_elements: usize,
    nodes: Option<PyReadonlyArray1<'py, f64>>,
    kind: &str,
    a: f64,
    b: f64,
    load: Option<PyReadonlyArray1<'py, f64>>,
    method: &str,
    pivoting: &str,
    derivatives: &str,
    residual: bool,
    threads: Option<usize>,
    order: usize,
    load_gauss: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<(Triple<'py>, Bound<'py, PyDict>)> {
    let cond = parse_conditions(kind, a, b)?;
    let mut opts = parse_options(method, pivoting, derivatives, residual)?;
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads: must be >= 1"));
    }
    opts.parallel = threads != Some(1);
    let pool = match threads {
        Some(t) if t > 1 => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| {
                    PyValueError::new_err(format!("threads: cannot start a thread pool: {e}"))
                })?,
        ),
        _ => None,
    };
    let nodes_slice = match &nodes {
        Some(t) => Some(slice("nodes", t)?),
        None => None,
    };
    let load_slice = match &load {
        Some(f) => Some(slice("load", f)?),
        None => None,
    };
    let mesh = mesh_from(t0, t1, n_elements, nodes_slice)?;
    let coef = ModalCoefficients {
        mass,
        damping,
        stiffness,
    };
    let gauss_slice = match &load_gauss {
        Some(f) => Some(slice("load_gauss", f)?),
        None => None,
    };
    let sys = ModalSystem::new(coef, mesh, load_slice)?
        .with_order(order)?
        .with_gauss_load(gauss_slice)?;
    let n = mesh.n_nodes();
    let want_derivs = opts.derivatives != Derivatives::None;
    let (eta, v, acc) = outputs(py, n, want_derivs)?;
    // SAFETY: the arrays were just created here and are not visible to Python yet, so no one
    // else reads or writes them while the GIL is released.
    let (eta_s, mut v_s, mut acc_s) = unsafe {
        (
            eta.as_slice_mut()?,
            v.as_ref().map(|x| x.as_slice_mut()).transpose()?,
            acc.as_ref().map(|x| x.as_slice_mut()).transpose()?,
        )
    };
    let report = py.detach(|| -> Result<_, CoreError> {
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
    let d = report_dict(py, &report)?;
    Ok(((eta, v, acc), d))
}

/// Many modal equations on one mesh, in parallel. Returns flat arrays (n_systems * n_nodes)
/// and one report dict or error message per system.
#[pyfunction]
#[pyo3(signature = (mass, damping, stiffness, kind, a, b, t0, t1, n_elements, nodes, loads, method, pivoting, derivatives, residual, threads, order=1, load_gauss=None))]
#[allow(clippy::too_many_arguments)]
fn solve_modal_batch<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray1<'py, f64>,
    damping: PyReadonlyArray1<'py, f64>,
    stiffness: PyReadonlyArray1<'py, f64>,
    kind: &str,
    a: PyReadonlyArray1<'py, f64>,
    b: PyReadonlyArray1<'py, f64>,
    t0: f64,
    t1: f64,
    n_elements: usize,
    nodes: Option<PyReadonlyArray1<'py, f64>>,
    loads: Option<PyReadonlyArray1<'py, f64>>,
    method: &str,
    pivoting: &str,
    derivatives: &str,
    residual: bool,
    threads: Option<usize>,
    order: usize,
    load_gauss: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<(Triple<'py>, Vec<Py<PyAny>>)> {
    let opts = parse_options(method, pivoting, derivatives, residual)?;
    let (m, c, k, aa, bb) = (
        slice("mass", &mass)?,
        slice("damping", &damping)?,
        slice("stiffness", &stiffness)?,
        slice("a", &a)?,
        slice("b", &b)?,
    );
    let count = m.len();
    for (name, len) in [
        ("damping", c.len()),
        ("stiffness", k.len()),
        ("a", aa.len()),
        ("b", bb.len()),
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
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads: must be >= 1"));
    }
    let mut items = Vec::with_capacity(count);
    for i in 0..count {
        items.push(BatchItem {
            coef: ModalCoefficients {
                mass: m[i],
                damping: c[i],
                stiffness: k[i],
            },
            cond: parse_conditions(kind, aa[i], bb[i])?,
        });
    }
    let nodes_slice = match &nodes {
        Some(t) => Some(slice("nodes", t)?),
        None => None,
    };
    let loads_slice = match &loads {
        Some(f) => Some(slice("loads", f)?),
        None => None,
    };
    let gauss_slice = match &load_gauss {
        Some(f) => Some(slice("load_gauss", f)?),
        None => None,
    };
    let mesh = mesh_from(t0, t1, n_elements, nodes_slice)?;
    let total = count
        .checked_mul(mesh.n_nodes())
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    let want_derivs = opts.derivatives != Derivatives::None;
    let (eta, v, acc) = outputs(py, total, want_derivs)?;
    // SAFETY: as in `solve_modal`: fresh arrays, invisible to Python until returned.
    let (eta_s, v_s, acc_s) = unsafe {
        (
            eta.as_slice_mut()?,
            v.as_ref().map(|x| x.as_slice_mut()).transpose()?,
            acc.as_ref().map(|x| x.as_slice_mut()).transpose()?,
        )
    };
    let results = py.detach(|| {
        solve_batch(
            &items,
            mesh,
            order,
            loads_slice,
            gauss_slice,
            &opts,
            BatchOutput {
                eta: eta_s,
                eta_dot: v_s,
                eta_ddot: acc_s,
            },
            threads,
        )
    })?;
    let mut reports = Vec::with_capacity(results.len());
    for r in results {
        reports.push(match r {
            Ok(rep) => report_dict(py, &rep)?.into_any().unbind(),
            Err(e) => {
                let err: PyErr = e.into();
                err.into_value(py).into_any()
            }
        });
    }
    Ok(((eta, v, acc), reports))
}

/// A general tridiagonal system; `method` is 'thomas', 'pivoted' or 'auto'.
#[pyfunction]
fn solve_tridiagonal<'py>(
    py: Python<'py>,
    lower: PyReadonlyArray1<'py, f64>,
    diag: PyReadonlyArray1<'py, f64>,
    upper: PyReadonlyArray1<'py, f64>,
    rhs: PyReadonlyArray1<'py, f64>,
    method: &str,
) -> PyResult<(Bound<'py, PyArray1<f64>>, String, f64)> {
    let (l, d, u, r) = (
        slice("lower", &lower)?,
        slice("diag", &diag)?,
        slice("upper", &upper)?,
        slice("rhs", &rhs)?,
    );
    if diag.len() == 0 {
        return Err(PyValueError::new_err("diag: must not be empty"));
    }
    let method = match method {
        "auto" => {
            if l.len() == d.len() && u.len() == d.len() && tridiagonal::thomas_is_safe(l, d, u) {
                "thomas"
            } else {
                "pivoted"
            }
        }
        "thomas" | "pivoted" => method,
        _ => {
            return Err(PyValueError::new_err(format!(
                "method: expected 'auto', 'thomas' or 'pivoted', got {method:?}"
            )))
        }
    };
    let (x, res) = py.detach(|| -> Result<_, CoreError> {
        let x = if method == "thomas" {
            tridiagonal::solve_thomas(l, d, u, r)?
        } else {
            tridiagonal::solve_pivoted(l, d, u, r)?
        };
        let res = tridiagonal::scaled_residual(l, d, u, r, &x);
        Ok((x, res))
    })?;
    Ok((x.into_pyarray(py), method.to_string(), res))
}

/// The element matrix of paper Eq. 8 as a nested list.
#[pyfunction]
#[pyo3(name = "element_matrix")]
fn element_matrix_py(mass: f64, damping: f64, stiffness: f64, h: f64) -> PyResult<[[f64; 2]; 2]> {
    for (name, v) in [
        ("mass", mass),
        ("damping", damping),
        ("omega2", stiffness),
        ("h", h),
    ] {
        if !v.is_finite() {
            return Err(CoreError::Value {
                argument: name,
                message: format!("must be finite, got {v}"),
            }
            .into());
        }
    }
    for (name, v) in [("mass", mass), ("h", h)] {
        if v <= 0.0 {
            return Err(CoreError::Value {
                argument: name,
                message: format!("must be > 0, got {v}"),
            }
            .into());
        }
    }
    let e = element_matrix(
        &ModalCoefficients {
            mass,
            damping,
            stiffness,
        },
        h,
    );
    if e.iter().flatten().any(|v| !v.is_finite()) {
        return Err(CoreError::Overflow {
            message: format!(
                "the element matrix is not representable in float64 (mass / h = {mass:e} / {h:e}, omega2 * h = {stiffness:e} * {h:e})"
            ),
        }
        .into());
    }
    Ok(e)
}

/// The numerical core of tractor_fem (private; import from `tractor_fem`).
#[pymodule]
mod _core {
    #[pymodule_export]
    use super::element_matrix_py;
    #[pymodule_export]
    use super::solve_coupled;
    #[pymodule_export]
    use super::solve_coupled_batch;
    #[pymodule_export]
    use super::solve_modal;
    #[pymodule_export]
    use super::solve_modal_batch;
    #[pymodule_export]
    use super::solve_tridiagonal;
}

// ---- coupled (non-decoupled) n-DOF solves -------------------------------------------------

fn parse_coupled_method(method: &str) -> PyResult<crate::coupled::CoupledMethod> {
    use crate::coupled::CoupledMethod;
    match method {
        "auto" => Ok(CoupledMethod::Auto),
        "shooting" => Ok(CoupledMethod::Shooting),
        "block_thomas" => Ok(CoupledMethod::BlockThomas),
        "sparse_lu" => Ok(CoupledMethod::SparseLu),
        _ => Err(PyValueError::new_err(format!(
            "method: expected 'auto', 'shooting', 'block_thomas' or 'sparse_lu', got {method:?}"
        ))),
    }
}

fn coupled_report_dict<'py>(
    py: Python<'py>,
    r: &crate::coupled::CoupledReport,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("solver", r.solver.name())?;
    d.set_item("fell_back", r.fell_back)?;
    d.set_item("segments", r.segments)?;
    d.set_item("min_pivot_ratio", r.min_pivot_ratio)?;
    d.set_item("scaled_residual", r.scaled_residual)?;
    Ok(d)
}

fn coupled_conditions<'a>(
    kind: &str,
    first: &'a [f64],
    second: &'a [f64],
) -> PyResult<crate::coupled::CoupledConditions<'a>> {
    use crate::coupled::CoupledConditions;
    match kind {
        "boundary" => Ok(CoupledConditions::Boundary {
            start: first,
            end: second,
        }),
        "initial" => Ok(CoupledConditions::Initial {
            value: first,
            rate: second,
        }),
        _ => Err(PyValueError::new_err(format!(
            "kind: expected 'boundary' or 'initial', got {kind:?}"
        ))),
    }
}

/// The validated coupled model on a uniform mesh, borrowing the matrices' data.
fn coupled_system<'a>(
    mass: &'a PyReadonlyArray1<'_, f64>,
    damping: &'a PyReadonlyArray1<'_, f64>,
    stiffness: &'a PyReadonlyArray1<'_, f64>,
    dof: usize,
    (t0, t1): (f64, f64),
    n_elements: usize,
) -> PyResult<crate::coupled::CoupledSystem<'a>> {
    let sys = crate::coupled::CoupledSystem {
        dof,
        mass: slice("mass", mass)?,
        damping: slice("damping", damping)?,
        stiffness: slice("stiffness", stiffness)?,
        t0,
        t1,
        n_elements,
    };
    sys.validate()?;
    Ok(sys)
}

/// The coupled equations `M x'' + B x' + K x = 0` (row-major flat `dof x dof` matrices) on a
/// uniform mesh; returns the flat `(n_elements + 1) * dof` nodal values and a report dict.
#[pyfunction]
#[pyo3(signature = (mass, damping, stiffness, dof, t0, t1, n_elements, kind, first, second, method, residual))]
#[allow(clippy::too_many_arguments)]
fn solve_coupled<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray1<'py, f64>,
    damping: PyReadonlyArray1<'py, f64>,
    stiffness: PyReadonlyArray1<'py, f64>,
    dof: usize,
    t0: f64,
    t1: f64,
    n_elements: usize,
    kind: &str,
    first: PyReadonlyArray1<'py, f64>,
    second: PyReadonlyArray1<'py, f64>,
    method: &str,
    residual: bool,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
    let method = parse_coupled_method(method)?;
    let sys = coupled_system(&mass, &damping, &stiffness, dof, (t0, t1), n_elements)?;
    let cond = coupled_conditions(kind, slice("first", &first)?, slice("second", &second)?)?;
    let (x, report) = py.detach(|| crate::coupled::solve_coupled(&sys, cond, method, residual))?;
    let d = coupled_report_dict(py, &report)?;
    Ok((x.into_pyarray(py), d))
}

type CoupledBatchOut<'py> = (Bound<'py, PyArray1<f64>>, Vec<Py<PyAny>>);

/// Many condition sets (`firsts`, `seconds`: flat `count * dof`) for one coupled model, in
/// parallel; returns the flat `count * (n_elements + 1) * dof` values and one report dict or
/// exception per set.
#[pyfunction]
#[pyo3(signature = (mass, damping, stiffness, dof, t0, t1, n_elements, kind, firsts, seconds, method, residual, threads))]
#[allow(clippy::too_many_arguments)]
fn solve_coupled_batch<'py>(
    py: Python<'py>,
    mass: PyReadonlyArray1<'py, f64>,
    damping: PyReadonlyArray1<'py, f64>,
    stiffness: PyReadonlyArray1<'py, f64>,
    dof: usize,
    t0: f64,
    t1: f64,
    n_elements: usize,
    kind: &str,
    firsts: PyReadonlyArray1<'py, f64>,
    seconds: PyReadonlyArray1<'py, f64>,
    method: &str,
    residual: bool,
    threads: Option<usize>,
) -> PyResult<CoupledBatchOut<'py>> {
    use crate::coupled::CoupledItem;
    let method = parse_coupled_method(method)?;
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads: must be >= 1"));
    }
    let sys = coupled_system(&mass, &damping, &stiffness, dof, (t0, t1), n_elements)?;
    let (fa, fb) = (slice("firsts", &firsts)?, slice("seconds", &seconds)?);
    if fa.len() % dof != 0 || fb.len() != fa.len() {
        return Err(CoreError::Shape {
            argument: "seconds",
            expected: fa.len(),
            got: fb.len(),
        }
        .into());
    }
    let count = fa.len() / dof;
    let mut items = Vec::with_capacity(count);
    for i in 0..count {
        items.push(CoupledItem {
            cond: coupled_conditions(
                kind,
                &fa[i * dof..(i + 1) * dof],
                &fb[i * dof..(i + 1) * dof],
            )?,
        });
    }
    let total = count
        .checked_mul((n_elements + 1).saturating_mul(dof))
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    let (x, results) = py.detach(|| -> Result<_, CoreError> {
        let mut x = try_zeroed(total)?;
        let r =
            crate::coupled::solve_coupled_batch(&sys, &items, method, residual, &mut x, threads)?;
        Ok((x, r))
    })?;
    let mut reports = Vec::with_capacity(results.len());
    for r in results {
        reports.push(match r {
            Ok(rep) => coupled_report_dict(py, &rep)?.into_any().unbind(),
            Err(e) => {
                let err: PyErr = e.into();
                err.into_value(py).into_any()
            }
        });
    }
    Ok((x.into_pyarray(py), reports))
}
