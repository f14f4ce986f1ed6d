//! A remote observer (a clinic dashboard) of a linked session: the Python example
//! `python/examples/zenoh_observer.py` (the `eclipse-zenoh` package) connects to the
//! therapist's bridge with mutual TLS while `telerehab-link session --observer` runs, from
//! inside the therapist's network namespace, and receives the therapist site's telemetry.
//! An observer with this CA's certificate for a name the bridge does not admit, or with a
//! certificate of another CA, receives nothing. (The patient's own certificate is the
//! peer's: the peer site may subscribe to everything the therapist's bridge forwards,
//! telemetry included.)
//!
//! Python: `$TELEREHAB_PYTHON`, else the project venv `.venv/bin/python` with `telerehab`
//! and `eclipse-zenoh` installed (`scripts/test-all.sh` makes it). Without one the test says
//! so and returns, unless `TELEREHAB_REQUIRE_PYTHON=1` (set by `scripts/test-all.sh`), which
//! makes it fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_telerehab-link");

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The Python with `telerehab` and `zenoh` importable, if any.
fn python() -> Option<PathBuf> {
    let py = std::env::var_os("TELEREHAB_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".venv/bin/python"));
    let ok = Command::new(&py)
        .args(["-c", "import zenoh, telerehab; telerehab.decode_payload"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(py);
    }
    let why = format!(
        "no Python with `telerehab` and `eclipse-zenoh` at `{}` (set TELEREHAB_PYTHON, or run \
         scripts/test-all.sh once)",
        py.display()
    );
    assert!(
        std::env::var_os("TELEREHAB_REQUIRE_PYTHON").is_none(),
        "{why}"
    );
    eprintln!("NOTE: skipped: {why}");
    None
}

/// Runs the observer with `extra` flags (inside `netns` when given); returns its exit code
/// and its JSON summary (`Null` when it printed none).
fn observer(py: &Path, netns: Option<&str>, file: &Path, extra: &[String]) -> (i32, Value) {
    let script = repo().join("python/examples/zenoh_observer.py");
    let mut cmd = match netns {
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns]).arg(py);
            c
        }
        None => Command::new(py),
    };
    let o = cmd
        .arg(script)
        .arg("--observer-file")
        .arg(file)
        .args(["--seconds", "5", "--every", "0", "--json"])
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let v = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l.trim()).ok())
        .unwrap_or(Value::Null);
    eprintln!(
        "observer {extra:?}: exit {:?}, {v}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.code().unwrap_or(-1), v)
}

/// `telerehab-link certs --name NAME --out DIR` (a new CA in DIR, or the one there).
fn make_cert(dir: &Path, name: &str) {
    let made = Command::new(BIN)
        .args(["certs", "--name", name, "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
}

#[test]
fn an_admitted_observer_sees_the_telemetry_and_others_see_nothing() {
    let Some(py) = python() else { return };
    let out = std::env::temp_dir().join(format!("telerehab-link-observer-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let name = format!("obs{}", std::process::id());
    let session = Command::new(BIN)
        .args([
            "session",
            "--sim",
            "--json",
            "--duration",
            "10",
            "--name",
            &name,
        ])
        .args(["--observer", "dashboard", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let file = out.join("observer.json");
    let t = Instant::now();
    while !file.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(90),
            "no observer.json: the bridges never came up"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let info: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let netns = info["netns"].as_str().map(str::to_string);
    let certs = out.join("certs");
    // Another clinic's CA, with the observer's common name.
    let other = out.join("other-ca");
    make_cert(&other, "dashboard");
    let as_cert = |dir: &Path, cn: &str| -> Vec<String> {
        vec![
            "--cert".into(),
            dir.join(format!("{cn}.pem")).display().to_string(),
            "--key".into(),
            dir.join(format!("{cn}.key")).display().to_string(),
        ]
    };
    // This CA's certificate for a name nobody admitted.
    make_cert(&certs, "stranger");
    // The three observers at once, while the session runs.
    let (ok, stranger, foreign) = std::thread::scope(|s| {
        let (py, ns, file) = (&py, netns.as_deref(), &file);
        let a = s.spawn(move || observer(py, ns, file, &[]));
        let pc = as_cert(&certs, "stranger");
        let b = s.spawn(move || observer(py, ns, file, &pc));
        let mut f = as_cert(&other, "dashboard");
        f.extend(["--ca".into(), other.join("ca.pem").display().to_string()]);
        let c = s.spawn(move || observer(py, ns, file, &f));
        (a.join().unwrap(), b.join().unwrap(), c.join().unwrap())
    });
    let done = session.wait_with_output().unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );

    // The admitted observer: the therapist's controller telemetry at its 1 kHz, decoded,
    // finite, in sequence order with (almost) nothing missing between first and last.
    assert_eq!(ok.0, 0, "the admitted observer received nothing: {}", ok.1);
    let tl = &ok.1["telemetry"];
    let samples = tl["samples"].as_u64().unwrap();
    let span = tl["last_seq"].as_u64().unwrap() - tl["first_seq"].as_u64().unwrap() + 1;
    assert!(samples > 1000, "{tl}");
    assert!(
        samples as f64 >= 0.95 * span as f64,
        "{samples} of {span} sequence numbers arrived: {tl}"
    );
    assert_eq!(tl["all_finite"], true, "{tl}");
    assert_eq!(ok.1["undecodable"], 0, "{}", ok.1);
    // A certificate of this CA for a name nobody admitted connects, and the access control
    // (deny by default) lets nothing reach it; another CA's certificate never connects.
    assert_eq!(stranger.0, 2, "{}", stranger.1);
    assert_eq!(stranger.1["telemetry"]["samples"], 0, "{}", stranger.1);
    assert_eq!(
        stranger.1["error"],
        Value::Null,
        "it did connect: {}",
        stranger.1
    );
    assert_eq!(foreign.0, 2, "{}", foreign.1);
    assert_eq!(foreign.1["telemetry"]["samples"], 0, "{}", foreign.1);
    assert!(
        foreign.1["error"].is_string(),
        "refused at the handshake: {}",
        foreign.1
    );
    let _ = std::fs::remove_dir_all(out);
}
