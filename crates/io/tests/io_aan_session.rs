//! \[aan\] in real processes. The shipped session (`crates/io/sessions/aan-circle.toml`)
//! runs the master law on the simulated planar2 with its spring patient and the slave law on
//! the simulated phantom3 with its therapist, at 1 kHz with joint torques. The test checks:
//! - no message is lost;
//! - the patient deviates inward from the target as the reference model admits;
//! - the slave shows the scaled deviation;
//! - a stalled peer takes the master's torques to zero with the watchdog's joint damping
//!   (the safe state of a torque-controlled robot: zero assistance, a damped arm).

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{DeviceCommand, DeviceState, command_mode, controller_state};

const SESSION: &str = include_str!("../sessions/aan-circle.toml");

#[test]
fn the_aan_circle_session_runs_end_to_end_and_its_safe_state_is_damped_zero_torque() {
    let name = unique("aan");
    let out = out_dir(&name);
    let file = out.join("aan.toml");
    let text = widened_timeouts(SESSION);
    std::fs::write(&file, text).unwrap();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 8.0, &[]));
    // Stall the therapist daemon for 0.4 s after the ramp of the target (5 s).
    let th = session_pid(&out, "therapist");
    std::thread::sleep(Duration::from_millis(6200));
    stall(th, Duration::from_millis(400));
    let o = run.wait_output(Duration::from_secs(180));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    assert_eq!(
        v["processes"]["patient"]["law"]["kind"], "aan_master",
        "{v}"
    );
    assert_eq!(
        v["processes"]["therapist"]["law"]["kind"], "aan_slave",
        "{v}"
    );
    assert_eq!(
        v["processes"]["patient"]["law"]["estimates_in_box"], true,
        "{v}"
    );

    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let pa: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    let th_states: Vec<DeviceState> = log.decode(&names.device_state("therapist")).unwrap();
    assert!(pa.len() > 5000 && th_states.len() > 5000);
    // Before the stall the patient is held near the circle, pulled inward by the springs: a
    // few times f / k = 11 mm inside the circle of centre (0.2, 0.3) m and r = 0.1 m. During
    // the stall nothing assists and the springs pull the damped arm further in.
    let pa_before: Vec<&DeviceState> = pa.iter().filter(|s| s.device_time < 6.0).collect();
    assert!(pa_before.len() > 4000);
    let r: Vec<f64> = pa_before
        .iter()
        .map(|s| ((s.x[0] - 0.2).powi(2) + (s.x[1] - 0.3).powi(2)).sqrt())
        .collect();
    let bad: Vec<(usize, f64, f64)> = r
        .iter()
        .enumerate()
        .filter(|(_, r)| !(0.05..0.11).contains(*r))
        .map(|(i, r)| (i, pa_before[i].device_time, *r))
        .collect();
    assert!(
        bad.is_empty(),
        "radius out of band at {} samples of {}: first {:?}, last {:?}",
        bad.len(),
        r.len(),
        bad.first(),
        bad.last()
    );
    // the slave moves alpha_x times the deviation, up to ~33 mm from its home
    let xs_max = th_states
        .iter()
        .map(|s| (s.x[0] - th_states[0].x[0]).abs())
        .fold(0.0, f64::max);
    assert!(xs_max > 0.01 && xs_max < 0.06, "slave excursion {xs_max} m");

    // Commands: joint torques within the law's limit while running; while the peer was
    // silent, the torques fall to zero and the safe state adds the joint damping.
    let cmds: Vec<DeviceCommand> = log.decode(&names.device_command("patient")).unwrap();
    let norm = |c: &DeviceCommand| (c.value[0].powi(2) + c.value[1].powi(2)).sqrt();
    let running: Vec<&DeviceCommand> = cmds
        .iter()
        .filter(|c| c.controller_state == controller_state::RUNNING)
        .collect();
    assert!(running.iter().all(|c| c.mode == command_mode::JOINT_TORQUE));
    assert!(cmds.iter().all(|c| norm(c) <= 20.0 * (1.0 + 1e-9)));
    let first_safe = cmds
        .iter()
        .position(|c| c.controller_state == controller_state::SAFE)
        .expect("the stalled peer tripped the patient's watchdog");
    let safe: Vec<&DeviceCommand> = cmds[first_safe..]
        .iter()
        .take_while(|c| c.controller_state == controller_state::SAFE)
        .collect();
    // the held torque is ramped down (never up) to zero...
    assert!(
        safe.windows(2).all(|w| norm(w[1]) <= norm(w[0])),
        "the torque ramps down monotonically"
    );
    let zero = safe
        .iter()
        .position(|c| norm(c) == 0.0)
        .expect("reaches zero");
    // ...and then stays at zero torque with the joint damping on both joints
    assert!(
        safe.len() - zero > 50,
        "{} of {} safe commands",
        safe.len() - zero,
        safe.len()
    );
    assert!(
        safe[zero..]
            .iter()
            .all(|c| norm(c) == 0.0 && c.damping[0] > 0.0 && c.damping[1] > 0.0),
        "in the safe state: zero torque, joint damping"
    );
    // the torque before the trip was not zero: the ramp took it down
    let before = cmds[..first_safe]
        .iter()
        .rev()
        .find(|c| c.controller_state == controller_state::RUNNING)
        .map(norm)
        .unwrap();
    assert!(before > 0.0);
    let wd = &v["processes"]["patient"]["events"];
    assert!(
        wd.as_array()
            .unwrap()
            .iter()
            .any(|e| e["name"] == "safe_reached"),
        "{wd}"
    );
}
