//! telerehab-io: talking to the outside world.
//!
//! The `telerehab` command line (list, reproduce and run scenarios, with tables, JSON and
//! trace files); the wire types, iceoryx2 transport, the real-time daemon, the simulated
//! device, MCAP logging, the live view (Foxglove WebSocket) and session orchestration.
//!
//! `unsafe` is denied crate-wide and allowed only where the operating system or the
//! zero-copy wire layout needs it (`transport`, `session`, `wire`, the live view's one socket
//! option), each block with a SAFETY note.
#![deny(unsafe_code)]
#![warn(missing_docs)]

#[allow(unsafe_code)]
pub mod campaign;
pub mod cli;
pub mod daemon;
pub mod device;
pub mod live;
pub mod logger;
#[allow(unsafe_code)]
pub mod session;
pub mod toml_file;
#[allow(unsafe_code)]
pub mod transport;
#[allow(unsafe_code)]
pub mod wire;
