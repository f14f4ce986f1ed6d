//! The README's main job needs only the `telerehab` binary: a session started from a
//! directory that holds nothing but a copy of it runs its device, daemons and logger as
//! subcommands of that same executable.

mod io_common;

use std::time::Duration;

use io_common::*;

#[test]
fn a_session_runs_from_a_directory_holding_only_telerehab() {
    let name = unique("solo");
    let bin_dir = out_dir(&format!("{name}_bin"));
    let bin = bin_dir.join("telerehab");
    std::fs::copy(telerehab(), &bin).expect("copying the telerehab binary");
    let entries: Vec<_> = std::fs::read_dir(&bin_dir).unwrap().collect();
    assert_eq!(
        entries.len(),
        1,
        "the binary directory holds only telerehab"
    );
    let out = out_dir(&name);
    let mut cmd = std::process::Command::new(&bin);
    cmd.args([
        "session",
        "--sim",
        "--duration",
        "3",
        "--json",
        "--name",
        &name,
    ])
    .arg("--out")
    .arg(&out)
    .current_dir(&bin_dir)
    .env_remove("TELEREHABD")
    .stdin(std::process::Stdio::null())
    .stdout(std::process::Stdio::piped())
    .stderr(std::process::Stdio::piped());
    let o = Guard::spawn(&mut cmd).wait_output(Duration::from_secs(90));
    assert!(
        o.status.success(),
        "exit {:?}; stderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    // Every child ran (their stats are all there) and the logger lost nothing.
    assert_eq!(v["early_exits"], serde_json::json!([]), "{v}");
    assert!(
        v["messages"]["published_complete"].as_bool().unwrap(),
        "{v}"
    );
    let published = v["messages"]["published"].as_u64().unwrap();
    assert!(published > 1000, "published {published}");
    assert_eq!(v["messages"]["logged"].as_u64().unwrap(), published);
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["gaps"], 0, "{v}");
    assert!(v["loop_iterations"].as_u64().unwrap() > 0);
    // Still only the one binary next to it: nothing was built or copied there.
    assert_eq!(std::fs::read_dir(&bin_dir).unwrap().count(), 1);
    let _ = std::fs::remove_dir_all(&bin_dir);
}

#[test]
fn telerehab_daemon_needs_a_configuration_file() {
    let o = std::process::Command::new(telerehab())
        .arg("daemon")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("CONFIG.toml"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn telerehab_daemon_and_telerehabd_read_the_same_configuration() {
    let dir = out_dir(&unique("dcfg"));
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "role = \"patient\"\nno_such_key = 1\n").unwrap();
    let runs: Vec<_> = [
        (telerehab(), &["daemon"][..]),
        (telerehab(), &["daemon", "--config"][..]),
        (telerehabd(), &[][..]),
        (telerehabd(), &["--config"][..]),
        (telerehabd(), &["daemon"][..]),
    ]
    .into_iter()
    .map(|(bin, args)| {
        std::process::Command::new(bin)
            .args(args)
            .arg(&cfg)
            .output()
            .unwrap()
    })
    .collect();
    // The same message after the program's name (`telerehab: error: ` or `telerehabd:
    // error: `), and the bad-input-file exit code 3 (issue 11; it was 2, now the usage code).
    let message = |o: &std::process::Output| {
        let e = String::from_utf8_lossy(&o.stderr).to_string();
        let (prog, rest) = e.split_once(": error: ").expect("`<prog>: error: ...`");
        assert!(prog == "telerehab" || prog == "telerehabd", "{e}");
        rest.to_string()
    };
    let first = message(&runs[0]);
    assert!(first.contains("bad.toml"), "{first}");
    for o in &runs {
        assert_eq!(o.status.code(), Some(3));
        assert_eq!(message(o), first);
    }
}

#[test]
fn session_help_documents_the_telerehabd_override() {
    let o = std::process::Command::new(telerehab())
        .args(["session", "--help"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(help.contains("TELEREHABD"), "{help}");
}
