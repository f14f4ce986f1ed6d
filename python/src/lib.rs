//! The extension module `telerehab._telerehab`: thin bindings over the Rust crates, one file
//! per area. Errors are raised as the pure-Python classes of `telerehab.errors`; arrays are
//! numpy float64 without per-sample Python objects.

use pyo3::prelude::*;

mod aan;
mod arrays;
mod errors;
mod lar;
mod mcap;
mod mirror;
mod passivity;
mod reflection;
mod robot;
mod sim;
mod stability;
mod therapy;

/// The extension module.
#[pymodule]
fn _telerehab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    sim::register(m)?;
    passivity::register(m)?;
    therapy::register(m)?;
    reflection::register(m)?;
    stability::register(m)?;
    robot::register(m)?;
    mcap::register(m)?;
    aan::register(m)?;
    lar::register(m)?;
    mirror::register(m)?;
    Ok(())
}
