//! SIGINT/SIGTERM handling: a flag the loops poll once per iteration. The handler only
//! stores to an atomic (async-signal-safe); sleeping loops are woken by EINTR.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::SeqCst);
    STOP.store(true, Ordering::SeqCst);
}

/// Installs the handler for SIGINT and SIGTERM (without SA_RESTART, so sleeps see EINTR).
pub fn install() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction with a valid handler and an empty mask.
        unsafe {
            let mut sa: libc::sigaction = core::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, core::ptr::null_mut());
        }
    }
}

/// True once SIGINT or SIGTERM arrived (or [`request`] was called).
pub fn requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Requests a stop from inside the process.
pub fn request() {
    STOP.store(true, Ordering::SeqCst);
}

/// The signal that requested the stop (0 if none).
pub fn signal() -> i32 {
    SIGNAL.load(Ordering::Relaxed)
}

/// Asks the kernel to send SIGTERM to this process when its parent dies, so a child never
/// outlives a killed parent (for processes not started by `telerehab session`, whose
/// children get the same setting before exec).
pub fn die_with_parent() {
    // SAFETY: prctl with PR_SET_PDEATHSIG and a valid signal number.
    unsafe {
        libc::prctl(
            libc::PR_SET_PDEATHSIG,
            libc::SIGTERM as libc::c_ulong,
            0,
            0,
            0,
        );
    }
}

/// Makes the child that `cmd` starts get SIGTERM when this process dies, also by SIGKILL
/// (`PR_SET_PDEATHSIG` survives `execve`), and exit at once if this process died before the
/// `prctl` took effect.
pub fn tie_child_to_us(cmd: &mut std::process::Command) {
    use std::os::unix::process::CommandExt;
    let parent = std::process::id();
    // SAFETY: prctl and getppid are async-signal-safe; no allocation in the closure.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGTERM as libc::c_ulong,
                0,
                0,
                0,
            );
            if libc::getppid() as u32 != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// A signal to send to another process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT.
    Interrupt,
    /// SIGTERM.
    Terminate,
    /// SIGKILL.
    Kill,
}

/// Sends `sig` to process `pid`; false if it does not exist.
pub fn send_signal(pid: u32, sig: Signal) -> bool {
    let s = match sig {
        Signal::Interrupt => libc::SIGINT,
        Signal::Terminate => libc::SIGTERM,
        Signal::Kill => libc::SIGKILL,
    };
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(pid as libc::pid_t, s) == 0 }
}
