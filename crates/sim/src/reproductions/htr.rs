//! `mtdpc-htr`: seed 000 sec. VIII, the human-in-the-loop tele-rehabilitation experiment as
//! a 2-DOF simulation.
//!
//! Patient site: the planar 2-DOF robot (rapier plant from `planar2.urdf`), held by a relaxed
//! patient arm (`human2d`) who tracks a target switching every second; the master applies
//! the (modulated) therapist force through `J^T` and compensates its own Coriolis, gravity
//! and friction with the analytic model (eq. 9, the robot's inertia stays in the loop).
//! Therapist site: the Phantom-like device with joint 3 locked (rapier plant from
//! `phantom3.urdf`) tracks the delayed patient velocity (eq. 12) with a Cartesian PD and
//! cancels the therapist's measured force (eq. 10); a simulated therapist (hand impedance and
//! intent) assists, then resists. The F/T sensor reading at the stylus is sent back (eq. 11).
//! Network: the two-channel link with 80 + 10 sin(pi t / 4) ms each way. The M-TDPC of the
//! foundation issue (N = 2, `xi_p = 5.56`, `xi_r = 0.56`, `Gamma_w = 0.7`, 30 N saturation)
//! runs at the patient side at the physics rate; in the last phase it is off (the 30 N
//! saturation stays).
//!
//! Choices the paper leaves open are in `scenarios/mtdpc-htr.toml`, with their reasons.

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;
use telerehab_core::passivity::{MtdpcConfig, PatientStabiliser, PortInput, StabiliserConfig};
use telerehab_core::robot::{Phantom3Locked, Planar2, RobotModel};
use telerehab_core::{Fault, Law};

use super::{Check, flag, num};
use crate::SimError;
use crate::human2d::{
    Grasp, Intent, PatientArm2d, PatientParams, Therapist2d, Tremor2d, Voluntary2d,
};
use crate::network::{Channel, ChannelConfig, DelayProfile};
use crate::report::Report;
use crate::robot::models::{phantom3_params, planar2_params};
use crate::robot::{Device, FtSensor, FtSensorConfig, MultibodyArm};
use crate::scenario::Scenario;
use crate::trace::Trace;

/// Network of the scenario.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrNetwork {
    /// Mean one-way delay (s).
    pub delay_mean: f64,
    /// Delay amplitude (s).
    pub delay_amplitude: f64,
    /// Delay angular frequency (rad/s).
    pub delay_omega: f64,
}

/// M-TDPC parameters.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrController {
    /// EOP of the relaxed hand (N s/m).
    pub xi_p: f64,
    /// Stability margin (N s/m).
    pub xi_r: f64,
    /// Forgetting factor.
    pub gamma_w: f64,
    /// Force saturation (N), also applied with the controller off.
    pub max_force: f64,
}

/// The patient.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrPatient {
    /// `"relaxed"` or `"rigid"`.
    pub grasp: String,
    /// Passive endpoint stiffness of the arm (N/m): scales the typical anisotropic one.
    pub stiffness_scale: f64,
    /// Targets relative to the robot's home position (m).
    pub targets: Vec<[f64; 2]>,
    /// Time between target switches (s).
    pub period: f64,
    /// Minimum-jerk movement time (s).
    pub movement_time: f64,
    /// Stiffness of the patient's motor command (N/m).
    pub command_stiffness: f64,
    /// Damping of the patient's motor command (N s/m).
    pub command_damping: f64,
    /// Tremor amplitude (N), 0 for none.
    pub tremor_amplitude: f64,
    /// Tremor frequency (Hz, 3-6).
    pub tremor_hz: f64,
}

/// The therapist and the slave's tracking controller.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrTherapist {
    /// Damping of the therapist's hand (N s/m).
    pub hand_damping: f64,
    /// Locked angle of the slave's joint 3 (rad).
    pub q3_locked: f64,
    /// Slave position gain (N/m).
    pub kp: f64,
    /// Slave velocity gain (N s/m).
    pub kv: f64,
    /// F/T sensor noise (N) and bandwidth (Hz).
    pub sensor_noise: f64,
    /// F/T sensor bandwidth (Hz).
    pub sensor_bandwidth_hz: f64,
}

/// A phase of the session.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrPhase {
    /// `assistive`, `resistive` or `controller_off` (report keys).
    pub name: String,
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// `"assist"` or `"resist"`.
    pub intent: String,
    /// Therapist gain (N s/m).
    pub gain: f64,
    /// M-TDPC on.
    pub controller: bool,
}

/// The `htr2d` scenario.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HtrScenario {
    /// Must be `"htr2d"`.
    pub experiment: String,
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Physics and controller step (s).
    pub dt: f64,
    /// Noise seed.
    pub seed: u64,
    /// Seconds after a phase starts that its statistics skip.
    pub settle: f64,
    /// Network.
    pub network: HtrNetwork,
    /// Controller.
    pub controller: HtrController,
    /// Patient.
    pub patient: HtrPatient,
    /// Therapist.
    pub therapist: HtrTherapist,
    /// Phases, in time order.
    pub phases: Vec<HtrPhase>,
}

impl HtrScenario {
    /// Checks the values; errors name the key.
    pub fn validate(&self) -> Result<(), SimError> {
        use crate::scenario::check;
        check("dt", self.dt, 1e-4, 0.01)?;
        check("settle", self.settle, 0.0, 100.0)?;
        check("network.delay_mean", self.network.delay_mean, 0.0, 2.0)?;
        check(
            "network.delay_amplitude",
            self.network.delay_amplitude,
            0.0,
            self.network.delay_mean,
        )?;
        check("network.delay_omega", self.network.delay_omega, 0.0, 1e3)?;
        check("controller.max_force", self.controller.max_force, 1.0, 1e3)?;
        if !["relaxed", "rigid"].contains(&self.patient.grasp.as_str()) {
            return Err(SimError::scenario(
                "patient.grasp",
                "one of \"relaxed\", \"rigid\"",
            ));
        }
        check(
            "patient.stiffness_scale",
            self.patient.stiffness_scale,
            0.0,
            10.0,
        )?;
        if self.patient.targets.is_empty() {
            return Err(SimError::scenario("patient.targets", "at least one target"));
        }
        for (i, t) in self.patient.targets.iter().enumerate() {
            check(&format!("patient.targets[{i}][0]"), t[0], -0.15, 0.15)?;
            check(&format!("patient.targets[{i}][1]"), t[1], -0.15, 0.15)?;
        }
        check("patient.period", self.patient.period, 0.05, 100.0)?;
        check(
            "patient.movement_time",
            self.patient.movement_time,
            0.01,
            self.patient.period,
        )?;
        check("therapist.kp", self.therapist.kp, 0.0, 1e5)?;
        check("therapist.kv", self.therapist.kv, 0.0, 1e4)?;
        check(
            "therapist.sensor_noise",
            self.therapist.sensor_noise,
            0.0,
            10.0,
        )?;
        check(
            "therapist.sensor_bandwidth_hz",
            self.therapist.sensor_bandwidth_hz,
            1.0,
            1e5,
        )?;
        if self.phases.is_empty() {
            return Err(SimError::scenario("phases", "at least one phase"));
        }
        let mut t = 0.0;
        for (i, p) in self.phases.iter().enumerate() {
            check(&format!("phases[{i}].start"), p.start, t, 1e4)?;
            check(&format!("phases[{i}].end"), p.end, p.start + 1e-3, 1e4)?;
            check(&format!("phases[{i}].gain"), p.gain, 0.0, 1e4)?;
            if !["assist", "resist"].contains(&p.intent.as_str()) {
                return Err(SimError::scenario(
                    format!("phases[{i}].intent"),
                    "one of \"assist\", \"resist\"",
                ));
            }
            t = p.end;
        }
        self.mtdpc_config()?;
        Ok(())
    }

    /// The patient-side M-TDPC of the `[controller]` table at the session's `dt`.
    fn mtdpc_config(&self) -> Result<MtdpcConfig, SimError> {
        MtdpcConfig::new(
            self.dt,
            self.controller.xi_p,
            self.controller.xi_r,
            self.controller.gamma_w,
        )
        .and_then(|c| c.with_max_force(self.controller.max_force))
        .map_err(SimError::config("controller"))
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.phases.last().map_or(0.0, |p| p.end)
    }
}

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
        s.validate()?;
        let dm = Device::Planar2;
        let desc_m = dm.description(&[]).map_err(|e| dev("master", e))?;
        let mut opts_m = dm.plant_options();
        opts_m.dt = s.dt;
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
        let grasp = if s.patient.grasp == "rigid" {
            Grasp::Rigid
        } else {
            Grasp::Relaxed
        };
        let mut params = PatientParams::typical(grasp, home_m);
        params.stiffness *= s.patient.stiffness_scale;
        let targets = s
            .patient
            .targets
            .iter()
            .map(|t| home_m + Vector2::new(t[0], t[1]))
            .collect();
        let voluntary = Voluntary2d::SwitchingTargets {
            targets,
            period: s.patient.period,
            movement_time: s.patient.movement_time,
            stiffness: s.patient.command_stiffness,
            damping: s.patient.command_damping,
        };
        let tremor = if s.patient.tremor_amplitude > 0.0 {
            Tremor2d::single(s.patient.tremor_amplitude, s.patient.tremor_hz, 0.0, 0.0)?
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
            bandwidth_hz: Some(s.therapist.sensor_bandwidth_hz),
            seed: s.seed,
        });
        let cfg = s.mtdpc_config()?;
        let delay = DelayProfile::Sinusoidal {
            mean: s.network.delay_mean,
            amplitude: s.network.delay_amplitude,
            omega: s.network.delay_omega,
        };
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
            to_slave: Channel::new(ChannelConfig::with_delay(delay.clone()), s.seed ^ 0x51),
            to_master: Channel::new(ChannelConfig::with_delay(delay), s.seed ^ 0xa7),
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
        let p = &self.s.phases[i];
        let intent = if p.intent == "assist" {
            Intent::Assist(p.gain)
        } else {
            Intent::Resist(p.gain)
        };
        self.therapist.set_intent(intent)?;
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
        // eq. (9): apply the reflected force and compensate the robot's own Coriolis,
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
        // eq. (12): the slave tracks the delayed patient velocity (and its integral).
        self.x_ref_s += v_hat * dt;
        let f_track =
            (self.x_ref_s - x_s) * self.s.therapist.kp + (v_hat - v_s) * self.s.therapist.kv;
        let f_hand = self.therapist.force(&x_s, &v_s);
        // eq. (10): cancel the therapist's measured force.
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
        // eq. (11): the therapist's force goes to the patient side.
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

/// Largest hand speed (m/s) that still counts as bounded.
const DIVERGENCE_SPEED: f64 = 1.0;

/// `mtdpc-htr`: runs the session and reports the paper's numbers.
pub fn run(s: &Scenario) -> Result<Report, SimError> {
    let Scenario::Htr2d(h) = s else {
        return Err(SimError::scenario(
            "experiment",
            "mtdpc-htr needs an htr2d scenario",
        ));
    };
    let samples = simulate(h)?;
    let mut report = Report::new(&h.name);
    let mut trace = Trace::with_columns(
        "session",
        &[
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
        ],
    );
    trace.reserve(samples.len() / 10 + 1);
    for s in samples.iter().step_by(10) {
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
    let mut bounded_on = true;
    let mut max_force: f64 = 0.0;
    for p in &h.phases {
        let window: Vec<&HtrSample> = samples
            .iter()
            .filter(|s| s.t >= p.start + h.settle && s.t < p.end)
            .collect();
        let n = window.len().max(1) as f64;
        let mean_v = window.iter().map(|s| s.v_p.norm()).sum::<f64>() / n;
        let peak_v = window.iter().map(|s| s.v_p.norm()).fold(0.0, f64::max);
        let sat = window.iter().filter(|s| s.saturated).count() as f64 / n;
        let all = samples.iter().filter(|s| s.t >= p.start && s.t < p.end);
        let finite = all.clone().all(|s| s.v_p.iter().all(|v| v.is_finite()));
        let bounded = finite && peak_v <= DIVERGENCE_SPEED;
        report.set(&format!("mean_abs_v.{}", p.name), mean_v);
        report.set(&format!("peak_v.{}", p.name), peak_v);
        report.set(&format!("saturated_share.{}", p.name), sat);
        report.set(
            &format!("mean_alpha.{}", p.name),
            window.iter().map(|s| s.alpha).sum::<f64>() / n,
        );
        if p.controller {
            bounded_on &= bounded;
        } else {
            let late: Vec<&&HtrSample> = window.iter().filter(|s| s.t >= p.end - 5.0).collect();
            let late_v = late.iter().map(|s| s.v_p.norm()).sum::<f64>() / late.len().max(1) as f64;
            report.set(
                "diverged_or_saturated.controller_off",
                !bounded || sat > 0.05 || late_v > 3.0 * mean_v.max(1e-9),
            );
        }
        max_force = max_force.max(all.map(|s| s.f_mod.norm()).fold(0.0, f64::max));
    }
    report.set("bounded.controller_on", bounded_on);
    report.set("max_force", max_force);
    report.set("parameters.xi_p", h.controller.xi_p);
    report.set("parameters.xi_r", h.controller.xi_r);
    report.set("parameters.gamma_w", h.controller.gamma_w);
    report.set("parameters.max_force", h.controller.max_force);
    report.set("paper.mean_abs_v.assistive", 0.2095);
    report.set("paper.mean_abs_v.resistive", 0.043);
    report.traces.push(trace);
    Ok(report)
}

/// The acceptance lines of REPRODUCTIONS.md `mtdpc-htr`.
pub fn accept(r: &Report) -> Vec<Check> {
    let a = num(r, "mean_abs_v.assistive");
    let res = num(r, "mean_abs_v.resistive");
    let off = flag(r, "diverged_or_saturated.controller_off");
    let on = flag(r, "bounded.controller_on");
    let fmax = num(r, "max_force");
    vec![
        Check::new(
            a > 3.0 * res,
            format!(
                "assistive mean |v| {a:.4} m/s > 3 x resistive {res:.4} m/s (paper 0.2095 vs 0.043)"
            ),
        ),
        Check::new(
            on,
            "bounded with the controller (assistive and resistive phases)",
        ),
        Check::new(
            off,
            "divergent or saturating oscillation without the controller",
        ),
        Check::new(
            fmax <= num(r, "parameters.max_force").max(30.0) + 1e-9,
            format!("reflected force within the 30 N saturation: max {fmax:.2} N"),
        ),
    ]
}
