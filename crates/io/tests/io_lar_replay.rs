//! \[lar\] standalone replay in real processes. The shipped session
//! (`crates/io/sessions/lar-replay.toml`) runs the `lar_replay` law on the simulated stiction
//! robot `lar_replay1` (~9 N m of breakaway friction, the patient's 15-35 N pushes) with the
//! target read from the shipped identification result (`lar-replay-impedance.json`, the output
//! of `telerehab ident impedance` on a `lar-dfr` session log), resolved relative to the
//! session file. The test checks:
//! - no message is lost; the law replays the displayed impedance of that file;
//! - the plate's travel follows the ideal response `M_d p'' + B_d p' + K_d p = f_p` of the
//!   target to the measured force, and without the observer it does not (stiction);
//! - a stalled device trips the patient's watchdog: the torque is ramped down to zero within
//!   the watchdog's `ramp` (at most `ramp / dt + 1` loop iterations: the loop never runs two
//!   iterations closer than `dt`, it skips late deadlines) and held at zero with the safe
//!   joint damping; the session then recovers (running again) and ends with exit 0.

mod io_common;

use std::path::Path;
use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{DeviceCommand, DeviceState, command_mode, controller_state};
use telerehab_sim::runner::lar::ideal_response;

const SESSION: &str = include_str!("../sessions/lar-replay.toml");
const IMPEDANCE: &str = include_str!("../sessions/lar-replay-impedance.json");

/// Writes the session (timeouts widened: what is tested is the law and its safe state, not
/// the watchdog's timing, io_watchdog.rs) and the identification file next to it.
fn session_in(out: &Path, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let text = edit(&widened_timeouts(SESSION));
    std::fs::write(out.join("lar-replay-impedance.json"), IMPEDANCE).unwrap();
    let file = out.join("replay.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// The plate travel `p[k]` (m, the state before sample k's torque) and the measured force
/// `f[k]` (N, sampled at the start of sample k) of the states with `device_time <= t_end`.
fn travel_and_force(states: &[DeviceState], t_end: f64) -> (Vec<f64>, Vec<f64>) {
    let mut p = vec![0.0];
    let mut f = Vec::new();
    for s in states.iter().take_while(|s| s.device_time <= t_end) {
        f.push(s.wrench[0]);
        p.push(s.x[0]);
    }
    p.truncate(f.len());
    (p, f)
}

/// RMS of `a - b` and RMS of `b`.
fn rms_err(a: &[f64], b: &[f64]) -> (f64, f64) {
    let n = a.len().min(b.len()) as f64;
    let e = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n;
    let r = b.iter().map(|y| y * y).sum::<f64>() / n;
    (e.sqrt(), r.sqrt())
}

fn run(
    file: &Path,
    name: &str,
    out: &Path,
    duration: f64,
    stall_at: Option<f64>,
) -> serde_json::Value {
    let stall_of = stall_at.map(|at| {
        (
            "device",
            Duration::from_secs_f64(at),
            Duration::from_millis(400),
        )
    });
    run_session_file(
        file,
        name,
        out,
        duration,
        stall_of,
        Duration::from_secs(180),
    )
}

#[test]
fn the_replay_session_follows_the_learnt_impedance_and_its_safe_state_is_damped_zero_torque() {
    let name = unique("replay");
    let out = out_dir(&name);
    let file = session_in(&out, |t| t.to_string());
    // The device stalls 0.4 s after about 10 s of the session.
    let v = run(&file, &name, &out, 16.0, Some(10.0));
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    let law = &v["processes"]["patient"]["law"];
    assert_eq!(law["kind"], "lar_replay", "{v}");
    assert_eq!(law["non_finite_steps"], 0, "{v}");
    // No command at the torque limit: neither the stall (a frozen state holds the torque) nor
    // a sample the daemon missed (bridged) kicks the observer (docs/safety.md).
    assert_eq!(law["saturated_steps"], 0, "{v}");
    let (m_d, b_d, k_d) = (
        law["mass"].as_f64().unwrap(),
        law["damping"].as_f64().unwrap(),
        law["stiffness"].as_f64().unwrap(),
    );
    // The displayed impedance of the file's arm, as the law's own conversion gives it.
    let id: serde_json::Value = serde_json::from_str(IMPEDANCE).unwrap();
    let arm = (
        id["m"].as_f64().unwrap(),
        id["b"].as_f64().unwrap(),
        id["k"].as_f64().unwrap(),
    );
    let zd = telerehab_io::daemon::law::lar_replay::target_of(arm, true).unwrap();
    assert_eq!((m_d, b_d, k_d), zd, "{v}");
    assert!(k_d > arm.2, "displayed, not the arm's: {zd:?} vs {arm:?}");

    let log = read_log(Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    assert!(states.len() > 10_000, "{}", states.len());

    // Response before the stall (the first 8 s of device time hold 3-4 pushes).
    let (p, f) = travel_and_force(&states, 8.0);
    let ideal = ideal_response((m_d, b_d, k_d), &f, 1e-3);
    let (err, size) = rms_err(&p, &ideal);
    let peak = ideal.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let peak_p = p.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    eprintln!(
        "replay: RMS error {:.3} mm, RMS ideal {:.3} mm, rel {:.3}; peak {:.2} mm (ideal {:.2} mm)",
        1e3 * err,
        1e3 * size,
        err / size,
        1e3 * peak_p,
        1e3 * peak
    );
    assert!(peak > 5e-3, "the pushes moved the target: {peak} m");
    // The band: the lar-replay reproduction's acceptance line for the observer (relative RMS
    // < 0.15 [its reference 0.051]). The daemon adds what the simulator has not: the law sees
    // the device state one loop later (shared memory, two 1 kHz loops), and the device's
    // own rate limit shapes the torque; the observer absorbs both as disturbance.
    assert!(err / size < 0.15, "rel RMS {}", err / size);
    assert!(
        (0.85..1.15).contains(&(peak_p / peak)),
        "peak travel {peak_p} m vs ideal {peak} m"
    );

    // The safe state: commands while the device was stalled.
    let cmds: Vec<DeviceCommand> = log.decode(&names.device_command("patient")).unwrap();
    assert!(
        cmds.iter()
            .filter(|c| c.controller_state == controller_state::RUNNING)
            .all(|c| c.mode == command_mode::JOINT_TORQUE && c.value[0].abs() <= 20.0)
    );
    let (first_safe, safe) = first_safe_window(&cmds, "the stalled device");
    let before = cmds[..first_safe]
        .iter()
        .rev()
        .find(|c| c.controller_state == controller_state::RUNNING)
        .map(|c| c.value[0].abs())
        .unwrap();
    assert!(
        safe.windows(2)
            .all(|w| w[1].value[0].abs() <= w[0].value[0].abs()),
        "the torque ramps down monotonically (from {before} N m)"
    );
    let zero = safe
        .iter()
        .position(|c| c.value[0] == 0.0)
        .expect("the torque reaches zero");
    // ramp 0.01 s at 1 kHz: at most 11 iterations with a torque left.
    assert!(zero <= 11, "{zero} iterations to zero torque");
    assert!(
        safe[zero..]
            .iter()
            .all(|c| c.value[0] == 0.0 && c.damping[0] == 2.0),
        "in the safe state: zero torque, the watchdog's joint damping 2 N m s/rad"
    );
    assert!(safe.len() - zero > 50, "{} held", safe.len() - zero);
    // Recovered: running again after the stall, the law reset and ramped back up.
    let after = &cmds[first_safe + safe.len()..];
    assert!(
        after
            .iter()
            .any(|c| c.controller_state == controller_state::RECOVERING)
            && after
                .iter()
                .any(|c| c.controller_state == controller_state::RUNNING),
        "the replay recovered"
    );
    assert_event(&v, "patient", "safe_reached");
}

/// The observer is what beats the stiction: the same session without it leaves the plate
/// stuck (or nearly) under pushes that move the ideal target by millimetres.
#[test]
fn without_the_observer_the_stiction_robot_does_not_replay_the_impedance() {
    let name = unique("replay_nodob");
    let out = out_dir(&name);
    let file = session_in(&out, |t| {
        let e = t.replacen("zeta = 0.0\n", "zeta = 0.0\nobserver = false\n", 1);
        assert_ne!(e, t);
        e
    });
    let v = run(&file, &name, &out, 9.0, None);
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    let law = &v["processes"]["patient"]["law"];
    let zd = (
        law["mass"].as_f64().unwrap(),
        law["damping"].as_f64().unwrap(),
        law["stiffness"].as_f64().unwrap(),
    );
    let log = read_log(Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    let (p, f) = travel_and_force(&states, 8.0);
    let ideal = ideal_response(zd, &f, 1e-3);
    let (err, size) = rms_err(&p, &ideal);
    eprintln!(
        "no observer: RMS error {:.3} mm, RMS ideal {:.3} mm, rel {:.3}",
        1e3 * err,
        1e3 * size,
        err / size
    );
    // The reproduction's none run: rel RMS 1.0 (stuck). Here at least 0.5: 3x the band of
    // the observer's run above.
    assert!(size > 1e-3 && err / size > 0.5, "rel RMS {}", err / size);
}
