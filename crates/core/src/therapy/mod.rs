//! Therapy: programmed virtual therapists, the assist-as-needed reference impedance model,
//! target and deviation mappings of \[aan\], and the trilateral mirror therapy of \[mirror\]
//! (the mirror, the guidance virtual fixture and the three robots' impedance surfaces).

pub mod mapping;
pub mod reference_impedance;
pub mod target;

pub use mapping::{DeviationMap, SlaveDesired, TargetFrame};
pub use reference_impedance::{
    DesiredTrajectory, ImpedanceState, ReferenceImpedance, ReferenceImpedanceConfig,
    circle_steady_deviation,
};
pub use target::{CircleTarget, TravelDirection};

pub mod gvf;
pub mod impedance;
pub mod mirror;
pub mod trilateral;
pub mod virtual_therapist;

pub use gvf::{DeadZone, GuidanceFixture, GvfConfig, GvfInput, GvfTelemetry, StiffnessSource};
pub use impedance::Impedance;
pub use mirror::MirrorMap;
pub use trilateral::{
    FunctionalSite, FunctionalSiteConfig, ImpairedSite, ImpairedSiteConfig, SiteInput, SiteOutput,
    SitePacket, SiteTelemetry, Surface, TherapistSite, TherapistSiteConfig,
};
pub use virtual_therapist::{
    TherapistInput, TherapistTelemetry, TherapyMode, VirtualTherapist, VirtualTherapistConfig,
};
