//! Fixed-step runners. The physics rate and the controller rate are separate; controller
//! outputs are held (zero-order hold) between controller samples.

pub mod aan;
pub mod htr;
pub mod identification;
pub mod lar;
pub mod mirror;
pub mod task_inversion;
pub mod teleop;

pub use htr::{HtrSample, HtrSim};
pub use identification::{IdentificationOutcome, run_identification};
pub use mirror::{MirrorOutcome, MirrorSim, run_mirror};
pub use task_inversion::{ProjectionOutcome, run_projection};
pub use teleop::{RunOutcome, run_teleop};
