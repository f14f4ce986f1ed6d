//! Direct force reflection (DFR) teleoperation, \[lar\] sec. II, eqs. (11), (17), (18).
//!
//! Conventions (\[lar\] spec sec. 2, 3.1):
//! - Joint space: `M theta'' + C theta' + G + F = tau + J^T f_ext`.
//! - Slave (patient side), eq. (17) with (11):
//!   `tau_s = K_v (Q theta_m' - theta_s') + K_p (Q theta_m - theta_s)` (N m), i.e.
//!   `T_s = K_s (Q Theta_m' - Theta_s')` with `K_s = diag(K_v + K_p / s)`; `theta_m`,
//!   `theta_m'` are the master's joint angle (rad) and velocity (rad/s) as received.
//! - Master (therapist side), eq. (18): `tau_m = J_m^T K_f f_p` (N m) with `f_p` the patient's
//!   force on the slave end effector (N) as received and `K_f = diag(K_f,i)`.
//! - Non-finite input: zero torque on that side and [`Fault::NON_FINITE_INPUT`].

use nalgebra::{SMatrix, SVector};

use crate::Fault;
use crate::error::{ConfigError, check_range};
use crate::law::Law;

/// Largest accepted gain (N m/rad, N m s/rad or dimensionless).
pub const MAX_DFR_GAIN: f64 = 1e7;

/// Validated DFR gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfrConfig<const N: usize> {
    k_f: SVector<f64, N>,
    k_p: SVector<f64, N>,
    k_v: SVector<f64, N>,
    q: SMatrix<f64, N, N>,
}

impl<const N: usize> DfrConfig<N> {
    /// `k_f` force-reflection gains, `k_p` (N m/rad) and `k_v` (N m s/rad) slave PD gains (each
    /// finite and >= 0), `q` the joint map (finite).
    pub fn new(
        k_f: SVector<f64, N>,
        k_p: SVector<f64, N>,
        k_v: SVector<f64, N>,
        q: SMatrix<f64, N, N>,
    ) -> Result<Self, ConfigError> {
        for i in 0..N {
            check_range("k_f", k_f[i], 0.0, MAX_DFR_GAIN)?;
            check_range("k_p", k_p[i], 0.0, MAX_DFR_GAIN)?;
            check_range("k_v", k_v[i], 0.0, MAX_DFR_GAIN)?;
        }
        if q.iter().any(|x| !x.is_finite()) {
            return Err(ConfigError::NonFinite("q"));
        }
        Ok(Self { k_f, k_p, k_v, q })
    }

    /// The joint map `Q`.
    pub fn q(&self) -> &SMatrix<f64, N, N> {
        &self.q
    }
}

/// One sample of both sites.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfrInput<const N: usize> {
    /// Master joint angles as received by the slave (rad).
    pub theta_m: SVector<f64, N>,
    /// Master joint velocities as received by the slave (rad/s).
    pub omega_m: SVector<f64, N>,
    /// Slave joint angles (rad).
    pub theta_s: SVector<f64, N>,
    /// Slave joint velocities (rad/s).
    pub omega_s: SVector<f64, N>,
    /// Patient force on the slave end effector as received by the master (N).
    pub f_p: SVector<f64, N>,
    /// Master Jacobian `J_m(theta_m)` at the master (m/rad).
    pub j_m: SMatrix<f64, N, N>,
}

/// The torques of both sites (N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfrOutput<const N: usize> {
    /// Master motor torques `tau_m` (N m).
    pub tau_m: SVector<f64, N>,
    /// Slave motor torques `tau_s` (N m).
    pub tau_s: SVector<f64, N>,
}

/// Telemetry: the last torques and the joint position error `Q theta_m - theta_s` (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DfrTelemetry<const N: usize> {
    /// Last output.
    pub torques: DfrOutput<N>,
    /// `Q theta_m - theta_s` (rad).
    pub position_error: SVector<f64, N>,
}

/// The DFR teleoperator's two laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dfr<const N: usize> {
    cfg: DfrConfig<N>,
    tel: DfrTelemetry<N>,
    fault: Fault,
}

fn finite<const R: usize, const C: usize>(x: &SMatrix<f64, R, C>) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// True when every component is finite, by compares only (`|x| < inf` is false for NaN and
/// the infinities): no arithmetic is added to the step, so its flop count stays the law's.
#[inline(always)]
fn all_below_inf<const N: usize>(x: &SVector<f64, N>) -> bool {
    x.iter().fold(true, |ok, v| ok & (v.abs() < f64::INFINITY))
}

impl<const N: usize> Dfr<N> {
    /// A teleoperator with gains `cfg`.
    pub fn new(cfg: DfrConfig<N>) -> Self {
        Self {
            cfg,
            tel: DfrTelemetry {
                torques: DfrOutput {
                    tau_m: SVector::zeros(),
                    tau_s: SVector::zeros(),
                },
                position_error: SVector::zeros(),
            },
            fault: Fault::NONE,
        }
    }

    /// Master torque (18) `tau_m = J_m^T K_f f_p` (N m); zero and a fault for non-finite input.
    #[inline]
    pub fn master_torque(
        &mut self,
        j_m: &SMatrix<f64, N, N>,
        f_p_remote: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        // [lar] eq. (18)
        let tau = j_m.transpose() * self.cfg.k_f.component_mul(f_p_remote);
        // Every input enters every product of the torque (a zero gain or Jacobian entry
        // still multiplies it), and a product or sum with a NaN or infinite operand is
        // never finite, so a finite torque implies finite inputs: the component checks run
        // only when it is not (issue 17: off the usual sample's path); the same faults.
        if !all_below_inf(&tau) {
            return self.master_torque_checked(j_m, f_p_remote);
        }
        self.tel.torques.tau_m = tau;
        tau
    }

    /// [`Self::master_torque`] with every input component checked first.
    #[cold]
    #[inline(never)]
    fn master_torque_checked(
        &mut self,
        j_m: &SMatrix<f64, N, N>,
        f_p_remote: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let tau = if finite(j_m) && finite(f_p_remote) {
            // [lar] eq. (18)
            j_m.transpose() * self.cfg.k_f.component_mul(f_p_remote)
        } else {
            self.fault |= Fault::NON_FINITE_INPUT;
            SVector::zeros()
        };
        self.tel.torques.tau_m = tau;
        tau
    }

    /// Slave torque (17) with (11) (N m); zero and a fault for non-finite input.
    #[inline]
    pub fn slave_torque(
        &mut self,
        theta_m_remote: &SVector<f64, N>,
        omega_m_remote: &SVector<f64, N>,
        theta_s: &SVector<f64, N>,
        omega_s: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let e = self.cfg.q * theta_m_remote - theta_s;
        let ed = self.cfg.q * omega_m_remote - omega_s;
        // [lar] eqs. (11), (17)
        let tau = self.cfg.k_v.component_mul(&ed) + self.cfg.k_p.component_mul(&e);
        // A finite torque implies finite inputs (as in `master_torque`: each input enters a
        // product or sum of a torque component); otherwise the checked path decides.
        if !all_below_inf(&tau) {
            return self.slave_torque_checked(theta_m_remote, omega_m_remote, theta_s, omega_s);
        }
        self.tel.position_error = e;
        self.tel.torques.tau_s = tau;
        tau
    }

    /// [`Self::slave_torque`] with every input component checked first.
    #[cold]
    #[inline(never)]
    fn slave_torque_checked(
        &mut self,
        theta_m_remote: &SVector<f64, N>,
        omega_m_remote: &SVector<f64, N>,
        theta_s: &SVector<f64, N>,
        omega_s: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let ok =
            finite(theta_m_remote) && finite(omega_m_remote) && finite(theta_s) && finite(omega_s);
        let tau = if ok {
            let e = self.cfg.q * theta_m_remote - theta_s;
            let ed = self.cfg.q * omega_m_remote - omega_s;
            self.tel.position_error = e;
            // [lar] eqs. (11), (17)
            self.cfg.k_v.component_mul(&ed) + self.cfg.k_p.component_mul(&e)
        } else {
            self.fault |= Fault::NON_FINITE_INPUT;
            SVector::zeros()
        };
        self.tel.torques.tau_s = tau;
        tau
    }
}

impl<const N: usize> Law for Dfr<N> {
    type Input = DfrInput<N>;
    type Output = DfrOutput<N>;
    type Telemetry = DfrTelemetry<N>;

    /// Inlined into the caller's loop (issue 17): out of line, its two-field output went
    /// through two 8-byte stores that the caller read back as one 16-byte load, a
    /// store-forwarding stall.
    #[inline]
    fn step(&mut self, i: &DfrInput<N>) -> DfrOutput<N> {
        self.fault = Fault::NONE;
        // The slave's torque first: computed after the master's, its gain loads overlapped
        // the master's telemetry store (a store-forwarding stall, 17.7 against 11 ns per
        // N = 1 step on the bench machine). Both are independent; the results are the same.
        let tau_s = self.slave_torque(&i.theta_m, &i.omega_m, &i.theta_s, &i.omega_s);
        let tau_m = self.master_torque(&i.j_m, &i.f_p);
        DfrOutput { tau_m, tau_s }
    }
    fn telemetry(&self) -> DfrTelemetry<N> {
        self.tel
    }
    fn fault(&self) -> Fault {
        self.fault
    }
    fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    fn planar() -> Dfr<2> {
        Dfr::new(
            DfrConfig::new(
                Vector2::new(0.3, 0.3),
                Vector2::new(4629.5, 1468.61),
                Vector2::new(57.87, 18.36),
                Matrix2::new(1.0, 0.0, -1.0, 1.0),
            )
            .unwrap(),
        )
    }

    #[test]
    fn slave_pulls_toward_q_theta_m_and_master_reflects_along_j_transpose() {
        let mut d = planar();
        let out = d.step(&DfrInput {
            theta_m: Vector2::new(0.1, 0.3),
            omega_m: Vector2::zeros(),
            theta_s: Vector2::new(0.1, 0.2),
            omega_s: Vector2::zeros(),
            f_p: Vector2::new(10.0, 0.0),
            j_m: Matrix2::new(-0.254, 0.0, 0.0, 0.2667),
        });
        // Q theta_m = (0.1, 0.2): no error, no torque (a wrong Q = I would give K_p2 * 0.1).
        assert!(out.tau_s.norm() < 1e-12, "{}", out.tau_s);
        // tau_m = J^T K_f f: the reflected force pushes the handle along the patient's force:
        // the hand must hold -K_f f = -3 N along x, tau_m1 = -0.254 * 3.
        assert!((out.tau_m[0] + 0.254 * 3.0).abs() < 1e-12);
        assert!(d.fault().is_none());
        let out = d.step(&DfrInput {
            theta_m: Vector2::new(0.0, 0.0),
            omega_m: Vector2::new(0.0, 1.0),
            theta_s: Vector2::new(0.0, 0.0),
            omega_s: Vector2::zeros(),
            f_p: Vector2::zeros(),
            j_m: Matrix2::identity(),
        });
        // A master joint-2 velocity maps to slave joint 2 only (Q row 2 = [-1, 1]).
        assert!(out.tau_s[0].abs() < 1e-12 && (out.tau_s[1] - 18.36).abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_gives_zero_torque_and_a_flag() {
        let mut d = planar();
        let out = d.step(&DfrInput {
            theta_m: Vector2::new(f64::NAN, 0.0),
            omega_m: Vector2::zeros(),
            theta_s: Vector2::zeros(),
            omega_s: Vector2::zeros(),
            f_p: Vector2::new(f64::INFINITY, 0.0),
            j_m: Matrix2::identity(),
        });
        assert_eq!(out.tau_s, Vector2::zeros());
        assert_eq!(out.tau_m, Vector2::zeros());
        assert!(d.fault().contains(Fault::NON_FINITE_INPUT));
        assert!(
            DfrConfig::new(
                Vector2::new(-1.0, 0.0),
                Vector2::zeros(),
                Vector2::zeros(),
                Matrix2::identity()
            )
            .is_err()
        );
    }

    /// `Dfr::step` before issue 17's unchecked fast path, frozen verbatim (the slave's torque,
    /// then the master's, each after the component checks of its inputs).
    fn former_step<const N: usize>(d: &mut Dfr<N>, i: &DfrInput<N>) -> DfrOutput<N> {
        d.fault = Fault::NONE;
        let ok =
            finite(&i.theta_m) && finite(&i.omega_m) && finite(&i.theta_s) && finite(&i.omega_s);
        let tau_s = if ok {
            let e = d.cfg.q * i.theta_m - i.theta_s;
            let ed = d.cfg.q * i.omega_m - i.omega_s;
            d.tel.position_error = e;
            d.cfg.k_v.component_mul(&ed) + d.cfg.k_p.component_mul(&e)
        } else {
            d.fault |= Fault::NON_FINITE_INPUT;
            SVector::zeros()
        };
        d.tel.torques.tau_s = tau_s;
        let tau_m = if finite(&i.j_m) && finite(&i.f_p) {
            i.j_m.transpose() * d.cfg.k_f.component_mul(&i.f_p)
        } else {
            d.fault |= Fault::NON_FINITE_INPUT;
            SVector::zeros()
        };
        d.tel.torques.tau_m = tau_m;
        DfrOutput { tau_m, tau_s }
    }

    use crate::edge_values::EDGE_VALUES as EDGES;

    fn bits<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> [[u64; R]; C] {
        core::array::from_fn(|c| core::array::from_fn(|r| m[(r, c)].to_bits()))
    }

    fn same_run<const N: usize>(cfg: DfrConfig<N>, seed: u64, steps: usize, p_edge: u64) {
        let (mut a, mut b) = (Dfr::new(cfg), Dfr::new(cfg));
        let mut x = seed;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut value = || {
            let r = next();
            if r % 100 < p_edge {
                EDGES[(r / 100 % EDGES.len() as u64) as usize]
            } else {
                (r >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
            }
        };
        for _ in 0..steps {
            let i = DfrInput::<N> {
                theta_m: SVector::from_fn(|_, _| value()),
                omega_m: SVector::from_fn(|_, _| value()),
                theta_s: SVector::from_fn(|_, _| value()),
                omega_s: SVector::from_fn(|_, _| value()),
                f_p: SVector::from_fn(|_, _| value()),
                j_m: SMatrix::from_fn(|_, _| value()),
            };
            let o0 = former_step(&mut a, &i);
            let o1 = Law::step(&mut b, &i);
            assert_eq!(bits(&o0.tau_m), bits(&o1.tau_m), "{i:?}");
            assert_eq!(bits(&o0.tau_s), bits(&o1.tau_s), "{i:?}");
            let (t0, t1) = (a.telemetry(), b.telemetry());
            assert_eq!(bits(&t0.torques.tau_m), bits(&t1.torques.tau_m), "{i:?}");
            assert_eq!(bits(&t0.torques.tau_s), bits(&t1.torques.tau_s), "{i:?}");
            assert_eq!(bits(&t0.position_error), bits(&t1.position_error), "{i:?}");
            assert_eq!(a.fault().bits(), b.fault().bits(), "{i:?}");
        }
    }

    /// Issue 17's fast path (the component checks only when a torque is not finite) against
    /// the frozen former step: outputs, telemetry (the position error kept across refused
    /// samples) and faults bit for bit, over runs mixing ordinary inputs with signed zeros,
    /// subnormals, overflowing magnitudes, NaN and infinities, with zero, unit and maximal
    /// gains and a `Q` with zeros. Fails, e.g., when the fast path tests only the first
    /// torque component (a non-finite `theta_s[1]` then passes unflagged).
    #[test]
    fn the_fast_path_gives_the_bits_of_the_checked_step_on_every_path() {
        let q2 = Matrix2::new(1.0, 0.0, -1.0, 1.0);
        let cfgs2 = [
            planar().cfg,
            DfrConfig::new(Vector2::zeros(), Vector2::zeros(), Vector2::zeros(), q2).unwrap(),
            DfrConfig::new(
                Vector2::repeat(MAX_DFR_GAIN),
                Vector2::repeat(MAX_DFR_GAIN),
                Vector2::new(0.0, MAX_DFR_GAIN),
                Matrix2::new(0.0, 0.0, 0.0, 1.0),
            )
            .unwrap(),
        ];
        for (k, cfg) in cfgs2.into_iter().enumerate() {
            for (p, seed) in [(0, 1), (3, 2), (20, 3), (60, 4)] {
                same_run(cfg, seed * 7919 + k as u64, 20_000, p);
            }
        }
        let one = nalgebra::Vector1::new(1.0);
        let cfgs1 = [
            DfrConfig::new(
                one * 0.3,
                one * 4629.5,
                one * 57.87,
                nalgebra::Matrix1::new(1.0),
            )
            .unwrap(),
            DfrConfig::new(one * 0.0, one * 0.0, one * 0.0, nalgebra::Matrix1::new(0.0)).unwrap(),
        ];
        for (k, cfg) in cfgs1.into_iter().enumerate() {
            for (p, seed) in [(0, 5), (10, 6), (50, 7)] {
                same_run(cfg, seed * 104_729 + k as u64, 20_000, p);
            }
        }
    }
}
