//! Therapy: programmed virtual therapists and (later) impedance models and fixtures.

pub mod virtual_therapist;

pub use virtual_therapist::{
    TherapistInput, TherapistTelemetry, TherapyMode, VirtualTherapist, VirtualTherapistConfig,
};
