//! telerehab-core: the control laws of haptics-enabled tele-rehabilitation.
//!
//! `#![no_std]`, no `alloc`: every controller is built once from a validated configuration
//! and then stepped with O(1) work, no allocation and no panic. Non-finite or absurd inputs
//! give a defined safe output and raise a [`Fault`] flag.
//!
//! Units are SI throughout (m, s, N, N s/m, J, W); the sample period is always a parameter.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod adaptive;
pub mod control;
#[cfg(test)]
mod edge_values;
pub mod error;
pub mod fault;
pub mod ident;
pub mod law;
pub mod math;
pub mod passivity;
pub mod reflection;
pub mod robot;
pub mod stability;
pub mod therapy;

pub use error::ConfigError;
pub use fault::Fault;
pub use law::Law;
