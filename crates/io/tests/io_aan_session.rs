//! \[aan\] in real processes. The shipped session (`crates/io/sessions/aan-circle.toml`)
//! runs the master law on the simulated planar2 with its spring patient and the slave law on
//! the simulated phantom3 with its therapist, at 1 kHz with joint torques. The test checks:
//! - no message is lost;
//! - the patient deviates inward from the target as the reference model admits;
//! - the slave shows the scaled deviation;
//! - a stalled peer takes the master's torques to zero with the watchdog's joint damping
//!   (the safe state of a torque-controlled robot: zero assistance, a damped arm);
//! - with the therapist guiding early (`guide_start`) over a network delayed 30 ms each way,
//!   the patient is pulled toward the target, the torques stay bounded, nothing is lost and
//!   nothing goes unstable.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{DeviceCommand, DeviceState, command_mode, controller_state};

const SESSION: &str = include_str!("../sessions/aan-circle.toml");

/// One session at a time: each runs five 1 kHz processes, and two at once on a small
/// machine make the loops late, which is not what these tests look at.
static ONE_SESSION: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn the_aan_circle_session_runs_end_to_end_and_its_safe_state_is_damped_zero_torque() {
    let _one = ONE_SESSION.lock().unwrap_or_else(|e| e.into_inner());
    let name = unique("aan");
    let out = out_dir(&name);
    let file = out.join("aan.toml");
    let text = widened_timeouts(SESSION);
    std::fs::write(&file, text).unwrap();
    // Stall the therapist daemon for 0.4 s after the ramp of the target (5 s).
    let stall_of = (
        "therapist",
        Duration::from_millis(6200),
        Duration::from_millis(400),
    );
    let v = run_session_file(
        &file,
        &name,
        &out,
        8.0,
        Some(stall_of),
        Duration::from_secs(180),
    );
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
    let (first_safe, safe) = first_safe_window(&cmds, "the stalled peer");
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
    assert_event(&v, "patient", "safe_reached");
}

/// Mean of `f` over the states with `device_time` in `[t0, t1)`.
fn mean_over(states: &[DeviceState], t0: f64, t1: f64, f: impl Fn(&DeviceState) -> f64) -> f64 {
    let v: Vec<f64> = states
        .iter()
        .filter(|s| s.device_time >= t0 && s.device_time < t1)
        .map(f)
        .collect();
    assert!(v.len() > 500, "{} samples in [{t0}, {t1})", v.len());
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn guided_over_a_delayed_network_the_patient_is_pulled_toward_the_target_and_stays_bounded() {
    const GUIDE: f64 = 5.0; // s: after the target's 5 s ramp
    const DELAY: f64 = 0.03; // s each way
    let _one = ONE_SESSION.lock().unwrap_or_else(|e| e.into_inner());
    let name = unique("aan-guided");
    let out = out_dir(&name);
    let file = out.join("aan.toml");
    let text = widened_timeouts(SESSION)
        .replacen("guide_start = 50.0", &format!("guide_start = {GUIDE}"), 1)
        .replace("# [network.", "[network.")
        .replace(
            "# delay = { kind = \"constant\", value = 0.03 }",
            &format!("delay = {{ kind = \"constant\", value = {DELAY} }}"),
        );
    assert!(text.contains(&format!("guide_start = {GUIDE}")), "{text}");
    assert_eq!(text.matches("\ndelay = ").count(), 2, "{text}");
    std::fs::write(&file, text).unwrap();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 13.0, &[]));
    let o = run.wait_output(Duration::from_secs(180));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    for site in ["patient", "therapist"] {
        let law = &v["processes"][site]["law"];
        assert_eq!(law["fault_steps"], 0, "{site}: {law}");
        assert_eq!(law["estimates_in_box"], true, "{site}: {law}");
    }

    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let pa: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    let th: Vec<DeviceState> = log.decode(&names.device_state("therapist")).unwrap();
    assert!(pa.len() > 10_000 && th.len() > 10_000);
    // The springs pull the patient inward, ~11 mm inside the circle (f / k) before the
    // guidance; the therapist's guide toward the slave's home (zero scaled deviation) drives
    // the model's input f_pa - alpha_f f_th toward zero and the patient back to the target.
    let r = |s: &DeviceState| ((s.x[0] - 0.2).powi(2) + (s.x[1] - 0.3).powi(2)).sqrt();
    let dev = |s: &DeviceState| (0.1 - r(s)).abs();
    let before = mean_over(&pa, 3.0, GUIDE, dev);
    let after = mean_over(&pa, 10.0, 13.0, dev);
    println!("patient deviation: {before:.5} m before the guidance, {after:.5} m after");
    assert!(
        (0.007..0.016).contains(&before),
        "deviation before the guidance {before} m"
    );
    assert!(
        after < 0.6 * before,
        "guided, the deviation {after} m is not below 0.6 x {before} m"
    );
    // no instability: the patient stays near the circle and the slave near its home
    let worst = pa
        .iter()
        .filter(|s| s.device_time > 0.5)
        .map(r)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
            (lo.min(r), hi.max(r))
        });
    assert!(
        worst.0 > 0.05 && worst.1 < 0.11,
        "patient radius range {worst:?} m"
    );
    let home = th[0].x;
    let xs_max = th
        .iter()
        .map(|s| ((s.x[0] - home[0]).powi(2) + (s.x[1] - home[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(xs_max < 0.06, "slave excursion {xs_max} m");
    // the therapist's hand is off before the guidance and acts after it
    let f_th = |s: &DeviceState| (s.wrench[0].powi(2) + s.wrench[1].powi(2)).sqrt();
    assert!(
        th.iter()
            .filter(|s| s.device_time < GUIDE - 0.01)
            .all(|s| f_th(s) == 0.0)
    );
    let guided = mean_over(&th, GUIDE + 2.0, 13.0, f_th);
    assert!(guided > 0.1, "therapist's force {guided} N while guiding");
    // bounded joint torques, the laws running throughout (no watchdog trip)
    for (site, limit) in [("patient", 20.0), ("therapist", 5.0)] {
        let cmds: Vec<DeviceCommand> = log.decode(&names.device_command(site)).unwrap();
        let norm = |c: &DeviceCommand| c.value.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(cmds.len() > 10_000, "{site}: {} commands", cmds.len());
        assert!(
            cmds.iter().all(|c| norm(c) <= limit * (1.0 + 1e-9)),
            "{site}"
        );
        // the watchdog never tripped; the loop's stop sends its one last command in SAFE
        let events = v["processes"][site]["events"].as_array().unwrap();
        assert!(
            events
                .iter()
                .all(|e| ["started", "engaging", "engaged", "stopped"]
                    .contains(&e["name"].as_str().unwrap_or(""))),
            "{site}: {events:?}"
        );
        let last_running = cmds
            .iter()
            .rposition(|c| c.controller_state == controller_state::RUNNING)
            .unwrap();
        assert!(
            cmds.len() - last_running <= 2,
            "{site}: {} commands after the last running one",
            cmds.len() - last_running - 1
        );
    }
}

#[test]
fn the_guidance_start_is_a_checked_session_key_defaulting_to_50_s() {
    use telerehab_io::session::SessionConfig;
    let cfg = SessionConfig::from_toml(SESSION).unwrap();
    let th = cfg
        .devices()
        .into_iter()
        .find(|d| d.robot == "aan_therapist3");
    assert_eq!(th.unwrap().guide_start, Some(50.0));
    // omitted: the device's default, aan-levels' 50 s
    let omitted = SESSION.replacen("guide_start = 50.0", "", 1);
    let cfg = SessionConfig::from_toml(&omitted).unwrap();
    assert!(cfg.devices().iter().all(|d| d.guide_start.is_none()));
    assert_eq!(telerehab_sim::device::aan::THERAPIST_START, 50.0);
    for bad in ["-1.0", "nan", "1e9"] {
        let text = SESSION.replacen("guide_start = 50.0", &format!("guide_start = {bad}"), 1);
        let e = SessionConfig::from_toml(&text).unwrap_err();
        assert!(e.contains("therapist.devices[0].guide_start"), "{bad}: {e}");
    }
    // only the aan therapist guides
    let text = SESSION.replacen(
        "robot = \"aan_therapist3\"\nguide_start",
        "robot = \"aan_therapist3\"\n[[therapist.devices]]\nrobot = \"phantom3\"\nsite = \"second\"\nguide_start",
        1,
    );
    assert_ne!(text, SESSION);
    let e = SessionConfig::from_toml(&text).unwrap_err();
    assert!(e.contains("therapist.devices[1].guide_start"), "{e}");
}
