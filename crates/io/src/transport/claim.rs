//! Claims on session names: one holder per session and component on one machine.
//!
//! iceoryx2 services are named `telerehab/<session>/...` machine-wide, so two sessions (or
//! two daemons, devices, loggers) under one name would drive each other's devices and log
//! each other's messages (issue 16, defect 1). Each process therefore claims
//! `<session>.<component>` before it opens a service: an exclusive `flock` on a file in
//! [`claim_dir`] that holds the claimer's pid. A second claimer is refused with one line
//! naming the holder's pid. The kernel releases the lock when its holder dies, also by
//! SIGKILL, so a crashed run never blocks the next one (its file is simply re-claimed).

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::PathBuf;

/// The directory of the claim files: `$TELEREHAB_CLAIM_DIR`, else `/tmp/telerehab-claims`
/// (created sticky and world-writable, like `/tmp`, so that the users of one machine
/// see each other's claims: iceoryx2's service names are shared by all of them).
pub fn claim_dir() -> PathBuf {
    std::env::var_os("TELEREHAB_CLAIM_DIR")
        .filter(|p| !p.is_empty())
        .map_or_else(|| PathBuf::from("/tmp/telerehab-claims"), PathBuf::from)
}

/// A held claim; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct Claim {
    _file: File,
    path: PathBuf,
}

impl Claim {
    /// The claim file.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}

/// Why a claim failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClaimError {
    /// Another live process holds the name.
    Held {
        /// `<session>.<component>`.
        what: String,
        /// The holder's pid, when its file could be read.
        pid: Option<u32>,
        /// The claim file.
        path: PathBuf,
    },
    /// The claim file could not be created or locked.
    Io {
        /// The claim file.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
}

impl core::fmt::Display for ClaimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ClaimError::Held { what, pid, path } => {
                let (session, component) = what.rsplit_once('.').unwrap_or((what, ""));
                let holder =
                    pid.map_or_else(|| "another process".to_string(), |p| format!("pid {p}"));
                write!(
                    f,
                    "session name `{session}` is in use: its {component} is held by {holder} \
                     (claim {}); stop it or choose another --name",
                    path.display()
                )
            }
            ClaimError::Io { path, reason } => {
                write!(
                    f,
                    "cannot claim the session name ({}): {reason}",
                    path.display()
                )
            }
        }
    }
}

impl core::error::Error for ClaimError {}

/// Claims `<session>.<component>` for this process (see the module documentation).
pub fn claim(session: &str, component: &str) -> Result<Claim, ClaimError> {
    let dir = claim_dir();
    let what = format!("{session}.{component}");
    let path = dir.join(format!("{what}.pid"));
    let io = |e: std::io::Error| ClaimError::Io {
        path: path.clone(),
        reason: e.to_string(),
    };
    if !dir.exists() {
        std::fs::create_dir_all(&dir).map_err(io)?;
        // Shared by every user, like /tmp; best effort (another user may have made it).
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o1777));
    }
    let mut writable = true;
    let mut file = match OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o644)
        .open(&path)
    {
        Ok(f) => f,
        // Another user's file (sticky directory): lock it read-only.
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => {
            writable = false;
            File::open(&path).map_err(io)?
        }
        Err(e) => return Err(io(e)),
    };
    // SAFETY: flock on a file descriptor we own.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r != 0 {
        let err = std::io::Error::last_os_error();
        if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
            let mut text = String::new();
            let _ = file.read_to_string(&mut text);
            return Err(ClaimError::Held {
                what,
                pid: text.trim().parse().ok(),
                path,
            });
        }
        return Err(io(err));
    }
    if writable {
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        write!(file, "{}", std::process::id()).map_err(io)?;
        file.flush().map_err(io)?;
    }
    Ok(Claim { _file: file, path })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_claim_is_refused_naming_the_holder_and_a_released_one_is_reclaimed() {
        let name = format!("claim_unit_{}", std::process::id());
        let a = claim(&name, "patient").unwrap();
        // flock is per open file: a second open in this process conflicts like another
        // process would.
        let e = claim(&name, "patient").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(&format!("pid {}", std::process::id()))
                && text.contains(&format!("`{name}`"))
                && text.contains("patient")
                && !text.contains('\n'),
            "{text}"
        );
        // Another component of the same session is independent.
        let b = claim(&name, "therapist").unwrap();
        drop(a);
        let a2 = claim(&name, "patient").unwrap();
        let _ = std::fs::remove_file(a2.path());
        let _ = std::fs::remove_file(b.path());
    }
}
