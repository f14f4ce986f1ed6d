//! telerehab-io (being built).
pub mod transport;
pub mod wire;
