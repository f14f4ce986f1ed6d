//! `telerehab.robot`: kinematics, mass matrix and regressors of the shipped robots.
//!
//! Devices: those of the simulator's device registry ([`DeviceId::ALL`]) with a kinematic
//! model: `planar2`, `phantom3`, `phantom3_locked` (joint 3 locked at `q3`), `handle1`; the
//! models are built once from the shipped URDF files, as the simulator's are, and cached.

use std::sync::OnceLock;

use nalgebra::{SMatrix, SVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use telerehab_core::robot::{
    Handle1, KinematicError, Phantom3, Planar2, RobotModel, cartesian_dynamics, cartesian_regressor,
};
use telerehab_sim::device::DeviceId;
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
    raise(
        py,
        "SingularConfigurationError",
        e.to_string(),
        Some("q".to_string()),
    )
}

/// A shipped model the simulator could not build (URDF, plant or parameters refused):
/// `ModelError`, as `telerehab.errors` documents.
fn model_error(py: Python<'_>, e: DeviceError) -> PyErr {
    raise(py, "ModelError", e.to_string(), Some("device".to_string()))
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

/// Builds a shipped model once per process (from its URDF, as the simulator does); later
/// calls copy the cached model, or its error.
fn cached<M: Copy + Send + Sync + 'static>(
    py: Python<'_>,
    cell: &'static OnceLock<Result<M, DeviceError>>,
    build: fn() -> Result<M, DeviceError>,
) -> PyResult<M> {
    cell.get_or_init(build)
        .as_ref()
        .copied()
        .map_err(|e| model_error(py, e.clone()))
}

fn planar2(py: Python<'_>) -> PyResult<Planar2> {
    static MODEL: OnceLock<Result<Planar2, DeviceError>> = OnceLock::new();
    cached(py, &MODEL, planar2_model)
}

fn phantom3(py: Python<'_>) -> PyResult<Phantom3> {
    static MODEL: OnceLock<Result<Phantom3, DeviceError>> = OnceLock::new();
    cached(py, &MODEL, phantom3_model)
}

fn handle1(py: Python<'_>) -> PyResult<Handle1> {
    static MODEL: OnceLock<Result<Handle1, DeviceError>> = OnceLock::new();
    cached(py, &MODEL, handle1_model)
}

/// The robot names: the registry's devices with a kinematic model, in registry order.
fn robot_names() -> Vec<&'static str> {
    DeviceId::names_where(DeviceId::has_model)
}

fn robot(py: Python<'_>, name: &str) -> PyResult<DeviceId> {
    DeviceId::ALL
        .into_iter()
        .find(|d| d.has_model() && d.name() == name)
        .ok_or_else(|| {
            raise(
                py,
                "ConfigError",
                format!(
                    "unknown robot `{name}`; one of {}",
                    robot_names().join(", ")
                ),
                Some("device".to_string()),
            )
        })
}

/// The error of a registered device without a kinematic model (`robot` refuses these first).
fn no_model(py: Python<'_>, d: DeviceId) -> PyErr {
    raise(
        py,
        "ConfigError",
        format!("`{}` has no kinematic model", d.name()),
        Some("device".to_string()),
    )
}

macro_rules! dispatch {
    ($py:expr, $device:expr, $q3:expr, |$m:ident| $body:expr) => {{
        let py = $py;
        match robot(py, $device)? {
            DeviceId::Planar2 => {
                let $m = planar2(py)?;
                $body
            }
            DeviceId::Phantom3 => {
                let $m = phantom3(py)?;
                $body
            }
            DeviceId::Phantom3Locked => {
                let $m = phantom3(py)?.locked($q3).map_err(|e| config_error(py, e))?;
                $body
            }
            DeviceId::Handle1 => {
                let $m = handle1(py)?;
                $body
            }
            // `robot` admits only devices with a kinematic model; the others (lti1, the
            // daemon's simulated handles) have none.
            d => Err(no_model(py, d)),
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

/// `fn $name(device, q, q3=0.0)`: the query `$what` at joint angles `q` (rad).
macro_rules! query_fn {
    ($(#[$doc:meta])* $name:ident => $what:expr) => {
        $(#[$doc])*
        #[pyfunction]
        #[pyo3(signature = (device, q, q3=0.0))]
        fn $name<'py>(
            py: Python<'py>,
            device: &str,
            q: PyReadonlyArray1<'py, f64>,
            q3: f64,
        ) -> PyResult<Bound<'py, PyAny>> {
            run_query(py, device, $what, Some(q), q3)
        }
    };
}

query_fn!(
    /// End-effector position (m) of `device` at joint angles `q` (rad).
    robot_fk => Query::Fk
);
query_fn!(
    /// Jacobian (m/rad).
    robot_jacobian => Query::Jacobian
);
query_fn!(
    /// Joint-space mass matrix (kg m^2).
    robot_mass_matrix => Query::MassMatrix
);
query_fn!(
    /// Cartesian mass matrix (kg), eq. (A4) of \[aan\].
    robot_cartesian_mass => Query::CartesianMass
);

/// Parameter vector `delta` of the regressor.
#[pyfunction]
#[pyo3(signature = (device, q3=0.0))]
fn robot_parameters<'py>(py: Python<'py>, device: &str, q3: f64) -> PyResult<Bound<'py, PyAny>> {
    run_query(py, device, Query::Parameters, None, q3)
}

/// Regressor `R(xi1, xi2, q, qd)` in joint (or Cartesian) space, eq. (6) of \[aan\].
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

/// Names of the robots the functions accept (`telerehab.robot.DEVICES`).
#[pyfunction]
fn robot_devices() -> Vec<&'static str> {
    robot_names()
}

/// Adds the robot functions to the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(robot_devices, m)?)?;
    m.add_function(wrap_pyfunction!(robot_fk, m)?)?;
    m.add_function(wrap_pyfunction!(robot_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(robot_mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(robot_cartesian_mass, m)?)?;
    m.add_function(wrap_pyfunction!(robot_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(robot_regressor, m)?)?;
    Ok(())
}
