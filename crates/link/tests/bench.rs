//! `telerehab-link bench`, short: every path it compares is measured in one run, and a CPU
//! wake-up latency request is in force during the run and gone after it. Latencies are
//! printed, never asserted (they are the benchmark's business).

use std::process::{Command, Stdio};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_telerehab-link");

fn n(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

/// The kernel's CPU wake-up latency in force (us), or `None` without access.
fn in_force_us() -> Option<i64> {
    let b = std::fs::read("/dev/cpu_dma_latency").ok()?;
    Some(i64::from(i32::from_ne_bytes(b.get(..4)?.try_into().ok()?)))
}

fn root() -> bool {
    // SAFETY: geteuid has no failure mode.
    unsafe { libc::geteuid() == 0 }
}

#[test]
fn the_bench_measures_every_path_with_the_latency_request_held_for_the_run_only() {
    if !root() {
        eprintln!("skipped: the bench needs root (namespaces, /dev/cpu_dma_latency)");
        return;
    }
    let before = in_force_us();
    let out =
        std::env::temp_dir().join(format!("telerehab-link-bench-test-{}", std::process::id()));
    let o = Command::new(BIN)
        .args(["bench", "--count", "300", "--cpu-latency-us", "0", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    eprintln!(
        "pair / UDP p50 {}, one machine p50 {} us",
        v["ratio_one_way_estimate"]["p50"], v["iceoryx2_alone"]["one_way_estimate_us"]["p50"]
    );
    // Every path was measured with every probe accounted for.
    for path in ["bridge_pair", "udp", "zenoh_alone", "iceoryx2_alone"] {
        let p = &v[path];
        let sent = n(&p["sent"]);
        assert_eq!(sent, 300, "{path}: {p}");
        assert_eq!(n(&p["lost"]), sent - n(&p["echoed"]), "{path}: {p}");
        assert!(
            p["one_way_estimate_us"]["p50"].as_f64().unwrap() > 0.0,
            "{path}: {p}"
        );
    }
    // The one-machine path neither crosses the link nor loses a packet on it.
    assert_eq!(n(&v["iceoryx2_alone"]["lost"]), 0, "{v}");
    for k in ["ratio_one_way_estimate", "ratio_link_adds_to_udp"] {
        assert!(v[k]["p50"].as_f64().is_some_and(f64::is_finite), "{k}: {v}");
    }
    // The request was in force while the bench ran, and is gone now: the bench was its
    // only holder, so what is in force is what was before.
    assert_eq!(v["cpu_idle"]["asked_us"], 0, "{v}");
    assert_eq!(v["cpu_idle"]["in_force_us"], 0, "{v}");
    assert_eq!(in_force_us(), before, "the request outlived the bench");
    let _ = std::fs::remove_dir_all(&out);
}
