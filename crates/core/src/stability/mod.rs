//! Stability analysis of the linear parts of a teleoperated rehabilitation system: pure
//! functions without allocation on rational transfer functions of order at most
//! [`MAX_ORDER`].
//!
//! - [`l1`]: the L1 norm `||H||_1 = int |h|` with a certified error bound (\[projection\], the norm
//!   of eq. (15)), [`Unbounded`] for integrators, unstable or improper systems;
//! - [`small_gain`](mod@small_gain): the small-gain test of \[projection\], eq. (15),
//!   `||H_s||_1 ||Z_p^{-1}||_1 < 1`;
//! - [`hinf`]: the H-infinity norm estimated on a frequency grid;
//! - [`circle`]: the circle criterion of \[mirror\] eq. (21) and a general SPR test;
//! - [`delayed`]: root count and delay margin of a delayed positive-feedback loop;
//! - [`trilateral`](mod@trilateral): the stability checker of the trilateral mirror-therapy
//!   system of \[mirror\] sec. III (eqs. 21-27 and the exact delayed loop);
//! - [`positive_real`]: positive-realness of `H(s)` (\[projection\], sec. II), used to validate the
//!   projection filter `H_s` of eq. (12).
//!
//! Coefficients enter in descending powers of `s` ([`TransferFunction::new`]), as on the
//! command line; internally polynomials are ascending ([`poly::Poly`]).

pub mod circle;
pub mod delayed;
pub mod hinf;
pub mod l1;
pub mod poly;
pub mod positive_real;
pub mod small_gain;
pub mod tf;
pub mod trilateral;

/// Largest supported degree of a numerator or denominator.
pub const MAX_ORDER: usize = 8;

pub use circle::{CircleCriterion, CircleReading, Spr, check_spr, circle_criterion};
pub use delayed::{DelayedLoopError, delay_margin, rhp_roots};
pub use hinf::{FrequencyGrid, HinfNorm, hinf_norm};
pub use l1::{L1Norm, L1Options, Unbounded, bibo_stable, l1_norm, l1_norm_with};
pub use positive_real::{NotPositiveReal, check_positive_real, is_positive_real};
pub use small_gain::{NotProvable, SmallGain, Verdict, small_gain};
pub use tf::{TfError, TransferFunction};
pub use trilateral::{
    LtiReport, SmallGainReport, TrilateralError, TrilateralParams, TrilateralReport,
    trilateral_check,
};
