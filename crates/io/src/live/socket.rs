//! The one socket option std does not offer: the kernel send buffer of a viewer's
//! connection, kept small so a slow viewer's backlog sits in its outbox (where it is
//! dropped oldest-first and counted) rather than in megabytes of kernel buffer (where it
//! would only add latency).

use std::net::TcpStream;
use std::os::fd::AsRawFd;

/// Kernel send buffer of a viewer's socket (bytes; Linux doubles it for bookkeeping): about
/// 75 ms of a full session's telemetry.
pub const SEND_BUFFER: usize = 128 * 1024;

/// Sets `SO_SNDBUF` of `s` to `bytes`.
pub fn limit_send_buffer(s: &TcpStream, bytes: usize) -> std::io::Result<()> {
    let v = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
    // SAFETY: `s` owns a valid socket descriptor for the duration of the call; the option
    // value points to a live `c_int` whose size is passed.
    let r = unsafe {
        libc::setsockopt(
            s.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_SNDBUF,
            (&v as *const libc::c_int).cast(),
            core::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}
