//! Virtual therapists (\[mtdpc\], eqs. 6-8).

use nalgebra::SVector;
use pyo3::prelude::*;
use telerehab_core::therapy::{TherapyMode, VirtualTherapist, VirtualTherapistConfig};

use crate::arrays::{MAX_CLASS_DOF, check_dof, run_out, same_rows, sample, sample_out, samples};
use crate::errors::{config_error, raise};

fn mode(py: Python<'_>, name: &str) -> PyResult<TherapyMode> {
    match name {
        "none" => Ok(TherapyMode::None),
        "resistive" => Ok(TherapyMode::Resistive),
        "power_assistive" => Ok(TherapyMode::PowerAssistive),
        "coordination_assistive" => Ok(TherapyMode::CoordinationAssistive),
        other => Err(raise(
            py,
            "ConfigError",
            format!(
                "parameter `mode` = {other:?}: expected \"none\", \"resistive\", \
                 \"power_assistive\" or \"coordination_assistive\""
            ),
            Some("mode".into()),
        )),
    }
}

fn mode_name(m: TherapyMode) -> &'static str {
    match m {
        TherapyMode::None => "none",
        TherapyMode::Resistive => "resistive",
        TherapyMode::PowerAssistive => "power_assistive",
        TherapyMode::CoordinationAssistive => "coordination_assistive",
    }
}

#[derive(Clone, Copy)]
enum Any {
    N1(VirtualTherapist<1>),
    N2(VirtualTherapist<2>),
    N3(VirtualTherapist<3>),
}

fn step_n<const N: usize>(t: &mut VirtualTherapist<N>, v: &[f64], g: &[f64], out: &mut [f64]) {
    let r = t.step(
        &SVector::<f64, N>::from_column_slice(v),
        &SVector::<f64, N>::from_column_slice(g),
    );
    out.copy_from_slice(r.as_slice());
}

impl Any {
    fn step(&mut self, v: &[f64], g: &[f64], out: &mut [f64]) {
        match self {
            Any::N1(t) => step_n(t, v, g, out),
            Any::N2(t) => step_n(t, v, g, out),
            Any::N3(t) => step_n(t, v, g, out),
        }
    }
    fn set_mode(&mut self, m: TherapyMode, gain: f64) -> Result<(), telerehab_core::ConfigError> {
        match self {
            Any::N1(t) => t.set_mode(m, gain),
            Any::N2(t) => t.set_mode(m, gain),
            Any::N3(t) => t.set_mode(m, gain),
        }
    }
    fn config(&self) -> VirtualTherapistConfig {
        match self {
            Any::N1(t) => *t.config(),
            Any::N2(t) => *t.config(),
            Any::N3(t) => *t.config(),
        }
    }
    fn reset(&mut self) {
        match self {
            Any::N1(t) => t.reset(),
            Any::N2(t) => t.reset(),
            Any::N3(t) => t.reset(),
        }
    }
}

/// A programmed virtual therapist: resistive (gain <= 0, N s/m), power-assistive (gain >= 0,
/// N s/m) or coordination-assistive toward a goal (gain >= 0, N/m).
#[pyclass(name = "VirtualTherapist", module = "telerehab._telerehab")]
pub struct PyVirtualTherapist {
    inner: Any,
    dof: usize,
}

#[pymethods]
impl PyVirtualTherapist {
    #[new]
    #[pyo3(signature = (*, dt, mode, gain, dof = 1))]
    fn new(py: Python<'_>, dt: f64, mode: &str, gain: f64, dof: usize) -> PyResult<Self> {
        let m = self::mode(py, mode)?;
        let cfg = VirtualTherapistConfig::new(dt, m, gain).map_err(|e| config_error(py, e))?;
        check_dof(py, dof)?;
        let inner = match dof {
            1 => Any::N1(VirtualTherapist::new(cfg)),
            2 => Any::N2(VirtualTherapist::new(cfg)),
            _ => Any::N3(VirtualTherapist::new(cfg)),
        };
        Ok(Self { inner, dof })
    }

    /// Switches therapy (a phase switch); the sign of `gain` is checked against `mode`.
    fn set_mode(&mut self, py: Python<'_>, mode: &str, gain: f64) -> PyResult<()> {
        let m = self::mode(py, mode)?;
        self.inner
            .set_mode(m, gain)
            .map_err(|e| config_error(py, e))
    }

    /// One sample: received velocity (m/s) and, for coordination, the goal (m) in; therapy
    /// force (N) out.
    #[pyo3(signature = (v_th, x_goal = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        v_th: &Bound<'py, PyAny>,
        x_goal: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let v = sample(py, "v_th", v_th, self.dof)?;
        let g = match x_goal {
            Some(g) => sample(py, "x_goal", g, self.dof)?,
            None => vec![0.0; self.dof],
        };
        let mut out = [0.0; MAX_CLASS_DOF];
        self.inner.step(&v, &g, &mut out[..self.dof]);
        sample_out(py, &out[..self.dof])
    }

    /// Whole arrays of shape (n,) or (n, dof); returns the force array.
    #[pyo3(signature = (v_th, x_goal = None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        v_th: &Bound<'py, PyAny>,
        x_goal: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let dof = self.dof;
        let vs = samples(py, "v_th", v_th, dof)?;
        let goal = match x_goal {
            Some(g) => {
                let gs = samples(py, "x_goal", g, dof)?;
                same_rows(py, ("v_th", &vs), ("x_goal", &gs))?;
                gs.data().to_vec()
            }
            None => vec![0.0; vs.rows * dof],
        };
        let n = vs.rows;
        let mut inner = self.inner;
        let vd = vs.data();
        let out = py.detach(move || {
            let mut out = vec![0.0; n * dof];
            for i in 0..n {
                let r = i * dof..(i + 1) * dof;
                inner.step(&vd[r.clone()], &goal[r.clone()], &mut out[r]);
            }
            (out, inner)
        });
        self.inner = out.1;
        run_out(py, out.0, vs.flat, dof)
    }

    /// Back to rest (x_th = 0).
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[getter]
    fn mode(&self) -> &'static str {
        mode_name(self.inner.config().mode())
    }
    #[getter]
    fn gain(&self) -> f64 {
        self.inner.config().gain()
    }
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }

    /// `VirtualTherapist(dt=0.01, mode='power_assistive', gain=16.0, dof=1)`.
    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "VirtualTherapist(dt={:?}, mode='{}', gain={:?}, dof={})",
            c.dt(),
            mode_name(c.mode()),
            c.gain(),
            self.dof
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVirtualTherapist>()?;
    Ok(())
}
