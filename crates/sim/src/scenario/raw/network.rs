//! The network piece: one channel direction (`delay = { kind = ... }`, `jitter`, `loss`,
//! `reorder`, `reorder_delay`, all in s or as probabilities) and a `[network]` table of
//! two directions. Used by the teleoperation and projection scenarios and by the daemon
//! and session files of `telerehab-io`.

use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::network::{ChannelConfig, DelayProfile};

/// A one-way delay profile as written: `{ kind = "constant", value }`,
/// `{ kind = "sinusoidal", mean, amplitude, omega }` (`mean + amplitude sin(omega t)`) or
/// `{ kind = "sampled", points = [[t, delay], ...] }`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RawDelay {
    /// A constant delay.
    Constant {
        /// Delay (s).
        value: f64,
    },
    /// `mean + amplitude sin(omega t)`, e.g. \[mtdpc\] Table I: 80 + 10 sin(pi t / 4) ms is
    /// `mean = 0.08, amplitude = 0.01, omega = 0.7853981633974483`.
    Sinusoidal {
        /// Mean delay (s).
        mean: f64,
        /// Amplitude (s).
        amplitude: f64,
        /// Angular frequency (rad/s).
        omega: f64,
    },
    /// Piecewise-linear `[t, delay]` points (s, s), held outside their range.
    Sampled {
        /// The points, times strictly increasing.
        points: Vec<[f64; 2]>,
    },
}

/// One direction of a link, as written.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawChannel {
    /// The one-way delay profile.
    pub delay: RawDelay,
    /// Extra delay uniform in [0, jitter] per packet (s).
    #[serde(default)]
    pub jitter: f64,
    /// Loss probability in [0, 0.99].
    #[serde(default)]
    pub loss: f64,
    /// Probability that a packet is held back by `reorder_delay` more.
    #[serde(default)]
    pub reorder: f64,
    /// The hold-back of a reordered packet (s).
    #[serde(default)]
    pub reorder_delay: f64,
}

impl Default for RawChannel {
    /// No delay, no impairment (the daemon's and session's default).
    fn default() -> Self {
        Self {
            delay: RawDelay::Constant { value: 0.0 },
            jitter: 0.0,
            loss: 0.0,
            reorder: 0.0,
            reorder_delay: 0.0,
        }
    }
}

/// A `[network]` table: `forward` (patient to therapist, carries the velocity) and
/// `backward` (therapist to patient, carries the force).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawNetwork {
    /// Patient to therapist.
    pub forward: RawChannel,
    /// Therapist to patient.
    pub backward: RawChannel,
}

/// The validated channel of a raw one; errors name `key.delay.mean`, `key.loss`, ...
pub fn channel(c: &RawChannel, key: &str) -> Result<ChannelConfig, SimError> {
    let delay = match &c.delay {
        RawDelay::Constant { value } => DelayProfile::Constant(*value),
        RawDelay::Sinusoidal {
            mean,
            amplitude,
            omega,
        } => DelayProfile::Sinusoidal {
            mean: *mean,
            amplitude: *amplitude,
            omega: *omega,
        },
        RawDelay::Sampled { points } => {
            DelayProfile::Sampled(points.iter().map(|p| (p[0], p[1])).collect())
        }
    };
    let cfg = ChannelConfig {
        delay,
        jitter: c.jitter,
        loss: c.loss,
        reorder: c.reorder,
        reorder_delay: c.reorder_delay,
    };
    cfg.validate(key)?;
    Ok(cfg)
}

/// Both validated directions `(forward, backward)` of a `[network]` table at `key`.
pub fn channels(n: &RawNetwork, key: &str) -> Result<(ChannelConfig, ChannelConfig), SimError> {
    Ok((
        channel(&n.forward, &format!("{key}.forward"))?,
        channel(&n.backward, &format!("{key}.backward"))?,
    ))
}
