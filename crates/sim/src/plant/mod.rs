//! Plants: continuous LTI systems and the coupled master-robot + patient-limb handle.

pub mod handle;
pub mod lti;
pub mod stiction_joint;

pub use handle::{Compensation, HandlePlant, MechanicalImpedance};
pub use lti::{Lti, transfer_function};
pub use stiction_joint::{StictionJoint, StictionJointParams};
