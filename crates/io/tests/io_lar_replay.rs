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
//!   the watchdog's `ramp` (from the last device state + `device_timeout` + `ramp` on, every
//!   iteration commands exactly zero torque) and held at zero with the safe joint damping;
//!   the session then recovers (running again) and ends with exit 0;
//! - with the shipped timeouts, the device or the supervisor (the therapist site, the
//!   heartbeat) killed during a push, and 0.1 s of NaN angle, force and velocity from the
//!   device (`inject_non_finite`): from the last valid message + timeout + ramp on, every
//!   iteration commands exactly zero torque with the safe damping, the trip and the safe
//!   state are logged, no command is ever non-finite; after the NaN the replay recovers;
//!   a 3 ms NaN burst trips nothing: the torque is held, then the gap bridged
//!   (docs/safety.md, "Tested safe-state bounds of the replay session").

mod io_common;

use std::path::Path;
use std::time::Duration;

use io_common::*;
use telerehab_io::daemon::watchdog::WatchdogConfig;
use telerehab_io::logger::read::read_log;
use telerehab_io::session::SessionConfig;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, WatchdogEvent, command_mode, controller_state,
    event_kind, watchdog_flags,
};
use telerehab_sim::runner::lar::ideal_response;

const SESSION: &str = include_str!("../sessions/lar-replay.toml");

/// One session of this file at a time: each runs three real-time loops pinned to one CPU
/// (`session.pin_loops`), and two sessions at once on the shared 2-core machine make the
/// device miss samples that are the load's, not the replay's.
static ONE_SESSION: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_session() -> std::sync::MutexGuard<'static, ()> {
    ONE_SESSION.lock().unwrap_or_else(|e| e.into_inner())
}
const IMPEDANCE: &str = include_str!("../sessions/lar-replay-impedance.json");

/// Writes the session (timeouts widened: what is tested is the law and its safe state, not
/// the watchdog's timing, io_watchdog.rs) and the identification file next to it.
fn session_in(out: &Path, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    write_session(out, &edit(&widened_timeouts(SESSION)))
}

/// Writes session `text` and the identification file next to it.
fn write_session(out: &Path, text: &str) -> std::path::PathBuf {
    std::fs::write(out.join("lar-replay-impedance.json"), IMPEDANCE).unwrap();
    let file = out.join("replay.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// The patient's watchdog of session file `file`, as the session loader reads it.
fn patient_watchdog(file: &Path) -> WatchdogConfig {
    let text = std::fs::read_to_string(file).unwrap();
    SessionConfig::from_toml_in(&text, file.parent().unwrap())
        .unwrap()
        .patient
        .watchdog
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
    let _one = one_session();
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
    assert!(
        safe[zero..]
            .iter()
            .all(|c| c.value[0] == 0.0 && c.damping[0] == 2.0),
        "in the safe state: zero torque, the watchdog's joint damping 2 N m s/rad"
    );
    // The bound is in time, not in loop iterations: from the last device state + timeout +
    // ramp on, every iteration is safe with exactly zero torque. (A count of iterations is
    // not the bound: a loop that wakes late runs its next deadlines closer together.)
    assert!(safe.len() - zero > 50, "{} held", safe.len() - zero);
    let wd = patient_watchdog(&file);
    let tele: Vec<ControllerTelemetry> = log.decode(&names.telemetry("patient")).unwrap();
    let trip = tele
        .iter()
        .position(|t| {
            t.state == controller_state::SAFE && t.watchdog & watchdog_flags::DEVICE_SILENT != 0
        })
        .expect("the stall tripped the device timeout");
    let last_ns = tele[trip].last_device_ns;
    // Until the device is back (the flag clears; the state leaves SAFE after that).
    let end_ns = tele[trip..]
        .iter()
        .find(|t| t.watchdog & watchdog_flags::DEVICE_SILENT == 0)
        .map(|t| t.loop_ns)
        .expect("the device came back");
    let bound_ns = last_ns + telerehab_io::daemon::watchdog::ns(wd.device_timeout + wd.ramp);
    let held = assert_safe_between(
        &tele,
        &cmds,
        (bound_ns, end_ns),
        watchdog_flags::DEVICE_SILENT,
        &wd,
    );
    assert!(held > 50, "{held} telemetry samples in the safe state");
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
    let _one = one_session();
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

/// The patient site's telemetry, watchdog events and device commands in the log of `v`.
fn patient_log(
    v: &serde_json::Value,
    name: &str,
) -> (
    Vec<ControllerTelemetry>,
    Vec<WatchdogEvent>,
    Vec<DeviceCommand>,
) {
    let log = read_log(Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(name);
    (
        log.decode(&names.telemetry("patient")).unwrap(),
        log.decode(&names.events("patient")).unwrap(),
        log.decode(&names.device_command("patient")).unwrap(),
    )
}

/// No non-finite value in any command sent to the device or in the commanded torque.
fn assert_all_finite(tele: &[ControllerTelemetry], cmds: &[DeviceCommand]) {
    assert!(cmds.len() > 1000, "{} commands", cmds.len());
    assert!(
        cmds.iter()
            .all(|c| c.value.iter().chain(&c.damping).all(|x| x.is_finite())),
        "a non-finite command was sent"
    );
    assert!(
        tele.iter()
            .all(|t| t.force_out.iter().all(|x| x.is_finite())),
        "a non-finite torque was commanded"
    );
}

/// Asserts the watchdog's safe state at every telemetry sample and every command sent by the
/// iterations in `[from_ns, until_ns)` (CLOCK_MONOTONIC): SAFE, exactly zero torque, the watchdog's joint
/// damping, the cause `flag` set. Returns the number of telemetry samples.
fn assert_safe_between(
    tele: &[ControllerTelemetry],
    cmds: &[DeviceCommand],
    (from_ns, until_ns): (u64, u64),
    flag: u32,
    wd: &WatchdogConfig,
) -> usize {
    let window = |t: u64| (from_ns..until_ns).contains(&t);
    let mut n = 0;
    for t in tele.iter().filter(|t| window(t.loop_ns)) {
        let at = t.loop_ns as f64 * 1e-9 - from_ns as f64 * 1e-9;
        assert_eq!(t.state, controller_state::SAFE, "+{at} s past the bound");
        assert_eq!(t.force_out[0], 0.0, "+{at} s past the bound");
        assert_eq!(t.device_damping, wd.safe_damping, "+{at} s");
        assert_ne!(t.watchdog & flag, 0, "+{at} s: watchdog {}", t.watchdog);
        n += 1;
    }
    // A command belongs to the iteration that sent it: the last one started before it.
    let iteration_of = |c: &DeviceCommand| {
        let k = tele.partition_point(|t| t.loop_ns <= c.header.stamp_ns);
        k.checked_sub(1).map(|k| tele[k].loop_ns)
    };
    for c in cmds.iter().filter(|c| iteration_of(c).is_some_and(&window)) {
        assert_eq!(c.controller_state, controller_state::SAFE);
        // Joint torques, or the daemon's last command as it stops (no output).
        assert!(
            [command_mode::JOINT_TORQUE, command_mode::IDLE].contains(&c.mode),
            "{c:?}"
        );
        assert_eq!((c.value[0], c.damping[0]), (0.0, wd.safe_damping), "{c:?}");
    }
    n
}

/// Waits (at most 30 s) until the replay's device reports a push of more than 10 N past
/// `after` s of device time: the device state as any process on the machine can read it.
fn wait_for_push(name: &str, after: f64) {
    use telerehab_io::transport::{self, WireSubscriber};
    let names = ServiceNames::new(name);
    let sid = telerehab_io::wire::session_id(name);
    let node = transport::node(&format!("io-lar-replay-{}", std::process::id())).unwrap();
    let mut sub =
        WireSubscriber::<DeviceState>::new(&node, &names.device_state("patient"), sid, 1).unwrap();
    let until = std::time::Instant::now() + Duration::from_secs(30);
    loop {
        while let Some(s) = sub.receive_raw().unwrap() {
            if s.device_time > after && s.wrench[0].abs() > 10.0 {
                return;
            }
        }
        assert!(std::time::Instant::now() < until, "no push seen");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The events of `kind` with the cause `flag`.
fn events_of(events: &[WatchdogEvent], kind: u32, flag: u32) -> Vec<&WatchdogEvent> {
    events
        .iter()
        .filter(|e| e.event == kind && e.watchdog & flag != 0)
        .collect()
}

/// Kills child `victim` of the shipped replay session (its own 5 ms device and 50 ms peer
/// timeouts, not widened) during a push, after the first 2 s, and checks what holds for
/// either loss: the session fails naming the victim and SIGKILL, nothing panics, no
/// non-finite command; from the last valid message of the lost input + its timeout + the
/// ramp on, every iteration is in the safe state for that cause; the trip is logged.
/// Returns the run, the telemetry, the events and the bound (ns past the last message).
fn kill_during_a_push(
    victim: &str,
    flag: u32,
) -> (KilledRun, Vec<ControllerTelemetry>, Vec<WatchdogEvent>, u64) {
    let _one = one_session();
    let name = unique(&format!("replay_kill_{victim}"));
    let out = out_dir(&name);
    let file = write_session(&out, SESSION);
    let wd = patient_watchdog(&file);
    let timeout = if flag == watchdog_flags::DEVICE_SILENT {
        wd.device_timeout
    } else {
        wd.peer_timeout
    };
    let bound_ns = telerehab_io::daemon::watchdog::ns(timeout + wd.ramp);
    let run = run_session_file_killing(
        &file,
        &name,
        &out,
        12.0,
        victim,
        || wait_for_push(&name, 2.0),
        Duration::from_secs(120),
    );
    let v = &run.summary;
    assert_eq!(run.code, Some(1), "{}", run.stderr);
    assert_eq!(v["signals"][victim], 9, "{v}");
    assert_eq!(v["failed"]["process"], victim, "{v}");
    let daemon_log = std::fs::read_to_string(out.join("patient.log")).unwrap();
    for text in [&run.stderr, &daemon_log] {
        assert!(!text.contains("panicked"), "{text}");
    }
    let (tele, events, cmds) = patient_log(v, &name);
    assert_all_finite(&tele, &cmds);
    // The last valid message of the lost input, as the daemon received it.
    let last = tele
        .iter()
        .map(|t| {
            if flag == watchdog_flags::DEVICE_SILENT {
                t.last_device_ns
            } else {
                t.last_peer_ns
            }
        })
        .max()
        .unwrap();
    assert!(last > 0, "no {victim} message arrived");
    // The replay was pushing a torque when the input was lost.
    let before = tele
        .iter()
        .rev()
        .find(|t| t.loop_ns <= last && t.state == controller_state::RUNNING)
        .expect("running before the loss");
    assert!(
        before.force_in[0].abs() > 5.0 && before.force_out[0].abs() > 0.1,
        "mid-push: force {} N, torque {} N m",
        before.force_in[0],
        before.force_out[0]
    );
    let held = assert_safe_between(&tele, &cmds, (last + bound_ns, u64::MAX), flag, &wd);
    assert!(held > 100, "{held} samples in the safe state");
    // Detected and logged: the trip for that cause after the last message, then the safe
    // state reached; the summary names the event.
    let site_t = |ns: u64| {
        let t = tele.iter().find(|t| t.loop_ns >= ns).unwrap();
        t.site_time
    };
    let trip = events_of(&events, event_kind::TRIPPED, flag)
        .into_iter()
        .find(|e| e.site_time >= site_t(last) - 1e-3)
        .unwrap_or_else(|| panic!("no trip after the loss: {events:?}"));
    assert!(
        events
            .iter()
            .any(|e| e.event == event_kind::SAFE_REACHED && e.site_time >= trip.site_time),
        "{events:?}"
    );
    let first_zero = tele
        .iter()
        .find(|t| t.loop_ns > last && t.state == controller_state::SAFE && t.force_out[0] == 0.0)
        .unwrap();
    eprintln!(
        "{victim} killed: last message {:.1} ms after the kill, trip at silence {:.1} ms, \
         zero torque {:.1} ms after the kill (bound {:.0} ms past the last message), torque \
         before {:.2} N m",
        (last as f64 - run.kill_ns as f64) * 1e-6,
        1e3 * if flag == watchdog_flags::DEVICE_SILENT {
            trip.device_silence
        } else {
            trip.peer_silence
        },
        (first_zero.loop_ns as f64 - run.kill_ns as f64) * 1e-6,
        bound_ns as f64 * 1e-6,
        before.force_out[0]
    );
    (run, tele, events, bound_ns)
}

/// The device killed (SIGKILL) mid-push: the patient daemon trips on `device silent`
/// within the shipped `device_timeout` (5 ms) and commands exactly zero torque with the
/// 2 N m s/rad joint damping from the last state + `device_timeout` + `ramp` (15 ms) on.
#[test]
fn a_device_killed_mid_push_gives_zero_torque_within_device_timeout_plus_ramp() {
    let (run, _, events, _) = kill_during_a_push("device", watchdog_flags::DEVICE_SILENT);
    let trip = events_of(&events, event_kind::TRIPPED, watchdog_flags::DEVICE_SILENT);
    assert!(
        trip.iter().any(|e| e.device_silence > 0.0),
        "the trip records the silence: {trip:?}"
    );
    // A killed device is silent, not a failed sensor: the trip must not say non-finite.
    assert!(
        trip.iter()
            .all(|e| e.watchdog & watchdog_flags::DEVICE_NON_FINITE == 0),
        "{trip:?}"
    );
    assert_patient_tripped_for(&run.summary, "device silent");
}

/// The session's summary has a patient `tripped` event whose reason says `why`, and the
/// patient daemon reached its safe state.
fn assert_patient_tripped_for(v: &serde_json::Value, why: &str) {
    assert!(
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["site"] == "patient"
                && e["event"] == "tripped"
                && e["reason"].as_str().unwrap_or("").contains(why)),
        "no patient trip for `{why}`: {v}"
    );
    assert_event(v, "patient", "safe_reached");
}

/// The supervisor (the therapist site, the replay's heartbeat) killed mid-push: the replay
/// trips on `peer silent` and commands zero torque from its last packet +
/// `peer_timeout` + `ramp` (60 ms) on, until the session ends.
#[test]
fn a_killed_supervisor_stops_the_replay_in_its_safe_state_within_peer_timeout_plus_ramp() {
    let (run, _, _, _) = kill_during_a_push("therapist", watchdog_flags::PEER_SILENT);
    assert_patient_tripped_for(&run.summary, "peer silent");
    assert!(
        run.stderr.contains("therapist") && run.stderr.contains("SIGKILL"),
        "{}",
        run.stderr
    );
}

/// The shipped session with its device given explicitly, publishing NaN (a failed sensor,
/// `inject_non_finite`) for `WINDOW` s in the angle, the force and the velocity.
const WINDOW: f64 = 0.1;
const FAULTS: [(&str, f64); 3] = [("q", 3.0), ("wrench", 5.5), ("qdot", 8.0)];

fn session_with_faults() -> String {
    let faults: Vec<String> = FAULTS
        .iter()
        .map(|(f, t)| format!("{{ field = \"{f}\", start = {t}, duration = {WINDOW} }}"))
        .collect();
    format!(
        "{SESSION}\n[[patient.devices]]\nrobot = \"lar_replay1\"\ninject_non_finite = [{}]\n",
        faults.join(", ")
    )
}

/// A NaN angle, force or velocity from the device, each for 0.1 s (100 states) during the
/// replay, with the shipped timeouts. The daemon's receiver rejects every such state
/// (counted in `device_rx.non_finite` and the telemetry's `rejected_non_finite`), so the law
/// never steps on one (`non_finite_steps` = 0; its own fallback `-D theta'` is the second
/// line, lar_replay.rs's unit test); the device counts as silent: the watchdog trips on
/// `device silent` and the torque is exactly zero with the safe damping from the last valid
/// state + `device_timeout` + `ramp` on, until valid states return. Then the replay
/// recovers (law reset, ramp up) and runs again. No command is ever non-finite.
#[test]
fn a_non_finite_angle_force_or_velocity_from_the_device_never_reaches_a_command() {
    let _one = one_session();
    let name = unique("replay_nan");
    let out = out_dir(&name);
    let file = write_session(&out, &session_with_faults());
    let wd = patient_watchdog(&file);
    let bound_ns = telerehab_io::daemon::watchdog::ns(wd.device_timeout + wd.ramp);
    let v = run_session_file(&file, &name, &out, 10.0, None, Duration::from_secs(120));
    let p = &v["processes"];
    let injected = p["device"]["injected_non_finite"].as_u64().unwrap();
    let per_window = (WINDOW / 1e-3).round() as u64;
    assert!(
        injected.abs_diff(FAULTS.len() as u64 * per_window) <= FAULTS.len() as u64,
        "{injected} NaN states published"
    );
    assert_eq!(p["patient"]["device_rx"]["non_finite"], injected, "{v}");
    let law = &p["patient"]["law"];
    assert_eq!(law["non_finite_steps"], 0, "{v}");
    assert_eq!(p["device"]["guard"]["refused_non_finite"], 0, "{v}");
    let (tele, events, cmds) = patient_log(&v, &name);
    assert_all_finite(&tele, &cmds);

    let mut seen = 0;
    for (field, start) in FAULTS {
        // The window as the daemon saw it: from the first rejected state to the first
        // valid one after it.
        let i = tele
            .iter()
            .position(|t| t.rejected_non_finite > seen)
            .unwrap_or_else(|| panic!("{field}: no state rejected"));
        let last = tele[i].last_device_ns;
        let j = i + tele[i..]
            .iter()
            .position(|t| t.last_device_ns > last)
            .unwrap_or_else(|| panic!("{field}: the device never came back"));
        seen = tele[j].rejected_non_finite;
        let rejected = seen - tele[i - 1].rejected_non_finite;
        assert!(
            rejected.abs_diff(per_window) <= 1,
            "{field}: {rejected} rejected"
        );
        let back = tele[j].loop_ns;
        let held = assert_safe_between(
            &tele,
            &cmds,
            (last + bound_ns, back),
            watchdog_flags::DEVICE_SILENT,
            &wd,
        );
        assert!(held > 50, "{field}: {held} samples in the safe state");
        let (t0, t1) = (tele[i].site_time, tele[j].site_time);
        let in_window = |k: u32| {
            events_of(&events, k, watchdog_flags::DEVICE_SILENT)
                .iter()
                .any(|e| (t0 - 1e-3..=t1).contains(&e.site_time))
        };
        assert!(
            in_window(event_kind::TRIPPED),
            "{field}: no trip: {events:?}"
        );
        // The trip names the cause: states arrived, all non-finite (a failed sensor), not a
        // silent device.
        assert!(
            events_of(
                &events,
                event_kind::TRIPPED,
                watchdog_flags::DEVICE_NON_FINITE
            )
            .iter()
            .any(|e| (t0 - 1e-3..=t1).contains(&e.site_time)),
            "{field}: the trip does not say the states were non-finite: {events:?}"
        );
        assert!(
            events
                .iter()
                .any(|e| e.event == event_kind::SAFE_REACHED && (t0..=t1).contains(&e.site_time)),
            "{field}: {events:?}"
        );
        // Recovered: ramped up again and running before the next fault (or the end).
        let after: Vec<&ControllerTelemetry> = tele[j..]
            .iter()
            .take_while(|t| t.site_time < t1 + 1.5)
            .collect();
        let up = after
            .iter()
            .position(|t| t.state == controller_state::RECOVERING)
            .unwrap_or_else(|| panic!("{field}: no recovery"));
        assert!(
            after[up..]
                .iter()
                .any(|t| t.state == controller_state::RUNNING && t.force_out[0] != 0.0),
            "{field}: not running again"
        );
        eprintln!(
            "{field} NaN from {start} s: {rejected} states rejected, {held} iterations at zero \
             torque, {:.1} ms from the last valid state to the first valid one",
            (back - last) as f64 * 1e-6
        );
    }
    assert!(
        events.iter().any(|e| e.event == event_kind::RECOVERED),
        "{events:?}"
    );
}

/// The injection key is checked like every session key: a bad field, start or duration is
/// refused naming its key.
#[test]
fn a_bad_injected_fault_is_refused_naming_its_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    for (fault, key) in [
        (
            "{ field = \"theta\", start = 1.0, duration = 0.1 }",
            "`patient.devices[0].inject_non_finite[0].field`",
        ),
        (
            "{ field = \"q\", start = -1.0, duration = 0.1 }",
            "`patient.devices[0].inject_non_finite[0].start`",
        ),
        (
            "{ field = \"q\", start = 1.0, duration = 0.1 }, { field = \"q\", start = 1.0, \
             duration = 0.0 }",
            "`patient.devices[0].inject_non_finite[1].duration`",
        ),
        (
            "{ field = \"q\", start = 1.0, duration = 0.1, value = 2.0 }",
            "value",
        ),
    ] {
        let text = format!(
            "{SESSION}\n[[patient.devices]]\nrobot = \"lar_replay1\"\ninject_non_finite = [{fault}]\n"
        );
        let e = SessionConfig::from_toml_in(&text, &dir).unwrap_err();
        assert!(e.contains(key), "{key}: {e}");
    }
    let ok = SessionConfig::from_toml_in(&session_with_faults(), &dir).unwrap();
    assert_eq!(ok.devices()[0].inject_non_finite.len(), FAULTS.len());
}

/// A NaN burst shorter than the device timeout (3 states of angle, force, velocity; the
/// timeouts widened so that no load-caused trip blurs it): every NaN state is rejected, the
/// law holds the torque it sent before the burst at each iteration without a new state,
/// then bridges the gap (`bridged_samples`); nothing trips, no command is non-finite.
#[test]
fn a_nan_burst_shorter_than_the_device_timeout_holds_the_torque_and_trips_nothing() {
    let _one = one_session();
    let name = unique("replay_nanburst");
    let out = out_dir(&name);
    let bursts = [("q", 2.0), ("wrench", 3.5), ("qdot", 5.0)];
    let faults: Vec<String> = bursts
        .iter()
        .map(|(f, t)| format!("{{ field = \"{f}\", start = {t}, duration = 0.003 }}"))
        .collect();
    let text = format!(
        "{}\n[[patient.devices]]\nrobot = \"lar_replay1\"\ninject_non_finite = [{}]\n",
        widened_timeouts(SESSION),
        faults.join(", ")
    );
    let file = write_session(&out, &text);
    let v = run_session_file(&file, &name, &out, 6.0, None, Duration::from_secs(120));
    let p = &v["processes"];
    let injected = p["device"]["injected_non_finite"].as_u64().unwrap();
    assert!((6..=9).contains(&injected), "{injected} NaN states");
    assert_eq!(p["patient"]["device_rx"]["non_finite"], injected, "{v}");
    let law = &p["patient"]["law"];
    assert_eq!(law["non_finite_steps"], 0, "{v}");
    assert!(
        law["bridged_samples"].as_u64().unwrap() >= injected,
        "the gaps were bridged: {law}"
    );
    let (tele, _, cmds) = patient_log(&v, &name);
    assert_all_finite(&tele, &cmds);
    assert!(
        tele.iter().all(|t| t.state != controller_state::SAFE),
        "a burst shorter than the timeout tripped the watchdog"
    );
    let mut seen = 0;
    for (field, _) in bursts {
        let i = tele
            .iter()
            .position(|t| t.rejected_non_finite > seen)
            .unwrap_or_else(|| panic!("{field}: no state rejected"));
        let last = tele[i].last_device_ns;
        let j = i + tele[i..]
            .iter()
            .position(|t| t.last_device_ns > last)
            .unwrap();
        seen = tele[j].rejected_non_finite;
        // The iterations without a new valid state send the torque of the last one.
        let k = tele[..i]
            .iter()
            .rposition(|t| t.last_device_ns < last)
            .map_or(0, |k| k + 1);
        let stepped = tele[k].force_out[0];
        assert!(
            tele[k..j].iter().all(|t| t.force_out[0] == stepped),
            "{field}: the torque was not held at {stepped} N m"
        );
        assert_eq!(tele[j - 1].state, controller_state::RUNNING, "{field}");
        eprintln!(
            "{field} burst: {} iterations held {stepped:.3} N m ({} states rejected)",
            j - k,
            tele[j].rejected_non_finite - tele[i - 1].rejected_non_finite
        );
    }
}
