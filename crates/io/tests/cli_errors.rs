//! One error convention for every binary (issue 11 item 4): `telerehab: error: ...`
//! (`telerehabd: error: ...`) in one line on stderr, the flag or key named as written, and
//! one exit code per class: 2 usage, 3 bad input file, 1 run-time failure.

use std::process::{Command, Output};

const USAGE: i32 = 2;
const INPUT: i32 = 3;

fn run(bin: &str, args: &[&str]) -> Output {
    Command::new(bin)
        .args(args)
        .env_remove("TELEREHABD")
        .output()
        .expect("the binary runs")
}

fn telerehab(args: &[&str]) -> Output {
    run(env!("CARGO_BIN_EXE_telerehab"), args)
}

fn telerehabd(args: &[&str]) -> Output {
    run(env!("CARGO_BIN_EXE_telerehabd"), args)
}

/// Exit `code`, stderr one line `<prog>: error: ...` containing every needle, no stdout.
#[track_caller]
fn assert_error(out: &Output, prog: &str, code: i32, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "exit code; stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(
        err.starts_with(&format!("{prog}: error: ")),
        "prefix `{prog}: error: `: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "`{n}` in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

fn temp_file(tag: &str, text: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("telerehab-clierr-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(format!("{tag}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_bad_flag_is_a_one_line_usage_error() {
    let out = telerehab(&["session", "--sim", "--duraton", "3"]);
    assert_error(&out, "telerehab", USAGE, &["--duraton", "--duration"]);
    let out = telerehab(&["session", "--sim", "--duration", "abc"]);
    assert_error(&out, "telerehab", USAGE, &["--duration", "abc"]);
    // Named as the flag, not as the file's `session.duration`.
    let out = telerehab(&["session", "--sim", "--duration", "-1"]);
    assert_error(&out, "telerehab", USAGE, &["--duration"]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("session.duration"));
    let out = telerehab(&["session"]);
    assert_error(&out, "telerehab", USAGE, &["--sim"]);
    let out = telerehab(&["reproduce", "no-such-thing"]);
    assert_error(&out, "telerehab", USAGE, &["no-such-thing"]);
    let out = telerehab(&["loop-probe", "--rate", "0"]);
    assert_error(&out, "telerehab", USAGE, &["--rate"]);
    let out = telerehab(&["stability", "l1", "--num", "1 x", "--den", "1 1"]);
    assert_eq!(out.status.code(), Some(USAGE));
    let out = telerehab(&["device", "--sim", "nope"]);
    assert_error(&out, "telerehab", USAGE, &["--sim", "nope"]);
    let out = telerehab(&["no-such-command"]);
    assert_error(&out, "telerehab", USAGE, &["no-such-command"]);
    let out = telerehabd(&["--bogus"]);
    assert_error(&out, "telerehabd", USAGE, &["--bogus"]);
    let out = telerehabd(&[]);
    assert_error(&out, "telerehabd", USAGE, &["CONFIG.toml"]);
    // --help and --version still succeed, on stdout.
    for args in [&["--help"][..], &["session", "--help"], &["--version"]] {
        let out = telerehab(args);
        assert!(out.status.success(), "{args:?}");
        assert!(!out.stdout.is_empty());
    }
}

#[test]
fn a_missing_file_is_a_one_line_input_error() {
    let out = telerehab(&["session", "/nonexistent/session.toml"]);
    assert_error(
        &out,
        "telerehab",
        INPUT,
        &["cannot read `/nonexistent/session.toml`"],
    );
    let out = telerehab(&["run", "/nonexistent/scenario.toml"]);
    assert_error(
        &out,
        "telerehab",
        INPUT,
        &["cannot read `/nonexistent/scenario.toml`"],
    );
    let out = telerehabd(&["/nonexistent/daemon.toml"]);
    assert_error(
        &out,
        "telerehabd",
        INPUT,
        &["cannot read `/nonexistent/daemon.toml`"],
    );
    let out = telerehab(&["daemon", "--config", "/nonexistent/daemon.toml"]);
    assert_error(&out, "telerehab", INPUT, &["/nonexistent/daemon.toml"]);
}

#[test]
fn a_bad_key_is_a_one_line_input_error_naming_the_key() {
    let session = telerehab_io::session::DEFAULT_SESSION;
    // A mistyped value: serde/toml's message has a multi-line source snippet.
    let f = temp_file(
        "session_type",
        &session.replace("ramp = 0.01", "ramp = \"fast\""),
    );
    let out = telerehab(&["session", f.to_str().unwrap()]);
    assert_error(&out, "telerehab", INPUT, &["patient.watchdog.ramp"]);
    // An unknown key.
    let f = temp_file(
        "session_unknown",
        &session.replace("seed = 0 ", "sede = 0 "),
    );
    let out = telerehab(&["session", f.to_str().unwrap()]);
    assert_error(&out, "telerehab", INPUT, &["sede"]);
    // Not TOML.
    let f = temp_file("session_syntax", &session.replace("[session]", "[session"));
    let out = telerehab(&["session", f.to_str().unwrap()]);
    assert_error(&out, "telerehab", INPUT, &["line 3"]);
    // A value out of range.
    let f = temp_file(
        "session_range",
        &session.replace("gain = 16.0", "gain = 2e5"),
    );
    let out = telerehab(&["session", f.to_str().unwrap()]);
    assert_error(&out, "telerehab", INPUT, &["phases[2].gain"]);
    // The daemon's file.
    let f = temp_file(
        "daemon",
        "session = \"x\"\nrole = \"patient\"\n[watchdog]\nramp = \"fast\"\n",
    );
    let out = telerehabd(&[f.to_str().unwrap()]);
    assert_error(&out, "telerehabd", INPUT, &["watchdog.ramp"]);
    let out = telerehab(&["daemon", f.to_str().unwrap()]);
    assert_error(&out, "telerehab", INPUT, &["watchdog.ramp"]);
    // A scenario file.
    let text = include_str!("../../sim/scenarios/mtdpc-sim2.toml")
        .replace("gamma_w = 0.7", "gamma_w = 1.7");
    let f = temp_file("scenario", &text);
    let out = telerehab(&["run", f.to_str().unwrap()]);
    assert_error(&out, "telerehab", INPUT, &["runs[0].controller.gamma_w"]);
}

#[test]
fn every_help_documents_the_exit_codes() {
    for args in [
        &["--help"][..],
        &["session", "--help"],
        &["daemon", "--help"],
        &["run", "--help"],
        &["reproduce", "--help"],
        &["stability", "l1", "--help"],
    ] {
        let out = telerehab(args);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains("Exit status: 0 success, 1 run-time failure, 2 usage error"),
            "{args:?}: {text}"
        );
        assert!(text.contains("3 bad input file"), "{args:?}: {text}");
    }
    let out = telerehabd(&["--help"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("3 bad input file"));
    let out = telerehab(&["session", "--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("30 s") && text.contains("$TMPDIR/telerehab"),
        "{text}"
    );
}
