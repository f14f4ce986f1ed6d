//! The passivity family: `MTDPC`, `TDPC`, `WindowedEnergyObserver`, EOP / SOP estimation and
//! the strong-passivity condition (27).

use nalgebra::SVector;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telerehab_core::Law;
use telerehab_core::passivity::{
    MtdpcConfig, PassivityIntegrals, PassivityTelemetry, PatientStabiliser, PortInput,
    StabiliserConfig, StabilizerLimits, TdpcConfig, WindowedEnergyObserver,
    predicted_reflection_ratio, strong_passivity,
};

use crate::arrays::{
    MAX_CLASS_DOF, MAX_DOF, Samples, check_dof, columns, same_rows, sample, sample_out, samples,
    samples_up_to,
};
use crate::errors::config_error;

#[inline]
fn step_n<const N: usize>(
    law: &mut PatientStabiliser<N>,
    v: &[f64],
    f: &[f64],
    out: &mut [f64],
) -> PassivityTelemetry {
    let input = PortInput::new(
        SVector::<f64, N>::from_column_slice(v),
        SVector::<f64, N>::from_column_slice(f),
    );
    out.copy_from_slice(law.step(&input).as_slice());
    law.telemetry()
}

/// Output and telemetry columns of a `run`, sized up front (no per-sample growth checks),
/// their buffers from the run-column cache (`arrays::columns`).
struct RunColumns {
    n: usize,
    out: Vec<f64>,
    observed: Vec<f64>,
    alpha: Vec<f64>,
    credited: Vec<f64>,
    carried: Vec<f64>,
    /// The fault bytes, `n` of them in the first `n.div_ceil(8)` words.
    fault: Vec<f64>,
}

impl RunColumns {
    fn new(n: usize, dof: usize) -> Self {
        Self {
            n,
            out: columns::buffer(n * dof),
            observed: columns::buffer(n),
            alpha: columns::buffer(n),
            credited: columns::buffer(n),
            carried: columns::buffer(n),
            fault: columns::buffer(n.div_ceil(8)),
        }
    }
}

/// The telemetry columns of the sample loop, `n` values each.
struct RunTelemetry<'a> {
    observed: &'a mut [f64],
    alpha: &'a mut [f64],
    credited: &'a mut [f64],
    carried: &'a mut [f64],
    fault: &'a mut [u8],
}

/// The sample loop, monomorphic in the law and N: the variant of the stabiliser is matched
/// once per run, not once per sample.
fn run_n<const N: usize>(
    law: &mut PatientStabiliser<N>,
    v: &[f64],
    f: &[f64],
    out: &mut [f64],
    tel: &mut RunTelemetry<'_>,
) {
    match law {
        PatientStabiliser::None(c) => fill::<N, _>(c, v, f, out, tel),
        PatientStabiliser::Tdpc(c) => fill::<N, _>(c, v, f, out, tel),
        PatientStabiliser::Mtdpc(c) => fill::<N, _>(c, v, f, out, tel),
    }
}

/// One law's steps over the samples, its output and telemetry written column by column.
#[inline]
fn fill<const N: usize, L>(
    law: &mut L,
    v: &[f64],
    f: &[f64],
    out: &mut [f64],
    tel: &mut RunTelemetry<'_>,
) where
    L: Law<Input = PortInput<N>, Output = SVector<f64, N>, Telemetry = PassivityTelemetry>,
{
    let columns = tel
        .observed
        .iter_mut()
        .zip(tel.alpha.iter_mut())
        .zip(tel.credited.iter_mut())
        .zip(tel.carried.iter_mut())
        .zip(tel.fault.iter_mut());
    let samples = v
        .chunks_exact(N)
        .zip(f.chunks_exact(N))
        .zip(out.chunks_exact_mut(N));
    for (((vc, fc), oc), ((((obs, alpha), credited), carried), fault)) in samples.zip(columns) {
        let input = PortInput::new(
            SVector::<f64, N>::from_column_slice(vc),
            SVector::<f64, N>::from_column_slice(fc),
        );
        oc.copy_from_slice(law.step(&input).as_slice());
        let t = law.telemetry();
        *obs = t.observed_energy;
        *alpha = t.alpha;
        *credited = t.credited_energy;
        *carried = t.carried_deficit;
        *fault = t.fault.bits();
    }
}

/// The patient-side stabiliser of a Python class, for 1 to 3 DOF (the number of axes is
/// chosen at run time; the law inside is core's [`PatientStabiliser`]).
#[derive(Clone, Copy)]
enum Port {
    D1(PatientStabiliser<1>),
    D2(PatientStabiliser<2>),
    D3(PatientStabiliser<3>),
}

impl Port {
    fn new(config: StabiliserConfig, dof: usize) -> Self {
        match dof {
            1 => Port::D1(PatientStabiliser::new(config)),
            2 => Port::D2(PatientStabiliser::new(config)),
            _ => Port::D3(PatientStabiliser::new(config)),
        }
    }

    fn step(&mut self, v: &[f64], f: &[f64], out: &mut [f64]) -> PassivityTelemetry {
        match self {
            Port::D1(c) => step_n(c, v, f, out),
            Port::D2(c) => step_n(c, v, f, out),
            Port::D3(c) => step_n(c, v, f, out),
        }
    }

    fn telemetry(&self) -> PassivityTelemetry {
        match self {
            Port::D1(c) => c.telemetry(),
            Port::D2(c) => c.telemetry(),
            Port::D3(c) => c.telemetry(),
        }
    }

    fn reset(&mut self) {
        match self {
            Port::D1(c) => c.reset(),
            Port::D2(c) => c.reset(),
            Port::D3(c) => c.reset(),
        }
    }

    fn run(&mut self, v: &[f64], f: &[f64], out: &mut [f64], tel: &mut RunTelemetry<'_>) {
        match self {
            Port::D1(c) => run_n(c, v, f, out, tel),
            Port::D2(c) => run_n(c, v, f, out, tel),
            Port::D3(c) => run_n(c, v, f, out, tel),
        }
    }
}

fn telemetry_dict<'py>(py: Python<'py>, t: &PassivityTelemetry) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("observed_energy", t.observed_energy)?;
    d.set_item("alpha", t.alpha)?;
    d.set_item("credit", t.credit)?;
    d.set_item("credited_energy", t.credited_energy)?;
    d.set_item("carried_deficit", t.carried_deficit)?;
    d.set_item("fault", t.fault.bits())?;
    Ok(d)
}

/// Shared Python-facing behaviour of the stabilisers.
struct PortState {
    port: Port,
    dof: usize,
}

impl PortState {
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        v: &Bound<'py, PyAny>,
        f: &Bound<'py, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        let v = sample(py, "v_p", v, self.dof)?;
        let f = sample(py, "f_th_hat", f, self.dof)?;
        let mut out = [0.0; MAX_CLASS_DOF];
        self.port.step(&v, &f, &mut out[..self.dof]);
        sample_out(py, &out[..self.dof])
    }

    fn run<'py>(
        &mut self,
        py: Python<'py>,
        v: &Bound<'py, PyAny>,
        f: &Bound<'py, PyAny>,
    ) -> PyResult<(Py<PyAny>, Bound<'py, PyDict>)> {
        let dof = self.dof;
        let vs = samples(py, "v_p", v, dof)?;
        let fs = samples(py, "f_th_hat", f, dof)?;
        same_rows(py, ("v_p", &vs), ("f_th_hat", &fs))?;
        let n = vs.rows;
        let mut port = self.port;
        let (vd, fd) = (vs.data(), fs.data());
        let mut c = RunColumns::new(n, dof);
        let c = py.detach(move || {
            let mut tel = RunTelemetry {
                observed: &mut c.observed[..n],
                alpha: &mut c.alpha[..n],
                credited: &mut c.credited[..n],
                carried: &mut c.carried[..n],
                fault: columns::bytes_mut(&mut c.fault, n),
            };
            port.run(vd, fd, &mut c.out[..n * dof], &mut tel);
            c
        });
        self.port = port;
        let width = if vs.flat { None } else { Some(dof) };
        let out_obj = columns::f64_array(py, c.out, c.n * dof, width)?;
        let d = PyDict::new(py);
        d.set_item(
            "observed_energy",
            columns::f64_array(py, c.observed, n, None)?,
        )?;
        d.set_item("alpha", columns::f64_array(py, c.alpha, n, None)?)?;
        d.set_item(
            "credited_energy",
            columns::f64_array(py, c.credited, n, None)?,
        )?;
        d.set_item(
            "carried_deficit",
            columns::f64_array(py, c.carried, n, None)?,
        )?;
        d.set_item("fault", columns::u8_array(py, c.fault, n)?)?;
        Ok((out_obj, d))
    }
}

/// The optional constructor arguments of a `repr` (`, max_force=30.0`), empty when unset.
fn limits_repr(l: StabilizerLimits) -> String {
    let mut s = String::new();
    if let Some(f) = l.max_force {
        s.push_str(&format!(", max_force={f:?}"));
    }
    if let Some(d) = l.max_damping {
        s.push_str(&format!(", max_damping={d:?}"));
    }
    s
}

/// The `#[pymethods]` of a port stabiliser class: its constructor and extra getters from
/// the caller, the shared `step`, `run`, `reset`, `telemetry` and `dof` here.
macro_rules! port_class {
    ($ty:ident, { $($specific:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($specific)*

            /// One sample: hand velocity (m/s) and received therapist force (N) in,
            /// force to reflect (N) out (a float for 1 DOF, else an array).
            fn step<'py>(
                &mut self,
                py: Python<'py>,
                v_p: &Bound<'py, PyAny>,
                f_th_hat: &Bound<'py, PyAny>,
            ) -> PyResult<Py<PyAny>> {
                self.state.step(py, v_p, f_th_hat)
            }

            /// Whole arrays of shape (n,) or (n, dof); returns (forces, telemetry arrays).
            fn run<'py>(
                &mut self,
                py: Python<'py>,
                v_p: &Bound<'py, PyAny>,
                f_th_hat: &Bound<'py, PyAny>,
            ) -> PyResult<(Py<PyAny>, Bound<'py, PyDict>)> {
                self.state.run(py, v_p, f_th_hat)
            }

            /// Back to rest.
            fn reset(&mut self) {
                self.state.port.reset();
            }

            /// Telemetry of the last step.
            #[getter]
            fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                telemetry_dict(py, &self.state.port.telemetry())
            }

            #[getter]
            fn dof(&self) -> usize {
                self.state.dof
            }

            #[getter]
            fn dt(&self) -> f64 {
                self.config.dt()
            }

            #[getter]
            fn gamma_w(&self) -> f64 {
                self.config.gamma_w()
            }
        }
    };
}

/// Modulated time-domain passivity control (\[mtdpc\], eqs. 28-40).
#[pyclass(name = "MTDPC", module = "telerehab._telerehab")]
pub struct PyMtdpc {
    state: PortState,
    config: MtdpcConfig,
}

port_class!(PyMtdpc, {
    #[new]
    #[pyo3(signature = (*, dt, xi_p, xi_r, gamma_w, dof = 1, max_force = None, max_damping = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        dt: f64,
        xi_p: f64,
        xi_r: f64,
        gamma_w: f64,
        dof: usize,
        max_force: Option<f64>,
        max_damping: Option<f64>,
    ) -> PyResult<Self> {
        check_dof(py, dof)?;
        let config = MtdpcConfig::new(dt, xi_p, xi_r, gamma_w)
            .and_then(|c| c.with_limits(StabilizerLimits::new(max_force, max_damping)?))
            .map_err(|e| config_error(py, e))?;
        let port = Port::new(StabiliserConfig::Mtdpc(config), dof);
        Ok(Self {
            state: PortState { port, dof },
            config,
        })
    }

    #[getter]
    fn xi_p(&self) -> f64 {
        self.config.xi_p()
    }

    #[getter]
    fn xi_r(&self) -> f64 {
        self.config.xi_r()
    }

    /// `MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=1)`, plus the limits when set.
    fn __repr__(&self) -> String {
        format!(
            "MTDPC(dt={:?}, xi_p={:?}, xi_r={:?}, gamma_w={:?}, dof={}{})",
            self.config.dt(),
            self.config.xi_p(),
            self.config.xi_r(),
            self.config.gamma_w(),
            self.state.dof,
            limits_repr(self.config.limits())
        )
    }
});

/// One-port time-domain passivity control (no limb credit).
#[pyclass(name = "TDPC", module = "telerehab._telerehab")]
pub struct PyTdpc {
    state: PortState,
    config: TdpcConfig,
}

port_class!(PyTdpc, {
    #[new]
    #[pyo3(signature = (*, dt, gamma_w = 1.0, dof = 1, max_force = None, max_damping = None))]
    fn new(
        py: Python<'_>,
        dt: f64,
        gamma_w: f64,
        dof: usize,
        max_force: Option<f64>,
        max_damping: Option<f64>,
    ) -> PyResult<Self> {
        check_dof(py, dof)?;
        let config = TdpcConfig::new(dt)
            .and_then(|c| c.with_gamma_w(gamma_w))
            .and_then(|c| c.with_limits(StabilizerLimits::new(max_force, max_damping)?))
            .map_err(|e| config_error(py, e))?;
        let port = Port::new(StabiliserConfig::Tdpc(config), dof);
        Ok(Self {
            state: PortState { port, dof },
            config,
        })
    }

    /// `TDPC(dt=0.01, gamma_w=1.0, dof=1)`, plus the limits when set.
    fn __repr__(&self) -> String {
        format!(
            "TDPC(dt={:?}, gamma_w={:?}, dof={}{})",
            self.config.dt(),
            self.config.gamma_w(),
            self.state.dof,
            limits_repr(self.config.limits())
        )
    }
});

/// The windowed energy observer of eq. (40).
#[pyclass(name = "WindowedEnergyObserver", module = "telerehab._telerehab")]
pub struct PyObserver {
    inner: WindowedEnergyObserver,
}

#[pymethods]
impl PyObserver {
    #[new]
    #[pyo3(signature = (*, gamma_w, dt))]
    fn new(py: Python<'_>, gamma_w: f64, dt: f64) -> PyResult<Self> {
        Ok(Self {
            inner: WindowedEnergyObserver::new(dt, gamma_w).map_err(|e| config_error(py, e))?,
        })
    }

    /// Advances by one sample of port power (W); returns LOP_obs (J).
    fn observe(&mut self, power: f64) -> f64 {
        self.inner.observe(power)
    }

    /// Records the power the damper dissipated this sample (W).
    fn record_dissipation(&mut self, power: f64) {
        self.inner.record_dissipation(power);
    }

    /// LOP_obs of the last observation (J).
    #[getter]
    fn observed(&self) -> f64 {
        self.inner.observed()
    }

    /// Back to rest.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// `WindowedEnergyObserver(gamma_w=0.7, dt=0.01, observed=...)`: the constructor's
    /// arguments and LOP_obs of the last observation (J).
    fn __repr__(&self) -> String {
        format!(
            "WindowedEnergyObserver(gamma_w={:?}, dt={:?}, observed={:?})",
            self.inner.gamma_w(),
            self.inner.dt(),
            self.inner.observed()
        )
    }
}

/// The force and velocity records of `eop`/`sop`, borrowed, and their width N.
fn pairs<'py>(
    py: Python<'py>,
    f: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    f_name: &str,
) -> PyResult<(Samples<'py>, Samples<'py>, usize)> {
    let (fs, dof) = samples_up_to(py, f_name, f, MAX_DOF)?;
    let vs = samples(py, "v", v, dof)?;
    same_rows(py, (f_name, &fs), ("v", &vs))?;
    Ok((fs, vs, dof))
}

/// `int f.v / int v.v` over samples of N components, non-finite samples skipped (the
/// integrals behind both `EopEstimator` and `SopEstimator`).
fn ratio<const N: usize>(f: &[f64], v: &[f64], dt: f64) -> Option<f64> {
    let mut integrals = PassivityIntegrals::default();
    for (fc, vc) in f.chunks_exact(N).zip(v.chunks_exact(N)) {
        integrals.push(
            &SVector::<f64, N>::from_column_slice(fc),
            &SVector::<f64, N>::from_column_slice(vc),
            dt,
        );
    }
    integrals.ratio()
}

/// The ratio for `dof` components; `pairs` has refused `dof` outside `1..=MAX_DOF`.
fn index(f: &[f64], v: &[f64], dof: usize, dt: f64) -> Option<f64> {
    match dof {
        1 => ratio::<1>(f, v, dt),
        2 => ratio::<2>(f, v, dt),
        3 => ratio::<3>(f, v, dt),
        4 => ratio::<4>(f, v, dt),
        5 => ratio::<5>(f, v, dt),
        _ => ratio::<MAX_DOF>(f, v, dt),
    }
}

/// EOP of a limb from an identification record, eq. (31): `int f_react.v / int v.v`
/// (N s/m), or None without motion. `f_react` (N) and `v` (m/s): shape (n,) or (n, N).
#[pyfunction]
#[pyo3(signature = (f_react, v, dt = 0.001))]
fn eop(
    py: Python<'_>,
    f_react: &Bound<'_, PyAny>,
    v: &Bound<'_, PyAny>,
    dt: f64,
) -> PyResult<Option<f64>> {
    let (f, v, dof) = pairs(py, f_react, v, "f_react")?;
    let (f, v) = (f.data(), v.data());
    Ok(py.detach(|| index(f, v, dof, dt)))
}

/// SOP (negative) or EOP of the therapy terminal, eq. (24): `int f_p.v / int v.v` (N s/m),
/// with `f_p` the force the patient applies to the terminal.
#[pyfunction]
#[pyo3(signature = (f_p, v, dt = 0.001))]
fn sop(
    py: Python<'_>,
    f_p: &Bound<'_, PyAny>,
    v: &Bound<'_, PyAny>,
    dt: f64,
) -> PyResult<Option<f64>> {
    let (f, v, dof) = pairs(py, f_p, v, "f_p")?;
    let (f, v) = (f.data(), v.data());
    Ok(py.detach(|| index(f, v, dof, dt)))
}

/// Condition (27): returns {"margin", "holds", "required_eop"} (N s/m).
#[pyfunction(name = "strong_passivity")]
fn strong_passivity_py<'py>(
    py: Python<'py>,
    xi_p: f64,
    delta_th: f64,
    xi_r: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let c = strong_passivity(xi_p, delta_th, xi_r);
    let d = PyDict::new(py);
    d.set_item("margin", c.margin)?;
    d.set_item("holds", c.holds)?;
    d.set_item("required_eop", c.required_eop)?;
    Ok(d)
}

/// The M-TDPC's expected reflection ratio `(xi_p - xi_r)/|delta_th|` in [0, 1].
#[pyfunction(name = "predicted_reflection_ratio")]
fn predicted_reflection_ratio_py(xi_p: f64, xi_r: f64, delta_th: f64) -> f64 {
    predicted_reflection_ratio(xi_p, xi_r, delta_th)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMtdpc>()?;
    m.add_class::<PyTdpc>()?;
    m.add_class::<PyObserver>()?;
    m.add_function(wrap_pyfunction!(eop, m)?)?;
    m.add_function(wrap_pyfunction!(sop, m)?)?;
    m.add_function(wrap_pyfunction!(strong_passivity_py, m)?)?;
    m.add_function(wrap_pyfunction!(predicted_reflection_ratio_py, m)?)?;
    Ok(())
}
