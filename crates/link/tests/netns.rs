//! The site link with real processes in two network namespaces (or on loopback where
//! namespaces cannot be made, see `sites`): each site runs its bridge over mutual TLS, the
//! patient site a probe publishing link packets at 1 kHz, the therapist site an echo. What
//! crosses is checked against the same validator the daemons use; peers with a missing or
//! foreign certificate, or a certificate for another site, must get nothing through.
//! Latencies are printed (the numbers), never asserted.

mod sites;

use std::time::Duration;

use serde_json::Value;
use sites::{Proc, Sites, last_json};

const UP: Duration = Duration::from_secs(20);

fn n(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

/// Starts both bridges and waits until each sees its peer.
fn bridges(s: &Sites, session: &str, extra: &[&str]) -> (Proc, Proc) {
    let t = s.bridge(&s.therapist, session, extra);
    assert!(
        t.wait_for("zenoh open", UP),
        "therapist bridge: {}",
        t.stderr()
    );
    let p = s.bridge(&s.patient, session, extra);
    assert!(
        p.wait_for("peers connected: 1", UP),
        "patient bridge: {}",
        p.stderr()
    );
    assert!(
        t.wait_for("peers connected: 1", UP),
        "therapist bridge: {}",
        t.stderr()
    );
    (p, t)
}

#[test]
fn a_healthy_link_keeps_every_header_and_accounts_for_every_packet() {
    let s = Sites::new("healthy");
    let session = "nslink";
    s.certs(session);
    // A fallback period of 10 s: the bridges forward only because the probe and the echo
    // wake them (as a daemon does), never because they looked.
    let (pb, tb) = bridges(&s, session, &["--poll-us", "10000000"]);
    let udp = format!("{}:{}", s.therapist.addr, s.port + 1);
    let echo = sites::spawn(
        &s.therapist,
        "echo",
        &[
            "echo",
            "--session",
            session,
            "--site",
            "therapist",
            "--udp",
            &udp,
        ],
    );
    assert!(echo.wait_for("", Duration::from_millis(300)));
    std::thread::sleep(Duration::from_millis(300));
    let count = "3000";
    let probe = sites::spawn(
        &s.patient,
        "probe",
        &[
            "probe",
            "--session",
            session,
            "--site",
            "patient",
            "--rate",
            "1000",
            "--count",
            count,
            "--udp",
            &udp,
        ],
    );
    let report = last_json(&probe.wait(Duration::from_secs(60)));
    let echo_err_path = echo.err.clone();
    echo.stop();
    let echo_err = std::fs::read_to_string(echo_err_path).unwrap_or_default();
    let ps = last_json(&pb.stop());
    let ts = last_json(&tb.stop());
    eprintln!(
        "mode: {}",
        if s.netns {
            "two network namespaces (veth)"
        } else {
            "loopback"
        }
    );
    eprintln!("probe: {report}");
    eprintln!("patient bridge: {ps}\ntherapist bridge: {ts}\necho: {echo_err}");

    let link = &report["link"];
    assert_eq!(n(&link["sent"]), 3000, "{report}");
    // The link drops rather than queues (congestion control `Drop`). On this shared, loaded
    // 2-core VM 0.2-5 % of the samples were dropped inside zenoh (the plain UDP echo lost up
    // to 0.3 % in the same runs), so the loss is printed, not asserted; every sample is
    // accounted for on both sides of each bridge below, and each loss shows as a gap.
    eprintln!("lost on the link: {} of 3000", n(&link["lost"]));
    // Every echo passed the daemons' validator: right session, one epoch, no duplicate, no
    // stale sample: session id, epoch and sequence crossed unchanged.
    assert_eq!(
        n(&link["validator"]["accepted"]),
        n(&link["echoed"]),
        "{report}"
    );
    assert_eq!(
        n(&link["validator"]["stale"]) + n(&link["validator"]["duplicate"]),
        0
    );
    // The echo found each probe's header sequence equal to the sequence the probe wrote
    // in its payload.
    assert!(echo_err.contains(" 0 header mismatches"), "{echo_err}");
    // Send stamps crossed unchanged: the one-way time from them is positive and below the
    // round trip (a rewritten stamp would give ~0 or garbage).
    if s.netns {
        let ow = link["one_way_shared_clock_us"]["p50"].as_f64().unwrap();
        let rtt = link["rtt_us"]["p50"].as_f64().unwrap();
        assert!(ow > 0.0 && ow < rtt, "one way {ow} us, round trip {rtt} us");
    }
    // iceoryx2 -> zenoh loses nothing at the sending bridge, and zenoh -> iceoryx2 nothing
    // at the receiving one: all 3000 probes were put, and what each receiving bridge
    // published is what its local reader got.
    let from_p = "telerehab/nslink/link/from_patient";
    let from_t = "telerehab/nslink/link/from_therapist";
    assert_eq!(n(&ps["sent"][from_p]), 3000, "{ps}");
    let echoed_by_echo: u64 = echo_err
        .split_whitespace()
        .nth(3)
        .and_then(|w| w.parse().ok())
        .unwrap_or(u64::MAX);
    assert_eq!(
        n(&ts["received"][from_p]),
        echoed_by_echo,
        "{ts} / {echo_err}"
    );
    assert_eq!(n(&ts["sent"][from_t]), echoed_by_echo, "{ts}");
    assert_eq!(n(&ps["received"][from_t]), n(&link["echoed"]), "{ps}");
    // Woken, not polling: with a 10 s fallback, the packets a bridge forwarded at its own
    // deadlines (its 20 ms peer checks) are a few percent at most; a publisher whose
    // notification never reached the bridge would leave them all to those deadlines.
    for b in [&ps, &ts] {
        let (woken, fallback) = (n(&b["link_sent_on_wake"]), n(&b["link_sent_on_fallback"]));
        eprintln!("forwarded on a wake-up {woken}, at a deadline {fallback}");
        assert!(woken > 0 && fallback * 10 < woken, "{b}");
    }
    for b in [&ps, &ts] {
        assert_eq!(
            n(&b["dropped_in"]) + n(&b["dropped_out"]) + n(&b["put_failed"]),
            0,
            "{b}"
        );
    }
}

/// A daemon that catches up after a stall publishes many link packets at once. The bridge
/// must carry such a burst whole: 100 packets back to back with one wake-up, twenty times,
/// through both bridges and back. (A bridge that put a whole burst on zenoh's thread
/// without letting zenoh send in between found zenoh's 16-batch queue full, waited on the
/// thread that empties it, and dropped: 1680 of 2000 lost when tried.)
#[test]
fn a_burst_of_link_packets_crosses_whole() {
    let s = Sites::new("burst");
    let session = "nsburst";
    s.certs(session);
    let (pb, tb) = bridges(&s, session, &["--poll-us", "10000000"]);
    let (echo, probe) = echo_and_probe(
        &s,
        session,
        &["--rate", "50", "--count", "2000", "--burst", "100"],
    );
    let report = last_json(&probe.wait(Duration::from_secs(60)));
    echo.stop();
    let ps = last_json(&pb.stop());
    let ts = last_json(&tb.stop());
    eprintln!("probe: {report}\npatient bridge: {ps}\ntherapist bridge: {ts}");
    let link = &report["link"];
    assert_eq!(n(&link["sent"]), 2000, "{report}");
    assert_eq!(n(&link["lost"]), 0, "{report}");
    assert_eq!(n(&link["validator"]["gaps"]), 0, "{report}");
    for b in [&ps, &ts] {
        assert_eq!(n(&b["put_failed"]) + n(&b["dropped_out"]), 0, "{b}");
    }
}

/// An echo at the therapist's site, then (300 ms later) a probe at the patient's with
/// `probe_args` (`--count N`, ...; 1 kHz unless `--rate`).
fn echo_and_probe(s: &Sites, session: &str, probe_args: &[&str]) -> (sites::Proc, sites::Proc) {
    let echo = sites::spawn(
        &s.therapist,
        "echo",
        &["echo", "--session", session, "--site", "therapist"],
    );
    std::thread::sleep(Duration::from_millis(300));
    let args = [
        &["probe", "--session", session, "--site", "patient"][..],
        probe_args,
    ]
    .concat();
    let probe = sites::spawn(&s.patient, "probe", &args);
    (echo, probe)
}

/// `telerehab link zping` (what `link bench` compares the bridges with): zenoh alone, with
/// the bridges' security and access control, carries the pings between the sites and back.
#[test]
fn zenoh_alone_carries_the_pings_between_the_sites() {
    let s = Sites::new("zping");
    let session = "nszping";
    s.certs(session);
    let pong = s.link_process(&s.therapist, session, "zping", &["--pong"]);
    assert!(pong.wait_for("zenoh open", UP), "{}", pong.stderr());
    let ping = s.link_process(&s.patient, session, "zping", &["--count", "300"]);
    let v = last_json(&ping.wait(Duration::from_secs(60)));
    pong.stop();
    eprintln!("zping: {v}");
    let z = &v["zenoh"];
    assert_eq!(n(&z["sent"]), 300, "{v}");
    // Every ping came back but a few a loaded machine may drop (express, drop on
    // congestion), each with a positive round trip.
    assert!(n(&z["echoed"]) >= 290, "{v}");
    assert_eq!(n(&z["lost"]), 300 - n(&z["echoed"]), "{v}");
    assert!(z["rtt_us"]["p50"].as_f64().unwrap() > 0.0, "{v}");
}

#[test]
fn without_the_bridges_nothing_crosses_between_the_sites() {
    // The sites share no iceoryx2 root: an echo at the therapist site never sees the
    // patient's probes unless bridges carry them.
    let s = Sites::new("isolated");
    let session = "nsiso";
    let (echo, probe) = echo_and_probe(&s, session, &["--count", "300"]);
    let report = last_json(&probe.wait(Duration::from_secs(30)));
    drop(echo);
    assert_eq!(n(&report["link"]["sent"]), 300, "{report}");
    assert_eq!(n(&report["link"]["echoed"]), 0, "{report}");
}

/// A zenoh peer that is not the patient's bridge: opens `TRL_ROGUE_CONFIG` (JSON5), puts
/// link packets of the session on the patient's key for `TRL_ROGUE_MS`, and prints the most
/// peers it ever had. Run by the tests inside the patient's site; ignored on its own.
#[test]
#[ignore]
fn rogue_peer() {
    use telerehab_io::wire::{Header, PROTOCOL_VERSION, SitePacket, Wire, kind, session_id};
    use zenoh::Wait;
    let Ok(cfg) = std::env::var("TRL_ROGUE_CONFIG") else {
        return;
    };
    let key = std::env::var("TRL_ROGUE_KEY").unwrap();
    let ms: u64 = std::env::var("TRL_ROGUE_MS").unwrap().parse().unwrap();
    let config = zenoh::Config::from_json5(&std::fs::read_to_string(cfg).unwrap()).unwrap();
    let z = zenoh::open(config).wait().unwrap();
    let publ = z.declare_publisher(key).wait().unwrap();
    let sid = session_id(&std::env::var("TRL_ROGUE_SESSION").unwrap());
    let mut peers_max = 0;
    for i in 0..ms {
        let p = SitePacket {
            header: Header {
                version: PROTOCOL_VERSION,
                kind: kind::SITE_PACKET,
                session_id: sid,
                epoch: 99,
                seq: i,
                stamp_ns: 0,
                reserved: 0,
            },
            dof: 1,
            ..Default::default()
        };
        let _ = publ.put(p.as_bytes().to_vec()).wait();
        if i % 20 == 0 {
            peers_max = peers_max.max(z.info().peers_zid().wait().count());
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    println!("{}", serde_json::json!({ "peers_max": peers_max }));
}

/// Runs [`rogue_peer`] in the patient's site with `tls` as its TLS section.
fn rogue(s: &Sites, session: &str, key: &str, tls: Value) -> Value {
    let cfg = serde_json::json!({
        "mode": "peer",
        "connect": { "endpoints": [s.secure_endpoint()], "timeout_ms": -1,
                     "exit_on_failure": false,
                     "retry": { "period_init_ms": 100, "period_max_ms": 200 } },
        "scouting": { "multicast": { "enabled": false }, "gossip": { "enabled": false } },
        "transport": { "link": { "tls": tls } },
    });
    let path = s
        .patient
        .dir
        .join(format!("rogue-{}.json5", key.len() ^ tls.to_string().len()));
    std::fs::create_dir_all(&s.patient.dir).unwrap();
    std::fs::write(&path, cfg.to_string()).unwrap();
    let exe = std::env::current_exe().unwrap();
    let out = s
        .patient
        .command(exe.to_str().unwrap())
        .args([
            "rogue_peer",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("TRL_ROGUE_CONFIG", &path)
        .env("TRL_ROGUE_KEY", key)
        .env("TRL_ROGUE_MS", "2000")
        .env("TRL_ROGUE_SESSION", session)
        .output()
        .unwrap();
    let v = last_json(&String::from_utf8_lossy(&out.stdout));
    assert!(
        v.is_object(),
        "rogue: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    v
}

#[test]
fn peers_without_a_valid_certificate_for_the_site_are_refused() {
    let s = Sites::new("refused");
    let session = "nsrefuse";
    s.certs(session);
    // Another clinic's CA, and this CA's certificates for another session and for a
    // site's wrong role.
    let other_ca = s.certs.parent().unwrap().join("other-ca");
    s.extra_certs(&other_ca, &["patient.nsrefuse"]);
    s.extra_certs(&s.certs, &["patient.othersession", "observer.nsrefuse"]);
    let tb = s.bridge(&s.therapist, session, &[]);
    assert!(tb.wait_for("zenoh open", UP), "{}", tb.stderr());
    let key = "telerehab/nsrefuse/link/from_patient";
    let ca = s.cert("ca", "pem");
    let with = |dir: &std::path::Path, cn: &str| {
        let c = dir.join(format!("{cn}.pem")).display().to_string();
        let k = dir.join(format!("{cn}.key")).display().to_string();
        serde_json::json!({ "root_ca_certificate": ca, "connect_certificate": c,
                            "connect_private_key": k, "verify_name_on_connect": true })
    };
    // 1. No client certificate at all: the TLS handshake fails (mutual TLS).
    let none = rogue(
        &s,
        session,
        key,
        serde_json::json!({ "root_ca_certificate": ca }),
    );
    // 2. A certificate of another CA, with the right common name.
    let foreign = rogue(&s, session, key, with(&other_ca, "patient.nsrefuse"));
    // 3. This CA's certificate, but for another session: connected, yet the access control
    //    lets nothing through.
    let other_session = rogue(&s, session, key, with(&s.certs, "patient.othersession"));
    // 4. This CA's certificate for an observer, trying to publish the patient's direction.
    let observer = rogue(&s, session, key, with(&s.certs, "observer.nsrefuse"));
    let ts = last_json(&tb.stop());
    eprintln!(
        "no cert: {none}\nforeign CA: {foreign}\nother session: {other_session}\nobserver: {observer}\ntherapist bridge: {ts}"
    );
    assert_eq!(
        n(&none["peers_max"]),
        0,
        "no client certificate was accepted"
    );
    assert_eq!(
        n(&foreign["peers_max"]),
        0,
        "a foreign CA's certificate was accepted"
    );
    // Nothing any rogue published reached the therapist site's iceoryx2 services.
    assert_eq!(n(&ts["received"][key]), 0, "{ts}");
    assert_eq!(
        n(&ts["dropped_in"]),
        0,
        "the access control, not the bridge, stopped them: {ts}"
    );
    // The refusals are counted at the bridge (no certificate, another CA's: each retried
    // every 100-200 ms for 2 s), with zenoh's reason.
    assert!(n(&ts["handshakes_failed"]) >= 2, "{ts}");
    assert!(
        ts["handshake_failure_reasons"]
            .as_object()
            .unwrap()
            .keys()
            .any(|r| r.to_lowercase().contains("certificate")),
        "{ts}"
    );
    // Only the CA-signed rogues got a transport at all (and nothing through it).
    assert!(n(&ts["peer_up"]) <= 2, "{ts}");
}

/// A 2 s cut, longer than the 0.5 s lease: the patient bridge reconnects by itself. (Over
/// zenoh's TLS-over-TCP link, `TELEREHAB_LINK_TEST_TRANSPORT=tls`, it recovered in one of
/// two runs here; over QUIC in every run.)
#[test]
fn a_cut_link_comes_back_by_itself() {
    let s = Sites::new("cut");
    if !s.netns {
        eprintln!("NOTE: skipped: cutting the link needs the two namespaces (root)");
        return;
    }
    let session = "nscut";
    s.certs(session);
    let (pb, tb) = bridges(&s, session, &["--lease-ms", "500"]);
    let (echo, probe) = echo_and_probe(&s, session, &["--count", "6000"]);
    std::thread::sleep(Duration::from_secs(2));
    s.link_up(false);
    std::thread::sleep(Duration::from_secs(2));
    s.link_up(true);
    let report = last_json(&probe.wait(Duration::from_secs(60)));
    drop(echo);
    let ps = last_json(&pb.stop());
    let ts = last_json(&tb.stop());
    eprintln!("probe: {report}\npatient bridge: {ps}\ntherapist bridge: {ts}");
    let link = &report["link"];
    // The 2 s cut lost packets (a lease of 0.5 s: the session was declared dead)...
    assert!(n(&link["lost"]) > 0, "{report}");
    // ...and the link came back without anyone restarting anything: the patient bridge
    // reconnected, and the last probes were echoed.
    assert!(n(&ps["peer_up"]) >= 2, "{ps}");
    assert!(n(&link["last_echoed_seq"]) >= 5900, "{report}");
    eprintln!(
        "cut 2 s: longest silence at the probe {} ms",
        link["max_silence_ms"]
    );
}
