//! Plants: continuous LTI systems and the coupled master-robot + patient-limb handle.

pub mod handle;
pub mod lti;

pub use handle::{Compensation, HandlePlant, MechanicalImpedance};
pub use lti::{Lti, transfer_function};
