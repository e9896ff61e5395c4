//! `solve_tridiagonal`, `element_matrix`, `superpose`, `node_times`, `gauss_times`, and the
//! passes over a forced run's inputs and outputs: `all_finite`, `stack_rows`, `deflections`,
//! `superpose_planes`.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::errors::{guarded, slice, zeros, zeros_2d};
use super::pool::detach;
use super::types::TridiagonalMethod;
use crate::assembly::{
    condensed_element, element_matrix as core_element_matrix, ModalCoefficients,
};
use crate::error::CoreError;
use crate::superpose::{superpose as core_superpose, Layout};
use crate::tridiagonal;

/// A general tridiagonal system; returns the solution, the method used ("thomas" or "pivoted")
/// and the scaled residual.
#[pyfunction]
#[pyo3(signature = (*, lower, diag, upper, rhs, method))]
pub fn solve_tridiagonal<'py>(
    py: Python<'py>,
    lower: PyReadonlyArray1<'py, f64>,
    diag: PyReadonlyArray1<'py, f64>,
    upper: PyReadonlyArray1<'py, f64>,
    rhs: PyReadonlyArray1<'py, f64>,
    method: &Bound<'py, TridiagonalMethod>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, &'static str, f64)> {
    guarded("solve_tridiagonal", || {
        let (l, d, u, r) = (
            slice("lower", &lower)?,
            slice("diag", &diag)?,
            slice("upper", &upper)?,
            slice("rhs", &rhs)?,
        );
        if d.is_empty() {
            return Err(PyValueError::new_err("diag: must not be empty"));
        }
        let thomas = match *method.get() {
            TridiagonalMethod::Auto => {
                l.len() == d.len() && u.len() == d.len() && tridiagonal::thomas_is_safe(l, d, u)
            }
            TridiagonalMethod::Thomas => true,
            TridiagonalMethod::Pivoted => false,
        };
        let (x, res) = detach(py, || -> Result<_, CoreError> {
            let x = if thomas {
                tridiagonal::solve_thomas(l, d, u, r)?
            } else {
                tridiagonal::solve_pivoted(l, d, u, r)?
            };
            let res = tridiagonal::scaled_residual(l, d, u, r, &x);
            Ok((x, res))
        })?;
        Ok((
            x.into_pyarray(py),
            if thomas { "thomas" } else { "pivoted" },
            res,
        ))
    })
}

/// The element matrix of paper Eq. 8 as nested lists; for `order` 2 or 3 with the interior
/// nodes condensed (the linear element plus the condensation's correction, as the solver's
/// rows take it).
#[pyfunction]
#[pyo3(signature = (*, mass, damping, omega2, h, order = 1))]
pub fn element_matrix(
    mass: f64,
    damping: f64,
    omega2: f64,
    h: f64,
    order: usize,
) -> PyResult<[[f64; 2]; 2]> {
    guarded("element_matrix", || {
        if !(1..=3).contains(&order) {
            return Err(CoreError::Value {
                argument: "order",
                message: format!("must be 1, 2 or 3, got {order}"),
            }
            .into());
        }
        for (name, v) in [
            ("mass", mass),
            ("damping", damping),
            ("omega2", omega2),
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
        let coef = ModalCoefficients {
            mass,
            damping,
            stiffness: omega2,
        };
        let mut e = core_element_matrix(&coef, h);
        let correction = condensed_element(&coef, h, order).correction;
        for (row, add) in e.iter_mut().zip(correction) {
            for (v, x) in row.iter_mut().zip(add) {
                *v += x;
            }
        }
        if e.iter().flatten().any(|v| !v.is_finite()) {
            return Err(CoreError::Overflow {
                message: format!(
                    "the element matrix is not representable in float64 (mass / h = {mass:e} / {h:e}, omega2 * h = {omega2:e} * {h:e})"
                ),
            }
            .into());
        }
        Ok(e)
    })
}

/// `a @ w` for a long history `a` of shape `(n, q)` (given as its C-contiguous transpose, shape
/// `(q, n)`, when `a_transposed`) and a small `w` of shape `(q, p)`: the C-contiguous `(n, p)`
/// product and whether every value of it is finite. One pass, parallel over blocks of rows.
#[pyfunction]
#[pyo3(signature = (*, a, w, a_transposed))]
pub fn superpose<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    w: PyReadonlyArray2<'py, f64>,
    a_transposed: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, bool)> {
    guarded("superpose", || {
        let [r, c] = [a.shape()[0], a.shape()[1]];
        let (n, layout) = if a_transposed {
            (c, Layout::Columns)
        } else {
            (r, Layout::Rows)
        };
        let [q, p] = [w.shape()[0], w.shape()[1]];
        let a_s = a
            .as_slice()
            .map_err(|_| PyValueError::new_err("a: must be a C-contiguous float64 array"))?;
        let w_s = w
            .as_slice()
            .map_err(|_| PyValueError::new_err("w: must be a C-contiguous float64 array"))?;
        let out = zeros_2d(py, n, p)?;
        // SAFETY: the array was just created here and is not visible to Python yet, so no one
        // else reads or writes it while the GIL is released.
        let out_s = unsafe { out.as_slice_mut()? };
        let finite = detach(py, || core_superpose(a_s, layout, n, w_s, q, p, out_s))?;
        Ok((out, finite))
    })
}

/// `sum_k planes[k] w[k, :]` of separate equally long float64 vectors `planes` and a
/// C-contiguous `(len(planes), p)` matrix `w`, as a new `(p, n)` array (one row per column of
/// `w`), and whether all of it is finite. One parallel pass; the planes are read in place.
#[pyfunction]
#[pyo3(signature = (*, planes, w))]
pub fn superpose_planes<'py>(
    py: Python<'py>,
    planes: Vec<PyReadonlyArray1<'py, f64>>,
    w: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, bool)> {
    guarded("superpose_planes", || {
        let rows: Vec<&[f64]> = planes
            .iter()
            .map(|a| slice("planes", a))
            .collect::<PyResult<_>>()?;
        let [q, p] = [w.shape()[0], w.shape()[1]];
        if q != rows.len() {
            return Err(PyValueError::new_err(format!(
                "w: one row per plane expected ({}), got {q}",
                rows.len()
            )));
        }
        let w_s = w
            .as_slice()
            .map_err(|_| PyValueError::new_err("w: must be a C-contiguous float64 array"))?;
        let n = rows.first().map_or(0, |a| a.len());
        let out = zeros_2d(py, p, n)?;
        // SAFETY: the array was just created here and is not visible to Python yet.
        let out_s = unsafe { out.as_slice_mut()? };
        let finite = detach(py, || {
            crate::superpose::superpose_planes(&rows, w_s, p, out_s)
        })?;
        Ok((out, finite))
    })
}

/// The node times `t1 + (t2 - t1) (i / n)` of `n_elements` equal elements (the last exactly
/// `t2`): the uniform mesh's own formula, filled in one parallel pass.
#[pyfunction]
#[pyo3(signature = (*, t1, t2, n_elements))]
pub fn node_times<'py>(
    py: Python<'py>,
    t1: f64,
    t2: f64,
    n_elements: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    guarded("node_times", || {
        let mesh = crate::assembly::Mesh::Uniform { t1, t2, n_elements };
        mesh.validate()?;
        let n_nodes = n_elements
            .checked_add(1)
            .ok_or(CoreError::Memory { bytes: usize::MAX })?;
        let arr = zeros(py, n_nodes)?;
        // SAFETY: the array was just created here and is not visible to Python yet.
        let t = unsafe { arr.as_slice_mut()? };
        detach(py, || {
            use rayon::prelude::*;
            const BLOCK: usize = 1 << 16;
            t.par_chunks_mut(BLOCK)
                .enumerate()
                .for_each(|(k, c)| mesh.nodes_into(k * BLOCK, c));
        });
        Ok(arr)
    })
}

/// The points `t_e + (t_{e+1} - t_e) c_k` of every element of the node times `t`, for the
/// fractions `c` of an element: flat, element-major (`(len(t) - 1) * len(c)`), in one parallel
/// pass (each value rounded as NumPy's `t[:-1] + h * c` would be).
#[pyfunction]
#[pyo3(signature = (*, t, fractions))]
pub fn gauss_times<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    fractions: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    guarded("gauss_times", || {
        let (t, c) = (slice("t", &t)?, slice("fractions", &fractions)?);
        let (n, q) = (t.len().saturating_sub(1), c.len());
        if q == 0 {
            return Err(PyValueError::new_err("fractions: expected at least one"));
        }
        let arr = zeros(
            py,
            n.checked_mul(q)
                .ok_or(CoreError::Memory { bytes: usize::MAX })?,
        )?;
        // SAFETY: the array was just created here and is not visible to Python yet.
        let out = unsafe { arr.as_slice_mut()? };
        detach(py, || {
            use rayon::prelude::*;
            const BLOCK: usize = 1 << 14;
            out.par_chunks_mut(BLOCK * q)
                .enumerate()
                .for_each(|(k, block)| {
                    let t = &t[k * BLOCK..];
                    match *c {
                        [a, b] => element_points(t, [a, b], block),
                        [a, b, d] => element_points(t, [a, b, d], block),
                        [a, b, d, e] => element_points(t, [a, b, d, e], block),
                        _ => {
                            for (j, row) in block.chunks_exact_mut(q).enumerate() {
                                let h = t[j + 1] - t[j];
                                for (v, &ck) in row.iter_mut().zip(c) {
                                    *v = t[j] + h * ck;
                                }
                            }
                        }
                    }
                });
        });
        Ok(arr)
    })
}

/// `out[j * Q + k] = t[j] + (t[j + 1] - t[j]) c[k]` for the elements of `out`'s rows, the
/// rule's size fixed for the loop.
#[inline(always)]
fn element_points<const Q: usize>(t: &[f64], c: [f64; Q], out: &mut [f64]) {
    for (row, w) in out.chunks_exact_mut(Q).zip(t.windows(2)) {
        let h = w[1] - w[0];
        for (v, ck) in row.iter_mut().zip(c) {
            *v = w[0] + h * ck;
        }
    }
}

/// Whether every value of the contiguous float64 array `a` (any shape) is finite: one
/// parallel read.
#[pyfunction]
#[pyo3(signature = (*, a))]
pub fn all_finite<'py>(py: Python<'py>, a: PyReadonlyArrayDyn<'py, f64>) -> PyResult<bool> {
    guarded("all_finite", || {
        let a = a
            .as_slice()
            .map_err(|_| PyValueError::new_err("a: must be a contiguous float64 array"))?;
        Ok(detach(py, || crate::passes::all_finite(a)))
    })
}

/// The equally long float64 vectors `inputs` as the rows of one new `(len(inputs), n)` array,
/// and whether every value is finite (checked in the same pass).
#[pyfunction]
#[pyo3(signature = (*, inputs))]
pub fn stack_rows<'py>(
    py: Python<'py>,
    inputs: Vec<PyReadonlyArray1<'py, f64>>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, bool)> {
    guarded("stack_rows", || {
        let rows: Vec<&[f64]> = inputs
            .iter()
            .map(|a| slice("inputs", a))
            .collect::<PyResult<_>>()?;
        let n = rows.first().map_or(0, |a| a.len());
        let out = zeros_2d(py, rows.len(), n)?;
        // SAFETY: the array was just created here and is not visible to Python yet.
        let out_s = unsafe { out.as_slice_mut()? };
        let finite = detach(py, || crate::passes::stack_rows(&rows, out_s))?;
        Ok((out, finite))
    })
}

/// Deflections of a C-contiguous history `x` (`(r, d)`): `x[:, i] - x[:, j]` for each pair
/// `(i, j)`, and `x[:, c] - inputs[j]` for each contact `(c, j)`, with `inputs` a C-contiguous
/// `(m, r)` array (one row per ground input). Returns the two `(r, len)` arrays.
#[pyfunction]
#[pyo3(signature = (*, x, pairs, inputs, contacts))]
#[allow(clippy::type_complexity)]
pub fn deflections<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    pairs: Vec<(usize, usize)>,
    inputs: PyReadonlyArray2<'py, f64>,
    contacts: Vec<(usize, usize)>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    guarded("deflections", || {
        let [r, d] = [x.shape()[0], x.shape()[1]];
        if inputs.shape()[1] != r && !contacts.is_empty() {
            return Err(PyValueError::new_err(format!(
                "inputs: expected {r} values per input (one per row of x), got {}",
                inputs.shape()[1]
            )));
        }
        let x_s = x
            .as_slice()
            .map_err(|_| PyValueError::new_err("x: must be a C-contiguous float64 array"))?;
        let in_s = inputs
            .as_slice()
            .map_err(|_| PyValueError::new_err("inputs: must be a C-contiguous float64 array"))?;
        let between = zeros_2d(py, r, pairs.len())?;
        let ground = zeros_2d(py, r, contacts.len())?;
        // SAFETY: both arrays were just created here and are not visible to Python yet.
        let (b_s, g_s) = unsafe { (between.as_slice_mut()?, ground.as_slice_mut()?) };
        detach(py, || {
            crate::passes::deflections(x_s, d, &pairs, in_s, &contacts, b_s, g_s)
        })?;
        Ok((between, ground))
    })
}
