//! Controllers of \[lar\]: direct-force-reflection teleoperation and the standalone replay of a
//! learnt impedance with a nonlinear disturbance observer, plus the teleoperator's hybrid
//! matrix and displayed impedance.
//!
//! - [`dfr`]: the DFR teleoperator's master and slave laws (eqs. 11, 17, 18);
//! - [`hybrid`]: the hybrid matrix (21)-(25), `Z_d` (45) in both readings and its fit (49);
//! - [`ndob`]: the nonlinear disturbance observer (A.1)-(A.8), discretised for 1 kHz;
//! - [`replay_impedance`]: the impedance law (37)-(43, corrected) that displays `M_d, B_d, K_d`.

pub mod dfr;
pub mod hybrid;
pub mod ndob;
pub mod replay_impedance;
