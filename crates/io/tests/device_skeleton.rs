//! The device-side safety of the device skeleton (`crates/io/examples/device_skeleton.rs`):
//! force limit, rate-of-change limit, command watchdog and command checks, tested as the
//! pure functions the example runs.

#[path = "../examples/device_skeleton/safety.rs"]
mod safety;

use safety::{Limits, actuator_force, check_command, command_fresh, limit_force, limit_rate};
use telerehab_io::wire::{DeviceCommand, MAX_DOF, command_mode, controller_state, device_status};

const MS: u64 = 1_000_000;
const DT: f64 = 1e-3;

fn limits() -> Limits {
    Limits {
        max_force: 10.0,
        max_rate: 1000.0, // 1 N per 1 ms step
        max_damping: 20.0,
        stale_damping: 0.0,
        command_timeout_ns: 20 * MS,
    }
}

fn command(force: f64, damping: f64) -> DeviceCommand {
    let mut c = DeviceCommand {
        dof: 1,
        mode: command_mode::CARTESIAN_FORCE,
        controller_state: controller_state::RUNNING,
        ..Default::default()
    };
    c.value[0] = force;
    c.damping[0] = damping;
    c
}

#[test]
fn force_limit_saturates_and_zeroes_nan() {
    assert_eq!(limit_force(25.0, 10.0), 10.0);
    assert_eq!(limit_force(-25.0, 10.0), -10.0);
    assert_eq!(limit_force(3.5, 10.0), 3.5);
    assert_eq!(limit_force(f64::NAN, 10.0), 0.0);
}

#[test]
fn rate_limit_slows_rises_but_never_falls() {
    assert_eq!(limit_rate(0.0, 5.0, 1.0), 1.0);
    assert_eq!(limit_rate(1.0, 5.0, 1.0), 2.0);
    assert_eq!(limit_rate(0.0, -5.0, 1.0), -1.0);
    // A fall toward zero is immediate.
    assert_eq!(limit_rate(5.0, 0.0, 1.0), 0.0);
    assert_eq!(limit_rate(5.0, 2.0, 1.0), 2.0);
    // A change of sign releases to zero first, then rises at the limit.
    assert_eq!(limit_rate(5.0, -5.0, 1.0), -1.0);
    assert_eq!(limit_rate(0.5, 0.7, 1.0), 0.7);
}

#[test]
fn watchdog_declares_a_command_stale_after_the_timeout() {
    let t = 20 * MS;
    assert!(!command_fresh(None, 5 * MS, t));
    assert!(command_fresh(Some(100 * MS), 100 * MS, t));
    assert!(command_fresh(Some(100 * MS), 120 * MS, t));
    assert!(!command_fresh(Some(100 * MS), 120 * MS + 1, t));
}

#[test]
fn commands_the_device_cannot_apply_are_named() {
    assert_eq!(check_command(&command(1.0, 0.0), 1), None);
    assert_eq!(check_command(&command(1.0, 0.0), 2), Some("dof"));
    let mut c = command(1.0, 0.0);
    c.mode = command_mode::JOINT_TORQUE;
    assert_eq!(check_command(&c, 1), Some("mode"));
    let mut c = command(1.0, 0.0);
    c.controller_state = 7;
    assert_eq!(check_command(&c, 1), Some("controller_state"));
    assert_eq!(
        check_command(&command(f64::INFINITY, 0.0), 1),
        Some("value")
    );
    assert_eq!(check_command(&command(1.0, -2.0), 1), Some("damping"));
}

#[test]
fn a_fresh_command_is_applied_within_the_force_and_rate_limits() {
    let lim = limits();
    let cmd = command(25.0, 0.0); // above the 10 N limit
    let xdot = [0.0; MAX_DOF];
    let mut f = [0.0; MAX_DOF];
    let mut peak: f64 = 0.0;
    for k in 0..30 {
        let prev = f[0];
        let out = actuator_force(Some(&cmd), true, &xdot, &f, 1, DT, &lim);
        assert_eq!(out.status, device_status::OK);
        f = out.force;
        assert!(f[0] - prev <= 1.0 + 1e-12, "step {k}: rise {}", f[0] - prev);
        assert!(f[1..].iter().all(|x| *x == 0.0), "unused slots");
        peak = peak.max(f[0]);
    }
    assert_eq!(f[0], 10.0);
    assert_eq!(peak, 10.0);
    // Damping from the command acts on the measured velocity: -b * xdot, clamped at 20.
    let mut xdot = [0.0; MAX_DOF];
    xdot[0] = 0.1;
    let mut prev = [0.0; MAX_DOF];
    prev[0] = -5.0;
    let out = actuator_force(Some(&command(0.0, 100.0)), true, &xdot, &prev, 1, DT, &lim);
    assert!((out.force[0] + 2.0).abs() < 1e-12, "{}", out.force[0]);
}

#[test]
fn a_stale_missing_or_unusable_command_gives_zero_force_at_once() {
    let lim = limits();
    let xdot = [0.0; MAX_DOF];
    let mut held = [0.0; MAX_DOF];
    held[0] = 8.0;
    let cmd = command(8.0, 0.0);
    // The watchdog: last command 21 ms ago with a 20 ms timeout.
    let fresh = command_fresh(Some(0), 21 * MS, lim.command_timeout_ns);
    let out = actuator_force(Some(&cmd), fresh, &xdot, &held, 1, DT, &lim);
    assert_eq!(out.force, [0.0; MAX_DOF]);
    assert_eq!(out.status, device_status::OK | device_status::COMMAND_STALE);
    // No command yet.
    let out = actuator_force(None, false, &xdot, &held, 1, DT, &lim);
    assert_eq!(out.force, [0.0; MAX_DOF]);
    assert_ne!(out.status & device_status::COMMAND_STALE, 0);
    // A command for another dof is refused.
    let mut two = cmd;
    two.dof = 2;
    let out = actuator_force(Some(&two), true, &xdot, &held, 1, DT, &lim);
    assert_eq!(out.force, [0.0; MAX_DOF]);
    assert_eq!(
        out.status,
        device_status::OK | device_status::COMMAND_REJECTED
    );
    // IDLE: no feedforward, the command's damping only.
    let mut idle = command(8.0, 2.0);
    idle.mode = command_mode::IDLE;
    let mut v = [0.0; MAX_DOF];
    v[0] = -0.5;
    let out = actuator_force(Some(&idle), true, &v, &held, 1, DT, &lim);
    assert_eq!(out.force[0], 1.0);
    assert_eq!(out.status, device_status::OK);
    // A stale command with a stale damping brakes, within the rate limit; a NaN velocity
    // gives no force.
    let damped = Limits {
        stale_damping: 2.0,
        ..lim
    };
    let out = actuator_force(Some(&cmd), false, &v, &[0.0; MAX_DOF], 1, DT, &damped);
    assert_eq!(out.force[0], 1.0);
    v[0] = f64::NAN;
    let out = actuator_force(Some(&cmd), false, &v, &[0.0; MAX_DOF], 1, DT, &damped);
    assert_eq!(out.force[0], 0.0);
}

#[test]
fn limits_are_checked_by_flag() {
    assert_eq!(limits().validate(), Ok(()));
    let bad = Limits {
        max_force: 0.0,
        ..limits()
    };
    assert!(bad.validate().unwrap_err().starts_with("--max-force"));
    let bad = Limits {
        stale_damping: 30.0,
        ..limits()
    };
    assert!(bad.validate().unwrap_err().starts_with("--stale-damping"));
    let bad = Limits {
        command_timeout_ns: 0,
        ..limits()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .starts_with("--command-timeout-ms")
    );
}

/// The byte layout docs/devices.md gives for drivers written in other languages.
#[test]
fn documented_wire_layout_and_session_id() {
    use core::mem::{align_of, offset_of, size_of};
    use telerehab_io::wire::{DeviceState, Header, kind, session_id};
    assert_eq!(size_of::<Header>(), 48);
    assert_eq!(
        [
            offset_of!(Header, version),
            offset_of!(Header, kind),
            offset_of!(Header, session_id),
            offset_of!(Header, epoch),
            offset_of!(Header, seq),
            offset_of!(Header, stamp_ns),
            offset_of!(Header, reserved),
        ],
        [0, 4, 8, 16, 24, 32, 40]
    );
    assert_eq!(size_of::<DeviceState>(), 368);
    assert_eq!(align_of::<DeviceState>(), 8);
    assert_eq!(
        [
            offset_of!(DeviceState, dof),
            offset_of!(DeviceState, status),
            offset_of!(DeviceState, q),
            offset_of!(DeviceState, qdot),
            offset_of!(DeviceState, x),
            offset_of!(DeviceState, xdot),
            offset_of!(DeviceState, wrench),
            offset_of!(DeviceState, applied),
            offset_of!(DeviceState, device_time),
            offset_of!(DeviceState, command_seq),
            offset_of!(DeviceState, round_trip_ns),
        ],
        [48, 52, 56, 104, 152, 200, 248, 296, 344, 352, 360]
    );
    assert_eq!(size_of::<DeviceCommand>(), 176);
    assert_eq!(align_of::<DeviceCommand>(), 8);
    assert_eq!(
        [
            offset_of!(DeviceCommand, dof),
            offset_of!(DeviceCommand, mode),
            offset_of!(DeviceCommand, value),
            offset_of!(DeviceCommand, damping),
            offset_of!(DeviceCommand, state_seq),
            offset_of!(DeviceCommand, state_stamp_ns),
            offset_of!(DeviceCommand, controller_state),
            offset_of!(DeviceCommand, reserved),
        ],
        [48, 52, 56, 104, 152, 160, 168, 172]
    );
    assert_eq!((kind::DEVICE_STATE, kind::DEVICE_COMMAND), (1, 2));
    assert_eq!(session_id("lab1"), 0x0489_91ad_9083_32ff);
}
