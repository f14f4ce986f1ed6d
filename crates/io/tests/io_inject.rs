//! Malformed, wrong-version, stale, duplicated and NaN-carrying packets injected by a test
//! publisher into a running patient daemon are rejected and counted; none reaches the
//! controller and the loop keeps running.

mod io_common;

use std::time::Duration;

use io_common::*;
use telerehab_io::daemon::DaemonStats;
use telerehab_io::transport::{self, ServiceNames, WirePublisher, WireSubscriber};
use telerehab_io::wire::{
    ControllerTelemetry, SitePacket, controller_state, packet_channel, session_id,
};

#[test]
fn injected_bad_packets_are_rejected_counted_and_never_reach_the_controller() {
    let name = unique("inject");
    let out = out_dir(&name);
    let names = ServiceNames::new(&name);
    let sid = session_id(&name);
    let node = transport::node("io-inject-test").unwrap();
    let mut tele =
        WireSubscriber::<ControllerTelemetry>::new(&node, &names.telemetry("patient"), sid, 1)
            .unwrap();
    let mut inj = WirePublisher::<SitePacket>::new(&node, &names.link("therapist"), sid).unwrap();

    let stats_path = out.join("patient.json");
    let cfg = format!(
        "session = \"{name}\"\nrole = \"patient\"\nstats_path = \"{}\"\n[controller]\nkind = \"mtdpc\"\nxi_p = 8.05\nxi_r = 1.05\ngamma_w = 0.7\nmax_force = 30.0\n",
        stats_path.display()
    );
    std::fs::write(out.join("patient.toml"), cfg).unwrap();
    let device = spawn_device(&name);
    let daemon = spawn_daemon(&out.join("patient.toml"));
    // Give both processes time to open their ports.
    std::thread::sleep(Duration::from_millis(700));

    let mut template = SitePacket {
        dof: 1,
        channel: packet_channel::FORCE,
        ..Default::default()
    };
    template.header = inj.next_header();
    let mut seq = 0u64;
    let mut injected = [0u32; 6];
    let mut telemetry = Vec::new();
    for i in 0..1500u64 {
        let mut p = template;
        p.header.seq = seq;
        p.force[0] = 2.0;
        inj.publish_raw(&p).unwrap();
        seq += 1;
        if i % 50 == 25 {
            let kind = (i / 50) as usize % 6;
            let mut b = template;
            b.header.seq = seq;
            b.force[0] = 2.0;
            match kind {
                0 => b.header.version = 99,
                1 => b.header.seq = seq - 3,
                2 => b.header.seq = seq - 1,
                3 => b.force[0] = f64::NAN,
                4 => b.dof = 9,
                _ => b.header.session_id ^= 1,
            }
            inj.publish_raw(&b).unwrap();
            injected[kind] += 1;
        }
        std::thread::sleep(Duration::from_millis(1));
        while let Some(t) = tele.receive_raw().unwrap() {
            telemetry.push(t);
        }
    }
    assert_eq!(injected, [5; 6]);
    std::thread::sleep(Duration::from_millis(100));
    daemon.signal(Signal::Terminate);
    let o = daemon.wait_output(Duration::from_secs(20));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    while let Some(t) = tele.receive_raw().unwrap() {
        telemetry.push(t);
    }
    drop(device);

    let stats: DaemonStats =
        serde_json::from_str(&std::fs::read_to_string(&stats_path).unwrap()).unwrap();
    let rx = stats.peer_rx;
    assert_eq!(rx.wrong_version, 5);
    assert_eq!(rx.stale, 5);
    assert_eq!(rx.duplicate, 5);
    assert_eq!(rx.non_finite, 5);
    assert_eq!(rx.malformed, 10);
    assert_eq!(rx.accepted, 1500);
    assert_eq!(rx.gaps, 0);

    // The controller only ever saw finite, good forces, and the loop kept running.
    assert!(telemetry.len() > 1000, "telemetry {}", telemetry.len());
    for w in telemetry.windows(2) {
        assert_eq!(w[1].header.seq, w[0].header.seq + 1, "telemetry gap");
    }
    assert!(
        telemetry
            .iter()
            .all(|t| t.force_in[0].is_finite() && t.force_out[0].is_finite())
    );
    assert!(
        telemetry
            .iter()
            .all(|t| t.force_in[0] == 0.0 || t.force_in[0] == 2.0)
    );
    assert!(
        telemetry
            .iter()
            .any(|t| t.state == controller_state::RUNNING)
    );
    let last = telemetry.last().unwrap();
    assert_eq!(last.rejected_version, 5);
    assert_eq!(last.rejected_non_finite, 5);
    assert!(stats.timing.iterations >= telemetry.len() as u64);
}
