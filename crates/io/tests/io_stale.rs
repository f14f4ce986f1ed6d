//! Stale shared-memory resources of a crashed earlier run do not stop a new session.

mod io_common;

use std::time::Duration;

use io_common::*;

#[test]
fn stale_shared_memory_of_a_crashed_run_does_not_stop_a_new_session() {
    let name = unique("stale");
    let out = out_dir(&name);
    // A "crashed" run: a device and a patient daemon of the same session, killed with
    // SIGKILL so their iceoryx2 resources stay behind.
    let cfg = format!("session = \"{name}\"\nrole = \"patient\"\n");
    std::fs::write(out.join("crashed.toml"), cfg).unwrap();
    let dev = spawn_device(&name);
    let daemon = spawn_daemon(&out.join("crashed.toml"));
    std::thread::sleep(Duration::from_millis(800));
    dev.signal(Signal::Kill);
    daemon.signal(Signal::Kill);
    drop(dev);
    drop(daemon);
    assert!(
        telerehab_io::transport::count_dead_nodes() >= 2,
        "the killed processes left no stale nodes behind"
    );

    // A new session with the same name starts, runs and loses nothing.
    let run = Guard::spawn(&mut session_cmd(&name, &out.join("new"), 2.0, &[]));
    let o = run.wait_output(Duration::from_secs(90));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["messages"]["lost"], 0);
    assert!(v["messages"]["logged"].as_u64().unwrap() > 1000);
    assert!(v["early_exits"].as_array().unwrap().is_empty(), "{v}");
    // The session removed the stale nodes before it started (or while it ran).
    assert_eq!(telerehab_io::transport::count_dead_nodes(), 0);
}
