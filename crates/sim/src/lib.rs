//! telerehab-sim: the world around the controllers.
//!
//! Plants (continuous LTI systems integrated with RK4 at the physics rate), simulated humans
//! (limb impedance and voluntary force), simulated devices (a plant or robot with its
//! simulated human, for the daemon's device process, and the one registry of device names),
//! a seeded network emulator (time-varying delay, jitter, loss, reordering), scenario files
//! (TOML, validated with the key's path in every error), a fixed-step runner with separate
//! physics and controller rates, metrics, and the named reproductions of the source papers'
//! experiments.
//!
//! Same scenario and same seed give bit-identical traces.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod device;
pub mod error;
pub mod human;
pub mod human2d;
pub mod metrics;
pub mod network;
pub mod plant;
pub mod report;
pub mod reproductions;
pub mod rng;
pub mod robot;
pub mod runner;
pub mod scenario;
pub mod trace;

pub use error::SimError;
pub use report::Report;
