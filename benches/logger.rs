//! MCAP logger throughput against the message rate: for each rate (1 .. 100 kHz), a fresh
//! logger process (this binary re-executed, running `telerehab_io::logger::run` exactly as
//! `telerehab log` does) logs 2 s of `DeviceState` messages (368 B) published on the
//! patient's device-state service at that rate by this process (a spinning publisher, the
//! deadlines absolute). The logger's own stats say how many it logged and how many it
//! missed (gaps). Prints one JSON object on stdout:
//! `{"rows": [{"rate_hz", "published", "logged", "gaps", "logged_per_s", "file_bytes"}]}`.
//!
//! `cargo bench --bench logger` (release; the spinning publisher takes one core).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use telerehab_io::logger::{LogArgs, LogStats, run};
use telerehab_io::transport::shutdown::{self, Signal, send_signal};
use telerehab_io::transport::{self, ServiceNames, WirePublisher};
use telerehab_io::wire::{DeviceState, session_id};

const ROLE_ENV: &str = "TELEREHAB_BENCH_LOGGER";
const SECONDS: f64 = 2.0;
const RATES_HZ: [u64; 8] = [1_000, 2_000, 5_000, 10_000, 15_000, 20_000, 50_000, 100_000];

fn main() {
    if let Ok(spec) = std::env::var(ROLE_ENV) {
        // spec = "session:out:stats:ready"
        let p: Vec<&str> = spec.split('|').collect();
        shutdown::install();
        shutdown::die_with_parent();
        let args = LogArgs {
            session: p[0].into(),
            out: PathBuf::from(p[1]),
            device_sites: vec!["patient".into()],
            stats: Some(p[2].into()),
            ready_file: Some(PathBuf::from(p[3])),
        };
        let stats = run(&args).unwrap();
        std::fs::write(p[2], serde_json::to_string(&stats).unwrap()).unwrap();
        return;
    }
    let dir = std::env::temp_dir().join(format!("telerehab-bench-logger-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rows = Vec::new();
    for rate in RATES_HZ {
        let session = format!("benchlog{}r{rate}", std::process::id());
        let out = dir.join(format!("{rate}.mcap"));
        let stats = dir.join(format!("{rate}.json"));
        let ready = dir.join(format!("{rate}.ready"));
        let spec = format!(
            "{session}|{}|{}|{}",
            out.display(),
            stats.display(),
            ready.display()
        );
        let mut child = Command::new(std::env::current_exe().unwrap())
            .env(ROLE_ENV, spec)
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while !ready.exists() {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "logger did not start"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        let node = transport::node("bench-logger-pub").unwrap();
        let names = ServiceNames::new(&session);
        let mut publ = WirePublisher::<DeviceState>::new(
            &node,
            &names.device_state("patient"),
            session_id(&session),
        )
        .unwrap();
        std::thread::sleep(Duration::from_millis(100));
        let n = (rate as f64 * SECONDS) as u64;
        let period = Duration::from_nanos(1_000_000_000 / rate);
        let s = DeviceState::default();
        let start = Instant::now();
        for k in 0..n {
            let deadline = start + period * k as u32;
            while Instant::now() < deadline {
                std::hint::spin_loop();
            }
            publ.publish(&s).unwrap();
        }
        let elapsed = start.elapsed().as_secs_f64();
        // Let the logger drain, then stop it.
        std::thread::sleep(Duration::from_millis(300));
        send_signal(child.id(), Signal::Terminate);
        child.wait().unwrap();
        let st: LogStats = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let file_bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
        rows.push(serde_json::json!({
            "rate_hz": rate,
            "published": n,
            "publish_seconds": elapsed,
            "logged": st.logged,
            "gaps": st.gaps,
            "logged_per_s": st.logged as f64 / elapsed,
            "file_bytes": file_bytes,
        }));
        drop(publ);
        drop(node);
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("{}", serde_json::json!({ "rows": rows }));
}
