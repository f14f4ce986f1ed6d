//! Therapy: programmed virtual therapists, and the trilateral mirror therapy of \[mirror\]
//! (the mirror, the guidance virtual fixture and the three robots' impedance surfaces).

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
