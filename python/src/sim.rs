//! Reproductions and scenario runs.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telerehab_sim::reproductions;
use telerehab_sim::{Report, scenario};

use crate::errors::sim_error;

/// The report as a dict: `name`, `metrics_json` (the CLI's `--json` object, acceptance
/// lines included for a reproduction), `traces` {run: {column: float64 array}},
/// `units` {column: unit}.
fn report_dict<'py>(py: Python<'py>, report: &Report) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &report.name)?;
    d.set_item("metrics_json", report.to_json().to_string())?;
    let traces = PyDict::new(py);
    let units = PyDict::new(py);
    for t in &report.traces {
        let cols = PyDict::new(py);
        for c in &t.columns {
            cols.set_item(&c.name, PyArray1::from_slice(py, &c.data))?;
            units.set_item(&c.name, &c.unit)?;
        }
        traces.set_item(&t.name, cols)?;
    }
    d.set_item("traces", traces)?;
    d.set_item("units", units)?;
    Ok(d)
}

/// Runs a named reproduction; returns the raw report dict (see `telerehab.reproduce`).
#[pyfunction]
fn reproduce<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let report = py
        .detach(|| reproductions::reproduce(name))
        .map_err(|e| sim_error(py, e))?;
    report_dict(py, &report)
}

/// Runs a scenario given as TOML text; returns the raw report dict.
#[pyfunction]
fn run_scenario_text<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyDict>> {
    let report = py
        .detach(|| {
            let s = scenario::parse(text)?;
            reproductions::run_scenario(&s)
        })
        .map_err(|e| sim_error(py, e))?;
    report_dict(py, &report)
}

/// Names of the reproductions.
#[pyfunction]
fn reproduction_names() -> Vec<&'static str> {
    reproductions::all().iter().map(|r| r.name).collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario_text, m)?)?;
    m.add_function(wrap_pyfunction!(reproduction_names, m)?)?;
    Ok(())
}
