//! Round trip daemon <-> device through iceoryx2 (shared memory, zero copy) and, with the
//! same payloads, through UDP on loopback, between two real processes.
//!
//! The bench binary re-executes itself as the echo peer (a stand-in for the device: it
//! answers every `DeviceState` with a `DeviceCommand`). Both transports are polled the
//! same way (non-blocking receive in a spin loop) so the numbers compare the transports,
//! not the wake-up mechanism; a blocking-UDP variant shows the kernel wake-up cost.
//! After criterion, a direct run of 20 000 round trips prints p50/p99 (us).
//!
//! `iceoryx2_in_process_publish_receive` is one publish and one receive of the state payload
//! within one process, no peer: the library's own cost per hop, which bounds how much
//! faster than UDP a round trip (two hops) can be on this machine;
//! `iceoryx2_native_pattern_in_process_publish_receive` is the same hop in iceoryx2's own
//! benchmark pattern: what our layer (header, stamping, pooled service, 2048-sample buffer)
//! adds per hop, with no second process in the number.
//!
//! Then ours and iceoryx2's pattern in 7 interleaved rounds (3000 round trips each, one peer
//! at a time, alternating): the median of the per-round p50 ratios is the comparison the
//! target reads (`scripts/bench-peers-report.py`), because two criterion blocks measured one
//! after the other on a shared machine see different loads (their ratio moved 1.2-2.8 between
//! runs of unchanged code). A third, diagnostic variant per round is iceoryx2's pattern with
//! both sides copying the whole message out of shared memory, as our subscriber does.

use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::Criterion;
use telerehab_io::transport::clock;
use telerehab_io::transport::shutdown::{self, Signal, send_signal};
use telerehab_io::transport::wake::{WakeListener, WakeNotifier};
use telerehab_io::transport::{self, WirePublisher, WireSubscriber};
use telerehab_io::wire::{DeviceCommand, DeviceState, Wire};

const ROLE_ENV: &str = "TELEREHAB_BENCH_ECHO";
const SID: u64 = 0xbe9c;

fn names(tag: &str) -> (String, String) {
    (
        format!("telerehab/bench_{tag}/ping"),
        format!("telerehab/bench_{tag}/pong"),
    )
}

/// The echo peer: runs until its parent dies (PDEATHSIG) or SIGTERM, at most 10 minutes.
fn echo(role: &str, tag: &str) {
    shutdown::install();
    shutdown::die_with_parent();
    let deadline = Instant::now() + Duration::from_secs(600);
    match role {
        "iceoryx2" => {
            let node = transport::node("bench-echo").unwrap();
            let (ping, pong) = names(tag);
            let mut sub = WireSubscriber::<DeviceState>::new(&node, &ping, SID, u64::MAX).unwrap();
            let mut publ = WirePublisher::<DeviceCommand>::new(&node, &pong, SID).unwrap();
            println!("ready");
            while !shutdown::requested() && Instant::now() < deadline {
                match sub.receive_raw().unwrap() {
                    Some(s) => {
                        let c = DeviceCommand {
                            state_seq: s.header.seq,
                            state_stamp_ns: s.header.stamp_ns,
                            ..Default::default()
                        };
                        publ.publish(&c).unwrap();
                    }
                    None => std::hint::spin_loop(),
                }
            }
        }
        "iceoryx2-native" => native::echo(tag, deadline, false),
        "iceoryx2-native-read" => native::echo(tag, deadline, true),
        "iceoryx2-wake" => {
            // The daemon's wake-up mode: sleep on the event listener, drain, answer, notify.
            clock::tighten_timer_slack();
            let node = transport::node("bench-echo").unwrap();
            let (ping, pong) = names(tag);
            let mut sub = WireSubscriber::<DeviceState>::new(&node, &ping, SID, u64::MAX).unwrap();
            let mut publ = WirePublisher::<DeviceCommand>::new(&node, &pong, SID).unwrap();
            let listener = WakeListener::new(&node, &ping).unwrap();
            let mut notifier = WakeNotifier::new(&node, &pong).unwrap();
            println!("ready");
            while !shutdown::requested() && Instant::now() < deadline {
                listener.wait_until(clock::monotonic_ns() + 100_000_000, shutdown::requested);
                while let Some(s) = sub.receive_raw().unwrap() {
                    let c = DeviceCommand {
                        state_seq: s.header.seq,
                        state_stamp_ns: s.header.stamp_ns,
                        ..Default::default()
                    };
                    publ.publish(&c).unwrap();
                    notifier.notify();
                }
            }
        }
        _ => {
            let blocking = role == "udp-blocking";
            let port: u16 = tag.parse().unwrap();
            let sock = UdpSocket::bind(("127.0.0.1", port)).unwrap();
            sock.set_nonblocking(!blocking).unwrap();
            if blocking {
                sock.set_read_timeout(Some(Duration::from_millis(100)))
                    .unwrap();
            }
            println!("ready");
            let mut buf = [0u8; 2048];
            while !shutdown::requested() && Instant::now() < deadline {
                match sock.recv_from(&mut buf) {
                    Ok((n, from)) => {
                        let s = DeviceState::from_bytes(&buf[..n]).unwrap();
                        let c = DeviceCommand {
                            state_seq: s.header.seq,
                            state_stamp_ns: s.header.stamp_ns,
                            ..Default::default()
                        };
                        sock.send_to(c.as_bytes(), from).unwrap();
                    }
                    Err(_) => std::hint::spin_loop(),
                }
            }
        }
    }
}

struct Peer(Child);
impl Drop for Peer {
    fn drop(&mut self) {
        send_signal(self.0.id(), Signal::Terminate);
        let _ = self.0.wait();
    }
}

fn spawn_peer(role: &str, tag: &str) -> Peer {
    let mut c = Command::new(std::env::current_exe().unwrap())
        .env(ROLE_ENV, format!("{role}:{tag}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    // Wait for "ready".
    use std::io::Read;
    let mut out = c.stdout.take().unwrap();
    let mut b = [0u8; 6];
    out.read_exact(&mut b).unwrap();
    Peer(c)
}

trait RoundTrip {
    fn round_trip(&mut self, s: &DeviceState) -> DeviceCommand;
}

struct Ice {
    publ: WirePublisher<DeviceState>,
    sub: WireSubscriber<DeviceCommand>,
    _node: transport::IpcNode,
}
impl RoundTrip for Ice {
    fn round_trip(&mut self, s: &DeviceState) -> DeviceCommand {
        let seq = self.publ.publish(s).unwrap();
        loop {
            if let Some(c) = self.sub.receive_raw().unwrap()
                && c.state_seq == seq
            {
                return c;
            }
            std::hint::spin_loop();
        }
    }
}

/// Our transport in the daemon's wake-up mode: publish and notify, then sleep on the
/// command's event listener until the answer is there (no polling).
struct WakeIce {
    publ: WirePublisher<DeviceState>,
    sub: WireSubscriber<DeviceCommand>,
    notifier: WakeNotifier,
    listener: WakeListener,
    _node: transport::IpcNode,
}
impl RoundTrip for WakeIce {
    fn round_trip(&mut self, s: &DeviceState) -> DeviceCommand {
        let seq = self.publ.publish(s).unwrap();
        self.notifier.notify();
        loop {
            if let Some(c) = self.sub.receive_raw().unwrap()
                && c.state_seq == seq
            {
                return c;
            }
            self.listener
                .wait_until(clock::monotonic_ns() + 100_000_000, || false);
        }
    }
}

fn wake_client(tag: &str) -> WakeIce {
    clock::tighten_timer_slack();
    let node = transport::node("bench-client").unwrap();
    let (ping, pong) = names(tag);
    let sub = WireSubscriber::<DeviceCommand>::new(&node, &pong, SID, u64::MAX).unwrap();
    let publ = WirePublisher::<DeviceState>::new(&node, &ping, SID).unwrap();
    let listener = WakeListener::new(&node, &pong).unwrap();
    let notifier = WakeNotifier::new(&node, &ping).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    WakeIce {
        publ,
        sub,
        notifier,
        listener,
        _node: node,
    }
}

struct Udp {
    sock: UdpSocket,
    seq: u64,
    blocking: bool,
}
impl RoundTrip for Udp {
    fn round_trip(&mut self, s: &DeviceState) -> DeviceCommand {
        let mut m = *s;
        m.header.seq = self.seq;
        self.seq += 1;
        self.sock.send(m.as_bytes()).unwrap();
        let mut buf = [0u8; 2048];
        loop {
            match self.sock.recv(&mut buf) {
                Ok(n) => {
                    let c = DeviceCommand::from_bytes(&buf[..n]).unwrap();
                    if c.state_seq == m.header.seq {
                        return c;
                    }
                }
                Err(_) if !self.blocking => std::hint::spin_loop(),
                Err(e) => panic!("udp recv: {e}"),
            }
        }
    }
}

fn ice_client(tag: &str) -> Ice {
    let node = transport::node("bench-client").unwrap();
    let (ping, pong) = names(tag);
    let sub = WireSubscriber::<DeviceCommand>::new(&node, &pong, SID, u64::MAX).unwrap();
    let publ = WirePublisher::<DeviceState>::new(&node, &ping, SID).unwrap();
    // Let the echo's subscriber connect.
    std::thread::sleep(Duration::from_millis(200));
    Ice {
        publ,
        sub,
        _node: node,
    }
}

fn udp_client(port: u16, blocking: bool) -> Udp {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.connect(("127.0.0.1", port)).unwrap();
    sock.set_nonblocking(!blocking).unwrap();
    Udp {
        sock,
        seq: 0,
        blocking,
    }
}

fn percentiles(rt: &mut dyn RoundTrip, n: usize) -> (f64, f64) {
    let s = DeviceState::default();
    for _ in 0..1000 {
        rt.round_trip(&s);
    }
    let mut v: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            rt.round_trip(&s);
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    v.sort_by(f64::total_cmp);
    (v[n / 2], v[n * 99 / 100])
}

/// p50 and p99 (us) of `n` round trips started at a 1 kHz pace (both sides idle between
/// samples, as in a session), not back to back.
fn paced_percentiles(rt: &mut dyn RoundTrip, n: usize) -> (f64, f64) {
    let s = DeviceState::default();
    let mut next = clock::monotonic_ns() + 1_000_000;
    let mut v: Vec<f64> = Vec::with_capacity(n);
    for i in 0..n + 200 {
        clock::sleep_until(next, || false);
        next += 1_000_000;
        let t = Instant::now();
        rt.round_trip(&s);
        if i >= 200 {
            v.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    v.sort_by(f64::total_cmp);
    (v[n / 2], v[n * 99 / 100])
}

fn main() {
    if let Ok(spec) = std::env::var(ROLE_ENV) {
        let (role, tag) = spec.split_once(':').unwrap();
        echo(role, tag);
        return;
    }
    let tag = format!("{}", std::process::id());
    let udp_port = 20_000 + (std::process::id() % 20_000) as u16;
    let mut c = Criterion::default().configure_from_args();
    let s = DeviceState::default();
    let n = 20_000;
    {
        let node = transport::node("bench-local").unwrap();
        let name = format!("telerehab/bench_{tag}/local");
        let mut publ = WirePublisher::<DeviceState>::new(&node, &name, SID).unwrap();
        let mut sub = WireSubscriber::<DeviceState>::new(&node, &name, SID, u64::MAX).unwrap();
        let mut g = c.benchmark_group("transport_hop");
        g.bench_function("iceoryx2_in_process_publish_receive", |b| {
            b.iter(|| {
                publ.publish(&s).unwrap();
                sub.receive_raw().unwrap()
            })
        });
        // iceoryx2's own pattern, the same hop: what our layer adds per hop, without a
        // second process, a second core or its scheduling.
        let (npubl, nsub) = native::local(&tag);
        g.bench_function("iceoryx2_native_pattern_in_process_publish_receive", |b| {
            b.iter(|| {
                npubl
                    .loan_uninit()
                    .unwrap()
                    .write_payload([0u8; native::STATE])
                    .send()
                    .unwrap();
                nsub.receive().unwrap().map(|x| x.payload()[0])
            })
        });
        g.finish();
    }
    let mut lines = Vec::new();
    // One peer at a time: a spinning idle peer would steal one of the two cores.
    for variant in ["iceoryx2", "iceoryx2-native", "udp", "udp-blocking"] {
        let (peer, mut rt): (Peer, Box<dyn RoundTrip>) = match variant {
            "iceoryx2" => {
                let p = spawn_peer("iceoryx2", &tag);
                (p, Box::new(ice_client(&tag)))
            }
            "iceoryx2-native" => {
                let p = spawn_peer("iceoryx2-native", &tag);
                (p, Box::new(native::client(&tag, false)))
            }
            "udp" => {
                let p = spawn_peer("udp", &udp_port.to_string());
                (p, Box::new(udp_client(udp_port, false)))
            }
            _ => {
                let p = spawn_peer("udp-blocking", &(udp_port + 1).to_string());
                (p, Box::new(udp_client(udp_port + 1, true)))
            }
        };
        let bench_name = match variant {
            "iceoryx2" => "iceoryx2_device_payload",
            "iceoryx2-native" => "iceoryx2_native_pattern_device_payload",
            "udp" => "udp_loopback_poll_device_payload",
            _ => "udp_loopback_blocking_device_payload",
        };
        {
            let mut g = c.benchmark_group("transport_round_trip");
            g.bench_function(bench_name, |b| b.iter(|| rt.round_trip(&s)));
            g.finish();
        }
        let (p50, p99) = percentiles(rt.as_mut(), n);
        lines.push((variant, p50, p99));
        drop(rt);
        drop(peer);
    }
    // Ours against iceoryx2's own pattern, interleaved: on a shared machine the load changes
    // within seconds, and two blocks measured one after the other (criterion's, above) see
    // different loads; their ratio spread 1.2-2.8 across runs with unchanged code (README).
    // Alternating short blocks and taking the median of the per-round ratios compares the two
    // under the same conditions. One peer at a time, as above.
    let rounds = 7;
    let per_round = 3000;
    let (mut ratios, mut read_ratios) = (Vec::new(), Vec::new());
    let (mut ours_p50, mut native_p50, mut read_p50) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        let p = spawn_peer("iceoryx2", &tag);
        let mut rt = ice_client(&tag);
        let (a, _) = percentiles(&mut rt, per_round);
        drop(rt);
        drop(p);
        let p = spawn_peer("iceoryx2-native", &tag);
        let mut rt = native::client(&tag, false);
        let (b, _) = percentiles(&mut rt, per_round);
        drop(rt);
        drop(p);
        // Diagnostic, not the target: iceoryx2's pattern with both sides reading the whole
        // message, as ours does.
        let p = spawn_peer("iceoryx2-native-read", &tag);
        let mut rt = native::client(&tag, true);
        let (c, _) = percentiles(&mut rt, per_round);
        drop(rt);
        drop(p);
        ours_p50.push(a);
        native_p50.push(b);
        read_p50.push(c);
        ratios.push(a / b);
        read_ratios.push(a / c);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let per_round_ratios: Vec<String> = ratios.iter().map(|r| format!("{r:.2}")).collect();
    // The session's loop wakes on events once per millisecond: the same two hops, paced at
    // 1 kHz so that both processes are idle between samples, in the daemon's wake-up mode
    // (event listener) and with blocking UDP. This is the floor of the device-measured round
    // trip on this machine, with no law, logging or telemetry in it.
    let paced_n = 3000;
    let mut paced = Vec::new();
    for variant in ["iceoryx2-wake", "udp-blocking"] {
        let (peer, mut rt): (Peer, Box<dyn RoundTrip>) = if variant == "iceoryx2-wake" {
            let p = spawn_peer("iceoryx2-wake", &tag);
            (p, Box::new(wake_client(&tag)))
        } else {
            let p = spawn_peer("udp-blocking", &(udp_port + 2).to_string());
            (p, Box::new(udp_client(udp_port + 2, true)))
        };
        let (p50, p99) = paced_percentiles(rt.as_mut(), paced_n);
        paced.push((format!("paced-{variant}"), p50, p99));
        drop(rt);
        drop(peer);
    }
    c.final_summary();
    println!(
        "round trip, {n} each, {} B state / {} B command, one echo process:",
        std::mem::size_of::<DeviceState>(),
        std::mem::size_of::<DeviceCommand>()
    );
    for (v, p50, p99) in &lines {
        println!("  {v:<13} p50 {p50:8.2} us  p99 {p99:8.2} us");
    }
    println!("round trip paced at 1 kHz, {paced_n} each (idle between samples):");
    for (v, p50, p99) in &paced {
        println!("  {v:<13} p50 {p50:8.2} us  p99 {p99:8.2} us");
    }
    println!(
        "interleaved ours/iceoryx2-native, {rounds} rounds of {per_round}: median p50 ours {:.3} us, iceoryx2-native {:.3} us, median ratio {:.3} (per round {})",
        median(&mut ours_p50),
        median(&mut native_p50),
        median(&mut ratios),
        per_round_ratios.join(" ")
    );
    println!(
        "interleaved ours/iceoryx2-native reading the whole message (diagnostic): median p50 {:.3} us, median ratio {:.3}",
        median(&mut read_p50),
        median(&mut read_ratios)
    );
    let ice = lines[0].1;
    println!(
        "  p50 ratio ours/iceoryx2-native {:.2}, udp-poll/iceoryx2 {:.1}, udp-blocking/iceoryx2 {:.1}",
        ice / lines[1].1,
        lines[2].1 / ice,
        lines[3].1 / ice
    );
}

/// iceoryx2's own publish-subscribe benchmark pattern (its `benchmarks/publish-subscribe`:
/// plain `ipc::Service`, a byte-array payload, history 0, subscriber buffer 1, safe
/// overflow, loan-uninit-send, busy-polling receive) with our payload sizes, between the
/// same two processes as our transport's round trip: the peer number for "same payload,
/// same wake-up mode". No header, no stamping, no validation.
mod native {
    use super::*;
    use iceoryx2::port::publisher::Publisher;
    use iceoryx2::port::subscriber::Subscriber;
    use iceoryx2::prelude::*;

    type Svc = iceoryx2::service::ipc::Service;
    pub const STATE: usize = std::mem::size_of::<DeviceState>();
    pub const COMMAND: usize = std::mem::size_of::<DeviceCommand>();

    fn open<const B: usize>(node: &Node<Svc>, name: &str) -> PortFactoryOf<B> {
        let sname: ServiceName = name.try_into().unwrap();
        node.service_builder(&sname)
            .publish_subscribe::<[u8; B]>()
            .history_size(0)
            .subscriber_max_buffer_size(1)
            .enable_safe_overflow(true)
            .open_or_create()
            .unwrap()
    }
    type PortFactoryOf<const B: usize> =
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [u8; B], ()>;

    fn names(tag: &str) -> (String, String) {
        (
            format!("telerehab/bench_native_{tag}/a2b"),
            format!("telerehab/bench_native_{tag}/b2a"),
        )
    }

    fn node() -> Node<Svc> {
        NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .unwrap()
    }

    /// The echo peer; with `read`, it copies the whole state out of shared memory as our
    /// subscriber does (iceoryx2's pattern reads only the 8 bytes it answers with).
    pub fn echo(tag: &str, deadline: Instant, read: bool) {
        let node = node();
        let (a2b, b2a) = names(tag);
        let sub: Subscriber<Svc, [u8; STATE], ()> = open::<STATE>(&node, &a2b)
            .subscriber_builder()
            .create()
            .unwrap();
        let publ: Publisher<Svc, [u8; COMMAND], ()> = open::<COMMAND>(&node, &b2a)
            .publisher_builder()
            .create()
            .unwrap();
        println!("ready");
        while !shutdown::requested() && Instant::now() < deadline {
            match sub.receive().unwrap() {
                Some(s) => {
                    if read {
                        let full: [u8; STATE] = *s.payload();
                        std::hint::black_box(&full);
                    }
                    let mut c = [0u8; COMMAND];
                    c[..8].copy_from_slice(&s.payload()[..8]);
                    publ.loan_uninit().unwrap().write_payload(c).send().unwrap();
                }
                None => std::hint::spin_loop(),
            }
        }
    }

    type StatePublisher = Publisher<Svc, [u8; STATE], ()>;
    type StateSubscriber = Subscriber<Svc, [u8; STATE], ()>;

    /// A publisher and a subscriber of the state payload in this process (one hop).
    pub fn local(tag: &str) -> (StatePublisher, StateSubscriber) {
        let node = Box::leak(Box::new(node()));
        let name = format!("telerehab/bench_native_{tag}/local");
        let f = open::<STATE>(node, &name);
        let sub = f.subscriber_builder().create().unwrap();
        let publ = f.publisher_builder().create().unwrap();
        (publ, sub)
    }

    pub struct Client {
        publ: Publisher<Svc, [u8; STATE], ()>,
        sub: Subscriber<Svc, [u8; COMMAND], ()>,
        seq: u64,
        read: bool,
        _node: Node<Svc>,
    }

    /// The client; with `read`, it copies the whole command out as our subscriber does.
    pub fn client(tag: &str, read: bool) -> Client {
        let node = node();
        let (a2b, b2a) = names(tag);
        let sub = open::<COMMAND>(&node, &b2a)
            .subscriber_builder()
            .create()
            .unwrap();
        let publ = open::<STATE>(&node, &a2b)
            .publisher_builder()
            .create()
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
        Client {
            publ,
            sub,
            seq: 0,
            read,
            _node: node,
        }
    }

    impl RoundTrip for Client {
        fn round_trip(&mut self, _s: &DeviceState) -> DeviceCommand {
            self.seq += 1;
            let mut p = [0u8; STATE];
            p[..8].copy_from_slice(&self.seq.to_le_bytes());
            self.publ
                .loan_uninit()
                .unwrap()
                .write_payload(p)
                .send()
                .unwrap();
            loop {
                if let Some(c) = self.sub.receive().unwrap()
                    && c.payload()[..8] == self.seq.to_le_bytes()
                {
                    if self.read {
                        let full: [u8; COMMAND] = *c.payload();
                        std::hint::black_box(&full);
                    }
                    return DeviceCommand::default();
                }
                std::hint::spin_loop();
            }
        }
    }
}
