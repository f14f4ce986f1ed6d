//! `telerehab ident impedance` on the MCAP log of a real session (the shipped simulated
//! session: device, two daemons, logger as separate processes), and on damaged logs: the
//! command reads the channel the core identifier needs, gives the core's own numbers, and
//! fails with one named line (never a panic) on bad input.

mod io_common;

use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

use io_common::*;
use telerehab_core::ident::{IdentConfig, IdentScratch, identify_axis};
use telerehab_io::logger::read::{read_columns, read_truncated};

fn ident(args: &[&str]) -> Output {
    std::process::Command::new(telerehab())
        .args(["ident", "impedance"])
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A clean failure: the exit code, one `telerehab: error:` line, no panic.
fn assert_clean_error(o: &Output, code: i32, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    let errors: Vec<&str> = e.lines().filter(|l| l.contains("error:")).collect();
    assert_eq!(errors.len(), 1, "{e}");
    assert!(errors[0].starts_with("telerehab: error: "), "{e}");
    for n in needles {
        assert!(errors[0].contains(n), "`{n}` not in: {e}");
    }
}

/// Runs the shipped session for 8 s with its logger; returns the log's path.
fn session_log(tag: &str) -> PathBuf {
    let name = unique(tag);
    let out = out_dir(&name);
    let run = Guard::spawn(&mut session_cmd(&name, &out, 8.0, &["--no-rt"]));
    let o = run.wait_output(Duration::from_secs(120));
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    PathBuf::from(v["log_path"].as_str().unwrap())
}

/// The core identifier on the log's columns, read independently of the command.
fn core_on_columns(
    log: &Path,
) -> (
    Result<telerehab_core::ident::AxisIdentification, String>,
    f64,
) {
    let cols = read_columns(log).unwrap();
    let (topic, c) = cols
        .iter()
        .find(|(t, _)| t.ends_with("/patient/device/state"))
        .unwrap();
    let x = &c["x[0]"];
    let f = &c["wrench[0]"];
    let t = &c["device_time"];
    assert!(x.len() > 5000, "{topic}: {} samples", x.len());
    // The documented sample period (`Recording::dt`): the median of the `device_time`
    // steps, unrounded. A rounded mean can be an ulp away from it, and that once moved M
    // by 2.3e-8 in CI: the identifier must get the same period as the command's.
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let cfg = IdentConfig::paper(dt).unwrap();
    let n = x.len();
    let mut bufs = vec![vec![0.0; n]; 5];
    let mut onsets = vec![0usize; 64];
    let [p, ff, v, a, pw] = &mut bufs[..] else {
        unreachable!()
    };
    let mut s = IdentScratch {
        p,
        f: ff,
        v,
        a,
        power: pw,
        onsets: &mut onsets,
    };
    (
        identify_axis(x, f, &cfg, &mut s).map_err(|e| e.to_string()),
        cfg.dt,
    )
}

#[test]
fn a_session_log_is_identified_as_the_core_identifies_its_columns_and_damage_is_named() {
    let log = session_log("identlog");
    let l = log.to_str().unwrap();

    // The shipped session has one device, the patient's: the default site is refused,
    // naming the flag and the sites the log has.
    assert_clean_error(&ident(&[l]), 3, &["--site `therapist`", "patient"]);
    assert_clean_error(
        &ident(&[l, "--site", "patient", "--axis", "3"]),
        2,
        &["--axis 3"],
    );
    assert_clean_error(
        &ident(&[l, "--site", "patient", "--p-on", "-1"]),
        2,
        &["--p-on"],
    );
    assert_clean_error(
        &ident(&[l, "--site", "patient", "--fc", "900"]),
        2,
        &["--fc"],
    );

    // The real log: the command's numbers are the core's on the same columns.
    let o = ident(&[l, "--site", "patient", "--json"]);
    let (core, dt) = core_on_columns(&log);
    match core {
        Ok(id) => {
            assert!(o.status.success(), "{}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["dt"].as_f64().unwrap(), dt, "{v}");
            assert!(
                v["topic"]
                    .as_str()
                    .unwrap()
                    .ends_with("/patient/device/state")
            );
            assert_eq!(v["truncated"], false);
            assert_eq!(v["onsets"].as_u64().unwrap() as usize, id.onsets);
            assert_eq!(v["nb_tot"].as_u64().unwrap() as usize, id.nb_tot);
            let best = id.best();
            assert_eq!(v["nb_pos"].as_u64().unwrap() as usize, best.nb_pos);
            for (key, want) in ["m", "b", "k"].iter().zip(best.mean) {
                let got = v[key].as_f64().unwrap();
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs(),
                    "{key}: {got} vs {want}"
                );
            }
            // One row per complete push; the positive ones are those the mean is made of.
            let pushes = v["pushes"].as_array().unwrap();
            assert_eq!(pushes.len(), id.nb_tot);
            let pos: Vec<&serde_json::Value> =
                pushes.iter().filter(|p| p["positive"] == true).collect();
            assert_eq!(pos.len(), best.nb_pos);
            let mean_m =
                pos.iter().map(|p| p["m"].as_f64().unwrap()).sum::<f64>() / pos.len() as f64;
            assert!((mean_m - best.mean[0]).abs() <= 1e-9 * best.mean[0].abs());
            assert_eq!(v["windows"].as_array().unwrap().len(), id.n_windows);
            // The text form has one line per push.
            let o = ident(&[l, "--site", "patient"]);
            assert!(o.status.success());
            let text = String::from_utf8_lossy(&o.stdout);
            assert!(text.contains("identified: M = "), "{text}");
            // One line per complete push, and the window table every 50 ms (19 rows).
            let push_rows = text
                .lines()
                .skip_while(|l| !l.starts_with("push "))
                .skip(1)
                .take_while(|l| !l.starts_with("windows"))
                .count();
            assert_eq!(push_rows, id.nb_tot, "{text}");
            let rows = text
                .lines()
                .skip_while(|l| !l.starts_with("windows"))
                .skip(1)
                .take_while(|l| !l.starts_with("identified"))
                .count();
            assert_eq!(rows, id.n_windows.div_ceil(5), "{text}");
        }
        Err(e) => {
            // The session's pushes may not give a feasible window: then the same failure,
            // one line, exit 1.
            assert_clean_error(&o, 1, &["/patient/device/state"]);
            assert!(stderr(&o).contains(&e), "{} vs {e}", stderr(&o));
        }
    }

    // Damaged files: a clean error or a warned partial read, never a panic.
    let bytes = std::fs::read(&log).unwrap();
    let dir = log.parent().unwrap();
    let write = |name: &str, b: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    let garbage: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    for (name, b) in [("garbage.mcap", &garbage[..]), ("empty.mcap", &[][..])] {
        let p = write(name, b);
        assert_clean_error(
            &ident(&[p.to_str().unwrap(), "--site", "patient"]),
            3,
            &[name, "not a readable MCAP log"],
        );
    }
    assert_clean_error(
        &ident(&["/nonexistent/telerehab/x.mcap"]),
        3,
        &["/nonexistent/telerehab/x.mcap"],
    );
    // Cut short (a crashed logger): read up to the last complete chunk, with a warning.
    let half = write("half.mcap", &bytes[..bytes.len() / 2]);
    let o = ident(&[half.to_str().unwrap(), "--site", "patient", "--json"]);
    let e = stderr(&o);
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains("warning:") && e.contains("incomplete"), "{e}");
    match o.status.code() {
        Some(0) => {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["truncated"], true);
        }
        _ => assert_clean_error(&o, o.status.code().unwrap_or(-1), &[]),
    }
    // Cut to less than one longest window of samples: too few samples, named.
    let short_cut = (1..bytes.len() / 16)
        .map(|i| i * 16)
        .find(|&n| {
            let p = write("probe.mcap", &bytes[..n]);
            read_truncated(&p).is_ok_and(|c| {
                c.topics
                    .iter()
                    .find(|(t, _)| t.ends_with("/patient/device/state"))
                    .is_some_and(|(_, m)| !m.is_empty() && m.len() < 1000)
            })
        })
        .expect("a cut with a few hundred states");
    let short = write("short.mcap", &bytes[..short_cut]);
    assert_clean_error(
        &ident(&[short.to_str().unwrap(), "--site", "patient"]),
        3,
        &["samples", "needs more than"],
    );
    // Bytes flipped inside the data: CRCs catch it; still no panic.
    let mut flipped = bytes.clone();
    for b in &mut flipped[bytes.len() / 3..bytes.len() / 3 + 64] {
        *b ^= 0xa5;
    }
    let p = write("flipped.mcap", &flipped);
    let o = ident(&[p.to_str().unwrap(), "--site", "patient"]);
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    assert!(matches!(o.status.code(), Some(0 | 1 | 3)), "{}", stderr(&o));
}
