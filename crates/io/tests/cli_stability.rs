//! `telerehab stability l1|small-gain` end to end.

use std::process::Command;

fn telerehab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_telerehab"))
        .args(args)
        .output()
        .expect("telerehab runs")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn l1_of_the_seeds_patient_admittance_is_one_fortieth() {
    let v = json(&telerehab(&[
        "stability",
        "l1",
        "--num",
        "1 0",
        "--den",
        "80 5",
        "--json",
    ]));
    assert!((v["l1"].as_f64().unwrap() - 0.025).abs() < 1e-10);
    assert_eq!(v["bounded"], true);
}

#[test]
fn l1_of_an_integrator_is_null_and_unbounded() {
    let v = json(&telerehab(&[
        "stability",
        "l1",
        "--num",
        "35 2",
        "--den",
        "1 0",
        "--json",
    ]));
    assert_eq!(v["l1"], serde_json::Value::Null);
    assert_eq!(v["bounded"], false);
    let text = telerehab(&["stability", "l1", "--num", "35 2", "--den", "1 0"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("integrator"));
}

#[test]
fn small_gain_says_not_provable_for_35_plus_2_over_s_and_stable_for_35() {
    let v = json(&telerehab(&[
        "stability",
        "small-gain",
        "--hs-num",
        "35 2",
        "--hs-den",
        "1 0",
        "--zp-num",
        "80 5",
        "--zp-den",
        "1 0",
        "--json",
    ]));
    assert_eq!(v["verdict"], "not_provable");
    assert_eq!(v["product"], serde_json::Value::Null);
    assert!(v["reason"].as_str().unwrap().contains("H_s"));
    let v = json(&telerehab(&[
        "stability",
        "small-gain",
        "--hs-num",
        "35",
        "--hs-den",
        "1",
        "--zp-num",
        "80 5",
        "--zp-den",
        "1 0",
        "--json",
    ]));
    assert_eq!(v["verdict"], "stable");
    assert!((v["product"].as_f64().unwrap() - 0.875).abs() < 1e-9);
}

#[test]
fn negative_coefficients_are_accepted() {
    let v = json(&telerehab(&[
        "stability",
        "l1",
        "--num",
        "-4",
        "--den",
        "1 -1",
        "--json",
    ]));
    assert_eq!(v["bounded"], false);
}

#[test]
fn malformed_coefficient_lists_give_one_line_and_a_non_zero_exit() {
    for args in [
        &["stability", "l1", "--num", "1 x", "--den", "1 1"][..],
        &["stability", "l1", "--num", "1", "--den", ""][..],
        &["stability", "l1", "--num", "1", "--den", "0 0"][..],
        &[
            "stability",
            "small-gain",
            "--hs-num",
            "1",
            "--hs-den",
            "1",
            "--zp-num",
            "nan",
            "--zp-den",
            "1",
        ][..],
    ] {
        let out = telerehab(args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.starts_with("telerehab: error:"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn l1_text_leads_with_the_certified_enclosure() {
    let out = telerehab(&["stability", "l1", "--num", "1 0", "--den", "80 5"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let rest = text
        .strip_prefix("||H||_1 in [")
        .unwrap_or_else(|| panic!("enclosure first: {text}"));
    let (lo, rest) = rest.split_once(", ").unwrap();
    let (hi, _) = rest.split_once(']').unwrap();
    let (lo, hi): (f64, f64) = (lo.parse().unwrap(), hi.parse().unwrap());
    // The exact norm of s / (80 s + 5) is 1/40.
    assert!(lo <= 0.025 && 0.025 <= hi && hi - lo < 1e-3, "{text}");
    assert!(text.len() < 120, "readable numbers: {text}");

    let out = telerehab(&[
        "stability",
        "small-gain",
        "--hs-num",
        "35",
        "--hs-den",
        "1",
        "--zp-num",
        "80 5",
        "--zp-den",
        "1 0",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("product in ["), "{text}");
    assert!(text.contains("stable ([projection] eq. (15))"), "{text}");
    assert!(!text.contains("seed"), "{text}");
}
