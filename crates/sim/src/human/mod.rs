//! Simulated humans: the patient's voluntary force and limb models.

pub mod push;
pub mod voluntary;

pub use push::Push;
pub use voluntary::{SineTerm, VoluntaryForce, VoluntarySampler};
