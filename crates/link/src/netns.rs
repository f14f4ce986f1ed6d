//! Two sites on one machine that share neither a network stack nor shared memory: each in
//! its own Linux network namespace (the two joined by a veth pair) and its own mount
//! namespace with private tmpfs at /dev/shm and /tmp/iceoryx2, so that no iceoryx2 service
//! or shared-memory segment of one site exists at the other. Needs root and `ip`, `mount`,
//! `unshare`, `nsenter` (util-linux, iproute2).
//!
//! Where namespaces cannot be made, [`Sites::create`] falls back to loopback: both sites in
//! this network stack, kept apart by iceoryx2 prefixes (`config/iceoryx2.toml` in each
//! site's working directory, which iceoryx2 reads from the working directory) and their own
//! claim directories, and says why.
//!
//! Everything made is removed by [`Sites::remove`] (and on drop). The names carry the
//! creating process's id (`trl<pid>x<k>p`, a mount directory `mnt-trl<pid>x<k>`), so that
//! [`cleanup_stale`] can remove what a killed process (SIGKILL) left behind.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};

static NEXT: AtomicU32 = AtomicU32::new(0);

fn run(cmd: &mut Command) -> Result<(), String> {
    let what = format!("{cmd:?}");
    let out = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|e| format!("{what}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{what}: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

fn sh(args: &[&str]) -> Result<(), String> {
    run(Command::new(args[0]).args(&args[1..]))
}

/// One site: its namespaces (if any), working directory and address on the link.
#[derive(Debug, Clone)]
pub struct Site {
    /// `patient` or `therapist`.
    pub name: &'static str,
    /// Network namespace name (under /run/netns), in namespace mode.
    pub netns: Option<String>,
    /// Persistent mount namespace file, in namespace mode.
    pub mntns: Option<PathBuf>,
    /// Working directory of the site's processes (the iceoryx2 config in loopback mode).
    pub dir: PathBuf,
    /// The site's address on the link.
    pub addr: String,
    /// The site's veth end, in namespace mode.
    pub ifname: Option<String>,
}

impl Site {
    /// A command running `program` inside this site (through `nsenter` in namespace mode),
    /// in the site's working directory, with the site's own claim directory.
    pub fn command(&self, program: impl AsRef<OsStr>) -> Command {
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
        c.current_dir(&self.dir)
            .env("TELEREHAB_CLAIM_DIR", self.dir.join("claims"));
        c
    }
}

/// The two sites.
#[derive(Debug)]
pub struct Sites {
    /// The patient's site.
    pub patient: Site,
    /// The therapist's site.
    pub therapist: Site,
    /// True when the sites are in two network namespaces (else on loopback).
    pub netns: bool,
    mnt_dir: Option<PathBuf>,
    made: bool,
}

/// True when this process runs as root.
pub fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

impl Sites {
    /// Two sites with working directories under `root`: in namespaces unless `loopback`
    /// (or they cannot be made: then `Err` in the second element says why, and the sites
    /// are on loopback).
    pub fn create(root: &Path, loopback: bool) -> Result<(Sites, Option<String>), String> {
        std::fs::create_dir_all(root)
            .map_err(|e| format!("cannot create `{}`: {e}", root.display()))?;
        let k = NEXT.fetch_add(1, Ordering::SeqCst);
        let why = if loopback {
            Some("loopback asked for".to_string())
        } else if !is_root() {
            Some("network namespaces need root".to_string())
        } else {
            match Self::namespaces(root, k) {
                Ok(s) => return Ok((s, None)),
                Err(e) => Some(e),
            }
        };
        let id = format!("{}x{k}", std::process::id());
        let mk = |name: &'static str| -> Result<Site, String> {
            let dir = root.join(name);
            std::fs::create_dir_all(dir.join("config"))
                .and_then(|()| {
                    std::fs::write(
                        dir.join("config/iceoryx2.toml"),
                        format!("[global]\nprefix = \"trl{id}{}_\"\n", &name[..1]),
                    )
                })
                .map_err(|e| format!("cannot write the site directory `{}`: {e}", dir.display()))?;
            Ok(Site {
                name,
                netns: None,
                mntns: None,
                dir,
                addr: "127.0.0.1".into(),
                ifname: None,
            })
        };
        Ok((
            Sites {
                patient: mk("patient")?,
                therapist: mk("therapist")?,
                netns: false,
                mnt_dir: None,
                made: false,
            },
            why,
        ))
    }

    fn namespaces(root: &Path, k: u32) -> Result<Sites, String> {
        let pid = std::process::id();
        let id = format!("{pid}x{k}");
        let (np, nt) = (format!("trl{id}p"), format!("trl{id}t"));
        // Interface names have at most 15 characters.
        let (vp, vt) = (format!("tl{pid}{k}p"), format!("tl{pid}{k}t"));
        // Each pair of namespaces is its own network: the addresses never collide.
        let (ap, at) = ("10.231.0.2".to_string(), "10.231.0.1".to_string());
        let mnt_dir = root.join(format!("mnt-trl{id}"));
        std::fs::create_dir_all(&mnt_dir)
            .map_err(|e| format!("cannot create `{}`: {e}", mnt_dir.display()))?;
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
            mnt_dir: None,
            made: true,
        };
        let m = mnt_dir.display().to_string();
        let steps = || -> Result<(), String> {
            sh(&["ip", "netns", "add", &np])?;
            sh(&["ip", "netns", "add", &nt])?;
            sh(&[
                "ip", "link", "add", &vp, "type", "veth", "peer", "name", &vt,
            ])?;
            sh(&["ip", "link", "set", &vp, "netns", &np])?;
            sh(&["ip", "link", "set", &vt, "netns", &nt])?;
            for (ns, dev, addr) in [(&np, &vp, &ap), (&nt, &vt, &at)] {
                sh(&[
                    "ip",
                    "-n",
                    ns,
                    "addr",
                    "add",
                    &format!("{addr}/24"),
                    "dev",
                    dev,
                ])?;
                sh(&["ip", "-n", ns, "link", "set", dev, "up"])?;
                sh(&["ip", "-n", ns, "link", "set", "lo", "up"])?;
            }
            Ok(())
        };
        let mounts = |s: &mut Sites| -> Result<(), String> {
            // The mount namespace files live on a private bind mount (a namespace file may
            // not be bound onto a shared mount).
            sh(&["mount", "--bind", &m, &m])?;
            s.mnt_dir = Some(mnt_dir.clone());
            sh(&["mount", "--make-private", &m])?;
            // Each site: a persistent mount namespace with its own /dev/shm and /tmp/iceoryx2.
            for site in [&s.patient, &s.therapist] {
                let f = site.mntns.as_ref().expect("namespace mode");
                std::fs::create_dir_all(site.dir.join("claims"))
                    .and_then(|()| std::fs::write(f, ""))
                    .map_err(|e| format!("`{}`: {e}", f.display()))?;
                run(Command::new("unshare")
                    .arg(format!("--mount={}", f.display()))
                    .args(["--propagation", "private", "true"]))?;
                run(Command::new("nsenter")
                    .arg(format!("--mount={}", f.display()))
                    .args([
                        "sh",
                        "-c",
                        "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && \
                         mount -t tmpfs tmpfs /tmp/iceoryx2",
                    ]))?;
            }
            Ok(())
        };
        match steps().and_then(|()| mounts(&mut s)) {
            Ok(()) => Ok(s),
            Err(e) => {
                s.remove(); // what was made
                Err(format!("cannot create the network namespaces: {e}"))
            }
        }
    }

    /// Sets the patient's veth end down (`false`) or up: a link cut.
    pub fn link_up(&self, up: bool) -> Result<(), String> {
        let (Some(ns), Some(ifn)) = (&self.patient.netns, &self.patient.ifname) else {
            return Err("cutting the link needs the two network namespaces".into());
        };
        sh(&[
            "ip",
            "-n",
            ns,
            "link",
            "set",
            ifn,
            if up { "up" } else { "down" },
        ])
    }

    /// A switch for the patient's veth end that acts without starting a process: an
    /// `ip -batch -` already running in the patient's namespace, fed one line per switch (on a
    /// loaded machine starting `ip` per cut took up to 0.7 s, which made a 0.2 s cut last
    /// 50 ms).
    pub fn link_switch(&self) -> Result<LinkSwitch, String> {
        let (Some(ns), Some(ifn)) = (&self.patient.netns, &self.patient.ifname) else {
            return Err("cutting the link needs the two network namespaces".into());
        };
        let child = Command::new("ip")
            .args(["-n", ns, "-force", "-batch", "-"])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .map_err(|e| format!("`ip -batch`: {e}"))?;
        Ok(LinkSwitch {
            child,
            ifname: ifn.clone(),
        })
    }

    /// Removes the namespaces and mounts (idempotent).
    pub fn remove(&mut self) {
        if !self.made {
            return;
        }
        for s in [&self.patient, &self.therapist] {
            if let Some(m) = &s.mntns {
                let _ = sh(&["umount", "-l", &m.display().to_string()]);
            }
            if let Some(n) = &s.netns {
                // Deleting a namespace removes its veth end, and with it the pair.
                let _ = sh(&["ip", "netns", "del", n]);
            }
        }
        if let Some(m) = self.mnt_dir.take() {
            let _ = sh(&["umount", "-l", &m.display().to_string()]);
            let _ = std::fs::remove_dir_all(&m);
        }
        self.made = false;
    }
}

impl Drop for Sites {
    fn drop(&mut self) {
        self.remove();
    }
}

/// The creating process id in a name made here (`trl<pid>x...`), if it is one.
fn owner(name: &str) -> Option<i32> {
    let rest = &name[name.find("trl")? + 3..];
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    if rest[digits.len()..].starts_with('x') {
        digits.parse().ok()
    } else {
        None
    }
}

fn alive(pid: i32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    pid > 0 && unsafe { libc::kill(pid, 0) == 0 || *libc::__errno_location() == libc::EPERM }
}

/// Removes the namespaces and mounts of sites whose creating process is gone (killed before
/// it could clean up); returns how many it removed. A no-op without root.
pub fn cleanup_stale() -> usize {
    if !is_root() {
        return 0;
    }
    let mut removed = 0;
    // Mounts first (innermost first: the namespace files, then their directory).
    let mut mounts: Vec<String> = std::fs::read_to_string("/proc/self/mountinfo")
        .unwrap_or_default()
        .lines()
        .filter_map(|l| l.split(' ').nth(4).map(str::to_string))
        .filter(|p| {
            p.split('/')
                .any(|c| c.starts_with("mnt-trl") && owner(c).is_some_and(|o| !alive(o)))
        })
        .collect();
    mounts.sort_by_key(|p| std::cmp::Reverse(p.len()));
    mounts.dedup();
    for m in mounts {
        if sh(&["umount", "-l", &m]).is_ok() {
            removed += 1;
        }
    }
    if let Ok(dir) = std::fs::read_dir("/run/netns") {
        for e in dir.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("trl")
                && owner(&n).is_some_and(|o| !alive(o))
                && sh(&["ip", "netns", "del", &n]).is_ok()
            {
                removed += 1;
            }
        }
    }
    removed
}

/// The patient's veth end, switched by a running `ip -batch -` ([`Sites::link_switch`]).
pub struct LinkSwitch {
    child: std::process::Child,
    ifname: String,
}

impl LinkSwitch {
    /// Sets the veth end up or down (the line is handed to `ip` at once; it acts within its
    /// scheduling latency).
    pub fn set(&mut self, up: bool) -> Result<(), String> {
        use std::io::Write;
        let line = format!(
            "link set {} {}\n",
            self.ifname,
            if up { "up" } else { "down" }
        );
        let stdin = self
            .child
            .stdin
            .as_mut()
            .ok_or_else(|| "`ip -batch` has no stdin".to_string())?;
        stdin
            .write_all(line.as_bytes())
            .and_then(|()| stdin.flush())
            .map_err(|e| format!("`ip -batch`: {e}"))
    }
}

impl Drop for LinkSwitch {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_their_owner() {
        assert_eq!(owner("trl4242x0p"), Some(4242));
        assert_eq!(owner("mnt-trl17x3"), Some(17));
        assert_eq!(owner("trl17p"), None, "not one of ours");
        assert_eq!(owner("netns0"), None);
        assert!(alive(std::process::id() as i32));
    }
}
