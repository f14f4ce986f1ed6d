//! Bindings of `telerehab_core::stability`: the L1 norm, the small-gain test of \[projection\],
//! eq. (15), positive realness and the grid H-infinity norm. Dict keys match the CLI's
//! `telerehab stability ... --json`.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;
use telerehab_core::stability::{
    FrequencyGrid, TfError, TransferFunction, check_positive_real, hinf_norm, l1_norm, small_gain,
};
use telerehab_sim::report::stability::{l1_json, small_gain_json};

use crate::errors::{config_error, raise};

fn tf_error(py: Python<'_>, label: &str, e: TfError) -> PyErr {
    let key = match e {
        TfError::Empty(w) | TfError::NonFinite(w) => w,
        TfError::OrderTooHigh { which, .. } => which,
        TfError::ZeroDenominator => "den",
    };
    raise(
        py,
        "ConfigError",
        format!("{label}: {e}"),
        Some(format!("{label}.{key}")),
    )
}

fn tf(py: Python<'_>, label: &str, num: &[f64], den: &[f64]) -> PyResult<TransferFunction> {
    TransferFunction::new(num, den).map_err(|e| tf_error(py, label, e))
}

/// A JSON value as the Python object `json.loads` would give (numbers stay int or float).
fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, item) in map {
                d.set_item(k, json_to_py(py, item)?)?;
            }
            d.into_any()
        }
    })
}

/// A JSON object (the CLI's `--json`, built by sim) as a dict.
pub fn json_dict<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyDict>> {
    Ok(json_to_py(py, v)?.cast_into::<PyDict>()?)
}

/// `{"l1": float | None, "bounded": bool, "error_bound": float | None, "reason": str | None}`,
/// the object of `telerehab stability l1 --json`.
#[pyfunction]
pub fn l1_norm_dict<'py>(
    py: Python<'py>,
    num: Vec<f64>,
    den: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let h = tf(py, "h", &num, &den)?;
    let r = py.detach(|| l1_norm(&h));
    json_dict(py, &l1_json(&r))
}

/// `{"product", "product_upper", "verdict": "stable" | "not_provable", "reason",
/// "hs_l1", "zp_inv_l1"}` for `H_s` and the patient impedance `Z_p` (eq. 3), the object of
/// `telerehab stability small-gain --json`.
#[pyfunction]
pub fn small_gain_dict<'py>(
    py: Python<'py>,
    hs_num: Vec<f64>,
    hs_den: Vec<f64>,
    zp_num: Vec<f64>,
    zp_den: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let hs = tf(py, "hs", &hs_num, &hs_den)?;
    let zp = tf(py, "zp", &zp_num, &zp_den)?;
    let r = py.detach(|| small_gain(&hs, &zp));
    json_dict(py, &small_gain_json(&r))
}

/// `None` when `num / den` is positive real, else the reason.
#[pyfunction]
pub fn positive_real_reason(
    py: Python<'_>,
    num: Vec<f64>,
    den: Vec<f64>,
) -> PyResult<Option<String>> {
    let h = tf(py, "h", &num, &den)?;
    Ok(check_positive_real(&h).err().map(|e| e.to_string()))
}

/// `(peak, omega)` of `|H(j omega)|` on a log grid (omega = inf for the feed-through);
/// raises ConfigError when `H` is unstable or improper.
#[pyfunction]
#[pyo3(signature = (num, den, w_min = 1e-4, w_max = 1e5, points = 2000))]
pub fn hinf_norm_grid(
    py: Python<'_>,
    num: Vec<f64>,
    den: Vec<f64>,
    w_min: f64,
    w_max: f64,
    points: usize,
) -> PyResult<(f64, f64)> {
    let h = tf(py, "h", &num, &den)?;
    let grid = FrequencyGrid::new(w_min, w_max, points).map_err(|e| config_error(py, e))?;
    let r = hinf_norm(&h, grid).map_err(|u| {
        raise(
            py,
            "ConfigError",
            format!("H has no finite H-inf norm: {u}"),
            Some("h".into()),
        )
    })?;
    Ok((r.peak, r.omega))
}

/// Adds this file's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(l1_norm_dict, m)?)?;
    m.add_function(wrap_pyfunction!(small_gain_dict, m)?)?;
    m.add_function(wrap_pyfunction!(positive_real_reason, m)?)?;
    m.add_function(wrap_pyfunction!(hinf_norm_grid, m)?)?;
    Ok(())
}
