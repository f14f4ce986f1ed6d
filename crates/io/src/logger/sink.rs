//! The logger's file sink: the MCAP file on disk is a complete, valid MCAP file after every
//! flush, so a logger killed at any moment (SIGKILL) leaves a file that the official
//! readers' default path (Python `make_reader(f).iter_messages()`, the Rust crate's
//! `MessageStream`) reads up to its last flushed chunk.
//!
//! The mcap writer runs without seeking ([`mcap::WriteOptions::disable_seeking`]): each
//! chunk is built in memory and handed over whole, so no placeholder chunk length ever
//! reaches the disk (the cause of issue 16's `RecordLengthLimitExceeded`: a chunk length of
//! 2^64-1 left by a killed writer). Bytes are kept in memory until the writer's flush, then
//! written with one positioned write at the end of the data, followed by a provisional end
//! of file: a `DataEnd` record and a `Footer` without summary (`summary_start = 0`, which
//! readers take as "read linearly") and the closing magic. The next flush writes its data
//! over that provisional end; [`CrashSafeFile::finish`] removes it after the writer's own
//! summary and footer.
//!
//! A write interrupted inside the kernel (a SIGKILL during the few microseconds of the
//! positioned write) can still leave a torn end; the linear reader
//! ([`super::read::read_truncated`], or the Python reader with `log_time_order=False`) still
//! reads such a file up to its last complete chunk.

use std::fs::File;
use std::io::{self, Write};
use std::os::unix::fs::FileExt;

/// MCAP magic.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// The provisional end written after every flush: `DataEnd { crc: 0 }`, `Footer { 0, 0, 0 }`
/// and the magic (0 means "not available" for each field).
fn provisional_end() -> Vec<u8> {
    let mut v = Vec::with_capacity(13 + 29 + 8);
    v.push(0x0F); // DataEnd
    v.extend_from_slice(&4u64.to_le_bytes());
    v.extend_from_slice(&0u32.to_le_bytes());
    v.push(0x02); // Footer
    v.extend_from_slice(&20u64.to_le_bytes());
    v.extend_from_slice(&0u64.to_le_bytes()); // summary_start
    v.extend_from_slice(&0u64.to_le_bytes()); // summary_offset_start
    v.extend_from_slice(&0u32.to_le_bytes()); // summary_crc
    v.extend_from_slice(MAGIC);
    v
}

/// An append-only file whose on-disk content is a valid MCAP file after every flush (see
/// the module documentation).
#[derive(Debug)]
pub struct CrashSafeFile {
    file: File,
    /// Bytes of the writer's data on disk (the provisional end follows them).
    committed: u64,
    pending: Vec<u8>,
    end: Vec<u8>,
}

impl CrashSafeFile {
    /// Wraps a new, empty file.
    pub fn new(file: File) -> Self {
        Self {
            file,
            committed: 0,
            pending: Vec::with_capacity(1 << 20),
            end: provisional_end(),
        }
    }

    /// Writes what is pending without a provisional end and cuts the file after it: call
    /// once the mcap writer has finished (its summary, footer and magic are the end).
    pub fn finish(mut self) -> io::Result<()> {
        self.file.write_all_at(&self.pending, self.committed)?;
        self.committed += self.pending.len() as u64;
        self.pending.clear();
        self.file.set_len(self.committed)?;
        self.file.sync_data()
    }

    /// Bytes of data on disk, without the provisional end.
    pub fn committed(&self) -> u64 {
        self.committed
    }
}

impl Write for CrashSafeFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.pending.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.pending.is_empty() && self.committed > 0 {
            return Ok(());
        }
        // One positioned write: the new data over the old provisional end, then a new one.
        self.pending.extend_from_slice(&self.end);
        let r = self.file.write_all_at(&self.pending, self.committed);
        let n = self.pending.len() - self.end.len();
        self.pending.truncate(n);
        r?;
        self.committed += n as u64;
        self.pending.clear();
        Ok(())
    }
}
