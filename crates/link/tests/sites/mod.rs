//! Two sites for the link tests: each in its own Linux network namespace (joined by a veth
//! pair) and its own mount namespace with private tmpfs at /dev/shm and /tmp/iceoryx2, so no
//! iceoryx2 service or shared-memory segment of one site exists at the other. Created and
//! removed by [`Sites`] (also on panic). Where namespaces cannot be made (not root), the
//! sites share loopback and are kept apart by iceoryx2 prefixes (`config/iceoryx2.toml` in
//! each site's working directory) instead, and the tests say so.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_telerehab-link");

static NEXT: AtomicU32 = AtomicU32::new(0);
/// One pair of sites at a time: the tests measure and count, and a 2-core machine running
/// two pairs of bridges at once stalls them.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub use telerehab_link::netns::Site;

/// The secure link protocol the tests use: `quic` (the default of `telerehab link
/// session`), or `tls` with `TELEREHAB_LINK_TEST_TRANSPORT=tls`.
pub fn protocol() -> &'static str {
    match std::env::var("TELEREHAB_LINK_TEST_TRANSPORT").as_deref() {
        Ok("tls") => "tls",
        _ => "quic",
    }
}

/// Starts `telerehab-link args...` in `site`; stdout and stderr go to `<dir>/<tag>.out`
/// and `<dir>/<tag>.err`.
pub fn spawn(site: &Site, tag: &str, args: &[&str]) -> Proc {
    std::fs::create_dir_all(&site.dir).unwrap();
    let out = site.dir.join(format!("{tag}.out"));
    let err = site.dir.join(format!("{tag}.err"));
    let child = site
        .command(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("start telerehab-link");
    Proc {
        child: Some(child),
        out,
        err,
    }
}

/// A running process of a site; interrupted (SIGINT) and reaped on drop.
pub struct Proc {
    child: Option<Child>,
    pub out: PathBuf,
    pub err: PathBuf,
}

impl Proc {
    /// Stderr so far.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Waits until stderr contains `needle`; false after `timeout`.
    pub fn wait_for(&self, needle: &str, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            if self.stderr().contains(needle) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }

    /// Waits for the process to exit by itself (at most `timeout`, then kills it); returns
    /// its stdout.
    pub fn wait(mut self, timeout: Duration) -> String {
        if let Some(mut c) = self.child.take() {
            let t0 = Instant::now();
            while t0.elapsed() < timeout {
                if let Ok(Some(_)) = c.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    /// Interrupts the process (SIGINT), waits for it and returns its stdout.
    pub fn stop(self) -> String {
        if let Some(c) = &self.child {
            // SAFETY: kill has no memory-safety preconditions.
            unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGINT) };
        }
        self.wait(Duration::from_secs(10))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            // SAFETY: as above.
            unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGINT) };
            std::thread::sleep(Duration::from_millis(200));
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The two sites of a test ([`telerehab_link::netns::Sites`]) and their certificates.
pub struct Sites {
    inner: telerehab_link::netns::Sites,
    pub patient: Site,
    pub therapist: Site,
    /// True when the sites are in two network namespaces.
    pub netns: bool,
    /// Where the certificates are.
    pub certs: PathBuf,
    /// The therapist's listening port.
    pub port: u16,
    root: PathBuf,
    _one_at_a_time: std::sync::MutexGuard<'static, ()>,
}

impl Sites {
    /// Two sites: in namespaces when possible, else on loopback (and says so).
    pub fn new(test: &str) -> Sites {
        let guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let k = NEXT.fetch_add(1, Ordering::SeqCst);
        let pid = std::process::id();
        let root = std::env::temp_dir().join(format!("telerehab-link-{test}-{pid}-{k}"));
        let _ = std::fs::remove_dir_all(&root);
        let (inner, why) = telerehab_link::netns::Sites::create(&root, false).unwrap();
        if let Some(why) = why {
            eprintln!(
                "NOTE: no network namespaces here ({why}): the two sites run on loopback in \
                 one network stack, kept apart by iceoryx2 prefixes"
            );
        }
        let port = if inner.netns {
            7447
        } else {
            20_000 + (pid % 20_000) as u16 + k as u16 * 7
        };
        Sites {
            patient: inner.patient.clone(),
            therapist: inner.therapist.clone(),
            netns: inner.netns,
            inner,
            certs: root.join("certs"),
            port,
            root,
            _one_at_a_time: guard,
        }
    }

    /// Generates the certificates of session `session` (CA, patient, therapist) at test time.
    pub fn certs(&self, session: &str) {
        let st = Command::new(BIN)
            .args(["certs", "--out"])
            .arg(&self.certs)
            .args([
                "--session",
                session,
                "--san",
                &self.therapist.addr,
                "--san",
                &self.patient.addr,
            ])
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success(), "telerehab link certs");
    }

    /// Certificates for other common names, from CA directory `dir` (made if absent).
    pub fn extra_certs(&self, dir: &Path, names: &[&str]) {
        let mut c = Command::new(BIN);
        c.args(["certs", "--out"]).arg(dir);
        for n in names {
            c.args(["--name", n]);
        }
        c.args(["--san", &self.therapist.addr, "--san", &self.patient.addr]);
        assert!(c.stdout(Stdio::null()).status().unwrap().success());
    }

    /// A certificate file path.
    pub fn cert(&self, name: &str, ext: &str) -> String {
        self.certs
            .join(format!("{name}.{ext}"))
            .display()
            .to_string()
    }

    /// The therapist's endpoint over the tests' secure protocol ([`protocol`]).
    pub fn secure_endpoint(&self) -> String {
        self.endpoint(protocol())
    }

    /// The therapist's endpoint.
    pub fn endpoint(&self, proto: &str) -> String {
        format!("{proto}/{}:{}", self.therapist.addr, self.port)
    }

    /// Starts the bridge of `site` over TLS with the session's own certificates; the
    /// therapist listens, the patient connects.
    pub fn bridge(&self, site: &Site, session: &str, extra: &[&str]) -> Proc {
        self.link_process(site, session, "bridge", extra)
    }

    /// `telerehab-link <sub>` with the bridge's flags for `site` (its certificates, listen
    /// or connect) and `extra`; its output files are named `<sub>-<site>`.
    pub fn link_process(&self, site: &Site, session: &str, sub: &str, extra: &[&str]) -> Proc {
        let cn = format!("{}.{session}", site.name);
        let (ca, cert, key) = (
            self.cert("ca", "pem"),
            self.cert(&cn, "pem"),
            self.cert(&cn, "key"),
        );
        let ep = self.secure_endpoint();
        let mut args = vec![
            sub,
            "--session",
            session,
            "--site",
            site.name,
            "--ca",
            &ca,
            "--cert",
            &cert,
            "--key",
            &key,
            "--json",
        ];
        args.push(if site.name == "therapist" {
            "--listen"
        } else {
            "--connect"
        });
        args.push(&ep);
        args.extend_from_slice(extra);
        spawn(site, &format!("{sub}-{}", site.name), &args)
    }

    /// Sets the patient's veth end down (`false`) or up.
    pub fn link_up(&self, up: bool) {
        self.inner.link_up(up).unwrap();
    }
}

impl Drop for Sites {
    fn drop(&mut self) {
        self.inner.remove();
        if std::env::var_os("TELEREHAB_KEEP_TEST_DIRS").is_none() {
            let _ = std::fs::remove_dir_all(&self.root);
        }
    }
}

/// The JSON object on the last non-empty line of `text`.
pub fn last_json(text: &str) -> serde_json::Value {
    // libtest prints `test name ... ` before a test's own output on the same line.
    let line = text
        .lines()
        .rev()
        .find_map(|l| l.find('{').map(|i| &l[i..]))
        .unwrap_or("null");
    serde_json::from_str(line).unwrap_or(serde_json::Value::Null)
}
