//! The three-site mirror-therapy session of \[mirror\] in real processes
//! (`crates/io/sessions/mirror.toml`): the therapist's simulated robot draws squares, the
//! patient's daemon drives the functional and the impaired limbs' robots with the mirror
//! and the GVF, 200 ms round trip, 1 kHz. Checked on the MCAP log: no message lost, the
//! functional limb mirrors the therapist on x, the impaired limb mirrors the functional one,
//! and the therapist's live stiffness commands reach the fixture: the one in bounds applied,
//! the one out of bounds clamped to kappa_max and counted.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::logger::read::read_log;
use telerehab_io::transport::ServiceNames;
use telerehab_io::wire::{ControllerTelemetry, DeviceState, SitePacket, packet_channel};

const SESSION: &str = include_str!("../sessions/mirror.toml");

fn corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

/// Axis `i` of the device's handle relative to its first sample, on the device's time grid
/// resampled at `t` (nearest earlier sample).
fn track(states: &[DeviceState], i: usize, t: &[f64]) -> Vec<f64> {
    let x0 = states[0].x[i];
    let mut j = 0;
    t.iter()
        .map(|&tk| {
            while j + 1 < states.len() && states[j + 1].device_time <= tk {
                j += 1;
            }
            states[j].x[i] - x0
        })
        .collect()
}

#[test]
fn three_robots_mirror_the_therapist_and_take_live_stiffness_commands() {
    let name = unique("mirror");
    let out = out_dir(&name);
    let file = out.join("mirror.toml");
    // Device timeouts widened for this shared 2-core machine (the watchdog's timing is
    // io_watchdog.rs's business, not this test's).
    let text = SESSION.replace("device_timeout = 0.005", "device_timeout = 0.25");
    assert_eq!(text.matches("device_timeout = 0.25").count(), 2);
    std::fs::write(&file, text).unwrap();
    let run = Guard::spawn(&mut session_file_cmd(Some(&file), &name, &out, 12.0, &[]));
    let o = run.wait_output(Duration::from_secs(180));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert!(
        v["messages"]["published_complete"].as_bool().unwrap(),
        "{v}"
    );
    assert_eq!(v["messages"]["lost"], 0, "{v}");
    assert_eq!(v["messages"]["published"], v["messages"]["logged"], "{v}");
    for d in ["device", "device-impaired", "device-therapist"] {
        assert!(v["devices"][d].is_object(), "{d}: {v}");
    }
    // The law's counters: two commands, the second (1000 N/m) clamped to kappa_max.
    let law = &v["processes"]["patient"]["law"];
    assert_eq!(law["kind"], "mirror_patient", "{v}");
    assert_eq!(law["commands_received"], 2, "{law}");
    assert_eq!(law["commands_clamped"], 1, "{law}");
    assert_eq!(law["kappa"], 400.0, "{law}");
    assert_eq!(law["kappa_requested"], 1000.0, "{law}");
    assert_eq!(
        v["processes"]["therapist"]["law"]["stiffness_commands_sent"], 2,
        "{v}"
    );

    let log = read_log(std::path::Path::new(v["log_path"].as_str().unwrap())).unwrap();
    let names = ServiceNames::new(&name);
    let pfl: Vec<DeviceState> = log.decode(&names.device_state("patient")).unwrap();
    let pil: Vec<DeviceState> = log.decode(&names.device_state("impaired")).unwrap();
    let th: Vec<DeviceState> = log.decode(&names.device_state("therapist")).unwrap();
    assert!(pfl.len() > 5000 && pil.len() > 5000 && th.len() > 5000);

    // The stiffness seen by the fixture, in the patient's telemetry: 375 before the first
    // command, 360 after it, 400 (clamped) after the second, the clamped count going to 1.
    let tele: Vec<ControllerTelemetry> = log.decode(&names.telemetry("patient")).unwrap();
    let running: Vec<&ControllerTelemetry> =
        tele.iter().filter(|t| t.therapist_gain > 0.0).collect();
    assert!(running.len() > 5000);
    let at = |a: f64, b: f64| {
        running
            .iter()
            .filter(move |t| t.site_time > a && t.site_time < b)
            .collect::<Vec<_>>()
    };
    for (a, b, kappa, clamped) in [
        (1.0, 3.5, 375.0, 0.0),
        (5.0, 7.5, 360.0, 0.0),
        (9.0, 11.5, 400.0, 1.0),
    ] {
        let w = at(a, b);
        assert!(w.len() > 1000, "{a}-{b} s: {} samples", w.len());
        assert!(
            w.iter()
                .all(|t| t.therapist_gain == kappa && t.credit == clamped),
            "{a}-{b} s: kappa {:?}",
            w.iter().map(|t| t.therapist_gain).collect::<Vec<_>>()
        );
    }
    // Always within the bounds, whatever was requested.
    assert!(
        running
            .iter()
            .all(|t| (350.0..=400.0).contains(&t.therapist_gain))
    );

    // The therapist's packets carry the commands with increasing sequence numbers.
    let from_t: Vec<SitePacket> = log.decode(&names.link("therapist")).unwrap();
    assert!(from_t.iter().all(|p| p.channel == packet_channel::STATE));
    let seqs: Vec<u64> = from_t.iter().map(|p| p.command_seq).collect();
    assert!(seqs.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(*seqs.last().unwrap(), 2);

    // The mirror: on x (lateral) the functional limb moves opposite to the therapist, on y
    // with it; the impaired limb mirrors the functional one. One common time grid from 1 s.
    let t: Vec<f64> = (0..900).map(|k| 1.0 + 0.01 * k as f64).collect();
    let (tx, ty) = (track(&th, 0, &t), track(&th, 1, &t));
    let (fx, fy) = (track(&pfl, 0, &t), track(&pfl, 1, &t));
    let (px, py) = (track(&pil, 0, &t), track(&pil, 1, &t));
    let span = |x: &[f64]| {
        x.iter().cloned().fold(f64::MIN, f64::max) - x.iter().cloned().fold(f64::MAX, f64::min)
    };
    assert!(
        span(&tx) > 0.05,
        "the therapist draws: x span {} m",
        span(&tx)
    );
    assert!(span(&fx) > 0.02 && span(&px) > 0.02, "the limbs move");
    let c = [
        corr(&tx, &fx),
        corr(&ty, &fy),
        corr(&fx, &px),
        corr(&fy, &py),
    ];
    println!(
        "corr(T,PFL) x {:.3} y {:.3}; corr(PFL,PIL) x {:.3} y {:.3}",
        c[0], c[1], c[2], c[3]
    );
    assert!(
        c[0] < -0.8 && c[1] > 0.8,
        "PFL mirrors the therapist: {c:?}"
    );
    assert!(c[2] < -0.8 && c[3] > 0.8, "PIL mirrors the PFL: {c:?}");
}
