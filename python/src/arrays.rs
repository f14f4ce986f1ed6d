//! Reading numpy arguments: float64 arrays of shape (n,) or (n, N), with clear errors.

use std::borrow::Cow;

use numpy::{
    IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors::{array_error, raise};

/// Largest number of degrees of freedom the whole-array functions (`reflect_array`,
/// `filter_hs`, `eop`, `sop`) accept.
pub const MAX_DOF: usize = 6;

/// Samples of a float64 numpy argument: the array's own memory when it is C-contiguous,
/// else (Fortran order, strided views) one row-major copy (never a Python object per sample).
pub struct Samples<'py> {
    array: PyReadonlyArrayDyn<'py, f64>,
    copy: Option<Vec<f64>>,
    /// Number of samples.
    pub rows: usize,
    /// Whether the input was one-dimensional (then results are too).
    pub flat: bool,
}

impl Samples<'_> {
    /// Row-major data, `rows * dof` values.
    pub fn data(&self) -> &[f64] {
        match &self.copy {
            Some(c) => c,
            None => self.array.as_slice().unwrap_or(&[]),
        }
    }
}

fn float64_array<'py>(
    py: Python<'py>,
    arg: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    obj.extract().map_err(|_| {
        let got = obj
            .getattr("dtype")
            .map(|d| d.to_string())
            .unwrap_or_else(|_| obj.get_type().to_string());
        array_error(
            py,
            arg,
            format!("`{arg}` must be a numpy float64 array, got {got}; use np.asarray({arg}, dtype=float)"),
        )
    })
}

fn borrowed(array: PyReadonlyArrayDyn<'_, f64>, rows: usize, flat: bool) -> Samples<'_> {
    // `as_slice` also accepts Fortran order, whose memory is not row-major.
    let copy = if array.is_c_contiguous() {
        None
    } else {
        Some(array.as_array().iter().copied().collect())
    };
    Samples {
        array,
        copy,
        rows,
        flat,
    }
}

/// Reads `obj` as float64 samples of `dof` components: shape `(n,)` when `dof == 1`, or
/// `(n, dof)`.
pub fn samples<'py>(
    py: Python<'py>,
    arg: &str,
    obj: &Bound<'py, PyAny>,
    dof: usize,
) -> PyResult<Samples<'py>> {
    let array = float64_array(py, arg, obj)?;
    let shape = array.shape().to_vec();
    let (rows, flat) = match shape.as_slice() {
        [n] if dof == 1 => (*n, true),
        [n, d] if *d == dof => (*n, false),
        _ => {
            return Err(array_error(
                py,
                arg,
                format!(
                    "`{arg}` has shape {shape:?}; expected (n,){} or (n, {dof}) for {dof} DOF",
                    if dof == 1 { "" } else { " only for 1 DOF," }
                ),
            ));
        }
    };
    Ok(borrowed(array, rows, flat))
}

/// Reads `obj` as float64 samples of any width from 1 to `max_dof`: shape `(n,)` (1
/// component) or `(n, N)`; returns the samples and N.
pub fn samples_up_to<'py>(
    py: Python<'py>,
    arg: &str,
    obj: &Bound<'py, PyAny>,
    max_dof: usize,
) -> PyResult<(Samples<'py>, usize)> {
    let array = float64_array(py, arg, obj)?;
    let (rows, flat, dof) = match *array.shape() {
        [n] => (n, true, 1),
        [n, d] if (1..=max_dof).contains(&d) => (n, false, d),
        ref s => {
            return Err(array_error(
                py,
                arg,
                format!(
                    "`{arg}` has shape {s:?}; expected (n,) or (n, N) with 1 <= N <= {max_dof}"
                ),
            ));
        }
    };
    Ok((borrowed(array, rows, flat), dof))
}

/// Row-major data of a 2-D float64 array: its own memory when it is C-contiguous, else one
/// copy.
pub fn rows_of<'a>(array: &'a PyReadonlyArray2<'_, f64>) -> Cow<'a, [f64]> {
    match array.as_slice() {
        Ok(s) if array.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(array.as_array().iter().copied().collect()),
    }
}

/// Reads one sample of `dof` components from a float or a sequence of floats.
pub fn sample(py: Python<'_>, arg: &str, obj: &Bound<'_, PyAny>, dof: usize) -> PyResult<Vec<f64>> {
    if let (true, Ok(x)) = (dof == 1, obj.extract::<f64>()) {
        return Ok(vec![x]);
    }
    match obj.extract::<Vec<f64>>() {
        Ok(v) if v.len() == dof => Ok(v),
        _ => Err(array_error(
            py,
            arg,
            format!(
                "`{arg}` must be {} for {dof} DOF",
                if dof == 1 {
                    "a float"
                } else {
                    "a sequence of floats"
                }
            ),
        )),
    }
}

/// Largest number of degrees of freedom of the stateful classes (stabilisers, virtual
/// therapist).
pub const MAX_CLASS_DOF: usize = 3;

/// Refuses a class's `dof` outside `1..=MAX_CLASS_DOF` with `ConfigError` keyed `dof`.
pub fn check_dof(py: Python<'_>, dof: usize) -> PyResult<()> {
    if (1..=MAX_CLASS_DOF).contains(&dof) {
        Ok(())
    } else {
        Err(raise(
            py,
            "ConfigError",
            format!("parameter `dof` = {dof} is outside its allowed range [1, {MAX_CLASS_DOF}]"),
            Some("dof".into()),
        ))
    }
}

/// Refuses two sample arguments of different lengths with `ArrayError` keyed `second`.
pub fn same_rows(
    py: Python<'_>,
    (first, a): (&str, &Samples<'_>),
    (second, b): (&str, &Samples<'_>),
) -> PyResult<()> {
    if a.rows == b.rows {
        Ok(())
    } else {
        Err(array_error(
            py,
            second,
            format!(
                "`{first}` has {} samples but `{second}` has {}",
                a.rows, b.rows
            ),
        ))
    }
}

/// The result of one step: a float for 1 DOF, else a float64 array of the components.
pub fn sample_out(py: Python<'_>, out: &[f64]) -> PyResult<Py<PyAny>> {
    Ok(match out {
        [x] => x.into_pyobject(py)?.into_any().unbind(),
        _ => PyArray1::from_slice(py, out).into_any().unbind(),
    })
}

/// The result of a run over `rows * dof` values: shape `(rows,)` when the input was
/// one-dimensional (`flat`), else `(rows, dof)`.
pub fn run_out(py: Python<'_>, out: Vec<f64>, flat: bool, dof: usize) -> PyResult<Py<PyAny>> {
    let rows = out.len() / dof.max(1);
    let arr = out.into_pyarray(py);
    Ok(if flat {
        arr.into_any().unbind()
    } else {
        arr.reshape([rows, dof])?.into_any().unbind()
    })
}
