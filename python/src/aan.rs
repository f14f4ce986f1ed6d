//! The assist-as-needed controllers of \[aan\] as step-level classes: `AanMaster` (planar2,
//! around the reference impedance model), `AanSlave` (phantom3, the scaled mapped deviation),
//! and `CircleTarget` (the moving target and its normal-tangential frame). Numpy in, numpy
//! out: `step` for one sample, `run` for whole arrays (one row per sample, no Python object
//! per sample, the same rows and telemetry as `step`); the shipped robots' analytic models give the structure, their parameters (off by
//! `model_error`, signs +, -, +, ...) only the initial estimates.

use nalgebra::{SVector, Vector2, Vector3};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, MasterOutput,
    MasterTelemetry, MasterToSlave, RobotTelemetry, SlaveInput, SlaveOutput, SlaveTelemetry,
    SlaveToMaster,
};
use telerehab_core::robot::{Phantom3, Planar2, RobotModel};
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TargetFrame, TravelDirection,
};
use telerehab_core::{Fault, Law};
use telerehab_sim::robot::{phantom3_model, planar2_model};

use crate::arrays::{Samples, run_out, same_rows, sample, sample_out, samples};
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

/// Width of a target-frame row: `x(2), xd(2), xdd(2), n(2), t(2), om, om_dot`.
const FRAME: usize = 12;
/// Width of the master's output row: `tau(2), x_m(2), xd_m(2), e_dd(2)`.
const MASTER_OUT: usize = 8;
/// Width of the slave's output row: `tau(3), f_th(2)`.
const SLAVE_OUT: usize = 5;

fn v2(s: &[f64]) -> Vector2<f64> {
    Vector2::new(s[0], s[1])
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

/// A target frame from its row of [`FRAME`] floats.
fn frame_from(v: &[f64]) -> TargetFrame {
    TargetFrame {
        x: v2(&v[0..2]),
        xd: v2(&v[2..4]),
        xdd: v2(&v[4..6]),
        n: v2(&v[6..8]),
        t: v2(&v[8..10]),
        om: v[10],
        om_dot: v[11],
    }
}

fn frame_array(f: &TargetFrame) -> [f64; FRAME] {
    [
        f.x.x, f.x.y, f.xd.x, f.xd.y, f.xdd.x, f.xdd.y, f.n.x, f.n.y, f.t.x, f.t.y, f.om, f.om_dot,
    ]
}

/// One master sample from its rows: `q(2), qd(2), f_pa(2), f_th(2)` and a target frame.
fn master_input(q: &[f64], qd: &[f64], f_pa: &[f64], f_th: &[f64], target: &[f64]) -> MasterInput {
    MasterInput {
        q: v2(q),
        qd: v2(qd),
        f_pa: v2(f_pa),
        from_slave: SlaveToMaster { f_th: v2(f_th) },
        target: frame_from(target),
    }
}

fn master_row(o: &MasterOutput) -> [f64; MASTER_OUT] {
    let m = o.to_slave;
    [
        o.tau.x, o.tau.y, m.x_m.x, m.x_m.y, m.xd_m.x, m.xd_m.y, m.e_dd.x, m.e_dd.y,
    ]
}

/// One slave sample from its rows: `q(3), qd(3), f_h(3)`, the master's output row and a
/// target frame.
fn slave_input(
    q: &[f64],
    qd: &[f64],
    f_h: &[f64],
    master: &[f64],
    target: &[f64],
) -> SlaveInput<3> {
    SlaveInput {
        q: v3(q),
        qd: v3(qd),
        f_h: v3(f_h),
        from_master: MasterToSlave {
            x_m: v2(&master[2..4]),
            xd_m: v2(&master[4..6]),
            e_dd: v2(&master[6..8]),
            target: frame_from(target),
        },
    }
}

fn slave_row(o: &SlaveOutput<3>) -> [f64; SLAVE_OUT] {
    [
        o.tau.x,
        o.tau.y,
        o.tau.z,
        o.to_master.f_th.x,
        o.to_master.f_th.y,
    ]
}

/// The float telemetry columns of the master, `(name, width)`, in [`master_columns`] order.
const MASTER_COLUMNS: &[(&str, usize)] = &[
    ("x_des", 2),
    ("x_tilde", 2),
    ("eps", 2),
    ("e", 2),
    ("e_d", 2),
    ("e_dd", 2),
    ("f_th_map", 2),
    ("gamma_hat", 1),
    ("delta_drift", 1),
];

fn master_columns(t: &MasterTelemetry, out: &mut [f64]) {
    let r = &t.robot;
    let i = &t.impedance;
    let parts: [&[f64]; 9] = [
        r.x_des.as_slice(),
        r.x_tilde.as_slice(),
        r.eps.as_slice(),
        i.e.as_slice(),
        i.e_d.as_slice(),
        i.e_dd.as_slice(),
        t.f_th_map.as_slice(),
        &[r.gamma_hat],
        &[r.delta_drift],
    ];
    fill(&parts, out);
}

/// The float telemetry columns of the slave, `(name, width)`, in [`slave_columns`] order.
const SLAVE_COLUMNS: &[(&str, usize)] = &[
    ("x", 3),
    ("x_des", 3),
    ("x_tilde", 3),
    ("eps", 3),
    ("gamma_hat", 1),
    ("delta_drift", 1),
];

fn slave_columns(t: &SlaveTelemetry<3>, out: &mut [f64]) {
    let r = &t.robot;
    let parts: [&[f64]; 6] = [
        r.x.as_slice(),
        r.x_des.as_slice(),
        r.x_tilde.as_slice(),
        r.eps.as_slice(),
        &[r.gamma_hat],
        &[r.delta_drift],
    ];
    fill(&parts, out);
}

fn fill(parts: &[&[f64]], out: &mut [f64]) {
    let mut k = 0;
    for p in parts {
        out[k..k + p.len()].copy_from_slice(p);
        k += p.len();
    }
}

fn width(columns: &[(&str, usize)]) -> usize {
    columns.iter().map(|c| c.1).sum()
}

/// Telemetry rows of one robot: the float columns side by side (`width(columns)` per
/// sample), then the integer ones.
struct TelemetryRows {
    columns: &'static [(&'static str, usize)],
    floats: Vec<f64>,
    clamped: Vec<u32>,
    cap_active: Vec<bool>,
    singular: Vec<bool>,
    fault: Vec<u8>,
}

impl TelemetryRows {
    fn new(columns: &'static [(&'static str, usize)], n: usize) -> Self {
        Self {
            columns,
            floats: Vec::with_capacity(n * width(columns)),
            clamped: Vec::with_capacity(n),
            cap_active: Vec::with_capacity(n),
            singular: Vec::with_capacity(n),
            fault: Vec::with_capacity(n),
        }
    }

    /// Appends one sample: `floats` filled by `f`, the rest from the robot's telemetry.
    fn push<const N: usize>(
        &mut self,
        r: &RobotTelemetry<N>,
        fault: Fault,
        f: impl FnOnce(&mut [f64]),
    ) {
        let w = width(self.columns);
        let at = self.floats.len();
        self.floats.resize(at + w, 0.0);
        f(&mut self.floats[at..]);
        self.clamped.push(r.clamped);
        self.cap_active.push(r.cap_active);
        self.singular.push(r.singular);
        self.fault.push(fault.bits());
    }

    /// The dict: one numpy array per name, shape `(n,)` for scalars and `(n, width)` else;
    /// `single` gives the last sample's values (floats and Python scalars) instead.
    fn into_dict<'py>(self, py: Python<'py>, single: bool) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let w = width(self.columns);
        let n = self.fault.len();
        let mut k = 0;
        for &(name, cw) in self.columns {
            let col: Vec<f64> = (0..n)
                .flat_map(|i| self.floats[i * w + k..i * w + k + cw].iter().copied())
                .collect();
            k += cw;
            if single {
                d.set_item(name, sample_out(py, &col)?)?;
            } else {
                d.set_item(name, run_out(py, col, cw == 1, cw)?)?;
            }
        }
        if single {
            d.set_item("clamped", self.clamped[0])?;
            d.set_item("cap_active", self.cap_active[0])?;
            d.set_item("singular", self.singular[0])?;
            d.set_item("fault", self.fault[0])?;
        } else {
            d.set_item("clamped", self.clamped.into_pyarray(py))?;
            d.set_item("cap_active", PyArray1::from_iter(py, self.cap_active))?;
            d.set_item("singular", PyArray1::from_iter(py, self.singular))?;
            d.set_item("fault", self.fault.into_pyarray(py))?;
        }
        Ok(d)
    }
}

/// Reads whole arrays of shape `(n, width)` under their names, all with the first's `n`.
fn columns<'py, const K: usize>(
    py: Python<'py>,
    args: [(&str, &Bound<'py, PyAny>, usize); K],
) -> PyResult<[Samples<'py>; K]> {
    let mut out: Vec<Samples<'py>> = Vec::with_capacity(K);
    for (name, obj, dof) in args {
        let s = samples(py, name, obj, dof)?;
        if let Some(first) = out.first() {
            same_rows(py, (args[0].0, first), (name, &s))?;
        }
        out.push(s);
    }
    out.try_into()
        .map_err(|_| PyErr::new::<pyo3::exceptions::PyRuntimeError, _>("column count"))
}

/// What `step`, `run` and `telemetry` share between the two controllers: five input rows
/// per sample (the Python arguments' names and row widths), one output row and the
/// telemetry columns.
trait RowLaw: Copy + Send {
    /// The inputs' names and row widths, in the order of the Python arguments.
    const INPUTS: [(&'static str, usize); 5];
    /// Width of an output row.
    const OUT: usize;
    /// Telemetry columns.
    const COLUMNS: &'static [(&'static str, usize)];
    /// Steps one sample from its input rows and appends its output row to `out`.
    fn step_rows(&mut self, rows: [&[f64]; 5], out: &mut Vec<f64>);
    /// Appends the last step's telemetry.
    fn push_telemetry(&self, tel: &mut TelemetryRows);
}

impl RowLaw for AanMaster<Planar2, 10> {
    const INPUTS: [(&'static str, usize); 5] = [
        ("q", 2),
        ("qd", 2),
        ("f_pa", 2),
        ("f_th", 2),
        ("target", FRAME),
    ];
    const OUT: usize = MASTER_OUT;
    const COLUMNS: &'static [(&'static str, usize)] = MASTER_COLUMNS;

    fn step_rows(&mut self, [q, qd, f_pa, f_th, target]: [&[f64]; 5], out: &mut Vec<f64>) {
        let o = self.step(&master_input(q, qd, f_pa, f_th, target));
        out.extend_from_slice(&master_row(&o));
    }

    fn push_telemetry(&self, tel: &mut TelemetryRows) {
        let t = self.telemetry();
        tel.push(&t.robot, self.fault(), |o| master_columns(&t, o));
    }
}

impl RowLaw for AanSlave<Phantom3, 3, 15> {
    const INPUTS: [(&'static str, usize); 5] = [
        ("q", 3),
        ("qd", 3),
        ("f_h", 3),
        ("master", MASTER_OUT),
        ("target", FRAME),
    ];
    const OUT: usize = SLAVE_OUT;
    const COLUMNS: &'static [(&'static str, usize)] = SLAVE_COLUMNS;

    fn step_rows(&mut self, [q, qd, f_h, master, target]: [&[f64]; 5], out: &mut Vec<f64>) {
        let o = self.step(&slave_input(q, qd, f_h, master, target));
        out.extend_from_slice(&slave_row(&o));
    }

    fn push_telemetry(&self, tel: &mut TelemetryRows) {
        let t = self.telemetry();
        tel.push(&t.robot, self.fault(), |o| slave_columns(&t, o));
    }
}

/// `step` of either controller: one sample of each input, one output row.
fn step_one<'py, L: RowLaw>(
    py: Python<'py>,
    law: &mut L,
    args: [&Bound<'py, PyAny>; 5],
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mut rows: [Vec<f64>; 5] = Default::default();
    for ((row, obj), (name, width)) in rows.iter_mut().zip(args).zip(L::INPUTS) {
        *row = sample(py, name, obj, width)?;
    }
    let mut out = Vec::with_capacity(L::OUT);
    law.step_rows(rows.each_ref().map(|r| r.as_slice()), &mut out);
    Ok(PyArray1::from_slice(py, &out))
}

/// `run` of either controller: whole arrays in, stepped without the GIL and without a Python
/// object per sample; `(out (n, OUT), telemetry arrays)`.
fn run_rows<'py, L: RowLaw>(
    py: Python<'py>,
    law: &mut L,
    args: [&Bound<'py, PyAny>; 5],
) -> PyResult<(Py<PyAny>, Bound<'py, PyDict>)> {
    let i = L::INPUTS;
    let cols: [Samples<'py>; 5] = columns(py, std::array::from_fn(|k| (i[k].0, args[k], i[k].1)))?;
    let n = cols[0].rows;
    let data = cols.each_ref().map(|c| c.data());
    let mut inner = *law;
    let (out, tel, inner) = py.detach(move || {
        let mut out = Vec::with_capacity(n * L::OUT);
        let mut tel = TelemetryRows::new(L::COLUMNS, n);
        for k in 0..n {
            let rows = std::array::from_fn(|j| &data[j][k * i[j].1..(k + 1) * i[j].1]);
            inner.step_rows(rows, &mut out);
            inner.push_telemetry(&mut tel);
        }
        (out, tel, inner)
    });
    *law = inner;
    Ok((run_out(py, out, false, L::OUT)?, tel.into_dict(py, false)?))
}

/// `telemetry` of either controller: the last step's, as one sample.
fn telemetry_of<'py, L: RowLaw>(py: Python<'py>, law: &L) -> PyResult<Bound<'py, PyDict>> {
    let mut rows = TelemetryRows::new(L::COLUMNS, 1);
    law.push_telemetry(&mut rows);
    rows.into_dict(py, true)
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

    /// The frames at the times `t` (s, shape (n,)) as a float64 array of shape (n, 12), one
    /// `frame` row per time (the `target` argument of the controllers' `run`).
    fn frames<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let ts = samples(py, "t", t, 1)?;
        let out: Vec<f64> = ts
            .data()
            .iter()
            .flat_map(|&t| frame_array(&self.inner.frame(t)))
            .collect();
        run_out(py, out, false, FRAME)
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
        step_one(py, &mut self.inner, [q, qd, f_pa, f_th, target])
    }

    /// Whole arrays, one row per sample: `q`, `qd`, `f_pa`, `f_th` of shape (n, 2) and
    /// `target` (n, 12) (`CircleTarget.frames`). Steps the controller through them (no
    /// Python object per sample) and returns `(out, telemetry)`: `out` (n, 8) as `step`'s
    /// rows, `telemetry` the arrays of `telemetry()`'s keys, one row per sample.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        f_pa: &Bound<'py, PyAny>,
        f_th: &Bound<'py, PyAny>,
        target: &Bound<'py, PyAny>,
    ) -> PyResult<(Py<PyAny>, Bound<'py, PyDict>)> {
        run_rows(py, &mut self.inner, [q, qd, f_pa, f_th, target])
    }

    /// The last step's telemetry: `x_des`, `x_tilde`, `eps`, `e`, `e_d`, `e_dd`, `f_th_map`
    /// (arrays) and `gamma_hat`, `delta_drift`, `clamped`, `cap_active`, `singular`, `fault`.
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        telemetry_of(py, &self.inner)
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
        step_one(py, &mut self.inner, [q, qd, f_h, master, target])
    }

    /// Whole arrays, one row per sample: `q`, `qd`, `f_h` of shape (n, 3), `master` (n, 8)
    /// (the master's `run` output) and `target` (n, 12). Returns `(out, telemetry)`: `out`
    /// (n, 5) as `step`'s rows, `telemetry` the arrays of `telemetry()`'s keys.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        f_h: &Bound<'py, PyAny>,
        master: &Bound<'py, PyAny>,
        target: &Bound<'py, PyAny>,
    ) -> PyResult<(Py<PyAny>, Bound<'py, PyDict>)> {
        run_rows(py, &mut self.inner, [q, qd, f_h, master, target])
    }

    /// The last step's telemetry: `x`, `x_des`, `x_tilde`, `eps` (arrays) and `gamma_hat`,
    /// `delta_drift`, `clamped`, `cap_active`, `singular`, `fault`.
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        telemetry_of(py, &self.inner)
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
