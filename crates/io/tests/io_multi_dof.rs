//! Multi-DOF daemons in real processes: a short session on the 2-DOF `planar2` robot runs on
//! both Cartesian axes with zero sequence gaps (read back from its MCAP log), and a daemon
//! refuses a device whose published `dof` is not its own.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, command_mode, controller_state,
};

#[test]
fn a_planar2_session_commands_force_on_both_axes_with_zero_gaps() {
    let name = unique("mdof");
    let out = out_dir(&name);
    // The shipped session, resistive from the start (D_th = -16), on planar2 (dof 2). The
    // watchdog timeouts are widened (device 250 ms, peer 500 ms): this machine's 2 cores are
    // shared with builds that stall a process for tens of ms, and what is tested here is
    // that the multi-DOF loop runs normally, not the watchdog's timing (io_watchdog.rs).
    let resistive = std::fs::read_to_string(resistive_session_file(&out)).unwrap();
    let mut text = resistive
        .replacen("robot = \"lti1\"", "robot = \"planar2\"", 1)
        .replacen(
            "device_timeout = 0.005\npeer_timeout = 0.05",
            "device_timeout = 0.25\npeer_timeout = 0.5",
            1,
        );
    text.push_str("\n[therapist.watchdog]\npeer_timeout = 0.5\n");
    assert!(text.contains("planar2") && text.contains("device_timeout = 0.25"));
    let file = out.join("planar2.toml");
    std::fs::write(&file, text).unwrap();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 2.5, &[]));
    let o = run.wait_output(Duration::from_secs(90));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert!(
        v["messages"]["published_complete"].as_bool().unwrap(),
        "{v}"
    );
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["gaps"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    assert_eq!(v["watchdog_events"], 0, "{v}");
    assert!(v["early_exits"].as_array().unwrap().is_empty(), "{v}");

    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    assert_eq!(log.metadata["telerehab.gaps"]["total_gaps"], "0");
    let names = ServiceNames::new(&name);
    let states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    assert!(states.len() > 1000);
    assert!(states.iter().all(|s| s.dof == 2));

    // Commands of normal operation: a Cartesian force on x and y, nothing on the unused
    // slots, no damping (the watchdog never tripped).
    let cmds: Vec<DeviceCommand> = log.decode(&names.device_command("patient")).unwrap();
    let running: Vec<&DeviceCommand> = cmds
        .iter()
        .filter(|c| c.controller_state == controller_state::RUNNING)
        .collect();
    assert!(running.len() > 1000, "{} running commands", running.len());
    let peak = |axis: usize| {
        running
            .iter()
            .map(|c| c.value[axis].abs())
            .fold(0.0, f64::max)
    };
    let (px, py) = (peak(0), peak(1));
    eprintln!("peak commanded force: x {px:.4} N, y {py:.4} N");
    assert!(px > 0.5, "x force peak {px} N");
    assert!(py > 0.05, "y force peak {py} N");
    for c in &cmds {
        assert_eq!(c.dof, 2);
        assert!(c.value[2..].iter().all(|f| *f == 0.0));
        assert!(c.damping[2..].iter().all(|d| *d == 0.0));
    }
    for c in &running {
        assert_eq!(c.mode, command_mode::CARTESIAN_FORCE);
        assert_eq!(c.damping[..2], [0.0, 0.0]);
    }
    // The stop command holds the safe damping on both axes.
    let last = cmds.last().unwrap();
    assert_eq!(last.mode, command_mode::IDLE);
    assert!(last.damping[0] > 0.0 && last.damping[1] == last.damping[0]);

    // Telemetry: the watchdog never tripped; both axes of velocity and force carried.
    let tele: Vec<ControllerTelemetry> = log.decode(&names.telemetry("patient")).unwrap();
    for (i, t) in tele.iter().enumerate() {
        assert_eq!(t.header.seq, i as u64);
        assert_eq!(t.watchdog_events, 0);
        assert_ne!(t.state, controller_state::SAFE);
    }
    assert!(tele.iter().any(|t| t.velocity[1].abs() > 1e-4));
    assert!(tele.iter().any(|t| t.force_out[1].abs() > 0.05));
    let packets: Vec<SitePacket> = log.decode(&names.link("therapist")).unwrap();
    assert!(packets.iter().all(|p| p.dof == 2));
    assert!(packets.iter().any(|p| p.force[1] != 0.0));
    // FRR per phase from the norm across both axes.
    let frr = v["frr"].as_array().unwrap();
    assert!(
        frr.iter()
            .any(|p| p["mean_f_received"].as_f64().is_some_and(|m| m > 0.0))
    );
}

#[test]
fn a_daemon_refuses_a_device_of_another_dof_by_name() {
    let name = unique("mdof_mismatch");
    let out = out_dir(&name);
    let cfg = format!(
        "session = \"{name}\"\nrole = \"patient\"\ndof = 2\nstats_path = \"{}\"\n",
        out.join("patient.json").display()
    );
    std::fs::write(out.join("patient.toml"), cfg).unwrap();
    let _device = spawn_device(&name);
    let daemon = spawn_daemon(&out.join("patient.toml"));
    // The daemon stops by itself at the first device state.
    let o = daemon.wait_output(Duration::from_secs(20));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("dof = 1") && err.contains("dof = 2") && err.contains("`dof`"),
        "{err}"
    );
}
