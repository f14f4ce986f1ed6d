//! Therapy: programmed virtual therapists and (later) impedance models and fixtures.

pub mod virtual_therapist;

pub use virtual_therapist::{
    TherapistTelemetry, TherapyMode, VirtualTherapist, VirtualTherapistConfig,
};
