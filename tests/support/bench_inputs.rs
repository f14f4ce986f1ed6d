//! The inputs and set-ups the benchmarks share (`benches/passivity.rs`, `benches/robot.rs`,
//! `benches/reflection.rs` and `benches/peers.rs`), so that the peer comparison measures
//! exactly what the per-crate benches measure.

use nalgebra::SVector;
use telerehab_core::passivity::{Mtdpc, MtdpcConfig, Tdpc, TdpcConfig, WindowedEnergyObserver};
use telerehab_core::reflection::{
    AugmentedConfig, AugmentedReflector, ProjectionConfig, ProjectionReflector, Therapy,
};
use telerehab_sim::robot::{Device, Integrator, MultibodyArm, PlantOptions};
use telerehab_sim::scenario::{HtrScenario, Scenario};

/// A fixed pseudo-random cycle of 1024 port inputs `(v, f)` (m/s, N), so every iteration of a
/// passivity-law bench exercises both branches (energy generated and dissipated).
pub fn port_inputs<const N: usize>() -> Vec<(SVector<f64, N>, SVector<f64, N>)> {
    (0..1024)
        .map(|k| {
            let x = k as f64 * 0.37;
            (
                SVector::from_fn(|i, _| (x + i as f64).sin()),
                SVector::from_fn(|i, _| 16.0 * (x + i as f64 - 0.4).sin()),
            )
        })
        .collect()
}

/// A short, deterministic cycle of reflection inputs `(f_th, f_v)` (N), so that the branch
/// predictor sees both the saturated and the unsaturated cases.
pub fn reflection_inputs<const N: usize>() -> [(SVector<f64, N>, SVector<f64, N>); 8] {
    core::array::from_fn(|k| {
        let f_th = SVector::<f64, N>::from_fn(|i, _| ((k * 7 + i * 3) % 11) as f64 - 5.0);
        let f_v = SVector::<f64, N>::from_fn(|i, _| ((k * 5 + i * 2) % 9) as f64 - 4.0 + 0.5);
        (f_th, f_v)
    })
}

/// The benched 1-DOF M-TDPC (dT = 10 ms, D_th = 8.05, D_p = 1.05, window 0.7 s).
pub fn mtdpc_n1() -> Mtdpc<1> {
    Mtdpc::new(MtdpcConfig::new(0.01, 8.05, 1.05, 0.7).unwrap())
}

/// The benched 2-DOF M-TDPC (dT = 10 ms, D_th = 5.56, D_p = 0.56, window 0.7 s).
pub fn mtdpc_n2() -> Mtdpc<2> {
    Mtdpc::new(MtdpcConfig::new(0.01, 5.56, 0.56, 0.7).unwrap())
}

/// The benched TDPC (dT = 10 ms).
pub fn tdpc_n1() -> Tdpc<1> {
    Tdpc::new(TdpcConfig::new(0.01).unwrap())
}

/// The benched windowed energy observer (dT = 10 ms, window 0.7 s).
pub fn observer() -> WindowedEnergyObserver {
    WindowedEnergyObserver::new(0.01, 0.7).unwrap()
}

/// The benched projection reflector (assistive, epsilon 1e-6 N).
pub fn projection<const N: usize>() -> ProjectionReflector<N> {
    ProjectionReflector::new(ProjectionConfig::new(Therapy::Assistive, 1e-6).unwrap())
}

/// The benched augmented reflector (assistive, epsilon 1e-6 N, beta 0.6).
pub fn augmented<const N: usize>() -> AugmentedReflector<N> {
    AugmentedReflector::new(AugmentedConfig::new(Therapy::Assistive, 1e-6, 0.6).unwrap())
}

/// A plant bench's inputs: the initial joint state and the constant joint torques, the same
/// on the MuJoCo side (`scripts/bench-peers-mujoco.py`, `ROBOTS`).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantInputs {
    /// Initial joint positions (rad).
    pub q0: Vec<f64>,
    /// Initial joint velocities (rad/s).
    pub qd0: Vec<f64>,
    /// Constant joint torques (N m).
    pub tau: Vec<f64>,
}

/// The plant inputs of robot `d`.
pub fn plant_inputs(d: Device) -> PlantInputs {
    let (q0, qd0, tau) = match d {
        Device::Planar2 => (vec![0.2, 0.3], vec![0.5, -0.5], vec![0.1, -0.05]),
        Device::Phantom3 => (
            vec![0.1, 0.3, 0.2],
            vec![0.5, -0.5, 0.3],
            vec![0.01, -0.02, 0.01],
        ),
        Device::Handle1 => (vec![0.2], vec![0.5], vec![0.1]),
    };
    PlantInputs { q0, qd0, tau }
}

/// The plant of robot `d` (default options) in the initial state of [`plant_inputs`].
pub fn moving_plant(d: Device) -> MultibodyArm {
    let mut arm = d.plant().unwrap();
    let i = plant_inputs(d);
    arm.set_state(&i.q0, &i.qd0).unwrap();
    arm
}

/// The plant of robot `d` stepped by `integrator`, in the initial state of [`plant_inputs`].
pub fn moving_plant_with(d: Device, integrator: Integrator) -> MultibodyArm {
    let desc = d.description(&[]).unwrap();
    let opts = PlantOptions {
        integrator,
        ..d.plant_options()
    };
    let mut arm = MultibodyArm::new(&desc, opts).unwrap();
    let i = plant_inputs(d);
    arm.set_state(&i.q0, &i.qd0).unwrap();
    arm
}

/// The shipped `mtdpc-htr` scenario (two rapier plants, humans, channels, M-TDPC).
pub fn htr_scenario() -> HtrScenario {
    let r = telerehab_sim::reproductions::find("mtdpc-htr").unwrap();
    let Scenario::Htr2d(s) = r.load().unwrap() else {
        panic!("mtdpc-htr is an htr2d scenario");
    };
    s
}
