//! Reading MCAP session logs: every channel as numpy arrays keyed by field name.

use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::raise;

/// Reads a session log (complete, or cut short by a crash) written by `telerehab log`:
/// `{topic: {field: float64 array}}`, decoded with the schemas stored in the file.
#[pyfunction]
fn read_mcap<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let topics = py
        .detach(|| telerehab_io::logger::read::read_columns(&path))
        .map_err(|e| {
            raise(
                py,
                "TelerehabIOError",
                format!("cannot read MCAP log `{}`: {e}", path.display()),
                Some(path.display().to_string()),
            )
        })?;
    let out = PyDict::new(py);
    for (topic, columns) in topics {
        let d = PyDict::new(py);
        for (field, data) in columns {
            d.set_item(field, data.into_pyarray(py))?;
        }
        out.set_item(topic, d)?;
    }
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    Ok(())
}
