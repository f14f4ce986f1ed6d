//! A counting global allocator proves that the robot models of `telerehab_core::robot`
//! (kinematics, dynamics, Cartesian transforms, regressors) allocate nothing.

mod common;

use common::bytes_allocated_by;
use nalgebra::{Vector1, Vector2, Vector3};
use telerehab_core::robot::{
    Handle1, Handle1Params, Phantom3, Phantom3Params, Planar2, Planar2Params, RobotModel,
    cartesian_dynamics, cartesian_regressor,
};

#[test]
fn the_counter_sees_an_allocation() {
    assert!(bytes_allocated_by(|| drop(std::hint::black_box(vec![0u8; 64]))) >= 64);
}

#[test]
fn robot_models_allocate_nothing() {
    let p2 = Planar2::new(Planar2Params::rehab_robot()).unwrap();
    let p3 = Phantom3::new(Phantom3Params::premium_like()).unwrap();
    let locked = p3.locked(0.2).unwrap();
    let h1 = Handle1::new(Handle1Params::screwdriver_handle()).unwrap();
    let n = bytes_allocated_by(|| {
        for k in 0..200 {
            let s = k as f64 * 0.01;
            let q2 = Vector2::new(s.sin(), 0.5 * s.cos());
            let q3 = Vector3::new(s.sin(), 0.3 * s.cos(), -0.2 + 0.1 * s);
            let q1 = Vector1::new(0.3 * s.sin());
            std::hint::black_box(p2.regressor(&q2, &q2, &q2, &q2));
            let _ = std::hint::black_box(cartesian_dynamics(&p2, &q2, &q2));
            let _ = std::hint::black_box(cartesian_regressor(&p2, &q2, &q2, &q2, &q2));
            let _ = std::hint::black_box(p2.forward_dynamics(&q2, &q2, &q2));
            std::hint::black_box(p3.regressor(&q3, &q3, &q3, &q3));
            let _ = std::hint::black_box(cartesian_dynamics(&p3, &q3, &q3));
            let _ = std::hint::black_box(cartesian_regressor(&locked, &q2, &q2, &q2, &q2));
            let _ = std::hint::black_box(cartesian_dynamics(&h1, &q1, &q1));
            // A singular or non-finite state is an error value, not an allocation.
            let singular = Vector2::new(0.0, std::f64::consts::FRAC_PI_2);
            let _ = std::hint::black_box(cartesian_dynamics(&p2, &singular, &q2).is_err());
            let _ =
                std::hint::black_box(cartesian_dynamics(&p2, &Vector2::new(f64::NAN, 0.0), &q2));
        }
    });
    assert_eq!(n, 0, "robot models allocated {n} bytes");
}
