//! A counting global allocator checks what the pieces of the daemon's loop iteration
//! allocate after construction: iceoryx2 receive of the wire payloads, receiver
//! validation, the emulated network, the watchdog and the timing statistics allocate
//! nothing, and neither do the four publishes: iceoryx2 0.10 creates a small shared state per
//! loaned sample, which our service flavour keeps in a fixed slot pool
//! (`transport::pooled_rc`) instead of a heap `Rc`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use telerehab_io::daemon::netem::{DelayLine, NetworkConfig};
use telerehab_io::daemon::timing::LoopTiming;
use telerehab_io::daemon::watchdog::{Watchdog, WatchdogConfig};
use telerehab_io::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock};
use telerehab_io::wire::{ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, session_id};

struct Counting;

static BYTES: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(|a| a.get()) {
            BYTES.fetch_add(layout.size(), Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn bytes_allocated_by(f: impl FnOnce()) -> usize {
    let before = BYTES.load(Ordering::SeqCst);
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    BYTES.load(Ordering::SeqCst) - before
}

#[test]
fn a_loop_iteration_allocates_nothing_after_construction() {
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
    let mut netem = DelayLine::new(NetworkConfig {
        delay_ms: 2.0,
        jitter_ms: 1.0,
        loss: 0.01,
        ..Default::default()
    });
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
