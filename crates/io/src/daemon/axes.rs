//! The daemon's axes: its controllers run on [`DAEMON_MAX_DOF`] Cartesian axes (x, y, z);
//! a site configured with `dof` < [`DAEMON_MAX_DOF`] uses the first `dof`, feeds the
//! controllers zeros on the others and commands zero there. The core controllers give
//! exactly zero output and no fault on zero-input axes, and the used axes behave as an
//! `N = dof` controller would, bit for bit (`tests/unused_axes.rs`).

use nalgebra::SVector;

use crate::wire::MAX_DOF;

/// Largest `dof` the daemon runs: Cartesian x, y, z (<= the wire's [`MAX_DOF`]).
pub const DAEMON_MAX_DOF: usize = 3;

const _: () = assert!(DAEMON_MAX_DOF <= MAX_DOF);

/// A vector on the daemon's axes (m/s or N per axis).
pub type Axes = SVector<f64, DAEMON_MAX_DOF>;

/// The first `dof` slots of a wire vector; the other axes are zero.
#[inline]
pub fn from_wire(a: &[f64; MAX_DOF], dof: usize) -> Axes {
    let mut v = Axes::zeros();
    for (i, x) in v.iter_mut().enumerate().take(dof) {
        *x = a[i];
    }
    v
}

/// A wire vector with the first `dof` axes of `v`; every other slot is exactly zero.
#[inline]
pub fn to_wire(v: &Axes, dof: usize) -> [f64; MAX_DOF] {
    let mut a = [0.0; MAX_DOF];
    for (i, x) in v.iter().enumerate().take(dof) {
        a[i] = *x;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_used_axes_cross_the_wire() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(from_wire(&a, 2), Axes::new(1.0, 2.0, 0.0));
        assert_eq!(from_wire(&a, 3), Axes::new(1.0, 2.0, 3.0));
        assert_eq!(
            to_wire(&Axes::new(1.0, 2.0, 3.0), 1),
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(telerehab_core::math::norm(&Axes::new(3.0, 4.0, 0.0)), 5.0);
    }
}
