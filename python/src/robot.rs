//! `telerehab.robot`: kinematics, mass matrix and regressors of the shipped robots.
//!
//! Devices: `planar2`, `phantom3`, `phantom3_locked` (joint 3 locked at `q3`), `handle1`;
//! the models are built from the shipped URDF files, as the simulator's are.

use nalgebra::{SMatrix, SVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use telerehab_core::robot::{KinematicError, RobotModel, cartesian_dynamics, cartesian_regressor};
use telerehab_sim::robot::{DeviceError, handle1_model, phantom3_model, planar2_model};

use crate::errors::{array_error, config_error, raise};

fn vec_of<const N: usize>(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<SVector<f64, N>> {
    let py = a.py();
    let s = a
        .as_slice()
        .map_err(|e| array_error(py, name, e.to_string()))?;
    if s.len() != N {
        return Err(array_error(
            py,
            name,
            format!("`{name}` must have {N} entries, got {}", s.len()),
        ));
    }
    Ok(SVector::<f64, N>::from_column_slice(s))
}

fn mat<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn kin_error(py: Python<'_>, e: KinematicError) -> PyErr {
    raise(py, "SingularConfigurationError", e.to_string(), None)
}

/// A shipped model the simulator could not build (URDF, plant or parameters refused):
/// `ModelError`, as `telerehab.errors` documents.
fn model_error(py: Python<'_>, e: DeviceError) -> PyErr {
    raise(py, "ModelError", e.to_string(), None)
}

/// What to compute.
#[derive(Clone, Copy)]
enum Query {
    Fk,
    Jacobian,
    MassMatrix,
    CartesianMass,
    Parameters,
}

fn query<'py, R: RobotModel<N, P>, const N: usize, const P: usize>(
    py: Python<'py>,
    m: &R,
    what: Query,
    q: Option<&PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyAny>> {
    let q = match (what, q) {
        (Query::Parameters, _) => SVector::<f64, N>::zeros(),
        (_, Some(q)) => vec_of::<N>("q", q)?,
        (_, None) => return Err(array_error(py, "q", "`q` is required".into())),
    };
    Ok(match what {
        Query::Fk => PyArray1::from_slice(py, m.fk(&q).as_slice()).into_any(),
        Query::Jacobian => mat(py, &m.jacobian(&q)).into_any(),
        Query::MassMatrix => mat(py, &m.mass_matrix(&q)).into_any(),
        Query::CartesianMass => {
            let cd = cartesian_dynamics(m, &q, &SVector::zeros()).map_err(|e| kin_error(py, e))?;
            mat(py, &cd.m_x).into_any()
        }
        Query::Parameters => PyArray1::from_slice(py, m.parameters().as_slice()).into_any(),
    })
}

fn regress<'py, R: RobotModel<N, P>, const N: usize, const P: usize>(
    py: Python<'py>,
    m: &R,
    args: [&PyReadonlyArray1<'py, f64>; 4],
    cartesian: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let q = vec_of::<N>("q", args[0])?;
    let qd = vec_of::<N>("qd", args[1])?;
    let xi1 = vec_of::<N>("xi1", args[2])?;
    let xi2 = vec_of::<N>("xi2", args[3])?;
    let r = if cartesian {
        cartesian_regressor(m, &q, &qd, &xi1, &xi2).map_err(|e| kin_error(py, e))?
    } else {
        m.regressor(&q, &qd, &xi1, &xi2)
    };
    Ok(mat(py, &r).into_any())
}

macro_rules! dispatch {
    ($py:expr, $device:expr, $q3:expr, |$m:ident| $body:expr) => {{
        let py = $py;
        match $device {
            "planar2" => {
                let $m = planar2_model().map_err(|e| model_error(py, e))?;
                $body
            }
            "phantom3" => {
                let $m = phantom3_model().map_err(|e| model_error(py, e))?;
                $body
            }
            "phantom3_locked" => {
                let $m = phantom3_model()
                    .map_err(|e| model_error(py, e))?
                    .locked($q3)
                    .map_err(|e| config_error(py, e))?;
                $body
            }
            "handle1" => {
                let $m = handle1_model().map_err(|e| model_error(py, e))?;
                $body
            }
            other => Err(raise(
                py,
                "ConfigError",
                format!(
                    "unknown robot `{other}`; one of planar2, phantom3, phantom3_locked, handle1"
                ),
                Some("device".to_string()),
            )),
        }
    }};
}

fn run_query<'py>(
    py: Python<'py>,
    device: &str,
    what: Query,
    q: Option<PyReadonlyArray1<'py, f64>>,
    q3: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let q = q.as_ref();
    dispatch!(py, device, q3, |m| query(py, &m, what, q))
}

/// End-effector position (m) of `device` at joint angles `q` (rad).
#[pyfunction]
#[pyo3(signature = (device, q, q3=0.0))]
fn robot_fk<'py>(
    py: Python<'py>,
    device: &str,
    q: PyReadonlyArray1<'py, f64>,
    q3: f64,
) -> PyResult<Bound<'py, PyAny>> {
    run_query(py, device, Query::Fk, Some(q), q3)
}

/// Jacobian (m/rad).
#[pyfunction]
#[pyo3(signature = (device, q, q3=0.0))]
fn robot_jacobian<'py>(
    py: Python<'py>,
    device: &str,
    q: PyReadonlyArray1<'py, f64>,
    q3: f64,
) -> PyResult<Bound<'py, PyAny>> {
    run_query(py, device, Query::Jacobian, Some(q), q3)
}

/// Joint-space mass matrix (kg m^2).
#[pyfunction]
#[pyo3(signature = (device, q, q3=0.0))]
fn robot_mass_matrix<'py>(
    py: Python<'py>,
    device: &str,
    q: PyReadonlyArray1<'py, f64>,
    q3: f64,
) -> PyResult<Bound<'py, PyAny>> {
    run_query(py, device, Query::MassMatrix, Some(q), q3)
}

/// Cartesian mass matrix (kg), eq. (A4) of seed 003.
#[pyfunction]
#[pyo3(signature = (device, q, q3=0.0))]
fn robot_cartesian_mass<'py>(
    py: Python<'py>,
    device: &str,
    q: PyReadonlyArray1<'py, f64>,
    q3: f64,
) -> PyResult<Bound<'py, PyAny>> {
    run_query(py, device, Query::CartesianMass, Some(q), q3)
}

/// Parameter vector `delta` of the regressor.
#[pyfunction]
#[pyo3(signature = (device, q3=0.0))]
fn robot_parameters<'py>(py: Python<'py>, device: &str, q3: f64) -> PyResult<Bound<'py, PyAny>> {
    run_query(py, device, Query::Parameters, None, q3)
}

/// Regressor `R(xi1, xi2, q, qd)` in joint (or Cartesian) space, eq. (6) of seed 003.
#[pyfunction]
#[pyo3(signature = (device, q, qd, xi1, xi2, cartesian=false, q3=0.0))]
#[allow(clippy::too_many_arguments)]
fn robot_regressor<'py>(
    py: Python<'py>,
    device: &str,
    q: PyReadonlyArray1<'py, f64>,
    qd: PyReadonlyArray1<'py, f64>,
    xi1: PyReadonlyArray1<'py, f64>,
    xi2: PyReadonlyArray1<'py, f64>,
    cartesian: bool,
    q3: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let args = [&q, &qd, &xi1, &xi2];
    dispatch!(py, device, q3, |m| regress(py, &m, args, cartesian))
}

/// Adds the robot functions to the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(robot_fk, m)?)?;
    m.add_function(wrap_pyfunction!(robot_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(robot_mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(robot_cartesian_mass, m)?)?;
    m.add_function(wrap_pyfunction!(robot_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(robot_regressor, m)?)?;
    Ok(())
}
