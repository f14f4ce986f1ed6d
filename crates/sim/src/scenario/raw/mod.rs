//! The file pieces shared by every schema (the teleoperation, projection and EOP scenarios,
//! the daemon and session files of `telerehab-io`), exactly as written in TOML (serde), and
//! the one function that turns each into a validated spec.
//!
//! Key convention: SI units without unit suffixes (`duration`, `start`, `mean` in s,
//! `omega` in rad/s, `rate` in Hz). Every conversion names the key by its dotted path and
//! goes through the core's checks where the core has one.
//!
//! Serde cannot combine `flatten` with `deny_unknown_fields`, so a schema lists the header
//! keys itself ([`header`]) and embeds the other pieces as tables: a channel
//! ([`network::RawChannel`]), a `[[phases]]` list ([`phases::RawPhase`]), a controller
//! ([`controller::RawController`]) and the verdict keys of an analysis ([`analysis`]).

pub mod analysis;
pub mod controller;
pub mod header;
pub mod network;
pub mod phases;

use serde::Deserialize;

pub use controller::{RawController, controller};
pub use network::{RawChannel, RawDelay, RawNetwork, channel, channels};
pub use phases::{
    GoalSpec, PhaseSpec, RawGoal, RawPhase, RawTherapy, check_phase_order, check_phase_starts,
    phases,
};

/// A transfer function `num(s) / den(s)`, coefficients in descending powers of s.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTf {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
}
