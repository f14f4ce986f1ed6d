//! telerehab-io (being built).
pub mod transport;
pub mod wire;
pub mod daemon;
pub mod device;
pub mod logger;
pub mod session;
