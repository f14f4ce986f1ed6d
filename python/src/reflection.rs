//! Bindings of `telerehab_core::reflection` (\[projection\]): the projection laws (13), (14), the
//! augmented laws (16), (17) and the `H_s` filter of eq. (12), over whole numpy arrays.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telerehab_core::reflection::{
    AugmentedConfig, AugmentedReflector, HsError, PositiveRealFilter, PositiveRealFilterConfig,
    Therapy,
};

use crate::arrays::{MAX_DOF, rows_of};
use crate::errors::{array_error, config_error, raise};

fn therapy(py: Python<'_>, name: &str) -> PyResult<Therapy> {
    match name {
        "resistive" => Ok(Therapy::Resistive),
        "assistive" => Ok(Therapy::Assistive),
        other => Err(raise(
            py,
            "ConfigError",
            format!("therapy must be \"resistive\" or \"assistive\", got `{other}`"),
            Some("therapy".into()),
        )),
    }
}

struct Reflected {
    f_r: Vec<f64>,
    ratio: Vec<f64>,
    coefficient: Vec<f64>,
    saturated: Vec<bool>,
    augmented: Vec<bool>,
    fault: Vec<u8>,
}

fn run_law<const N: usize>(cfg: AugmentedConfig, f_th: &[f64], f_v: &[f64]) -> Reflected {
    let rows = f_th.len() / N;
    let mut law = AugmentedReflector::<N>::new(cfg);
    let mut out = Reflected {
        f_r: Vec::with_capacity(rows * N),
        ratio: Vec::with_capacity(rows),
        coefficient: Vec::with_capacity(rows),
        saturated: Vec::with_capacity(rows),
        augmented: Vec::with_capacity(rows),
        fault: Vec::with_capacity(rows),
    };
    for k in 0..rows {
        let a = nalgebra::SVector::<f64, N>::from_column_slice(&f_th[k * N..(k + 1) * N]);
        let b = nalgebra::SVector::<f64, N>::from_column_slice(&f_v[k * N..(k + 1) * N]);
        let f = law.step(&a, &b);
        out.f_r.extend_from_slice(f.as_slice());
        let t = law.telemetry();
        out.ratio.push(t.ratio);
        out.coefficient.push(t.coefficient);
        out.saturated.push(t.saturated());
        out.augmented.push(t.augmented);
        out.fault.push(t.fault.bits());
    }
    out
}

/// The reflection law over arrays of shape (T, N): returns `f_r` (T, N) and the per-sample
/// telemetry `ratio`, `coefficient`, `saturated`, `augmented`, `fault` (T,).
/// `beta = 0` is the plain projection (13)/(14); `beta > 0` the augmented law (16)/(17).
#[pyfunction]
#[pyo3(signature = (therapy_name, f_th_hat, f_v, epsilon = 1e-6, beta = 0.0))]
pub fn reflect_array<'py>(
    py: Python<'py>,
    therapy_name: &str,
    f_th_hat: PyReadonlyArray2<'py, f64>,
    f_v: PyReadonlyArray2<'py, f64>,
    epsilon: f64,
    beta: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let t = therapy(py, therapy_name)?;
    let cfg = AugmentedConfig::new(t, epsilon, beta).map_err(|e| config_error(py, e))?;
    let (sa, sb) = (f_th_hat.shape().to_vec(), f_v.shape().to_vec());
    if sa != sb {
        return Err(array_error(
            py,
            "f_v",
            format!("f_th_hat has shape {sa:?} but f_v has shape {sb:?}"),
        ));
    }
    let (rows, n) = (sa[0], sa[1]);
    if n == 0 || n > MAX_DOF {
        return Err(array_error(
            py,
            "f_v",
            format!("between 1 and {MAX_DOF} degrees of freedom are supported, got {n}"),
        ));
    }
    let (a, b) = (rows_of(&f_th_hat), rows_of(&f_v));
    let out = py.detach(|| match n {
        1 => run_law::<1>(cfg, &a, &b),
        2 => run_law::<2>(cfg, &a, &b),
        3 => run_law::<3>(cfg, &a, &b),
        4 => run_law::<4>(cfg, &a, &b),
        5 => run_law::<5>(cfg, &a, &b),
        _ => run_law::<6>(cfg, &a, &b),
    });
    let d = PyDict::new(py);
    let f_r = PyArray1::from_vec(py, out.f_r).reshape([rows, n])?;
    d.set_item("f_r", f_r)?;
    d.set_item("ratio", PyArray1::from_vec(py, out.ratio))?;
    d.set_item("coefficient", PyArray1::from_vec(py, out.coefficient))?;
    d.set_item("saturated", PyArray1::from_vec(py, out.saturated))?;
    d.set_item("augmented", PyArray1::from_vec(py, out.augmented))?;
    d.set_item("fault", PyArray1::from_vec(py, out.fault))?;
    Ok(d)
}

fn hs_error(py: Python<'_>, e: HsError) -> PyErr {
    let key = match e {
        HsError::Config(c) => c.parameter().to_string(),
        _ => "h_s".to_string(),
    };
    raise(py, "ConfigError", e.to_string(), Some(key))
}

fn run_filter<const N: usize>(cfg: PositiveRealFilterConfig, v: &[f64]) -> Vec<f64> {
    let mut f = PositiveRealFilter::<N>::new(cfg);
    let mut out = Vec::with_capacity(v.len());
    for row in v.chunks_exact(N) {
        let y = f.step(&nalgebra::SVector::<f64, N>::from_column_slice(row));
        out.extend_from_slice(y.as_slice());
    }
    out
}

/// `f_v = H_s(s) v_p` (eq. 12) over a velocity array of shape (T, N), sampled every `dt`
/// seconds, from rest. `H_s = num / den` (descending powers of s) must be positive real.
#[pyfunction]
pub fn filter_hs<'py>(
    py: Python<'py>,
    num: Vec<f64>,
    den: Vec<f64>,
    dt: f64,
    v_p: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cfg = PositiveRealFilterConfig::rational(dt, &num, &den).map_err(|e| hs_error(py, e))?;
    let shape = v_p.shape().to_vec();
    let n = shape[1];
    if n == 0 || n > MAX_DOF {
        return Err(array_error(
            py,
            "v_p",
            format!("between 1 and {MAX_DOF} degrees of freedom are supported, got {n}"),
        ));
    }
    let v = rows_of(&v_p);
    let out = py.detach(|| match n {
        1 => run_filter::<1>(cfg, &v),
        2 => run_filter::<2>(cfg, &v),
        3 => run_filter::<3>(cfg, &v),
        4 => run_filter::<4>(cfg, &v),
        5 => run_filter::<5>(cfg, &v),
        _ => run_filter::<6>(cfg, &v),
    });
    PyArray1::from_vec(py, out).reshape([shape[0], n])
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(reflect_array, m)?)?;
    m.add_function(wrap_pyfunction!(filter_hs, m)?)?;
    Ok(())
}
