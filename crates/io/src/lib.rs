//! telerehab-io: talking to the outside world.
//!
//! For now: the `telerehab` command line (list, reproduce and run scenarios, with tables,
//! JSON and trace files). The real-time daemon, wire types, iceoryx2 transport and MCAP
//! logging live here as they land.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod cli;
