//! Simulated humans: the patient's voluntary force and limb models.

pub mod voluntary;

pub use voluntary::{SineTerm, VoluntaryForce, VoluntarySampler};
