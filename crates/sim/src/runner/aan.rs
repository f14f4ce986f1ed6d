//! The assist-as-needed session of \[aan\] sec. 6 on the rapier robot plants, stepped at the
//! scenario's `dt` (physics and both controllers).
//!
//! Patient site: the planar 2-DOF robot (rapier plant from `planar2.urdf`) held by a
//! massless spring patient (zero-rest-length springs toward the circle's centre, total
//! stiffness `K_e`, plus a tremor force in the tremor runs) and pushed by an unmodelled,
//! bounded disturbance `u_m`. Therapist site: the 3-DOF Phantom-like device (rapier plant
//! from `phantom3.urdf`, gravity on) with the disturbance `u_s`, held by a therapist who
//! guides the slave toward its origin after `therapist.start`:
//! `F_h = sigma(t) y`, `tau_h y_dot = -(K_p x_s + K_i int x_s + B xd_s) - y`, `sigma` ramping
//! 0 -> 1. Both controllers are the core's [`AanMaster`] and [`AanSlave`] on the analytic
//! models' structure with the initial estimates off by `model_error` (signs alternating
//! +, -, +, ...); they never read the plants' parameters. Forces reach them only through the
//! F/T sensors (ideal unless `sensor_noise > 0`). Step order: \[aan\] spec sec. 2.9.

use nalgebra::{SVector, Vector2, Vector3};
use telerehab_core::Law;
use telerehab_core::adaptive::{
    AanMaster, AanRobotConfig, AanRobotParams, AanSlave, MasterInput, SlaveInput,
    therapist_force_from_handle,
};
use telerehab_core::robot::{Phantom3, Planar2, RobotModel, cartesian_dynamics};
use telerehab_core::therapy::{
    CircleTarget, DeviationMap, ReferenceImpedanceConfig, TravelDirection,
};

use crate::SimError;
use crate::human2d::{StiffEnvironment, Tremor2d};
use crate::robot::models::{phantom3_model, planar2_model};
use crate::robot::{Device, FtSensor, FtSensorConfig, Integrator, MultibodyArm};
use crate::scenario::{AanDirection, AanMapping, AanRun, AanScenario, AanWrong};
use crate::trace::Trace;

/// Largest master tracking error (m) that still counts as bounded.
pub const DIVERGED_XM: f64 = 0.05;
/// Largest slave tracking error (m) that still counts as bounded.
pub const DIVERGED_XS: f64 = 0.1;

/// One controller sample.
#[derive(Debug, Clone, Copy, Default)]
pub struct AanSample {
    /// Time (s).
    pub t: f64,
    /// Target (m).
    pub x_tar: Vector2<f64>,
    /// Inward normal of the target frame.
    pub n: Vector2<f64>,
    /// Tangent along the travel.
    pub tan: Vector2<f64>,
    /// Master position from the plant (m).
    pub x_m: Vector2<f64>,
    /// Master desired position (m).
    pub x_des_m: Vector2<f64>,
    /// Slave task position `fk(q_s) - o_s`, x-y (m), from the plant.
    pub x_s: Vector2<f64>,
    /// Slave height (m).
    pub z_s: f64,
    /// Slave desired position (m).
    pub x_des_s: Vector2<f64>,
    /// Patient force on the master handle (N).
    pub f_pa: Vector2<f64>,
    /// Force on the therapist `f_th = -F_h` (N, slave x-y).
    pub f_th: Vector2<f64>,
    /// `f_th,Map` (N, master frame).
    pub f_th_map: Vector2<f64>,
    /// Master robust gain (N).
    pub gamma_m: f64,
    /// Slave robust gain (N).
    pub gamma_s: f64,
    /// Master estimates inside their box.
    pub in_box: bool,
    /// Lyapunov function V1 of the master (only in a `lyapunov` run, else 0).
    pub v1: f64,
}

/// The result of one run.
#[derive(Debug, Clone)]
pub struct AanRunResult {
    /// Run name.
    pub name: String,
    /// Samples, one per step until the end or divergence.
    pub samples: Vec<AanSample>,
    /// Stayed bounded to the end.
    pub bounded: bool,
    /// Time the run ended (s).
    pub t_end: f64,
    /// Every estimate of both robots stayed in its box at every step.
    pub params_in_box: bool,
    /// Both robust gains never decreased and never exceeded their caps.
    pub gamma_monotone_capped: bool,
}

fn dev(key: &str, e: impl std::fmt::Display) -> SimError {
    SimError::scenario(key, e.to_string())
}

/// `delta (1 + e s_i)`, `s = (+1, -1, +1, ...)`.
pub fn off_by<const P: usize>(d: SVector<f64, P>, e: f64) -> SVector<f64, P> {
    SVector::from_fn(|i, _| d[i] * (1.0 + if i % 2 == 0 { e } else { -e }))
}

/// Newton inverse kinematics of a square arm from `q0`.
fn ik<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    x: &SVector<f64, N>,
    q0: SVector<f64, N>,
) -> Result<SVector<f64, N>, SimError> {
    let mut q = q0;
    for _ in 0..60 {
        let j = m.jacobian(&q);
        let dx = x - m.fk(&q);
        let step = j
            .try_inverse()
            .ok_or_else(|| SimError::scenario("target", "start point is singular"))?
            * dx;
        q += step;
    }
    if (m.fk(&q) - x).norm() > 1e-9 {
        return Err(SimError::scenario("target", "start point out of reach"));
    }
    Ok(q)
}

/// The bounded disturbances `u_m` (N, master handle) and `u_s` (N, slave handle), unknown to
/// the controllers: per axis `offset + amplitude sin(2 pi f t + phase)`,
/// `u_m = (0.4 + 0.4 sin(2 pi 0.2 t + p0), -0.3 + 0.4 sin(2 pi 0.33 t + p1))`,
/// `u_s = (0.05 + 0.1 sin(2 pi 0.25 t + p2), -0.05 + 0.1 sin(2 pi 0.4 t + p3), 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AanDisturbance {
    /// Phases `p0..p3` (rad).
    pub phase: [f64; 4],
}

impl AanDisturbance {
    /// Offsets of `u_m` (N, x and y).
    pub const MASTER_OFFSET: [f64; 2] = [0.4, -0.3];
    /// Amplitudes of `u_m`'s sinusoids (N).
    pub const MASTER_AMPLITUDE: [f64; 2] = [0.4, 0.4];
    /// Frequencies of `u_m`'s sinusoids (Hz).
    pub const MASTER_FREQUENCY: [f64; 2] = [0.2, 0.33];
    /// Offsets of `u_s` (N, x and y; z is 0).
    pub const SLAVE_OFFSET: [f64; 2] = [0.05, -0.05];
    /// Amplitudes of `u_s`'s sinusoids (N).
    pub const SLAVE_AMPLITUDE: [f64; 2] = [0.1, 0.1];
    /// Frequencies of `u_s`'s sinusoids (Hz).
    pub const SLAVE_FREQUENCY: [f64; 2] = [0.25, 0.4];

    /// The specification's phases (0, 1, 0, 2 rad).
    pub const SPEC: Self = Self {
        phase: [0.0, 1.0, 0.0, 2.0],
    };

    /// The specification's phases without a seed; with one, every phase uniform in
    /// [0, 2 pi) from the seeded generator.
    pub fn from_seed(seed: Option<u64>) -> Self {
        match seed {
            None => Self::SPEC,
            Some(seed) => {
                let mut rng = crate::rng::Rng::new(seed);
                Self {
                    phase: std::array::from_fn(|_| 2.0 * std::f64::consts::PI * rng.uniform()),
                }
            }
        }
    }

    fn axis(offset: f64, amplitude: f64, frequency: f64, phase: f64, t: f64) -> f64 {
        offset + amplitude * (2.0 * std::f64::consts::PI * frequency * t + phase).sin()
    }

    /// `u_m` (N) at `t` (s).
    pub fn master(&self, t: f64) -> Vector2<f64> {
        let (o, a, f, p) = (
            Self::MASTER_OFFSET,
            Self::MASTER_AMPLITUDE,
            Self::MASTER_FREQUENCY,
            &self.phase,
        );
        Vector2::new(
            Self::axis(o[0], a[0], f[0], p[0], t),
            Self::axis(o[1], a[1], f[1], p[1], t),
        )
    }

    /// `u_s` (N) at `t` (s).
    pub fn slave(&self, t: f64) -> Vector3<f64> {
        let (o, a, f, p) = (
            Self::SLAVE_OFFSET,
            Self::SLAVE_AMPLITUDE,
            Self::SLAVE_FREQUENCY,
            &self.phase,
        );
        Vector3::new(
            Self::axis(o[0], a[0], f[0], p[2], t),
            Self::axis(o[1], a[1], f[1], p[3], t),
            0.0,
        )
    }
}

fn gains<const P: usize>(
    s: &AanScenario,
    r: &AanRun,
    master: bool,
    delta0: SVector<f64, P>,
) -> AanRobotParams<P> {
    let c = &s.control;
    let mut p = if master {
        let mut p = AanRobotParams::paper_master(delta0);
        p.b3 = c.b3_master;
        p.psi = SVector::repeat(c.psi_master);
        p.rho = c.rho_master;
        p.gamma0 = c.gamma0_master;
        p.gamma_max = c.gamma_max_master;
        p
    } else {
        let mut p = AanRobotParams::paper_slave(delta0);
        p.b3 = c.b3_slave;
        p.psi = SVector::repeat(c.psi_slave);
        p.rho = c.rho_slave;
        p.gamma0 = c.gamma0_slave;
        p.gamma_max = c.gamma_max_slave;
        p
    };
    p.dt = s.dt;
    p.b1 = c.b1;
    p.b2 = c.b2;
    p.beta_tanh = c.beta_tanh;
    p.box_lo = c.box_lo;
    p.box_hi = c.box_hi;
    p.safeguards = r.safeguards && !r.lyapunov;
    if !r.adaptation {
        p.psi = SVector::zeros();
        p.rho = 0.0;
    }
    if r.lyapunov {
        p.rho = 0.0;
    }
    p
}

fn map_of(m: AanMapping) -> DeviationMap {
    match m {
        AanMapping::Cartesian => DeviationMap::Cartesian,
        AanMapping::NormalTangential => DeviationMap::NormalTangential,
    }
}

/// Runs `run` of the scenario `s`.
pub fn simulate_run(s: &AanScenario, run: &AanRun) -> Result<AanRunResult, SimError> {
    simulate_run_with(s, run, Integrator::default())
}

/// Runs `run` of the scenario `s` with both plants stepped by `integrator` (the benches
/// compare the plant's integrators on the same run).
pub fn simulate_run_with(
    s: &AanScenario,
    run: &AanRun,
    integrator: Integrator,
) -> Result<AanRunResult, SimError> {
    s.validate()?;
    let dt = s.dt;
    let key = |k: &str| format!("runs.{}.{k}", run.name);
    // plants (true parameters) and the analytic structure the controllers use
    let dm = Device::Planar2;
    let mut opts_m = dm.plant_options();
    opts_m.dt = dt;
    opts_m.integrator = integrator;
    let mut master_plant =
        MultibodyArm::new(&dm.description(&[]).map_err(|e| dev("master", e))?, opts_m)
            .map_err(|e| dev("master", e))?;
    let ds = Device::Phantom3;
    let mut opts_s = ds.plant_options();
    opts_s.dt = dt;
    opts_s.integrator = integrator;
    let mut slave_plant =
        MultibodyArm::new(&ds.description(&[]).map_err(|e| dev("slave", e))?, opts_s)
            .map_err(|e| dev("slave", e))?;
    let mm: Planar2 = planar2_model().map_err(|e| dev("master", e))?;
    let sm: Phantom3 = phantom3_model().map_err(|e| dev("slave", e))?;
    let err = run.model_error.unwrap_or(s.control.model_error);
    // the controllers get only these initial estimates
    let pm = gains(s, run, true, off_by(mm.parameters(), err));
    let ps = gains(s, run, false, off_by(sm.parameters(), err));
    let imp = ReferenceImpedanceConfig::new(dt, run.m, run.c, run.k, s.alpha_f)
        .map_err(SimError::config(key("impedance")))?;
    let map = map_of(run.mapping);
    let mut master = AanMaster::new(
        mm,
        AanRobotConfig::new(pm).map_err(SimError::config("control.master"))?,
        imp,
        map,
    );
    let origin = sm.fk(&Vector3::zeros());
    let mut slave = AanSlave::new(
        sm,
        AanRobotConfig::new(ps).map_err(SimError::config("control.slave"))?,
        origin,
        s.alpha_x,
        map,
    )
    .map_err(SimError::config("alpha_x"))?;
    let wrong = run.wrong;
    if wrong == Some(AanWrong::AdaptationSign)
        && !(master.inject_flipped_adaptation() && slave.inject_flipped_adaptation())
    {
        return Err(SimError::scenario(
            key("wrong"),
            "the flipped adaptation needs telerehab-core's `wrong-implementations` feature",
        ));
    }
    let t = &s.target;
    let dir = match t.direction {
        AanDirection::CounterClockwise => TravelDirection::CounterClockwise,
        AanDirection::Clockwise => TravelDirection::Clockwise,
    };
    let centre = Vector2::new(t.centre[0], t.centre[1]);
    let target = CircleTarget::new(centre, t.radius, t.speed, t.start_angle, dir, t.ramp)
        .map_err(SimError::config("target"))?;
    // humans
    let p = &s.patient;
    let env = StiffEnvironment::ring(
        centre,
        p.springs,
        p.stiffness / p.springs as f64,
        p.anchor_radius,
        0.0,
        p.damping,
    )?;
    let tremor = if run.tremor && p.tremor_amplitude > 0.0 {
        Tremor2d::single(
            p.tremor_amplitude,
            p.tremor_frequency,
            p.tremor_angle_deg.to_radians(),
            0.0,
        )?
    } else {
        Tremor2d::none()
    };
    let sensor_cfg = |seed: u64| FtSensorConfig {
        noise_std: s.sensor_noise,
        seed,
        ..FtSensorConfig::default()
    };
    let mut sensor_m = FtSensor::new(sensor_cfg(s.seed ^ 0x3a));
    let mut sensor_s = FtSensor::new(sensor_cfg(s.seed ^ 0xc5));
    // start: master on the target at rest, slave at home at rest
    let q0 = ik(&mm, &target.frame(0.0).x, Vector2::new(0.3, 0.2))?;
    master_plant
        .set_state(q0.as_slice(), &[0.0, 0.0])
        .map_err(|e| dev("master", e))?;
    let disturbance = run.disturbance && !run.lyapunov;
    let dist = AanDisturbance::from_seed(s.disturbance_seed);
    let h = &s.therapist;
    let (mut y, mut int_xs) = (Vector2::<f64>::zeros(), Vector2::<f64>::zeros());
    let duration = run.duration.unwrap_or(s.duration);
    let steps = (duration / dt).round() as usize;
    let mut samples = Vec::with_capacity(steps);
    let (mut bounded, mut t_end) = (true, duration);
    let (mut in_box, mut monotone) = (true, true);
    let (mut last_gm, mut last_gs) = (pm.gamma0, ps.gamma0);
    let truth = mm.parameters();
    for k in 0..steps {
        let time = k as f64 * dt;
        let frame = target.frame(time);
        let q_m = Vector2::from_column_slice(master_plant.q());
        let qd_m = Vector2::from_column_slice(master_plant.qd());
        let q_s = Vector3::from_column_slice(slave_plant.q());
        let qd_s = Vector3::from_column_slice(slave_plant.qd());
        let x_m = mm.fk(&q_m);
        let xd_m = mm.jacobian(&q_m) * qd_m;
        let x_s3 = sm.fk(&q_s) - origin;
        let xd_s3 = sm.jacobian(&q_s) * qd_s;
        let x_s = Vector2::new(x_s3.x, x_s3.y);
        // the humans from the plants' states at t_k
        let f_pa = env.force(&x_m, &xd_m) + tremor.force(time);
        let f_h = if run.therapist && time >= h.start {
            let sigma = if h.ramp > 0.0 {
                ((time - h.start) / h.ramp).min(1.0)
            } else {
                1.0
            };
            let f = y * sigma;
            let xd_s = Vector2::new(xd_s3.x, xd_s3.y);
            let drive = -(x_s * h.kp + int_xs * h.ki + xd_s * h.b);
            y += (drive - y) * (dt / h.lag);
            int_xs += x_s * dt;
            f
        } else {
            Vector2::zeros()
        };
        let f_h3 = Vector3::new(f_h.x, f_h.y, 0.0);
        let f_pa_meas = sensor_m.read(&Vector3::new(f_pa.x, f_pa.y, 0.0), dt);
        let f_h_meas = sensor_s.read(&f_h3, dt);
        let f_pa_meas = Vector2::new(f_pa_meas.x, f_pa_meas.y);
        let mut f_th_sent = therapist_force_from_handle(&f_h_meas);
        match wrong {
            Some(AanWrong::TherapistSign) => f_th_sent = -f_th_sent,
            Some(AanWrong::UnmappedForce) => {
                // the master's map turns T^T f_th back into f_th
                f_th_sent = map.vector_to_slave(&f_th_sent, &frame);
            }
            _ => {}
        }
        let mut mo = master.step(&MasterInput {
            q: q_m,
            qd: qd_m,
            f_pa: f_pa_meas,
            from_slave: telerehab_core::adaptive::SlaveToMaster { f_th: f_th_sent },
            target: frame,
        });
        match wrong {
            Some(AanWrong::NoPatientFeedForward) => {
                mo.tau += mm.jacobian(&q_m).transpose() * f_pa_meas;
            }
            Some(AanWrong::NoFrameRotation) => {
                mo.to_slave.target.om = 0.0;
                mo.to_slave.target.om_dot = 0.0;
            }
            Some(AanWrong::NoMasterAcceleration) => mo.to_slave.e_dd = Vector2::zeros(),
            _ => {}
        }
        let so = slave.step(&SlaveInput {
            q: q_s,
            qd: qd_s,
            f_h: f_h_meas,
            from_master: mo.to_slave,
        });
        let mt = master.telemetry();
        let st = slave.telemetry();
        let gm = master.side().gamma();
        let gs = slave.side().gamma();
        in_box &= master.side().estimate().in_box() && slave.side().estimate().in_box();
        monotone &= gm >= last_gm && gs >= last_gs;
        if pm.safeguards {
            monotone &= gm <= pm.gamma_max && gs <= ps.gamma_max;
        }
        (last_gm, last_gs) = (gm, gs);
        let v1 = if run.lyapunov {
            let eps = mt.robot.eps;
            let m_x = cartesian_dynamics::<Planar2, 2, 10>(&mm, &q_m, &qd_m)
                .map(|c| c.m_x)
                .unwrap_or_else(|_| nalgebra::Matrix2::from_element(f64::NAN));
            let mut dtl = master.side().estimate().delta_hat() - truth;
            // planar2 is horizontal: its gravity columns (d5, d6) are identically zero, their
            // errors constants that never enter V1_dot.
            dtl[4] = 0.0;
            dtl[5] = 0.0;
            0.5 * eps.dot(&(m_x * eps)) + 0.5 / pm.psi[0].max(1e-300) * dtl.dot(&dtl)
        } else {
            0.0
        };
        let sample = AanSample {
            t: time,
            x_tar: frame.x,
            n: frame.n,
            tan: frame.t,
            x_m,
            x_des_m: mt.robot.x_des,
            x_s,
            z_s: x_s3.z,
            x_des_s: st.desired.x,
            f_pa,
            f_th: -f_h,
            f_th_map: mt.f_th_map,
            gamma_m: gm,
            gamma_s: gs,
            in_box,
            v1,
        };
        let xtm = (x_m - sample.x_des_m).norm();
        let xts = (x_s3 - Vector3::new(sample.x_des_s.x, sample.x_des_s.y, 0.0)).norm();
        let finite = [xtm, xts, mo.tau.norm(), so.tau.norm()]
            .iter()
            .all(|v| v.is_finite());
        samples.push(sample);
        if !finite || xtm > DIVERGED_XM || xts > DIVERGED_XS {
            bounded = false;
            t_end = time;
            break;
        }
        // the plants, with the humans' forces and the disturbances
        let u_m = if disturbance {
            dist.master(time)
        } else {
            Vector2::zeros()
        };
        let u_s = if disturbance {
            dist.slave(time)
        } else {
            Vector3::zeros()
        };
        master_plant
            .step(
                mo.tau.as_slice(),
                Vector3::new(f_pa.x + u_m.x, f_pa.y + u_m.y, 0.0),
            )
            .map_err(|e| dev("master", e))?;
        slave_plant
            .step(so.tau.as_slice(), f_h3 + u_s)
            .map_err(|e| dev("slave", e))?;
    }
    Ok(AanRunResult {
        name: run.name.clone(),
        samples,
        bounded,
        t_end,
        params_in_box: in_box,
        gamma_monotone_capped: monotone,
    })
}

/// Every run of the scenario, in order.
pub fn simulate(s: &AanScenario) -> Result<Vec<AanRunResult>, SimError> {
    s.runs.iter().map(|r| simulate_run(s, r)).collect()
}

/// The run's trace at 100 Hz (`t, x_tar, x_m, x_des_m, x_s, x_des_s, f_pa, f_th, gamma`).
pub fn trace(r: &AanRunResult, dt: f64) -> Trace {
    let mut tr = Trace::with_columns(
        &r.name,
        &[
            ("t", "s"),
            ("x_tar_x", "m"),
            ("x_tar_y", "m"),
            ("x_m_x", "m"),
            ("x_m_y", "m"),
            ("x_des_m_x", "m"),
            ("x_des_m_y", "m"),
            ("x_s_x", "m"),
            ("x_s_y", "m"),
            ("x_des_s_x", "m"),
            ("x_des_s_y", "m"),
            ("f_pa_x", "N"),
            ("f_pa_y", "N"),
            ("f_th_x", "N"),
            ("f_th_y", "N"),
            ("gamma_m", "N"),
            ("gamma_s", "N"),
        ],
    );
    let every = ((0.01 / dt).round() as usize).max(1);
    for s in r.samples.iter().step_by(every) {
        tr.push(&[
            s.t,
            s.x_tar.x,
            s.x_tar.y,
            s.x_m.x,
            s.x_m.y,
            s.x_des_m.x,
            s.x_des_m.y,
            s.x_s.x,
            s.x_s.y,
            s.x_des_s.x,
            s.x_des_s.y,
            s.f_pa.x,
            s.f_pa.y,
            s.f_th.x,
            s.f_th.y,
            s.gamma_m,
            s.gamma_s,
        ]);
    }
    tr
}
