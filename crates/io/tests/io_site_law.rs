//! The site-law plug-in point in real processes: a session whose two sites run the
//! `pd_coupling` law, each on its own simulated planar2 (the therapist's device spawned by
//! the session from `[[therapist.devices]]`), exchanging `STATE` packets. The log has both
//! devices with zero gaps; the packets carry the device positions; the commands follow the
//! law and its limit; and a stalled peer takes the patient's commands to zero with the
//! safe damping, as the built-in laws' watchdog does.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{
    DeviceCommand, DeviceState, SitePacket, command_mode, controller_state, packet_channel,
};

const SESSION: &str = include_str!("../sessions/pd-coupling.toml");

#[test]
fn two_sites_couple_their_devices_through_the_site_law() {
    let name = unique("law");
    let out = out_dir(&name);
    let file = out.join("pd.toml");
    let text = widened_timeouts(SESSION);
    std::fs::write(&file, text).unwrap();
    // Stall the therapist daemon for 0.4 s in the middle: the patient's peer watchdog
    // (0.1 s) must take its commands to zero with the safe damping, and recover.
    let stall_of = (
        "therapist",
        Duration::from_millis(2200),
        Duration::from_millis(400),
    );
    let v = run_session_file(
        &file,
        &name,
        &out,
        4.0,
        Some(stall_of),
        Duration::from_secs(120),
    );
    assert!(
        v["messages"]["published_complete"].as_bool().unwrap(),
        "{v}"
    );
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    assert!(v["devices"]["device"].is_object(), "{v}");
    assert!(v["devices"]["device-therapist"].is_object(), "{v}");
    assert_eq!(
        v["processes"]["patient"]["law"]["kind"], "pd_coupling",
        "{v}"
    );

    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let p_states: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    let t_states: Vec<DeviceState> = log.decode(&names.device_state("therapist")).unwrap();
    assert!(p_states.len() > 2000 && t_states.len() > 2000);

    // Each site's packets are STATE packets with its own device's positions.
    let from_p: Vec<SitePacket> = log.decode(&names.link("patient")).unwrap();
    let from_t: Vec<SitePacket> = log.decode(&names.link("therapist")).unwrap();
    assert!(
        from_p
            .iter()
            .all(|p| p.channel == packet_channel::STATE && p.dof == 2)
    );
    let moving = from_t.iter().rev().find(|p| p.position[0] != 0.0).unwrap();
    assert!(
        t_states.iter().any(|s| s.x == moving.position),
        "a therapist packet's position is a therapist device position"
    );

    // Commands: Cartesian, within the law's limit, non-zero in normal operation; zero
    // force with the safe damping while the peer was silent.
    let cmds: Vec<DeviceCommand> = log.decode(&names.device_command("patient")).unwrap();
    let norm = |c: &DeviceCommand| (c.value[0].powi(2) + c.value[1].powi(2)).sqrt();
    let running: Vec<&DeviceCommand> = cmds
        .iter()
        .filter(|c| c.controller_state == controller_state::RUNNING)
        .collect();
    assert!(
        running
            .iter()
            .all(|c| c.mode == command_mode::CARTESIAN_FORCE)
    );
    assert!(cmds.iter().all(|c| norm(c) <= 4.0 * (1.0 + 1e-9)));
    let peak = running.iter().map(|c| norm(c)).fold(0.0, f64::max);
    assert!(peak > 0.05, "the coupling pulls: peak {peak} N");
    let safe: Vec<&DeviceCommand> = cmds
        .iter()
        .filter(|c| c.controller_state == controller_state::SAFE)
        .collect();
    assert!(
        !safe.is_empty(),
        "the stalled peer tripped the patient's watchdog"
    );
    assert_event(&v, "patient", "safe_reached");
    assert!(
        safe.iter()
            .rev()
            .take(50)
            .all(|c| norm(c) == 0.0 && c.damping[0] > 0.0),
        "in the safe state: zero force, safe damping"
    );
}
