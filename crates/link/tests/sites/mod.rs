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

fn run(cmd: &mut Command) -> bool {
    cmd.stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn sh(args: &[&str]) -> bool {
    run(Command::new(args[0]).args(&args[1..]))
}

/// One site: its namespaces (if any) and its working directory.
pub struct Site {
    pub name: &'static str,
    /// Network namespace name (netns mode).
    pub netns: Option<String>,
    /// Persistent mount namespace file (netns mode).
    pub mntns: Option<PathBuf>,
    /// Working directory (logs; the iceoryx2 config in loopback mode).
    pub dir: PathBuf,
    /// The address of this site on the link.
    pub addr: String,
    /// The veth end of this site (netns mode).
    pub ifname: Option<String>,
}

impl Site {
    /// A command running `program` inside this site.
    pub fn command(&self, program: &str) -> Command {
        let mut c = match (&self.netns, &self.mntns) {
            (Some(n), Some(m)) => {
                let mut c = Command::new("nsenter");
                c.arg(format!("--net=/run/netns/{n}"))
                    .arg(format!("--mount={}", m.display()))
                    .arg("--")
                    .arg(program);
                c
            }
            _ => Command::new(program),
        };
        c.current_dir(&self.dir);
        c
    }

    /// Starts `telerehab-link args...` in this site; stdout and stderr go to `<dir>/<tag>.out`
    /// and `<dir>/<tag>.err`.
    pub fn spawn(&self, tag: &str, args: &[&str]) -> Proc {
        let out = self.dir.join(format!("{tag}.out"));
        let err = self.dir.join(format!("{tag}.err"));
        let child = self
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

/// The two sites of a test.
pub struct Sites {
    pub patient: Site,
    pub therapist: Site,
    /// True when the sites are in two network namespaces.
    pub netns: bool,
    /// Where the certificates are.
    pub certs: PathBuf,
    /// The therapist's listening port.
    pub port: u16,
    root: PathBuf,
    mnt_dir: Option<PathBuf>,
    _one_at_a_time: std::sync::MutexGuard<'static, ()>,
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

impl Sites {
    /// Two sites: in namespaces when possible, else on loopback.
    pub fn new(test: &str) -> Sites {
        let lock = || ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let mut guard = Some(lock());
        let k = NEXT.fetch_add(1, Ordering::SeqCst);
        let pid = std::process::id();
        let id = format!("{}{}", pid % 100_000, k);
        let root = std::env::temp_dir().join(format!("telerehab-link-{test}-{pid}-{k}"));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        let certs = root.join("certs");
        let port = 7447;
        if is_root()
            && let Some(mut s) =
                Self::namespaces(&id, &root, k, pid, guard.take().unwrap_or_else(lock))
        {
            s.certs = certs;
            s.port = port;
            return s;
        }
        eprintln!(
            "NOTE: cannot create network namespaces here (needs root and `ip`): the two sites \
             run on loopback in one network stack, kept apart by iceoryx2 prefixes"
        );
        let port = 20_000 + (pid % 20_000) as u16 + k as u16 * 7;
        let mk = |name: &'static str| {
            let dir = root.join(name);
            std::fs::create_dir_all(dir.join("config")).unwrap();
            std::fs::write(
                dir.join("config/iceoryx2.toml"),
                format!("[global]\nprefix = \"trl{id}{}_\"\n", &name[..1]),
            )
            .unwrap();
            Site {
                name,
                netns: None,
                mntns: None,
                dir,
                addr: "127.0.0.1".into(),
                ifname: None,
            }
        };
        Sites {
            patient: mk("patient"),
            therapist: mk("therapist"),
            netns: false,
            certs,
            port,
            root,
            mnt_dir: None,
            _one_at_a_time: guard.take().unwrap_or_else(lock),
        }
    }

    fn namespaces(
        id: &str,
        root: &Path,
        k: u32,
        pid: u32,
        guard: std::sync::MutexGuard<'static, ()>,
    ) -> Option<Sites> {
        let (np, nt) = (format!("trl{id}p"), format!("trl{id}t"));
        let (vp, vt) = (format!("trl{id}vp"), format!("trl{id}vt"));
        let net = format!("10.{}.{}", 200 + (k % 50), pid % 250);
        let (ap, at) = (format!("{net}.2"), format!("{net}.1"));
        let mnt_dir = root.join("mnt");
        std::fs::create_dir_all(&mnt_dir).ok()?;
        let mut s = Sites {
            patient: Site {
                name: "patient",
                netns: Some(np.clone()),
                mntns: Some(mnt_dir.join("patient")),
                dir: root.join("patient"),
                addr: ap.clone(),
                ifname: Some(vp.clone()),
            },
            therapist: Site {
                name: "therapist",
                netns: Some(nt.clone()),
                mntns: Some(mnt_dir.join("therapist")),
                dir: root.join("therapist"),
                addr: at.clone(),
                ifname: Some(vt.clone()),
            },
            netns: true,
            certs: PathBuf::new(),
            port: 0,
            root: root.to_path_buf(),
            mnt_dir: None,
            _one_at_a_time: guard,
        };
        let m = mnt_dir.to_str()?;
        let ok = sh(&["ip", "netns", "add", &np])
            && sh(&["ip", "netns", "add", &nt])
            && sh(&[
                "ip", "link", "add", &vp, "type", "veth", "peer", "name", &vt,
            ])
            && sh(&["ip", "link", "set", &vp, "netns", &np])
            && sh(&["ip", "link", "set", &vt, "netns", &nt])
            && sh(&[
                "ip",
                "-n",
                &np,
                "addr",
                "add",
                &format!("{ap}/24"),
                "dev",
                &vp,
            ])
            && sh(&[
                "ip",
                "-n",
                &nt,
                "addr",
                "add",
                &format!("{at}/24"),
                "dev",
                &vt,
            ])
            && sh(&["ip", "-n", &np, "link", "set", &vp, "up"])
            && sh(&["ip", "-n", &nt, "link", "set", &vt, "up"])
            && sh(&["ip", "-n", &np, "link", "set", "lo", "up"])
            && sh(&["ip", "-n", &nt, "link", "set", "lo", "up"])
            && sh(&["mount", "--bind", m, m])
            && {
                s.mnt_dir = Some(mnt_dir.clone());
                sh(&["mount", "--make-private", m])
            };
        // Each site: a persistent mount namespace with its own /dev/shm and /tmp/iceoryx2.
        let ok = ok
            && [&s.patient, &s.therapist].iter().all(|site| {
                let f = site.mntns.as_ref().unwrap();
                std::fs::create_dir_all(&site.dir).is_ok()
                    && std::fs::write(f, "").is_ok()
                    && run(Command::new("unshare")
                        .arg(format!("--mount={}", f.display()))
                        .args(["--propagation", "private", "true"]))
                    && run(Command::new("nsenter")
                        .arg(format!("--mount={}", f.display()))
                        .args([
                            "sh",
                            "-c",
                            "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && \
                             mount -t tmpfs tmpfs /tmp/iceoryx2",
                        ]))
            });
        if ok {
            Some(s)
        } else {
            drop(s); // removes what was made
            None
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

    /// The therapist's endpoint.
    pub fn endpoint(&self, proto: &str) -> String {
        format!("{proto}/{}:{}", self.therapist.addr, self.port)
    }

    /// Starts the bridge of `site` over TLS with the session's own certificates; the
    /// therapist listens, the patient connects.
    pub fn bridge(&self, site: &Site, session: &str, extra: &[&str]) -> Proc {
        let cn = format!("{}.{session}", site.name);
        let (ca, cert, key) = (
            self.cert("ca", "pem"),
            self.cert(&cn, "pem"),
            self.cert(&cn, "key"),
        );
        let ep = self.endpoint("tls");
        let mut args = vec![
            "bridge",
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
        site.spawn(&format!("bridge-{}", site.name), &args)
    }

    /// Sets the patient's veth end down (`false`) or up.
    pub fn link_up(&self, up: bool) {
        let (Some(ns), Some(ifn)) = (&self.patient.netns, &self.patient.ifname) else {
            return;
        };
        assert!(sh(&[
            "ip",
            "-n",
            ns,
            "link",
            "set",
            ifn,
            if up { "up" } else { "down" }
        ]));
    }
}

impl Drop for Sites {
    fn drop(&mut self) {
        for s in [&self.patient, &self.therapist] {
            if let Some(m) = &s.mntns {
                let _ = sh(&["umount", "-l", &m.display().to_string()]);
            }
            if let Some(n) = &s.netns {
                // Deleting a namespace removes its veth end, and with it the pair.
                let _ = sh(&["ip", "netns", "del", n]);
            }
        }
        if let Some(m) = &self.mnt_dir {
            let _ = sh(&["umount", "-l", &m.display().to_string()]);
        }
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
