//! The rapier plants against the analytic core models (issue 4, section 5), the URDF
//! loader's errors, and the force sensor.

use nalgebra::{SMatrix, SVector, Vector3};
use telerehab_core::robot::{Phantom3, Planar2, Planar2Params, RobotModel};
use telerehab_sim::rng::Rng;
use telerehab_sim::robot::models::{handle1_params, phantom3_params, planar2_params};
use telerehab_sim::robot::{
    Device, FtSensor, FtSensorConfig, Integrator, MultibodyArm, PlantOptions, UrdfError,
    handle1_model, parse_arm, phantom3_model, planar2_model,
};

fn random_q(rng: &mut Rng, n: usize, span: f64) -> Vec<f64> {
    (0..n).map(|_| (rng.uniform() * 2.0 - 1.0) * span).collect()
}

fn plant(device: Device, lock: &[(&str, f64)], opts: PlantOptions) -> MultibodyArm {
    let desc = device.description(lock).unwrap();
    MultibodyArm::new(&desc, opts).unwrap()
}

fn check_mass_matrix<M: RobotModel<N, P>, const N: usize, const P: usize>(
    arm: &mut MultibodyArm,
    model: &M,
    q: &[f64],
) -> f64 {
    arm.set_state(q, &vec![0.0; N]).unwrap();
    let m_rapier = arm.mass_matrix();
    let m = model.mass_matrix(&SVector::<f64, N>::from_column_slice(q));
    let mut err: f64 = 0.0;
    for i in 0..N {
        for j in 0..N {
            let e = (m_rapier[(i, j)] - m[(i, j)]).abs();
            assert!(e.is_finite(), "non-finite rapier mass matrix {m_rapier}");
            err = err.max(e);
        }
    }
    err
}

#[test]
fn rapier_mass_matrix_equals_the_analytic_one_at_random_configurations() {
    let mut rng = Rng::new(4);
    let no_armature = PlantOptions {
        armature: Vec::new(),
        ..PlantOptions::default()
    };
    let mut p2 = plant(Device::Planar2, &[], no_armature.clone());
    let mut p3 = plant(Device::Phantom3, &[], no_armature.clone());
    let mut h1 = plant(Device::Handle1, &[], no_armature.clone());
    let m2 = Planar2::new(Planar2Params {
        armature: [0.0; 2],
        ..*planar2_model().unwrap().params()
    })
    .unwrap();
    let mut pp = *phantom3_model().unwrap().params();
    pp.armature = [0.0; 3];
    pp.turret_inertia = phantom3_model().unwrap().params().turret_inertia;
    let m3 = Phantom3::new(pp).unwrap();
    let h = handle1_model().unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..25 {
        worst = worst.max(check_mass_matrix(&mut p2, &m2, &random_q(&mut rng, 2, 1.5)));
        worst = worst.max(check_mass_matrix(&mut p3, &m3, &random_q(&mut rng, 3, 1.5)));
        worst = worst.max(check_mass_matrix(&mut h1, &h, &random_q(&mut rng, 1, 1.5)));
    }
    eprintln!("largest |M_rapier - M| = {worst:e}");
    assert!(worst < 1e-9, "largest |M_rapier - M| = {worst:e}");

    // With the armature in both.
    let mut p2a = plant(Device::Planar2, &[], Device::Planar2.plant_options());
    let mut p3a = plant(Device::Phantom3, &[], Device::Phantom3.plant_options());
    let (m2a, m3a) = (planar2_model().unwrap(), phantom3_model().unwrap());
    for _ in 0..10 {
        let e2 = check_mass_matrix(&mut p2a, &m2a, &random_q(&mut rng, 2, 1.5));
        let e3 = check_mass_matrix(&mut p3a, &m3a, &random_q(&mut rng, 3, 1.5));
        assert!(e2 < 1e-9 && e3 < 1e-9, "with armature: {e2:e} {e3:e}");
    }

    // The Phantom with joint 3 locked: rapier's 2x2 matrix is the analytic locked one.
    let q3 = 0.3;
    let mut locked = plant(Device::Phantom3, &[("joint3", q3)], no_armature);
    let ml = m3.locked(q3).unwrap();
    for _ in 0..10 {
        let e = check_mass_matrix(&mut locked, &ml, &random_q(&mut rng, 2, 1.5));
        assert!(e < 1e-9, "locked: {e:e}");
    }
}

#[test]
fn analytic_models_built_from_the_urdf_match_the_documented_defaults() {
    let from_urdf = *planar2_model().unwrap().params();
    assert_eq!(from_urdf.length, Planar2Params::rehab_robot().length);
    let a = Planar2::new(from_urdf).unwrap().parameters();
    let b = Planar2::new(Planar2Params::rehab_robot())
        .unwrap()
        .parameters();
    assert!((a - b).amax() < 1e-12, "{a} vs {b}");
    let a = phantom3_model().unwrap().parameters();
    let b = Phantom3::new(telerehab_core::robot::Phantom3Params::premium_like())
        .unwrap()
        .parameters();
    assert!((a - b).amax() < 1e-12, "{a} vs {b}");
    // [lar] Table I: the handle's inertia 0.052 kg m^2, lever 0.267 m.
    let h = handle1_model().unwrap();
    assert!((h.params().inertia - 0.052).abs() < 1e-12);
    assert_eq!(h.params().lever, 0.267);
}

/// Smooth torque sequence: sums of sines, different per joint, zero at t = 0.
fn torque(t: f64, amp: &[f64]) -> Vec<f64> {
    amp.iter()
        .enumerate()
        .map(|(i, a)| {
            let k = i as f64;
            a * ((1.3 + 0.7 * k) * t).sin() * (1.0 - (-3.0 * t).exp())
                + 0.5 * a * ((2.9 + 0.4 * k) * t + k).sin() * (1.0 - (-3.0 * t).exp())
        })
        .collect()
}

/// Integrates the analytic model with RK4 under the same zero-order-held torques and
/// returns (RMS error / range, peak error / range) of the worst joint.
fn compare_trajectories<M: RobotModel<N, P>, const N: usize, const P: usize>(
    arm: &mut MultibodyArm,
    model: &M,
    amp: &[f64],
    seconds: f64,
) -> (f64, f64) {
    let dt = arm.dt();
    let steps = (seconds / dt).round() as usize;
    let mut q = SVector::<f64, N>::zeros();
    let mut qd = SVector::<f64, N>::zeros();
    let f = |q: &SVector<f64, N>, qd: &SVector<f64, N>, tau: &SVector<f64, N>| {
        model.forward_dynamics(q, qd, tau).unwrap()
    };
    let mut ra = vec![Vec::with_capacity(steps); N];
    let mut rr = vec![Vec::with_capacity(steps); N];
    for k in 0..steps {
        let t = k as f64 * dt;
        let tau_v = torque(t, amp);
        let tau = SVector::<f64, N>::from_column_slice(&tau_v);
        arm.step(&tau_v, Vector3::zeros()).unwrap();
        // RK4 on (q, qd) with tau held over the step.
        let k1v = f(&q, &qd, &tau);
        let k1q = qd;
        let k2v = f(&(q + k1q * (dt / 2.0)), &(qd + k1v * (dt / 2.0)), &tau);
        let k2q = qd + k1v * (dt / 2.0);
        let k3v = f(&(q + k2q * (dt / 2.0)), &(qd + k2v * (dt / 2.0)), &tau);
        let k3q = qd + k2v * (dt / 2.0);
        let k4v = f(&(q + k3q * dt), &(qd + k3v * dt), &tau);
        let k4q = qd + k3v * dt;
        q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
        qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        let qr = arm.q();
        for i in 0..N {
            ra[i].push(q[i]);
            rr[i].push(qr[i]);
        }
    }
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..N {
        let (lo, hi) = ra[i]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let range = hi - lo;
        assert!(range > 0.05, "joint {i} hardly moves: range {range}");
        let mut se = 0.0;
        let mut peak: f64 = 0.0;
        for (a, r) in ra[i].iter().zip(&rr[i]) {
            se += (a - r) * (a - r);
            peak = peak.max((a - r).abs());
        }
        let rms = (se / steps as f64).sqrt();
        worst.0 = worst.0.max(rms / range);
        worst.1 = worst.1.max(peak / range);
    }
    worst
}

#[test]
fn rapier_joint_trajectories_follow_the_rk4_analytic_model_for_5_s() {
    // Limits off so that the comparison is of the dynamics alone; friction on (same law).
    let opts = |d: Device| PlantOptions {
        limits: false,
        ..d.plant_options()
    };
    let mut p2 = plant(Device::Planar2, &[], opts(Device::Planar2));
    let (rms, peak) = compare_trajectories(&mut p2, &planar2_model().unwrap(), &[0.6, 0.25], 5.0);
    eprintln!(
        "planar2: rms {:.3} %, peak {:.3} % of range",
        rms * 100.0,
        peak * 100.0
    );
    assert!(rms < 0.01 && peak < 0.02, "planar2: rms {rms}, peak {peak}");

    let mut h1 = plant(Device::Handle1, &[], opts(Device::Handle1));
    let (rms, peak) = compare_trajectories(&mut h1, &handle1_model().unwrap(), &[0.2], 5.0);
    eprintln!(
        "handle1: rms {:.3} %, peak {:.3} % of range",
        rms * 100.0,
        peak * 100.0
    );
    assert!(rms < 0.01 && peak < 0.02, "handle1: rms {rms}, peak {peak}");

    // The Phantom without gravity (open-loop motion under gravity is a chaotic double
    // pendulum; gravity is checked statically below).
    let mut o = opts(Device::Phantom3);
    o.gravity = [0.0; 3];
    let mut p3 = plant(Device::Phantom3, &[], o);
    let mut mp = *phantom3_model().unwrap().params();
    mp.gravity = 0.0;
    let m3 = Phantom3::new(mp).unwrap();
    let (rms, peak) = compare_trajectories(&mut p3, &m3, &[0.02, 0.02, 0.01], 5.0);
    eprintln!(
        "phantom3: rms {:.3} %, peak {:.3} % of range",
        rms * 100.0,
        peak * 100.0
    );
    assert!(
        rms < 0.01 && peak < 0.02,
        "phantom3: rms {rms}, peak {peak}"
    );
}

#[test]
fn analytic_gravity_torque_holds_the_phantom_still_in_rapier() {
    let opts = PlantOptions {
        limits: false,
        ..Device::Phantom3.plant_options()
    };
    let mut arm = plant(Device::Phantom3, &[], opts);
    let model = phantom3_model().unwrap();
    let q0 = [0.2, 0.4, -0.3];
    arm.set_state(&q0, &[0.0; 3]).unwrap();
    let g = model.gravity(&SVector::<f64, 3>::from_column_slice(&q0));
    for _ in 0..1000 {
        arm.step(g.as_slice(), Vector3::zeros()).unwrap();
    }
    let drift = arm
        .q()
        .iter()
        .zip(q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-6, "drift {drift:e} rad after 1 s");
    // Without it the arm falls.
    let mut arm = plant(Device::Phantom3, &[], Device::Phantom3.plant_options());
    arm.set_state(&q0, &[0.0; 3]).unwrap();
    for _ in 0..200 {
        arm.step(&[0.0; 3], Vector3::zeros()).unwrap();
    }
    assert!(arm.q()[1] < q0[1] - 0.05);
}

fn energy_drift(arm: &mut MultibodyArm, q0: &[f64], qd0: &[f64], seconds: f64) -> f64 {
    arm.set_state(q0, qd0).unwrap();
    let e0 = arm.kinetic_energy() + arm.potential_energy();
    let n = arm.ndofs();
    let mut worst: f64 = 0.0;
    let mut scale = 0.0f64;
    for _ in 0..(seconds / arm.dt()).round() as usize {
        arm.step(&vec![0.0; n], Vector3::zeros()).unwrap();
        let e = arm.kinetic_energy() + arm.potential_energy();
        worst = worst.max((e - e0).abs());
        scale = scale.max(arm.kinetic_energy());
    }
    worst / scale.max(e0.abs())
}

#[test]
fn unforced_frictionless_arm_keeps_its_energy_within_half_a_percent_for_10_s() {
    let opts = PlantOptions {
        friction: false,
        limits: false,
        ..Device::Planar2.plant_options()
    };
    let mut p2 = plant(Device::Planar2, &[], opts);
    let drift = energy_drift(&mut p2, &[0.1, 0.3], &[1.5, -2.0], 10.0);
    eprintln!("planar2 energy drift {:.4} %", drift * 100.0);
    assert!(drift < 0.005, "planar2 drift {drift}");
    // Analytic kinetic energy agrees with rapier's body-level energy (at a set state: after a
    // step rapier's body velocities belong to the configuration before the position update).
    let m = planar2_model().unwrap();
    p2.set_state(&[0.4, -0.7], &[2.0, 1.0]).unwrap();
    let q = SVector::<f64, 2>::from_column_slice(p2.q());
    let qd = SVector::<f64, 2>::from_column_slice(p2.qd());
    let rel = (m.kinetic_energy(&q, &qd) - p2.kinetic_energy()).abs() / p2.kinetic_energy();
    assert!(rel < 1e-9, "kinetic energy mismatch {rel:e}");

    let opts = PlantOptions {
        friction: false,
        limits: false,
        gravity: [0.0; 3],
        ..Device::Phantom3.plant_options()
    };
    let mut p3 = plant(Device::Phantom3, &[], opts);
    let drift = energy_drift(&mut p3, &[0.0, 0.2, 0.1], &[1.0, -1.0, 2.0], 10.0);
    eprintln!("phantom3 energy drift {:.4} %", drift * 100.0);
    assert!(drift < 0.005, "phantom3 drift {drift}");
}

#[test]
fn force_sensor_reads_the_applied_force_in_steady_state() {
    // The handle pushed by a constant force, the motors holding it with -J^T f: the arm
    // stays put (so rapier and the analytic Jacobian agree on statics) and the sensor reads f.
    let mut arm = plant(Device::Planar2, &[], Device::Planar2.plant_options());
    let model = planar2_model().unwrap();
    let q0 = [0.3, 0.5];
    arm.set_state(&q0, &[0.0, 0.0]).unwrap();
    let f = Vector3::new(4.0, -7.0, 0.0);
    let j: SMatrix<f64, 2, 2> = model.jacobian(&SVector::<f64, 2>::from_column_slice(&q0));
    let tau = -(j.transpose() * f.xy());
    let mut ideal = FtSensor::new(FtSensorConfig::default());
    let mut real = FtSensor::new(FtSensorConfig::ati_gamma_like(3));
    let mut mean = Vector3::zeros();
    let mut last = Vector3::zeros();
    let n = 3000;
    for _ in 0..n {
        arm.step(tau.as_slice(), f).unwrap();
        last = ideal.read(&arm.applied_force(), arm.dt());
        mean += real.read(&arm.applied_force(), arm.dt()) / n as f64;
    }
    let drift = (arm.q()[0] - q0[0]).abs().max((arm.q()[1] - q0[1]).abs());
    assert!(drift < 1e-6, "arm moved {drift:e} rad under balanced load");
    assert!((last - f).amax() < 1e-12);
    assert!(
        (mean - f - Vector3::new(0.1, -0.1, 0.05)).amax() < 0.01,
        "{mean}"
    );
    // The end effector is where the analytic FK puts it.
    let x = model.fk(&SVector::<f64, 2>::from_column_slice(&q0));
    assert!((arm.x().xy() - x).amax() < 1e-9);
}

#[test]
fn plant_refuses_non_finite_input_safely() {
    let mut arm = plant(Device::Planar2, &[], Device::Planar2.plant_options());
    let flags = arm.step(&[f64::NAN, 0.0], Vector3::zeros()).unwrap();
    assert!(flags.non_finite_input);
    assert!(arm.q().iter().all(|v| v.is_finite()));
    let flags = arm.step(&[100.0, 0.0], Vector3::zeros()).unwrap();
    assert!(flags.saturated);
    assert!(arm.step(&[0.0], Vector3::zeros()).is_err());
}

const GOOD: &str = r#"<robot name="r">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
</robot>"#;

fn element(e: UrdfError) -> String {
    e.element().unwrap_or("").to_string()
}

#[test]
fn malformed_or_unsupported_urdf_gives_an_error_naming_the_element() {
    assert!(parse_arm(GOOD, &[]).is_ok());
    // Malformed XML.
    let e = parse_arm("<robot name=\"r\"><link name=\"a\">", &[]).unwrap_err();
    assert!(matches!(e, UrdfError::Parse(_)), "{e}");
    // Unsupported joint type.
    let bad = GOOD.replace("type=\"revolute\"", "type=\"prismatic\"");
    let e = parse_arm(&bad, &[]).unwrap_err();
    assert_eq!(element(e.clone()), "j1", "{e}");
    assert!(e.to_string().contains("unsupported joint type"));
    // A moving link without mass.
    let bad = GOOD.replace("<mass value=\"1\"/>", "<mass value=\"0\"/>");
    assert_eq!(element(parse_arm(&bad, &[]).unwrap_err()), "l1");
    // A joint referring to a missing link.
    let bad = GOOD.replace("<child link=\"l1\"/>", "<child link=\"nowhere\"/>");
    assert_eq!(element(parse_arm(&bad, &[]).unwrap_err()), "j1");
    // Non-finite numbers.
    let bad = GOOD.replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 nan\"/>");
    assert_eq!(element(parse_arm(&bad, &[]).unwrap_err()), "j1");
    // A branching tree.
    let bad = GOOD.replace(
        "</robot>",
        r#"<joint name="j2" type="revolute"><parent link="base"/><child link="l2"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <link name="l2"><inertial><mass value="1"/>
        <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link></robot>"#,
    );
    assert_eq!(element(parse_arm(&bad, &[]).unwrap_err()), "base");
    // Locking a joint that does not exist.
    assert_eq!(element(parse_arm(GOOD, &[("j9", 0.0)]).unwrap_err()), "j9");
    // A description that does not fit an analytic model is refused by name too.
    let desc = parse_arm(GOOD, &[]).unwrap();
    assert!(planar2_params(&desc, [0.0; 2], 0.01).is_err());
    assert!(phantom3_params(&desc, [0.0; 3], 0.01, 9.81).is_err());
    assert!(handle1_params(&desc, 0.0, 0.01).is_err());
}

#[test]
fn every_shipped_device_loads_and_steps() {
    for d in Device::ALL {
        let mut arm = d.plant().unwrap();
        for _ in 0..10 {
            arm.step(&vec![0.0; arm.ndofs()], Vector3::zeros()).unwrap();
        }
        assert!(arm.q().iter().all(|v| v.is_finite()), "{}", d.name());
    }
}

#[test]
fn collisions_are_off_unless_asked_and_an_obstacle_stops_the_handle() {
    // The handle pushed along +x by 5 N toward a wall whose face is 3 cm beyond the
    // handle's surface (sphere radius 3 cm).
    let run = |collisions: bool| {
        let opts = PlantOptions {
            collisions,
            ..Device::Planar2.plant_options()
        };
        let mut arm = plant(Device::Planar2, &[], opts);
        arm.set_state(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
        let x0 = arm.x();
        let wall_face = x0.x + 0.03 + 0.03;
        if collisions {
            arm.add_obstacle_box([0.05, 0.2, 0.2], [wall_face + 0.05, x0.y, 0.0])
                .unwrap();
        } else {
            assert!(
                arm.add_obstacle_box([0.05, 0.2, 0.2], [1.0, 0.0, 0.0])
                    .is_err()
            );
        }
        for _ in 0..1500 {
            arm.step(&[0.0, 0.0], Vector3::new(5.0, 0.0, 0.0)).unwrap();
        }
        (arm.x().x - x0.x, wall_face - x0.x)
    };
    let (free, _) = run(false);
    let (blocked, gap) = run(true);
    assert!(free > 0.08, "without collisions the handle moves {free} m");
    let sphere = 0.03;
    assert!(
        blocked < gap - sphere + 0.005,
        "with the wall at {gap} m the handle centre moved {blocked} m"
    );
    assert!(
        blocked > 0.5 * (gap - sphere),
        "it does reach the wall: {blocked} m"
    );
}

#[test]
fn colliders_add_no_mass_and_meshes_are_refused_by_link() {
    let opts = PlantOptions {
        collisions: true,
        ..Device::Planar2.plant_options()
    };
    let mut arm = plant(Device::Planar2, &[], opts);
    let e = check_mass_matrix(&mut arm, &planar2_model().unwrap(), &[0.3, -0.2]);
    assert!(e < 1e-9, "colliders changed the mass matrix by {e:e}");

    let with_mesh = GOOD.replace(
        "</inertial></link>",
        "</inertial><collision><geometry><mesh filename=\"l1.stl\"/></geometry></collision></link>",
    );
    let desc = parse_arm(&with_mesh, &[]).unwrap();
    assert!(MultibodyArm::new(&desc, PlantOptions::default()).is_ok());
    let err = MultibodyArm::new(
        &desc,
        PlantOptions {
            collisions: true,
            ..PlantOptions::default()
        },
    )
    .err()
    .expect("mesh refused");
    assert!(err.to_string().contains("`l1`"), "{err}");
}

/// The energy and analytic-agreement checks above, for every integrator (the same bounds).
#[test]
fn every_integrator_keeps_the_energy_and_follows_the_analytic_model() {
    for integrator in [Integrator::Rapier, Integrator::Euler, Integrator::Rk4] {
        let opts = PlantOptions {
            friction: false,
            limits: false,
            integrator,
            ..Device::Planar2.plant_options()
        };
        let mut p2 = plant(Device::Planar2, &[], opts);
        assert_eq!(p2.integrator(), integrator);
        let d2 = energy_drift(&mut p2, &[0.1, 0.3], &[1.5, -2.0], 10.0);
        let opts = PlantOptions {
            friction: false,
            limits: false,
            gravity: [0.0; 3],
            integrator,
            ..Device::Phantom3.plant_options()
        };
        let mut p3 = plant(Device::Phantom3, &[], opts);
        let d3 = energy_drift(&mut p3, &[0.0, 0.2, 0.1], &[1.0, -1.0, 2.0], 10.0);
        let opts = |d: Device| PlantOptions {
            limits: false,
            integrator,
            ..d.plant_options()
        };
        let mut p2 = plant(Device::Planar2, &[], opts(Device::Planar2));
        let a2 = compare_trajectories(&mut p2, &planar2_model().unwrap(), &[0.6, 0.25], 5.0);
        let mut h1 = plant(Device::Handle1, &[], opts(Device::Handle1));
        let a1 = compare_trajectories(&mut h1, &handle1_model().unwrap(), &[0.2], 5.0);
        let mut o = opts(Device::Phantom3);
        o.gravity = [0.0; 3];
        let mut p3 = plant(Device::Phantom3, &[], o);
        let mut mp = *phantom3_model().unwrap().params();
        mp.gravity = 0.0;
        let m3 = Phantom3::new(mp).unwrap();
        let a3 = compare_trajectories(&mut p3, &m3, &[0.02, 0.02, 0.01], 5.0);
        eprintln!(
            "{integrator:?}: energy drift planar2 {:.2e} %, phantom3 {:.2e} %; vs analytic (rms, peak % of range) planar2 {:.4}/{:.4}, handle1 {:.4}/{:.4}, phantom3 {:.4}/{:.4}",
            d2 * 100.0,
            d3 * 100.0,
            a2.0 * 100.0,
            a2.1 * 100.0,
            a1.0 * 100.0,
            a1.1 * 100.0,
            a3.0 * 100.0,
            a3.1 * 100.0
        );
        // The analytic agreement bounds of the default test hold for every integrator; the
        // energy bound (0.5 %) for rapier's pipeline and RK4, not for one Euler step per ms.
        for (what, (rms, peak)) in [("planar2", a2), ("handle1", a1), ("phantom3", a3)] {
            assert!(
                rms < 0.01 && peak < 0.02,
                "{integrator:?} {what}: rms {rms}, peak {peak}"
            );
        }
        if integrator != Integrator::Euler {
            assert!(d2 < 0.005 && d3 < 0.005, "{integrator:?}: drift {d2} {d3}");
        } else {
            assert!(
                d2 > 0.005,
                "Euler's drift {d2} is the reason it is not the default"
            );
        }
    }
}

#[test]
fn own_dynamics_mass_matrix_equals_rapiers_at_random_configurations() {
    let mut rng = Rng::new(17);
    for d in Device::ALL {
        let with = |integrator| PlantOptions {
            integrator,
            ..d.plant_options()
        };
        let mut r = plant(d, &[], with(Integrator::Rapier));
        let mut o = plant(d, &[], with(Integrator::Rk4));
        for _ in 0..20 {
            let q = random_q(&mut rng, r.ndofs(), 1.5);
            let qd = vec![0.0; r.ndofs()];
            r.set_state(&q, &qd).unwrap();
            o.set_state(&q, &qd).unwrap();
            let e = (r.mass_matrix() - o.mass_matrix()).amax();
            assert!(e < 1e-9, "{}: |M_rapier - M_own| = {e:e}", d.name());
            assert!((r.x() - o.x()).amax() < 1e-12, "{}: end effector", d.name());
            let pe = (r.potential_energy() - o.potential_energy()).abs();
            assert!(pe < 1e-12, "{}: potential energy {pe:e}", d.name());
        }
    }
}

#[test]
fn a_joint_pushed_into_its_limit_stops_there_with_every_integrator() {
    // Planar2's joint 1 ranges over [-1, 1] rad; 2 N m pushes it into the upper stop.
    for integrator in [Integrator::Rapier, Integrator::Euler, Integrator::Rk4] {
        let opts = PlantOptions {
            integrator,
            ..Device::Planar2.plant_options()
        };
        let mut arm = plant(Device::Planar2, &[], opts);
        arm.set_state(&[0.8, 0.0], &[0.0, 0.0]).unwrap();
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            arm.step(&[2.0, 0.0], Vector3::zeros()).unwrap();
            peak = peak.max(arm.q()[0]);
        }
        eprintln!(
            "{integrator:?}: peak q1 {peak:.5} rad, final q1 {:.5}, qd1 {:.2e}",
            arm.q()[0],
            arm.qd()[0]
        );
        assert!(peak < 1.0 + 0.01, "{integrator:?}: overshoot to {peak}");
        assert!(
            (arm.q()[0] - 1.0).abs() < 0.01,
            "{integrator:?}: {}",
            arm.q()[0]
        );
        assert!(
            arm.qd()[0].abs() < 1e-3,
            "{integrator:?}: qd1 {}",
            arm.qd()[0]
        );
        // The limited joint does not stick: pulled back, it leaves the stop.
        for _ in 0..200 {
            arm.step(&[-2.0, 0.0], Vector3::zeros()).unwrap();
        }
        assert!(arm.q()[0] < 0.95, "{integrator:?}: stuck at {}", arm.q()[0]);
    }
}
