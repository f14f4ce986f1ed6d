//! A counting global allocator checks what the daemon's loop allocates after
//! construction: a whole site iteration (`Site::iterate`, patient and therapist, with a
//! watchdog trip and recovery) allocates nothing, and piece by piece: iceoryx2 receive of
//! the wire payloads, receiver validation, the emulated network, the watchdog and the
//! timing statistics allocate nothing, and neither do the four publishes: iceoryx2 0.10 creates a small shared state per
//! loaned sample, which our service flavour keeps in a fixed slot pool
//! (`transport::pooled_rc`) instead of a heap `Rc`.

// The counting allocator shared with the workspace-level allocation tests.
#[path = "../../../tests/common/mod.rs"]
mod common;

use common::bytes_allocated_by;
use std::sync::Mutex;
use telerehab_io::daemon::config::DaemonConfig;
use telerehab_io::daemon::netem::{ChannelConfig, DelayLine, DelayProfile};
use telerehab_io::daemon::site::{Next, Site};
use telerehab_io::daemon::timing::LoopTiming;
use telerehab_io::daemon::watchdog::{Watchdog, WatchdogConfig};
use telerehab_io::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock};
use telerehab_io::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, packet_channel, session_id,
};

/// The slot pool is process-wide: the tests of this file run one at a time so that one's
/// loans never show in the other's `slots_in_use`.
static SERIAL: Mutex<()> = Mutex::new(());

#[test]
fn a_loop_iteration_allocates_nothing_after_construction() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let name = format!("noalloc_{}", std::process::id());
    let names = ServiceNames::new(&name);
    let sid = session_id(&name);
    let node = transport::node("io-no-alloc").unwrap();
    let mut state_pub =
        WirePublisher::<DeviceState>::new(&node, &names.device_state("patient"), sid).unwrap();
    let mut state_sub =
        WireSubscriber::<DeviceState>::new(&node, &names.device_state("patient"), sid, 5_000_000)
            .unwrap();
    let mut cmd_pub =
        WirePublisher::<DeviceCommand>::new(&node, &names.device_command("patient"), sid).unwrap();
    let mut pkt_pub =
        WirePublisher::<SitePacket>::new(&node, &names.link("therapist"), sid).unwrap();
    let mut pkt_sub =
        WireSubscriber::<SitePacket>::new(&node, &names.link("therapist"), sid, 50_000_000)
            .unwrap();
    let mut tele_pub =
        WirePublisher::<ControllerTelemetry>::new(&node, &names.telemetry("patient"), sid).unwrap();
    let mut netem = DelayLine::new(
        ChannelConfig {
            jitter: 0.001,
            loss: 0.01,
            ..ChannelConfig::with_delay(DelayProfile::Constant(0.002))
        },
        1,
    );
    let mut wd = Watchdog::new(&WatchdogConfig::default());
    let mut timing = LoopTiming::new(1_000_000);

    // bytes allocated per piece: publish state, publish packet, receive state, receive
    // packets + netem, watchdog, publish command, publish telemetry, timing.
    let mut bytes = [0usize; 8];
    for k in 0..5_200u64 {
        let armed = k >= 200; // warm up first (connections are set up on first use)
        let mut m = |i: usize, f: &mut dyn FnMut()| {
            if armed {
                bytes[i] += bytes_allocated_by(f);
            } else {
                f();
            }
        };
        let now = clock::monotonic_ns();
        let mut s = DeviceState {
            dof: 1,
            ..Default::default()
        };
        s.xdot[0] = (k as f64 * 1e-3).sin();
        m(0, &mut || {
            state_pub.publish(&s).unwrap();
        });
        let mut p = SitePacket {
            dof: 1,
            channel: 2,
            ..Default::default()
        };
        p.force[0] = 1.0;
        m(1, &mut || {
            pkt_pub.publish(&p).unwrap();
        });
        let mut last_dev = None;
        m(2, &mut || {
            while let Some(_s) = state_sub.receive_valid(now, |_, _| {}).unwrap() {
                last_dev = Some(now);
            }
        });
        m(3, &mut || {
            while let Some(p) = pkt_sub.receive_valid(now, |_, _| {}).unwrap() {
                netem.push(p, p.header.stamp_ns.min(now), 0.0);
            }
            let _ = netem.pop_due(now + 3_000_000);
        });
        let mut scale = 0.0;
        m(4, &mut || {
            scale = wd.update(now, true, last_dev, Some(now)).scale;
        });
        let mut c = DeviceCommand::default();
        c.value[0] = scale;
        m(5, &mut || {
            cmd_pub.publish(&c).unwrap();
        });
        let t = ControllerTelemetry {
            iteration: k,
            ..Default::default()
        };
        m(6, &mut || {
            tele_pub.publish(&t).unwrap();
        });
        m(7, &mut || timing.record(clock::monotonic_ns() - now));
    }
    assert_eq!(
        bytes, [0; 8],
        "bytes allocated by: publish state, publish packet, receive state, receive packets + \
         netem, watchdog, publish command, publish telemetry, timing"
    );
    assert_eq!(
        transport::pooled_rc::slots_in_use(),
        0,
        "every loaned sample's pool slot is released after send"
    );
}

/// Drives one site's whole loop iteration (`daemon::site::Site::iterate`: receive and
/// validate, emulated network, watchdog, controller or virtual therapist, four publishes,
/// events) on a synthetic 1 kHz clock, with the peer silent for 120 ms in the middle so the
/// watchdog trips and recovers while the counter is armed.
/// `law`: a site law's table (`law = {...}`, [`telerehab_io::daemon::law`]) in place of the
/// role's built-in law, with a device at either site.
fn whole_iteration_bytes(role: &str, law: Option<&str>) -> (usize, u64, u64) {
    let tag = if law.is_some() { "law" } else { "builtin" };
    let session = format!("noalloc_site_{role}_{tag}_{}", std::process::id());
    let law_lines = law.map_or(String::new(), |l| format!("has_device = true\nlaw = {l}"));
    let cfg = DaemonConfig::from_toml(&format!(
        r#"
session = "{session}"
role = "{role}"
dof = 2
{law_lines}
[controller]
kind = "mtdpc"
xi_p = 8.05
xi_r = 1.05
gamma_w = 0.7
max_force = 30.0
[[phases]]
name = "rest"
start = 0.0
therapy = "none"
gain = 0.0
[[phases]]
name = "assist"
start = 1.0
therapy = "power_assistive"
gain = 16.0
[network]
delay = {{ kind = "constant", value = 0.005 }}
jitter = 0.001
loss = 0.01
"#
    ))
    .unwrap();
    let names = ServiceNames::new(&session);
    let sid = session_id(&session);
    let node = transport::node("io-no-alloc-site").unwrap();
    let peer = if role == "patient" {
        "therapist"
    } else {
        "patient"
    };
    let mut state_pub =
        WirePublisher::<DeviceState>::new(&node, &names.device_state(role), sid).unwrap();
    let mut peer_pub = WirePublisher::<SitePacket>::new(&node, &names.link(peer), sid).unwrap();

    let mut now = clock::monotonic_ns();
    let mut site = Site::open(&cfg, now).unwrap();
    let mut bytes = 0;
    for k in 0..6_000u64 {
        now += 1_000_000;
        let phase = k as f64 * 1e-3;
        let mut s = DeviceState {
            dof: 2,
            ..Default::default()
        };
        s.xdot[0] = 0.2 * phase.sin();
        s.xdot[1] = 0.1 * phase.cos();
        let mut p = SitePacket {
            dof: 2,
            channel: if law.is_some() {
                packet_channel::STATE
            } else if role == "patient" {
                packet_channel::FORCE
            } else {
                packet_channel::VELOCITY
            },
            ..Default::default()
        };
        p.velocity = s.xdot;
        p.position[0] = 0.01 * phase.cos();
        p.force[0] = 3.0 * phase.cos();
        p.force[1] = -2.0 * phase.sin();
        let peer_silent = (3_000..3_120).contains(&k);
        let mut step = || {
            state_pub.publish(&s).unwrap();
            if !peer_silent {
                peer_pub.publish(&p).unwrap();
            }
            assert_eq!(site.iterate(now, 20_000).unwrap(), Next::Continue);
        };
        if k >= 500 {
            bytes += bytes_allocated_by(step);
        } else {
            step();
        }
    }
    let iterations = site.iterations();
    let stats = site.finish(now, 0).unwrap();
    assert_eq!(stats.publish_failed, 0, "{role}: every publish succeeded");
    assert_eq!(
        stats.peer_rx.accepted + stats.peer_rx.gaps,
        6_000 - 120,
        "{role}: {stats:?}"
    );
    (bytes, iterations, stats.watchdog_events)
}

#[test]
fn a_whole_daemon_iteration_allocates_nothing_including_a_watchdog_trip() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let pd = "{ kind = \"pd_coupling\", stiffness = 100.0, damping = 1.0 }";
    for (role, law) in [
        ("patient", None),
        ("therapist", None),
        ("patient", Some(pd)),
        ("therapist", Some(pd)),
    ] {
        let (bytes, iterations, trips) = whole_iteration_bytes(role, law);
        assert_eq!(iterations, 6_000, "{role}");
        assert!(
            trips >= 1,
            "{role}: the 120 ms peer silence tripped the watchdog"
        );
        assert_eq!(bytes, 0, "{role}: bytes allocated by 5 500 iterations");
    }
}
