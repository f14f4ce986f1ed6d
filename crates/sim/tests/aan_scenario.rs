//! The `aan` scenario schema and runner: errors by key, determinism, the safeguard caps
//! against the discrete limits of the shipped robots, and the tremor band that separates
//! the paper's filtering from a Table 1 model.

use nalgebra::{Vector2, Vector3};
use telerehab_core::robot::{RobotModel, cartesian_dynamics};
use telerehab_sim::reproductions::{self, find};
use telerehab_sim::robot::{phantom3_model, planar2_model};
use telerehab_sim::runner::aan::simulate_run;
use telerehab_sim::scenario::{self, AanScenario, Scenario};

fn shipped(name: &str) -> AanScenario {
    match find(name).unwrap().load().unwrap() {
        Scenario::Aan(s) => *s,
        _ => panic!("{name} is an aan scenario"),
    }
}

#[test]
fn errors_name_the_key() {
    let text = find("aan-levels").unwrap().scenario;
    let e = scenario::parse(&text.replace("radius = 0.1 ", "radius = -0.1 ")).unwrap_err();
    assert_eq!(e.key().as_deref(), Some("target.radius"));
    let e = scenario::parse(&text.replace("b3_master = 240.0", "b3_master = 240.0\nb4 = 1.0"))
        .unwrap_err();
    assert_eq!(e.key().as_deref(), Some("control.b4"), "{e}");
    let e = scenario::parse(&text.replace("mapping = \"cartesian\"", "mapping = \"polar\""))
        .unwrap_err();
    assert!(e.key().unwrap().starts_with("runs[0].mapping"), "{e}");
    // a gain the core refuses is named by the core's parameter
    let bad = text.replace("b3_master = 240.0", "b3_master = 2000.0");
    let Scenario::Aan(s) = scenario::parse(&bad).unwrap() else {
        panic!()
    };
    let e = simulate_run(&s, &s.runs[0]).unwrap_err();
    assert_eq!(e.key().as_deref(), Some("control.master.b3"));
}

#[test]
fn the_same_scenario_gives_bit_identical_metrics() {
    let mut s = shipped("aan-nt-mapping");
    s.duration = 3.0;
    s.windows.pre = [1.0, 2.0];
    s.windows.post = [2.0, 3.0];
    s.windows.early = [0.0, 1.0];
    s.windows.late = [2.0, 3.0];
    s.windows.tremor_pre = [0.0, 3.0];
    s.windows.tremor_post = [0.0, 3.0];
    let text_a = reproductions::run_scenario(&Scenario::Aan(Box::new(s.clone()))).unwrap();
    let text_b = reproductions::run_scenario(&Scenario::Aan(Box::new(s))).unwrap();
    assert_eq!(text_a.to_json().to_string(), text_b.to_json().to_string());
    assert_eq!(text_a.acceptance, None);
}

/// Smallest eigenvalue of the Cartesian inertia over a grid of the task space (kg).
fn lambda_min<R: RobotModel<N, P>, const N: usize, const P: usize>(
    m: &R,
    points: &[nalgebra::SVector<f64, N>],
    q0: nalgebra::SVector<f64, N>,
) -> f64 {
    let mut lo = f64::INFINITY;
    for x in points {
        let mut q = q0;
        for _ in 0..60 {
            q += m.jacobian(&q).try_inverse().unwrap() * (x - m.fk(&q));
        }
        let cd = cartesian_dynamics::<R, N, P>(m, &q, &nalgebra::SVector::zeros()).unwrap();
        let dm = nalgebra::DMatrix::from_iterator(N, N, cd.m_x.iter().copied());
        lo = lo.min(dm.symmetric_eigen().eigenvalues.min());
    }
    lo
}

#[test]
fn the_robust_gain_caps_lie_below_the_discrete_limits_of_the_shipped_robots() {
    // gamma_max beta_tanh dt < 2 lambda_min(M_x) ([aan] spec sec. 2.7, consequence 3), over
    // the master's circle with level 3's deviation and the slave's +-0.1 m square (level 3
    // shows alpha_x x 33 mm).
    let s = shipped("aan-levels");
    let (beta, dt) = (s.control.beta_tanh, s.dt);
    let m = planar2_model().unwrap();
    let c = Vector2::new(s.target.centre[0], s.target.centre[1]);
    let pts: Vec<Vector2<f64>> = (0..16)
        .flat_map(|i| {
            let a = i as f64 * std::f64::consts::PI / 8.0;
            [0.1, 0.067].map(|r| c + Vector2::new(a.cos(), a.sin()) * r)
        })
        .collect();
    let lm = lambda_min(&m, &pts, Vector2::new(0.3, 0.2));
    assert!(
        s.control.gamma_max_master * beta * dt < 2.0 * lm,
        "master: lambda_min {lm}"
    );
    let sm = phantom3_model().unwrap();
    let o = sm.fk(&Vector3::zeros());
    let pts: Vec<Vector3<f64>> = [-0.1, 0.0, 0.1]
        .iter()
        .flat_map(|&dx| [-0.1, 0.0, 0.1].map(|dy| o + Vector3::new(dx, dy, 0.0)))
        .collect();
    let ls = lambda_min(&sm, &pts, Vector3::zeros());
    assert!(
        s.control.gamma_max_slave * beta * dt < 2.0 * ls,
        "slave: lambda_min {ls}"
    );
    // the specification's 0.4 N would not be (phantom3 is lighter than its planar slave)
    assert!(0.4 * beta * dt > 2.0 * ls, "lambda_min {ls}");
    // and the caps exceed the disturbances' bounds (0.8 N, 0.15 N), as the proof needs
    assert!(s.control.gamma_max_master > 0.8 && s.control.gamma_max_slave > 0.15);
}

#[test]
fn table_1_level_1_as_a_tremor_filter_fails_the_filter_band() {
    // Named wrong configuration: omega_n = 15 rad/s (Table 1) instead of 2 (Table 3) passes
    // about 28 times more tremor (0.57 mm/N at 5 Hz): outside filter1's [0.015, 0.026].
    let mut s = shipped("aan-tremor");
    let mut run = s.runs[0].clone();
    run.duration = Some(51.0);
    (run.k, run.c, run.m) = (400.0, 37.33, 1.78);
    s.runs = vec![run];
    let r = reproductions::run_scenario(&Scenario::Aan(Box::new(s))).unwrap();
    let v = r.number("filter1.trem_dev_mm").unwrap();
    assert!(v > 0.4 && v < 0.8, "{v}");
    assert!(!(0.015..=0.026).contains(&v));
}
