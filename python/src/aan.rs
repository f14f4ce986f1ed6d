//! The assist-as-needed controllers of \[aan\] as step-level classes: `AanMaster` (planar2,
//! around the reference impedance model), `AanSlave` (phantom3, the scaled mapped deviation),
//! and `CircleTarget` (the moving target and its normal-tangential frame). Numpy in, numpy
//! out; the shipped robots' analytic models give the structure, their parameters (off by
//! `model_error`, signs +, -, +, ...) only the initial estimates.

use nalgebra::{SVector, Vector2, Vector3};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telerehab_core::Law;
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, MasterToSlave, SlaveInput,
    SlaveToMaster,
};
use telerehab_core::robot::{Phantom3, Planar2, RobotModel};
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TargetFrame, TravelDirection,
};
use telerehab_sim::robot::{phantom3_model, planar2_model};

use crate::arrays::sample;
use crate::errors::{config_error, raise};

fn mapping(py: Python<'_>, name: &str) -> PyResult<DeviationMap> {
    match name {
        "cartesian" => Ok(DeviationMap::Cartesian),
        "normal_tangential" => Ok(DeviationMap::NormalTangential),
        other => Err(raise(
            py,
            "ConfigError",
            format!(
                "parameter `mapping` = {other:?}: expected \"cartesian\" or \"normal_tangential\""
            ),
            Some("mapping".into()),
        )),
    }
}

fn model_err(py: Python<'_>, e: impl std::fmt::Display) -> PyErr {
    raise(py, "ModelError", e.to_string(), Some("device".into()))
}

fn off_by<const P: usize>(d: SVector<f64, P>, e: f64) -> SVector<f64, P> {
    SVector::from_fn(|i, _| d[i] * (1.0 + if i % 2 == 0 { e } else { -e }))
}

fn check_error(py: Python<'_>, e: f64) -> PyResult<f64> {
    telerehab_core::error::check_range("model_error", e, 0.0, 0.9).map_err(|e| config_error(py, e))
}

/// Frame array layout: `x(2), xd(2), xdd(2), n(2), t(2), om, om_dot`.
fn frame_of(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<TargetFrame> {
    let v = sample(py, "target", obj, 12)?;
    let v2 = |i: usize| Vector2::new(v[i], v[i + 1]);
    Ok(TargetFrame {
        x: v2(0),
        xd: v2(2),
        xdd: v2(4),
        n: v2(6),
        t: v2(8),
        om: v[10],
        om_dot: v[11],
    })
}

fn frame_array(f: &TargetFrame) -> [f64; 12] {
    [
        f.x.x, f.x.y, f.xd.x, f.xd.y, f.xdd.x, f.xdd.y, f.n.x, f.n.y, f.t.x, f.t.y, f.om, f.om_dot,
    ]
}

/// The circle target of \[aan\] sec. 6.1 with its speed ramp.
#[pyclass(name = "CircleTarget", module = "telerehab._telerehab")]
pub struct PyCircleTarget {
    inner: CircleTarget,
}

#[pymethods]
impl PyCircleTarget {
    #[new]
    #[pyo3(signature = (*, centre = (0.2, 0.3), radius = 0.1, speed = 0.05, start_angle = 0.0, clockwise = false, ramp = 5.0))]
    fn new(
        py: Python<'_>,
        centre: (f64, f64),
        radius: f64,
        speed: f64,
        start_angle: f64,
        clockwise: bool,
        ramp: f64,
    ) -> PyResult<Self> {
        let dir = if clockwise {
            TravelDirection::Clockwise
        } else {
            TravelDirection::CounterClockwise
        };
        let inner = CircleTarget::new(
            Vector2::new(centre.0, centre.1),
            radius,
            speed,
            start_angle,
            dir,
            ramp,
        )
        .map_err(|e| config_error(py, e))?;
        Ok(Self { inner })
    }

    /// The frame at `t` (s) as a float64 array of 12: `x(2), xd(2), xdd(2), n(2), t(2), om,
    /// om_dot` (m, m/s, m/s^2, unit vectors, rad/s, rad/s^2).
    fn frame<'py>(&self, py: Python<'py>, t: f64) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &frame_array(&self.inner.frame(t)))
    }

    /// `CircleTarget(radius=0.1, omega=0.5)`.
    fn __repr__(&self) -> String {
        format!(
            "CircleTarget(radius={:?}, omega={:?})",
            self.inner.radius(),
            self.inner.omega()
        )
    }
}

/// The master (patient) controller on planar2: eq. (2) with (9), (20), (22).
#[pyclass(name = "AanMaster", module = "telerehab._telerehab")]
pub struct PyAanMaster {
    inner: AanMaster<Planar2, 10>,
}

#[pymethods]
impl PyAanMaster {
    #[new]
    #[pyo3(signature = (*, dt = 0.001, k = 400.0, c = 37.33, m = 1.78, alpha_f = 4.0, mapping = "cartesian", model_error = 0.3, safeguards = true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        dt: f64,
        k: f64,
        c: f64,
        m: f64,
        alpha_f: f64,
        mapping: &str,
        model_error: f64,
        safeguards: bool,
    ) -> PyResult<Self> {
        let map = self::mapping(py, mapping)?;
        let model = planar2_model().map_err(|e| model_err(py, e))?;
        let mut p =
            AanRobotParams::paper_master(off_by(model.parameters(), check_error(py, model_error)?));
        p.dt = dt;
        p.safeguards = safeguards;
        let cfg = AanRobotConfig::new(p).map_err(|e| config_error(py, e))?;
        let imp =
            ReferenceImpedanceConfig::new(dt, m, c, k, alpha_f).map_err(|e| config_error(py, e))?;
        Ok(Self {
            inner: AanMaster::new(model, cfg, imp, map),
        })
    }

    /// One sample: joint `q` (rad), `qd` (rad/s), the patient's force `f_pa` (N), the
    /// therapist force `f_th` (N, from the slave) and the target frame (12 floats, see
    /// `CircleTarget.frame`). Returns 8 floats: `tau(2)` (N m) and the message for the slave
    /// `x_m(2), xd_m(2), e_dd(2)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        f_pa: &Bound<'py, PyAny>,
        f_th: &Bound<'py, PyAny>,
        target: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v2 = |name: &str, o: &Bound<'py, PyAny>| -> PyResult<Vector2<f64>> {
            let v = sample(py, name, o, 2)?;
            Ok(Vector2::new(v[0], v[1]))
        };
        let input = MasterInput {
            q: v2("q", q)?,
            qd: v2("qd", qd)?,
            f_pa: v2("f_pa", f_pa)?,
            from_slave: SlaveToMaster {
                f_th: v2("f_th", f_th)?,
            },
            target: frame_of(py, target)?,
        };
        let o = self.inner.step(&input);
        let m = o.to_slave;
        Ok(PyArray1::from_slice(
            py,
            &[
                o.tau.x, o.tau.y, m.x_m.x, m.x_m.y, m.xd_m.x, m.xd_m.y, m.e_dd.x, m.e_dd.y,
            ],
        ))
    }

    /// The last step's telemetry: `x_des`, `x_tilde`, `eps`, `e`, `e_d`, `e_dd`, `f_th_map`
    /// (arrays) and `gamma_hat`, `delta_drift`, `clamped`, `cap_active`, `singular`, `fault`.
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.telemetry();
        let d = PyDict::new(py);
        d.set_item("x_des", PyArray1::from_slice(py, t.robot.x_des.as_slice()))?;
        d.set_item(
            "x_tilde",
            PyArray1::from_slice(py, t.robot.x_tilde.as_slice()),
        )?;
        d.set_item("eps", PyArray1::from_slice(py, t.robot.eps.as_slice()))?;
        d.set_item("e", PyArray1::from_slice(py, t.impedance.e.as_slice()))?;
        d.set_item("e_d", PyArray1::from_slice(py, t.impedance.e_d.as_slice()))?;
        d.set_item(
            "e_dd",
            PyArray1::from_slice(py, t.impedance.e_dd.as_slice()),
        )?;
        d.set_item("f_th_map", PyArray1::from_slice(py, t.f_th_map.as_slice()))?;
        d.set_item("gamma_hat", t.robot.gamma_hat)?;
        d.set_item("delta_drift", t.robot.delta_drift)?;
        d.set_item("clamped", t.robot.clamped)?;
        d.set_item("cap_active", t.robot.cap_active)?;
        d.set_item("singular", t.robot.singular)?;
        d.set_item("fault", self.inner.fault().bits())?;
        Ok(d)
    }

    /// The parameter estimate `delta_hat` (planar2's 10 parameters).
    fn delta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.side().estimate().delta_hat().as_slice())
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// `AanMaster(k=400.0, c=37.33, m=1.78)`.
    fn __repr__(&self) -> String {
        let c = self.inner.impedance().config();
        format!(
            "AanMaster(k={:?}, c={:?}, m={:?})",
            c.k()[0],
            c.c()[0],
            c.m()[0]
        )
    }
}

/// The slave (therapist) controller on phantom3 (3-DOF, height held): eq. (10), (20), (22).
#[pyclass(name = "AanSlave", module = "telerehab._telerehab")]
pub struct PyAanSlave {
    inner: AanSlave<Phantom3, 3, 15>,
}

#[pymethods]
impl PyAanSlave {
    #[new]
    #[pyo3(signature = (*, dt = 0.001, alpha_x = 3.0, mapping = "cartesian", model_error = 0.3, safeguards = true, gamma_max = 0.2))]
    fn new(
        py: Python<'_>,
        dt: f64,
        alpha_x: f64,
        mapping: &str,
        model_error: f64,
        safeguards: bool,
        gamma_max: f64,
    ) -> PyResult<Self> {
        let map = self::mapping(py, mapping)?;
        let model = phantom3_model().map_err(|e| model_err(py, e))?;
        let mut p =
            AanRobotParams::paper_slave(off_by(model.parameters(), check_error(py, model_error)?));
        p.dt = dt;
        p.safeguards = safeguards;
        p.gamma_max = gamma_max;
        let cfg = AanRobotConfig::new(p).map_err(|e| config_error(py, e))?;
        let origin = model.fk(&Vector3::zeros());
        let inner =
            AanSlave::new(model, cfg, origin, alpha_x, map).map_err(|e| config_error(py, e))?;
        Ok(Self { inner })
    }

    /// One sample: joint `q`, `qd` (3 each), the handle force `f_h` (N, 3: what the
    /// therapist applies), the master's 8-float output and the target frame (12 floats).
    /// Returns 5 floats: `tau(3)` (N m) and `f_th(2)` (N, for the master).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        f_h: &Bound<'py, PyAny>,
        master: &Bound<'py, PyAny>,
        target: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v3 = |name: &str, o: &Bound<'py, PyAny>| -> PyResult<Vector3<f64>> {
            let v = sample(py, name, o, 3)?;
            Ok(Vector3::new(v[0], v[1], v[2]))
        };
        let m = sample(py, "master", master, 8)?;
        let msg = MasterToSlave {
            x_m: Vector2::new(m[2], m[3]),
            xd_m: Vector2::new(m[4], m[5]),
            e_dd: Vector2::new(m[6], m[7]),
            target: frame_of(py, target)?,
        };
        let o = self.inner.step(&SlaveInput {
            q: v3("q", q)?,
            qd: v3("qd", qd)?,
            f_h: v3("f_h", f_h)?,
            from_master: msg,
        });
        Ok(PyArray1::from_slice(
            py,
            &[
                o.tau.x,
                o.tau.y,
                o.tau.z,
                o.to_master.f_th.x,
                o.to_master.f_th.y,
            ],
        ))
    }

    /// The last step's telemetry: `x`, `x_des`, `x_tilde`, `eps` (arrays) and `gamma_hat`,
    /// `delta_drift`, `clamped`, `cap_active`, `singular`, `fault`.
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.telemetry();
        let d = PyDict::new(py);
        d.set_item("x", PyArray1::from_slice(py, t.robot.x.as_slice()))?;
        d.set_item("x_des", PyArray1::from_slice(py, t.robot.x_des.as_slice()))?;
        d.set_item(
            "x_tilde",
            PyArray1::from_slice(py, t.robot.x_tilde.as_slice()),
        )?;
        d.set_item("eps", PyArray1::from_slice(py, t.robot.eps.as_slice()))?;
        d.set_item("gamma_hat", t.robot.gamma_hat)?;
        d.set_item("delta_drift", t.robot.delta_drift)?;
        d.set_item("clamped", t.robot.clamped)?;
        d.set_item("cap_active", t.robot.cap_active)?;
        d.set_item("singular", t.robot.singular)?;
        d.set_item("fault", self.inner.fault().bits())?;
        Ok(d)
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// `AanSlave(origin=[...])`.
    fn __repr__(&self) -> String {
        let o = self.inner.origin();
        format!("AanSlave(origin=[{:?}, {:?}, {:?}])", o.x, o.y, o.z)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCircleTarget>()?;
    m.add_class::<PyAanMaster>()?;
    m.add_class::<PyAanSlave>()?;
    Ok(())
}
