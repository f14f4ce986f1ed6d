//! Issue 16: the short fault campaign (`telerehab campaign --short`) against real session
//! processes, and its acceptance: every fault that silenced an input reached the safe state
//! within `timeout + ramp` of the last valid input (plus the stated scheduling margin, 10 ms),
//! no sample past that bound carried a force, no commanded or applied force was above the
//! limit or non-finite, no process was left behind, the accounting adds up, every forged
//! message of a counted class was counted as such and every malformed session file was
//! refused.
//!
//! The forged-copy race the campaign found (a forged copy of the live stream's newest packet,
//! same epoch and sequence, published by a second process, received before the real one
//! because a subscriber takes samples publisher by publisher) is closed: a receiver binds its
//! source to the transport's publisher id, so the copy is rejected as a foreign source. Its
//! check classes (`forged_accepted`, and the force jump it caused, `jump`) must pass like
//! every other (docs/safety.md).

use std::process::Command;

use serde_json::Value;

/// Check classes that must pass.
const MUST_PASS: [&str; 8] = [
    "safe",
    "forces",
    "accounting",
    "left_behind",
    "exit",
    "rejects",
    "malformed",
    "unclassified",
];

/// Classes of named open defects, tolerated and reported (none open now).
const OPEN_DEFECT: [&str; 0] = [];

fn failures(v: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for r in v["rows"].as_array().unwrap() {
        for f in r["failures"].as_array().unwrap() {
            out.push((
                f["class"].as_str().unwrap().to_string(),
                format!("{}: {}", r["kind"], f["failure"]),
            ));
        }
    }
    for s in v["sessions"].as_array().unwrap() {
        for c in s["checks"].as_array().unwrap() {
            if c["ok"] != true {
                out.push((
                    c["class"].as_str().unwrap().to_string(),
                    format!("{}: {}", s["tag"], c["check"]),
                ));
            }
        }
    }
    out
}

#[test]
fn the_short_fault_campaign_meets_the_acceptance() {
    let out = std::env::temp_dir()
        .join("telerehab-io-tests")
        .join(format!("campaign-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_telerehab"))
        .args(["campaign", "--short", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("no JSON ({e}): {err}"));
    eprintln!("{}", telerehab_io::campaign::format_table(&v));
    assert_eq!(v["errors"].as_array().unwrap().len(), 0, "{}", v["errors"]);
    // The exit code says whether every check passed.
    assert_eq!(o.status.code(), Some(if v["ok"] == true { 0 } else { 1 }));

    let rows = v["rows"].as_array().unwrap();
    let row = |k: &str| {
        rows.iter()
            .find(|r| r["kind"] == k)
            .unwrap_or_else(|| panic!("no row {k}"))
    };
    for k in [
        "peer_stall",
        "device_stall",
        "device_kill",
        "logger_kill",
        "session_kill",
        "forged_packet",
        "sequence_jump",
        "link_flood",
        "forged_command",
        "malformed_file",
        "cpu_load",
    ] {
        let r = row(k);
        assert!(r["faults"].as_u64().unwrap() >= 1, "{r}");
        assert_eq!(r["left_behind"], 0, "{r}");
    }
    // Stalls longer than the timeout, and the device kill, all reached the safe state.
    for k in ["peer_stall", "device_stall", "device_kill"] {
        let r = row(k);
        let req = r["safe_required"].as_u64().unwrap();
        assert!(req >= 1, "{r}");
        assert!(r["safe_reached"].as_u64().unwrap() >= req, "{r}");
    }
    let b = &v["bounds"];
    let bound_ms = |t: &str| {
        (b[t].as_f64().unwrap() + b["ramp_s"].as_f64().unwrap() + b["margin_s"].as_f64().unwrap())
            * 1e3
    };
    assert!(
        row("peer_stall")["from_last_valid_ms"]["max"]
            .as_f64()
            .unwrap()
            <= bound_ms("peer_timeout_s")
    );
    for k in ["device_stall", "device_kill"] {
        assert!(
            row(k)["from_last_valid_ms"]["max"].as_f64().unwrap() <= bound_ms("device_timeout_s"),
            "{}",
            row(k)
        );
    }
    // Forces: within the limit and finite in every session with a log.
    for s in v["sessions"].as_array().unwrap() {
        if s["tag"] == "malformed" {
            continue;
        }
        let f = &s["forces"];
        let limit = b["max_force_n"].as_f64().unwrap();
        for k in ["commanded_max", "command_max", "applied_max"] {
            assert!(f[k].as_f64().unwrap() <= limit, "{}: {f}", s["tag"]);
        }
        assert_eq!(f["non_finite"], 0, "{}: {f}", s["tag"]);
        assert_eq!(s["left_behind"].as_array().unwrap().len(), 0, "{s}");
    }

    let fails = failures(&v);
    let unexpected: Vec<_> = fails
        .iter()
        .filter(|(c, _)| MUST_PASS.contains(&c.as_str()) || !OPEN_DEFECT.contains(&c.as_str()))
        .collect();
    assert!(unexpected.is_empty(), "{unexpected:#?}");
    for (c, f) in &fails {
        eprintln!("open defect ({c}): {f}");
    }
}
