//! Bindings of the trilateral mirror therapy of \[mirror\]: the guidance virtual fixture
//! (eq. 2), the circle criterion (21) and the trilateral stability checker. Dict keys match
//! `telerehab stability circle --json` and a set of `telerehab stability trilateral --json`.

use nalgebra::SVector;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telerehab_core::stability::{
    TrilateralError, TrilateralParams, circle_criterion, trilateral_check,
};
use telerehab_core::therapy::{DeadZone, GuidanceFixture, GvfConfig, GvfTelemetry, Impedance};
use telerehab_sim::reproductions::mirror::{checker_json, circle_json};

use crate::arrays::{MAX_CLASS_DOF, check_dof, run_out, same_rows, sample, sample_out, samples};
use crate::errors::{config_error, raise};
use crate::stability::json_dict;

#[derive(Clone, Copy)]
enum Any {
    N1(GuidanceFixture<1>),
    N2(GuidanceFixture<2>),
    N3(GuidanceFixture<3>),
}

fn step_n<const N: usize>(
    g: &mut GuidanceFixture<N>,
    xd: &[f64],
    x: &[f64],
    k: f64,
    out: &mut [f64],
) {
    let f = g.step(
        &SVector::<f64, N>::from_column_slice(xd),
        &SVector::<f64, N>::from_column_slice(x),
        k,
    );
    out.copy_from_slice(f.as_slice());
}

impl Any {
    fn step(&mut self, xd: &[f64], x: &[f64], k: f64, out: &mut [f64]) {
        match self {
            Any::N1(g) => step_n(g, xd, x, k, out),
            Any::N2(g) => step_n(g, xd, x, k, out),
            Any::N3(g) => step_n(g, xd, x, k, out),
        }
    }
    fn telemetry(&self) -> GvfTelemetry {
        match self {
            Any::N1(g) => g.telemetry(),
            Any::N2(g) => g.telemetry(),
            Any::N3(g) => g.telemetry(),
        }
    }
    fn config(&self) -> GvfConfig {
        match self {
            Any::N1(g) => *g.config(),
            Any::N2(g) => *g.config(),
            Any::N3(g) => *g.config(),
        }
    }
    fn kappa(&self) -> f64 {
        match self {
            Any::N1(g) => g.kappa(),
            Any::N2(g) => g.kappa(),
            Any::N3(g) => g.kappa(),
        }
    }
    fn reset(&mut self) {
        match self {
            Any::N1(g) => g.reset(),
            Any::N2(g) => g.reset(),
            Any::N3(g) => g.reset(),
        }
    }
}

/// The guidance virtual fixture of \[mirror\] eq. (2): `F = K e` outside the dead zone of
/// radius `radius` (m) about `x_des`, 0 inside; the stiffness request (N/m) is projected
/// onto `[kappa_min, kappa_max]`. With `gamma` (N m^-2 s^-1) and `dt` (s) the stiffness
/// follows the projected integral law instead (not from the paper).
#[pyclass(name = "GuidanceFixture", module = "telerehab._telerehab")]
pub struct PyGuidanceFixture {
    inner: Any,
    dof: usize,
}

#[pymethods]
impl PyGuidanceFixture {
    #[new]
    #[pyo3(signature = (*, radius, kappa_min, kappa_max, dead_zone = "hard", gamma = None, dt = None, dof = 2))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        radius: f64,
        kappa_min: f64,
        kappa_max: f64,
        dead_zone: &str,
        gamma: Option<f64>,
        dt: Option<f64>,
        dof: usize,
    ) -> PyResult<Self> {
        let dz = match dead_zone {
            "hard" => DeadZone::Hard,
            "soft" => DeadZone::Soft,
            other => {
                return Err(raise(
                    py,
                    "ConfigError",
                    format!("parameter `dead_zone` = {other:?}: expected \"hard\" or \"soft\""),
                    Some("dead_zone".into()),
                ));
            }
        };
        let mut cfg = GvfConfig::new(radius, kappa_min, kappa_max)
            .map_err(|e| config_error(py, e))?
            .with_dead_zone(dz);
        match (gamma, dt) {
            (Some(g), Some(dt)) => {
                cfg = cfg
                    .with_adaptation(g, dt)
                    .map_err(|e| config_error(py, e))?
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(raise(
                    py,
                    "ConfigError",
                    "parameter `dt` is needed with `gamma`".into(),
                    Some("dt".into()),
                ));
            }
            (None, Some(_)) => {
                return Err(raise(
                    py,
                    "ConfigError",
                    "parameter `gamma` is needed with `dt`".into(),
                    Some("gamma".into()),
                ));
            }
        }
        check_dof(py, dof)?;
        let inner = match dof {
            1 => Any::N1(GuidanceFixture::new(cfg)),
            2 => Any::N2(GuidanceFixture::new(cfg)),
            _ => Any::N3(GuidanceFixture::new(cfg)),
        };
        Ok(Self { inner, dof })
    }

    /// One sample: desired and actual position (m) and the stiffness request (N/m, ignored
    /// by the adaptive law) in; `F_GVF` (N) out.
    #[pyo3(signature = (x_des, x, kappa = f64::NAN))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        x_des: &Bound<'py, PyAny>,
        x: &Bound<'py, PyAny>,
        kappa: f64,
    ) -> PyResult<Py<PyAny>> {
        let xd = sample(py, "x_des", x_des, self.dof)?;
        let xx = sample(py, "x", x, self.dof)?;
        let mut out = [0.0; MAX_CLASS_DOF];
        self.inner.step(&xd, &xx, kappa, &mut out[..self.dof]);
        sample_out(py, &out[..self.dof])
    }

    /// Whole arrays: `x_des`, `x` of shape (n,) or (n, dof), `kappa` a float or an array of
    /// n requests; returns the force array.
    #[pyo3(signature = (x_des, x, kappa = None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        x_des: &Bound<'py, PyAny>,
        x: &Bound<'py, PyAny>,
        kappa: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let dof = self.dof;
        let xd = samples(py, "x_des", x_des, dof)?;
        let xs = samples(py, "x", x, dof)?;
        same_rows(py, ("x_des", &xd), ("x", &xs))?;
        let n = xd.rows;
        let ks: Vec<f64> = match kappa {
            None => vec![f64::NAN; n],
            Some(k) => match k.extract::<f64>() {
                Ok(v) => vec![v; n],
                Err(_) => {
                    let ks = samples(py, "kappa", k, 1)?;
                    same_rows(py, ("x_des", &xd), ("kappa", &ks))?;
                    ks.data().to_vec()
                }
            },
        };
        let (a, b) = (xd.data().to_vec(), xs.data().to_vec());
        let mut inner = self.inner;
        let (out, inner) = py.detach(move || {
            let mut out = vec![0.0; n * dof];
            for (i, &k) in ks.iter().enumerate().take(n) {
                let r = i * dof..(i + 1) * dof;
                inner.step(&a[r.clone()], &b[r.clone()], k, &mut out[r]);
            }
            (out, inner)
        });
        self.inner = inner;
        run_out(py, out, xd.flat, dof)
    }

    /// Telemetry of the last step: `kappa` and `kappa_requested` (N/m), `clamped`, `active`,
    /// `error_norm` (m), `fault` (bits).
    #[getter]
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.telemetry();
        let d = PyDict::new(py);
        d.set_item("kappa", t.kappa)?;
        d.set_item("kappa_requested", t.kappa_requested)?;
        d.set_item("clamped", t.clamped)?;
        d.set_item("active", t.active)?;
        d.set_item("error_norm", t.error_norm)?;
        d.set_item("fault", t.fault.bits())?;
        Ok(d)
    }

    /// The stiffness the next force will use (N/m).
    #[getter]
    fn kappa(&self) -> f64 {
        self.inner.kappa()
    }
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }

    /// Back to `K = kappa_min`.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// `GuidanceFixture(radius=0.005, kappa_min=350.0, kappa_max=400.0, dead_zone='hard', dof=2)`.
    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "GuidanceFixture(radius={:?}, kappa_min={:?}, kappa_max={:?}, dead_zone='{}', dof={})",
            c.radius(),
            c.kappa_min(),
            c.kappa_max(),
            match c.dead_zone() {
                DeadZone::Hard => "hard",
                DeadZone::Soft => "soft",
            },
            self.dof
        )
    }
}

/// \[mirror\] eq. (21), corrected, for `Z_Y = m_y s^2 + b_y s + k_y`: the dict of
/// `telerehab stability circle --json`.
#[pyfunction]
#[pyo3(signature = (m_y, b_y, k_y, kappa_min, kappa_max, dead_zone = false))]
pub fn circle_criterion_dict<'py>(
    py: Python<'py>,
    m_y: f64,
    b_y: f64,
    k_y: f64,
    kappa_min: f64,
    kappa_max: f64,
    dead_zone: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let c =
        circle_criterion(m_y, b_y, k_y, kappa_min, kappa_max).map_err(|e| config_error(py, e))?;
    json_dict(py, &circle_json(&c, dead_zone))
}

fn imp(py: Python<'_>, name: &str, z: [f64; 3]) -> PyResult<Impedance> {
    Impedance::mbk(z[0], z[1], z[2]).map_err(|e| {
        raise(
            py,
            "ConfigError",
            format!("{name}: {e}"),
            Some(format!("{name}.{}", e.parameter())),
        )
    })
}

/// The trilateral checker of \[mirror\] sec. III for one DOF: impedances `[M, B, K]` (kg,
/// N s/m, N/m), the stiffness range (N/m) and the round trip (s); the dict of one set of
/// `telerehab stability trilateral --json`.
#[pyfunction]
#[pyo3(signature = (*, therapist_arm, therapist_local, feedback, pfl_arm, pfl_local, pfl_coupling, pil_arm, pil_local, kappa_min, kappa_max, rtt))]
#[allow(clippy::too_many_arguments)]
pub fn trilateral_stability_dict<'py>(
    py: Python<'py>,
    therapist_arm: [f64; 3],
    therapist_local: [f64; 3],
    feedback: [f64; 3],
    pfl_arm: [f64; 3],
    pfl_local: [f64; 3],
    pfl_coupling: [f64; 3],
    pil_arm: [f64; 3],
    pil_local: [f64; 3],
    kappa_min: f64,
    kappa_max: f64,
    rtt: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = TrilateralParams {
        therapist_arm: imp(py, "therapist_arm", therapist_arm)?,
        therapist_local: imp(py, "therapist_local", therapist_local)?,
        feedback: imp(py, "feedback", feedback)?,
        pfl_arm: imp(py, "pfl_arm", pfl_arm)?,
        pfl_local: imp(py, "pfl_local", pfl_local)?,
        pfl_coupling: imp(py, "pfl_coupling", pfl_coupling)?,
        pil_arm: imp(py, "pil_arm", pil_arm)?,
        pil_local: imp(py, "pil_local", pil_local)?,
        kappa_min,
        kappa_max,
    };
    let r = py.detach(|| trilateral_check(&p, rtt));
    match r {
        Ok(c) => json_dict(py, &checker_json(&c)),
        Err(TrilateralError::Config(e)) => Err(config_error(py, e)),
        Err(e) => Err(raise(py, "ConfigError", e.to_string(), None)),
    }
}

/// The trilateral checker on every per-DOF set of a `mirror` scenario given as TOML text, at
/// the round trip `rtt` (s; default the scenario's `tau1 + tau2`): the object of
/// `telerehab stability trilateral FILE.toml --json`, `{"rtt": s, "sets": {name: set}}`.
#[pyfunction]
#[pyo3(signature = (text, rtt = None))]
pub fn trilateral_stability_text_dict<'py>(
    py: Python<'py>,
    text: &str,
    rtt: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    use telerehab_sim::reproductions::mirror::scenario_sets;
    use telerehab_sim::scenario::{Scenario, parse};
    let s = parse(text).map_err(|e| crate::errors::sim_error(py, e))?;
    let Scenario::Mirror(m) = s else {
        return Err(raise(
            py,
            "ScenarioError",
            "key `experiment`: the trilateral checker needs a \"mirror\" scenario".to_string(),
            Some("experiment".to_string()),
        ));
    };
    let rtt = rtt.unwrap_or(m.tau1 + m.tau2);
    if !rtt.is_finite() || !(0.0..=1e3).contains(&rtt) {
        return Err(raise(
            py,
            "ConfigError",
            format!("rtt: {rtt} s is outside [0, 1000] s"),
            Some("rtt".to_string()),
        ));
    }
    let sets = scenario_sets(&m).map_err(|e| crate::errors::sim_error(py, e))?;
    let mut obj = serde_json::Map::new();
    for (name, p) in sets {
        match py.detach(|| trilateral_check(&p, rtt)) {
            Ok(c) => {
                obj.insert(name, checker_json(&c));
            }
            Err(e) => {
                return Err(raise(
                    py,
                    "ConfigError",
                    format!("set `{name}`: {e}"),
                    Some(name),
                ));
            }
        }
    }
    json_dict(py, &serde_json::json!({ "rtt": rtt, "sets": obj }))
}

/// Adds this file's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGuidanceFixture>()?;
    m.add_function(wrap_pyfunction!(circle_criterion_dict, m)?)?;
    m.add_function(wrap_pyfunction!(trilateral_stability_dict, m)?)?;
    m.add_function(wrap_pyfunction!(trilateral_stability_text_dict, m)?)?;
    Ok(())
}
