//! Bindings of the \[lar\] identifier and displayed impedance: `lar_identify_impedance` runs the
//! core's identification (pre-filter, absorbed-power onsets, least squares with the VAF window
//! search) on recorded numpy arrays, per Cartesian axis; `lar_displayed_impedance` evaluates
//! the fit (49) of `Z_d` (eq. 45) in either reading for the 1-DOF (Table I) or 2-DOF (sec. V.B)
//! teleoperator.

use nalgebra::{SMatrix, SVector};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use telerehab_core::control::hybrid::{Convention, DfrLinear, Mbk};
use telerehab_core::ident::{IdentConfig, IdentScratch, OnsetConfig, identify_axis};

use crate::arrays::{MAX_DOF, same_rows, samples_up_to};
use crate::errors::{config_error, raise};

/// Capacity for onset indices per axis.
const MAX_ONSETS: usize = 4096;

/// Identifies M, B, K per axis from the handle position `p` (m, shape (n,) or (n, N)) and the
/// hand's force on the handle `f` (N, same shape) sampled every `dt` s. Returns
/// `{"axes": [{...}, ...]}`, one dict per axis with `m, b, k, sd, t_w, nb_pos, nb_tot,
/// mean_vaf, onsets` (sample indices) and the window table `table` (`t_w, nb_pos, mean_vaf,
/// m, b, k` lists), or `error` (str) when no window is feasible.
#[pyfunction]
#[pyo3(signature = (p, f, dt, fc = Some(20.0), p_on = 1e-3, e_min = 5e-3, t_ref = 1.0, vaf_min = 95.0))]
#[allow(clippy::too_many_arguments)]
pub fn lar_identify_impedance<'py>(
    py: Python<'py>,
    p: &Bound<'py, PyAny>,
    f: &Bound<'py, PyAny>,
    dt: f64,
    fc: Option<f64>,
    p_on: f64,
    e_min: f64,
    t_ref: f64,
    vaf_min: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (ps, dof) = samples_up_to(py, "p", p, MAX_DOF)?;
    let (fs, fdof) = samples_up_to(py, "f", f, MAX_DOF)?;
    same_rows(py, ("p", &ps), ("f", &fs))?;
    if dof != fdof {
        return Err(raise(
            py,
            "ArrayError",
            format!("`p` has {dof} axes but `f` has {fdof}"),
            Some("f".into()),
        ));
    }
    let onset = OnsetConfig::new(p_on, e_min, t_ref).map_err(|e| config_error(py, e))?;
    let base = IdentConfig::paper(dt).map_err(|e| config_error(py, e))?;
    let cfg = IdentConfig {
        fc,
        onset,
        vaf_min,
        ..base
    }
    .validated()
    .map_err(|e| config_error(py, e))?;
    let n = ps.rows;
    let (pd, fd) = (ps.data().to_vec(), fs.data().to_vec());
    let results = py.detach(move || {
        let mut out = Vec::new();
        for axis in 0..dof {
            let pa: Vec<f64> = (0..n).map(|k| pd[k * dof + axis]).collect();
            let fa: Vec<f64> = (0..n).map(|k| fd[k * dof + axis]).collect();
            let (mut a, mut b, mut c, mut d, mut e) = (
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
            );
            let mut onsets = vec![0usize; MAX_ONSETS];
            let r = {
                let mut s = IdentScratch {
                    p: &mut a,
                    f: &mut b,
                    v: &mut c,
                    a: &mut d,
                    power: &mut e,
                    onsets: &mut onsets,
                };
                identify_axis(&pa, &fa, &cfg, &mut s)
            };
            let found = r.as_ref().map(|x| x.onsets.min(MAX_ONSETS)).unwrap_or(0);
            onsets.truncate(found);
            out.push((r, onsets, e));
        }
        out
    });
    let axes = PyList::empty(py);
    for (r, onsets, power) in results {
        let d = PyDict::new(py);
        match r {
            Ok(id) => {
                let best = id.best();
                d.set_item("m", best.mean[0])?;
                d.set_item("b", best.mean[1])?;
                d.set_item("k", best.mean[2])?;
                d.set_item("sd", best.sd.to_vec())?;
                d.set_item("t_w", best.t_w)?;
                d.set_item("nb_pos", best.nb_pos)?;
                d.set_item("nb_tot", id.nb_tot)?;
                d.set_item("mean_vaf", best.vaf_avg)?;
                let rows = &id.table[..id.n_windows];
                let table = PyDict::new(py);
                table.set_item("t_w", rows.iter().map(|r| r.t_w).collect::<Vec<_>>())?;
                table.set_item("nb_pos", rows.iter().map(|r| r.nb_pos).collect::<Vec<_>>())?;
                table.set_item(
                    "mean_vaf",
                    rows.iter().map(|r| r.vaf_avg).collect::<Vec<_>>(),
                )?;
                table.set_item("m", rows.iter().map(|r| r.mean[0]).collect::<Vec<_>>())?;
                table.set_item("b", rows.iter().map(|r| r.mean[1]).collect::<Vec<_>>())?;
                table.set_item("k", rows.iter().map(|r| r.mean[2]).collect::<Vec<_>>())?;
                d.set_item("table", table)?;
                d.set_item("error", py.None())?;
            }
            Err(e) => {
                for key in ["m", "b", "k"] {
                    d.set_item(key, f64::NAN)?;
                }
                d.set_item("error", e.to_string())?;
            }
        }
        d.set_item("onsets", onsets)?;
        d.set_item("power", PyArray1::from_vec(py, power))?;
        axes.append(d)?;
    }
    let out = PyDict::new(py);
    out.set_item("axes", axes)?;
    Ok(out)
}

fn matrix_list<const N: usize>(m: &SMatrix<f64, N, N>) -> Vec<Vec<f64>> {
    (0..N)
        .map(|i| (0..N).map(|j| m[(i, j)]).collect())
        .collect()
}

fn zd_dict<'py, const N: usize>(
    py: Python<'py>,
    lin: &DfrLinear<N>,
    th: &Mbk<N>,
    convention: Convention,
) -> PyResult<Bound<'py, PyDict>> {
    let f = lin
        .fit_low_frequency(th, convention, 1.0)
        .map_err(|e| raise(py, "ConfigError", e.to_string(), Some("therapist".into())))?;
    let d = PyDict::new(py);
    d.set_item("m", matrix_list(&f.m))?;
    d.set_item("b", matrix_list(&f.b))?;
    d.set_item("k", matrix_list(&f.k))?;
    Ok(d)
}

/// The fit (49) `M_d s + B_d + K_d / s` of the displayed impedance (45) for a therapist
/// `Z_th = diag(m s + b + k/s)`: `m, b, k` lists of 1 (Table I teleoperator) or 2 (sec. V.B)
/// values; `convention` `"consistent"` (default) or `"printed"`. Returns `{"m", "b", "k"}` as
/// N x N nested lists.
#[pyfunction]
#[pyo3(signature = (m, b, k, convention = "consistent"))]
pub fn lar_displayed_impedance<'py>(
    py: Python<'py>,
    m: Vec<f64>,
    b: Vec<f64>,
    k: Vec<f64>,
    convention: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let c = match convention {
        "consistent" => Convention::Consistent,
        "printed" => Convention::AsPrinted,
        other => {
            return Err(raise(
                py,
                "ConfigError",
                format!("convention `{other}`: one of \"consistent\", \"printed\""),
                Some("convention".into()),
            ));
        }
    };
    if m.len() != b.len() || m.len() != k.len() {
        return Err(raise(
            py,
            "ConfigError",
            "m, b and k must have the same length".into(),
            Some("b".into()),
        ));
    }
    match m.len() {
        1 => zd_dict(
            py,
            &DfrLinear::<1>::lar_table1(),
            &Mbk::diagonal(
                SVector::<f64, 1>::new(m[0]),
                SVector::<f64, 1>::new(b[0]),
                SVector::<f64, 1>::new(k[0]),
            ),
            c,
        ),
        2 => zd_dict(
            py,
            &DfrLinear::<2>::lar_planar(),
            &Mbk::diagonal(
                SVector::<f64, 2>::new(m[0], m[1]),
                SVector::<f64, 2>::new(b[0], b[1]),
                SVector::<f64, 2>::new(k[0], k[1]),
            ),
            c,
        ),
        n => Err(raise(
            py,
            "ConfigError",
            format!("{n} axes: the shipped teleoperators have 1 (Table I) or 2 (sec. V.B)"),
            Some("m".into()),
        )),
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lar_identify_impedance, m)?)?;
    m.add_function(wrap_pyfunction!(lar_displayed_impedance, m)?)?;
    Ok(())
}
