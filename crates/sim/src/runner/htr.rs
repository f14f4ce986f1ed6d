//! The 2-DOF human-in-the-loop tele-rehabilitation session of \[mtdpc\] sec. VIII on the
//! rapier robot plants, stepped at the scenario's `dt` (physics and controller rate).
//!
//! Patient site: the planar 2-DOF robot (rapier plant from `planar2.urdf`), held by a
//! patient arm (`human2d`) who tracks a target switching every period; the master applies
//! the (modulated) therapist force through `J^T` and compensates its own Coriolis, gravity
//! and friction with the analytic model (\[mtdpc\] eq. (9), the robot's inertia stays in the
//! loop). Therapist site: the Phantom-like device with joint 3 locked (rapier plant from
//! `phantom3.urdf`) tracks the delayed patient velocity (\[mtdpc\] eq. (12)) with a Cartesian
//! PD and cancels the therapist's measured force (\[mtdpc\] eq. (10)); a simulated therapist
//! (hand impedance and intent) assists or resists. The F/T sensor reading at the stylus is
//! sent back (\[mtdpc\] eq. (11)). The patient-side M-TDPC runs in the phases with the
//! controller on; otherwise the received force is reflected directly, saturated at the same
//! `max_force`.

use nalgebra::{Vector2, Vector3};
use telerehab_core::passivity::{PatientStabiliser, PortInput, StabiliserConfig};
use telerehab_core::robot::{Phantom3Locked, Planar2, RobotModel};
use telerehab_core::{Fault, Law};

use crate::SimError;
use crate::human2d::{Intent, PatientArm2d, PatientParams, Therapist2d, Tremor2d, Voluntary2d};
use crate::network::Channel;
use crate::robot::models::{phantom3_params, planar2_params};
use crate::robot::{Device, FtSensor, FtSensorConfig, Integrator, MultibodyArm};
use crate::scenario::HtrScenario;
use crate::trace::Trace;

fn dev(key: &str, e: impl std::fmt::Display) -> SimError {
    SimError::scenario(key, e.to_string())
}

/// One sample of the session (logged at every step).
#[derive(Debug, Clone, Copy, Default)]
pub struct HtrSample {
    /// Time (s).
    pub t: f64,
    /// Patient handle velocity (m/s).
    pub v_p: Vector2<f64>,
    /// Patient handle position relative to home (m).
    pub x_p: Vector2<f64>,
    /// Slave handle velocity (m/s).
    pub v_s: Vector2<f64>,
    /// Force the patient applies to the handle (N).
    pub f_pa: Vector2<f64>,
    /// Received therapist force (N).
    pub f_th_hat: Vector2<f64>,
    /// Force reflected to the patient (N).
    pub f_mod: Vector2<f64>,
    /// Injected damping (N s/m).
    pub alpha: f64,
    /// Whether the force was saturated.
    pub saturated: bool,
}

/// The simulated session, stepped at `dt`.
pub struct HtrSim {
    s: HtrScenario,
    master: MultibodyArm,
    master_model: Planar2,
    slave: MultibodyArm,
    slave_model: Phantom3Locked,
    patient: PatientArm2d,
    therapist: Therapist2d,
    sensor: FtSensor,
    /// The M-TDPC of the phases with the controller on.
    mtdpc: PatientStabiliser<2>,
    /// The saturated direct reflection of the phases with the controller off.
    direct: PatientStabiliser<2>,
    to_slave: Channel<Vector2<f64>>,
    to_master: Channel<Vector2<f64>>,
    home_m: Vector2<f64>,
    home_s: Vector2<f64>,
    x_ref_s: Vector2<f64>,
    f_meas: Vector2<f64>,
    phase: usize,
    k: u64,
}

impl HtrSim {
    /// Builds the session at rest.
    pub fn new(s: &HtrScenario) -> Result<Self, SimError> {
        Self::with_integrator(s, Integrator::default())
    }

    /// Builds the session at rest with both plants stepped by `integrator` (the benches
    /// compare the plant's integrators on the same session).
    pub fn with_integrator(s: &HtrScenario, integrator: Integrator) -> Result<Self, SimError> {
        s.validate()?;
        let dm = Device::Planar2;
        let desc_m = dm.description(&[]).map_err(|e| dev("master", e))?;
        let mut opts_m = dm.plant_options();
        opts_m.dt = s.dt;
        opts_m.integrator = integrator;
        let master = MultibodyArm::new(&desc_m, opts_m).map_err(|e| dev("master", e))?;
        let a = dm.armature();
        let master_model = Planar2::new(
            planar2_params(&desc_m, [a[0], a[1]], 0.01).map_err(|e| dev("master", e))?,
        )
        .map_err(SimError::config("master"))?;

        let ds = Device::Phantom3;
        let lock = [("joint3", s.therapist.q3_locked)];
        let desc_s = ds
            .description(&lock)
            .map_err(|e| dev("therapist.q3_locked", e))?;
        let mut opts_s = ds.plant_options();
        opts_s.dt = s.dt;
        opts_s.armature.truncate(2);
        opts_s.integrator = integrator;
        let slave = MultibodyArm::new(&desc_s, opts_s).map_err(|e| dev("slave", e))?;
        let desc_full = ds.description(&[]).map_err(|e| dev("slave", e))?;
        let a = ds.armature();
        let full = telerehab_core::robot::Phantom3::new(
            phantom3_params(&desc_full, [a[0], a[1], a[2]], 0.01, 9.81)
                .map_err(|e| dev("slave", e))?,
        )
        .map_err(SimError::config("slave"))?;
        let slave_model = full
            .locked(s.therapist.q3_locked)
            .map_err(SimError::config("therapist.q3_locked"))?;

        let home_m = master_model.fk(&Vector2::zeros());
        let home_s = slave_model.fk(&Vector2::zeros());
        let mut params = PatientParams::typical(s.patient.grasp, home_m);
        params.stiffness *= s.patient.stiffness_scale;
        let targets = s.patient.targets.iter().map(|t| home_m + t).collect();
        let voluntary = Voluntary2d::SwitchingTargets {
            targets,
            period: s.patient.period,
            movement_time: s.patient.movement_time,
            stiffness: s.patient.command_stiffness,
            damping: s.patient.command_damping,
        };
        let tremor = if s.patient.tremor_amplitude > 0.0 {
            Tremor2d::single(
                s.patient.tremor_amplitude,
                s.patient.tremor_frequency,
                0.0,
                0.0,
            )?
        } else {
            Tremor2d::none()
        };
        let mut patient = PatientArm2d::new(params, voluntary, tremor)?;
        patient.grasp(home_m, Vector2::zeros());
        let therapist = Therapist2d::new(
            nalgebra::Matrix2::identity() * s.therapist.hand_damping,
            nalgebra::Matrix2::zeros(),
            Vector2::zeros(),
            Intent::None,
        )?;
        let sensor = FtSensor::new(FtSensorConfig {
            bias: [0.0; 3],
            noise_std: s.therapist.sensor_noise,
            bandwidth_hz: Some(s.therapist.sensor_bandwidth),
            seed: s.seed,
        });
        let cfg = s.mtdpc_config()?;
        let mut sim = Self {
            master,
            master_model,
            slave,
            slave_model,
            patient,
            therapist,
            sensor,
            mtdpc: PatientStabiliser::new(StabiliserConfig::Mtdpc(cfg)),
            direct: PatientStabiliser::new(
                StabiliserConfig::none(Some(s.controller.max_force))
                    .map_err(SimError::config("controller"))?,
            ),
            to_slave: Channel::new(s.network.forward.clone(), s.seed ^ 0x51),
            to_master: Channel::new(s.network.backward.clone(), s.seed ^ 0xa7),
            home_m,
            home_s,
            x_ref_s: Vector2::zeros(),
            f_meas: Vector2::zeros(),
            phase: 0,
            k: 0,
            s: s.clone(),
        };
        sim.enter_phase(0)?;
        Ok(sim)
    }

    fn enter_phase(&mut self, i: usize) -> Result<(), SimError> {
        self.therapist.set_intent(self.s.phases[i].intent)?;
        self.phase = i;
        Ok(())
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.s.dt
    }

    /// True when the session is over.
    pub fn finished(&self) -> bool {
        self.time() >= self.s.duration() - 1e-9
    }

    /// One step of `dt`: both sites, the network and the controller.
    pub fn step(&mut self) -> Result<HtrSample, SimError> {
        let t = self.time();
        let dt = self.s.dt;
        while self.phase + 1 < self.s.phases.len() && t >= self.s.phases[self.phase].end - 1e-12 {
            self.enter_phase(self.phase + 1)?;
        }
        let controller_on = self.s.phases[self.phase].controller;

        // --- patient site ---
        let qm = Vector2::from_column_slice(self.master.q());
        let qdm = Vector2::from_column_slice(self.master.qd());
        let x_p = self.master.x().xy();
        let v_p = self.master.xd().xy();
        let f_pa = self.patient.step(t, dt, &x_p, &v_p);
        let f_th_hat = self
            .to_master
            .receive(t)
            .map_or(Vector2::zeros(), |p| p.payload);
        let law = if controller_on {
            &mut self.mtdpc
        } else {
            &mut self.direct
        };
        let f_mod = law.step(&PortInput::new(v_p, f_th_hat));
        let tel = law.telemetry();
        let (alpha, saturated) = (tel.alpha, tel.fault.contains(Fault::SATURATED));
        // [mtdpc] eq. (9): apply the reflected force and compensate the robot's own Coriolis,
        // gravity and friction with the analytic model (the inertia stays in the loop).
        let m = &self.master_model;
        let tau_m = m.jacobian(&qm).transpose() * f_mod
            + m.coriolis(&qm, &qdm) * qdm
            + m.gravity(&qm)
            + m.friction(&qdm);
        self.master
            .step(tau_m.as_slice(), Vector3::new(f_pa.x, f_pa.y, 0.0))
            .map_err(|e| dev("master", e))?;
        self.to_slave.send(t, v_p);

        // --- therapist site ---
        let qs = Vector2::from_column_slice(self.slave.q());
        let qds = Vector2::from_column_slice(self.slave.qd());
        let x_s = self.slave.x().xy() - self.home_s;
        let v_s = self.slave.xd().xy();
        let v_hat = self
            .to_slave
            .receive(t)
            .map_or(Vector2::zeros(), |p| p.payload);
        // [mtdpc] eq. (12): the slave tracks the delayed patient velocity (and its integral).
        self.x_ref_s += v_hat * dt;
        let f_track =
            (self.x_ref_s - x_s) * self.s.therapist.kp + (v_hat - v_s) * self.s.therapist.kv;
        let f_hand = self.therapist.force(&x_s, &v_s);
        // [mtdpc] eq. (10): cancel the therapist's measured force.
        let sm = &self.slave_model;
        let tau_s = sm.jacobian(&qs).transpose() * (f_track - self.f_meas)
            + sm.coriolis(&qs, &qds) * qds
            + sm.gravity(&qs)
            + sm.friction(&qds);
        self.slave
            .step(tau_s.as_slice(), Vector3::new(f_hand.x, f_hand.y, 0.0))
            .map_err(|e| dev("slave", e))?;
        let reading = self.sensor.read(&self.slave.applied_force(), dt);
        self.f_meas = reading.xy();
        // [mtdpc] eq. (11): the therapist's force goes to the patient side.
        self.to_master.send(t, self.f_meas);

        self.k += 1;
        Ok(HtrSample {
            t,
            v_p,
            x_p: x_p - self.home_m,
            v_s,
            f_pa,
            f_th_hat,
            f_mod,
            alpha,
            saturated,
        })
    }
}

/// Runs the whole session and returns its samples.
pub fn simulate(s: &HtrScenario) -> Result<Vec<HtrSample>, SimError> {
    let mut sim = HtrSim::new(s)?;
    let mut out = Vec::with_capacity((s.duration() / s.dt) as usize + 1);
    while !sim.finished() {
        out.push(sim.step()?);
    }
    Ok(out)
}

/// Columns of the session trace, with units.
pub const COLUMNS: &[(&str, &str)] = &[
    ("t", "s"),
    ("x_p", "m"),
    ("y_p", "m"),
    ("vx_p", "m/s"),
    ("vy_p", "m/s"),
    ("fx_th_hat", "N"),
    ("fy_th_hat", "N"),
    ("fx_mod", "N"),
    ("fy_mod", "N"),
    ("alpha", "N s/m"),
];

/// Every `TRACE_DECIMATION`-th sample goes into the session trace.
pub const TRACE_DECIMATION: usize = 10;

/// The `session` trace of [`COLUMNS`]: every [`TRACE_DECIMATION`]-th sample.
pub fn trace(samples: &[HtrSample]) -> Trace {
    let mut trace = Trace::with_columns("session", COLUMNS);
    trace.reserve(samples.len() / TRACE_DECIMATION + 1);
    for s in samples.iter().step_by(TRACE_DECIMATION) {
        trace.push(&[
            s.t,
            s.x_p.x,
            s.x_p.y,
            s.v_p.x,
            s.v_p.y,
            s.f_th_hat.x,
            s.f_th_hat.y,
            s.f_mod.x,
            s.f_mod.y,
            s.alpha,
        ]);
    }
    trace
}
