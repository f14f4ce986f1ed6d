//! telerehab-io (being built).
pub mod daemon;
pub mod device;
pub mod logger;
pub mod session;
pub mod transport;
pub mod wire;
