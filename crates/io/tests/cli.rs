//! The `telerehab` binary end to end: output formats, trace files, and one-line errors.

use std::process::Command;

fn telerehab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_telerehab"))
        .args(args)
        .output()
        .expect("telerehab runs")
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("telerehab-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn reproduce_json_has_the_documented_keys_as_fractions() {
    let out = telerehab(&["reproduce", "mtdpc-sim2", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for run in ["mtdpc", "tdpc"] {
        for phase in ["resistive", "assistive"] {
            let frr = v["frr"][run][phase].as_f64().unwrap();
            assert!((0.0..=1.5).contains(&frr), "frr is a fraction: {frr}");
        }
        for phase in ["none", "resistive", "assistive"] {
            assert!(v["mean_abs_v"][run][phase].as_f64().unwrap() > 0.0);
        }
        assert!(v["bounded"][run].as_bool().unwrap());
    }
    assert!(v["predicted_assistive_frr"].as_f64().unwrap() > 0.4);
    assert!(
        v["acceptance"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["passed"] == true)
    );
}

#[test]
fn out_dir_gets_metrics_and_one_csv_per_run() {
    let dir = temp_dir("out");
    let out = telerehab(&["reproduce", "mtdpc-sim3", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success());
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert!(metrics["overshoot"]["gamma_w_1"].as_f64().unwrap() > 1.0);
    let csv = std::fs::read_to_string(dir.join("gamma_w_0_7.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t[s],phase[index],v_p[m/s]"), "{header}");
    // 180 s at 100 Hz.
    assert_eq!(lines.count(), 18000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_accepts_a_shipped_scenario_file() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../sim/scenarios/mtdpc-sim1.toml"
    );
    let out = telerehab(&["run", path, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["bounded"]["phase2"], false);
}

fn assert_one_line_error(out: &std::process::Output, needle: &str) {
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("telerehab: error: "), "{err}");
    assert!(err.contains(needle), "`{needle}` in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn unknown_reproduction_is_one_clear_line() {
    let out = telerehab(&["reproduce", "no-such-thing"]);
    assert_one_line_error(&out, "unknown reproduction `no-such-thing`");
}

#[test]
fn bad_scenario_key_is_reported_with_its_path() {
    let dir = temp_dir("badkey");
    std::fs::create_dir_all(&dir).unwrap();
    let text = include_str!("../../sim/scenarios/mtdpc-sim2.toml")
        .replace("gamma_w = 0.7", "gamma_w = 0.7, gamma = 3");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = telerehab(&["run", path.to_str().unwrap()]);
    assert_one_line_error(&out, "runs[0].controller");
    assert!(String::from_utf8_lossy(&out.stderr).contains("gamma"));

    let text = include_str!("../../sim/scenarios/mtdpc-sim2.toml")
        .replace("gamma_w = 0.7", "gamma_w = 1.7");
    std::fs::write(&path, text).unwrap();
    let out = telerehab(&["run", path.to_str().unwrap()]);
    assert_one_line_error(&out, "runs[0].controller.gamma_w");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unreadable_file_is_one_clear_line() {
    let out = telerehab(&["run", "/nonexistent/scenario.toml"]);
    assert_one_line_error(&out, "cannot read `/nonexistent/scenario.toml`");
}

#[test]
fn tables_carry_units_integer_counts_and_no_debug_text() {
    let out = telerehab(&["reproduce", "mtdpc-sim2"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |key: &str| {
        text.lines()
            .find(|l| l.split_whitespace().next() == Some(key))
            .unwrap_or_else(|| panic!("`{key}` in:\n{text}"))
            .to_string()
    };
    assert!(line("mean_abs_v.mtdpc.assistive").ends_with("[m/s]"));
    assert!(line("frr.mtdpc.assistive").contains("0.4392 [1]"));
    assert!(line("sop.mtdpc.resistive").ends_with("[N s/m]"));
    assert!(line("min_patient_energy.mtdpc").ends_with("[J]"));
    // Counts are integers, without a unit.
    assert!(line("packets.mtdpc.forward.sent").ends_with(" 18000"));
    // One format: 4 significant digits, no 6-decimal padding.
    assert!(!text.contains("0.000000"), "{text}");

    let out = telerehab(&["reproduce", "projection-experiment"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("Some("), "{text}");
    assert!(text.contains("(diverged at 5.37 s)"), "{text}");
    assert!(text.contains("opposing_samples.projection_on"));
    assert!(
        text.lines()
            .any(|l| l.starts_with("  opposing_samples.projection_on") && l.ends_with(" 1350")),
        "{text}"
    );
    assert!(text.contains("small_gain.verdict") && !text.contains("\"stable\""));
}

#[test]
fn out_says_what_it_wrote_on_stderr_and_json_stays_one_object() {
    let dir = temp_dir("wrote");
    let out = telerehab(&[
        "reproduce",
        "mtdpc-sim3",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let _: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let err = String::from_utf8_lossy(&out.stderr);
    let wrote: Vec<&str> = err.lines().filter(|l| l.starts_with("wrote ")).collect();
    assert_eq!(wrote.len(), 3, "metrics.json and two CSV files: {err}");
    assert!(wrote[0].ends_with("metrics.json"), "{err}");
    for l in wrote {
        assert!(std::path::Path::new(&l["wrote ".len()..]).is_file(), "{l}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn list_names_the_papers_by_key_and_title_in_aligned_columns() {
    let out = telerehab(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("seed 0"), "{text}");
    assert!(text.contains("[mtdpc] Modulated time-domain passivity control"));
    assert!(text.contains("[projection] Projection-based force reflection"));
    // The place in the paper starts in the same column on every reproduction's line.
    let cols: Vec<usize> = text
        .lines()
        .filter(|l| l.starts_with("    mtdpc-") || l.starts_with("    projection-"))
        .map(|l| l.find("sec. ").expect("a place in the paper"))
        .collect();
    assert_eq!(cols.len(), 7, "{text}");
    assert!(cols.iter().all(|&c| c == cols[0]), "{text}");

    let v: serde_json::Value =
        serde_json::from_slice(&telerehab(&["list", "--json"]).stdout).expect("one JSON object");
    let first = &v["reproductions"][0];
    for key in ["name", "source", "scenario", "description"] {
        assert!(first[key].is_string(), "`{key}` kept: {first}");
    }
    assert_eq!(first["paper"], "mtdpc");
}

#[test]
fn top_level_help_describes_the_tool() {
    let out = telerehab(&["--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("tele-rehabilitation"), "{text}");
    assert!(
        !text.contains("I/O for"),
        "not the crate's description: {text}"
    );
    for word in ["reproduce", "session", "stability", "README.md"] {
        assert!(text.contains(word), "`{word}` in: {text}");
    }
}
