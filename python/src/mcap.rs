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

/// The payload kinds `decode_payload` knows, by the service they travel on.
const PAYLOAD_KINDS: &str = "telemetry, events, link, device_state, device_command";

/// Decodes one payload as it crosses iceoryx2 or zenoh (its raw bytes, e.g. a zenoh
/// sample's payload on `telerehab/<session>/<site>/telemetry`) into `{field: float}`, with
/// the field names of `read_mcap`. `kind`: telemetry, events, link, device_state,
/// device_command.
#[pyfunction]
fn decode_payload<'py>(
    py: Python<'py>,
    kind: &str,
    payload: &[u8],
) -> PyResult<Bound<'py, PyDict>> {
    use telerehab_io::logger::read::decode_payload as d;
    use telerehab_io::wire::{
        ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, WatchdogEvent,
    };
    let fields = match kind {
        "telemetry" => d::<ControllerTelemetry>(payload),
        "events" => d::<WatchdogEvent>(payload),
        "link" => d::<SitePacket>(payload),
        "device_state" => d::<DeviceState>(payload),
        "device_command" => d::<DeviceCommand>(payload),
        other => {
            return Err(raise(
                py,
                "ConfigError",
                format!("kind `{other}`: expected one of {PAYLOAD_KINDS}"),
                Some("kind".into()),
            ));
        }
    }
    .map_err(|e| {
        raise(
            py,
            "TelerehabIOError",
            e.to_string(),
            Some("payload".into()),
        )
    })?;
    let out = PyDict::new(py);
    for (k, v) in fields {
        out.set_item(k, v)?;
    }
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(decode_payload, m)?)?;
    Ok(())
}
