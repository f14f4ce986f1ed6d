//! Therapy: programmed virtual therapists, and the assist-as-needed reference impedance model,
//! target and deviation mappings of \[aan\].

pub mod mapping;
pub mod reference_impedance;
pub mod target;
pub mod virtual_therapist;

pub use mapping::{DeviationMap, SlaveDesired, TargetFrame};
pub use reference_impedance::{
    DesiredTrajectory, ImpedanceState, ReferenceImpedance, ReferenceImpedanceConfig,
    circle_steady_deviation,
};
pub use target::{CircleTarget, TravelDirection};
pub use virtual_therapist::{
    TherapistInput, TherapistTelemetry, TherapyMode, VirtualTherapist, VirtualTherapistConfig,
};
