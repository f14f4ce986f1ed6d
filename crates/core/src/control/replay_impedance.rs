//! The standalone replay of a learnt impedance: impedance control with the nonlinear
//! disturbance observer, \[lar\] sec. IV.A, eqs. (37)-(43) with (43) corrected.
//!
//! Conventions (\[lar\] spec sec. 2, 6):
//! - Target (37), passive convention: `M_d (p'' - p_d'') + B_d (p' - p_d') + K_d (p - p_d) = f_p`
//!   with `p = fk(theta) - fk(home)` (m) and `f_p` the patient's measured force on the end
//!   effector (N); here `p_d = 0` (the replay holds the plate at home).
//! - Per sample: `w` by backward difference, `p' = J w`;
//!   (42) `a_p = -M_d^-1 [B_d p' + K_d p - f_p]`; (40) `a_q = J^-1 (a_p - J' w)`;
//!   (38) + (43, corrected) `tau_s = M^ a_q + N^ - J^T f_p - tau^_d` (N m), with
//!   `N^ = C(theta, w) w + G(theta)` from the robot model and `tau^_d` from the
//!   [`Ndob`] (or 0 without one). The `-J^T f_p` term is missing from the
//!   printed (43); without it the patient's force acts twice (an option for comparison,
//!   [`ReplayConfig::without_force_feedforward`]).
//! - Near a singular `J` (dexterity below the model's minimum) or with non-finite input: the
//!   damped fallback `tau_s = -D w` (D in N m s/rad, 0 when `w` is unknown) and a fault flag.

use nalgebra::{SMatrix, SVector};

use super::ndob::{Ndob, NdobConfig};
use crate::Fault;
use crate::error::{ConfigError, check_positive, check_range};
use crate::law::Law;
use crate::robot::{RobotModel, checked_jacobian};

/// Validated replay parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayConfig<const N: usize> {
    m_d: SMatrix<f64, N, N>,
    m_d_inv: SMatrix<f64, N, N>,
    b_d: SMatrix<f64, N, N>,
    k_d: SMatrix<f64, N, N>,
    dt: f64,
    damping: f64,
    home: SVector<f64, N>,
    dob: Option<NdobConfig>,
    force_feedforward: bool,
}

impl<const N: usize> ReplayConfig<N> {
    /// The target `M_d` (kg, invertible), `B_d` (N s/m), `K_d` (N/m) (finite), the sample period
    /// `dt` (s), the fallback damping `damping` (N m s/rad, >= 0), the home joint angles, and
    /// the observer (None: no disturbance compensation).
    pub fn new(
        m_d: SMatrix<f64, N, N>,
        b_d: SMatrix<f64, N, N>,
        k_d: SMatrix<f64, N, N>,
        dt: f64,
        damping: f64,
        home: SVector<f64, N>,
        dob: Option<NdobConfig>,
    ) -> Result<Self, ConfigError> {
        for (name, m) in [("m_d", &m_d), ("b_d", &b_d), ("k_d", &k_d)] {
            if m.iter().any(|x| !x.is_finite()) {
                return Err(ConfigError::NonFinite(name));
            }
        }
        if home.iter().any(|x| !x.is_finite()) {
            return Err(ConfigError::NonFinite("home"));
        }
        let m_d_inv = m_d.try_inverse().ok_or(ConfigError::Invalid {
            name: "m_d",
            reason: "must be invertible",
        })?;
        check_positive("dt", dt)?;
        check_range("damping", damping, 0.0, 1e6)?;
        Ok(Self {
            m_d,
            m_d_inv,
            b_d,
            k_d,
            dt,
            damping,
            home,
            dob,
            force_feedforward: true,
        })
    }

    /// The law with (43) as printed (no `-J^T f_p`): for comparison only, the patient's force
    /// then acts twice and the displayed stiffness falls.
    pub fn without_force_feedforward(mut self) -> Self {
        self.force_feedforward = false;
        self
    }

    /// The target inertia `M_d` (kg).
    pub fn m_d(&self) -> &SMatrix<f64, N, N> {
        &self.m_d
    }
}

/// One sample: joint angles (rad) and the measured patient force (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayInput<const N: usize> {
    /// Joint angles (rad).
    pub theta: SVector<f64, N>,
    /// Patient force on the end effector (N).
    pub f_p: SVector<f64, N>,
}

/// Telemetry of the replay law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayTelemetry<const N: usize> {
    /// Commanded Cartesian acceleration `a_p` (m/s^2), eq. (42).
    pub a_p: SVector<f64, N>,
    /// Estimated disturbance `tau^_d` (N m).
    pub tau_d_hat: SVector<f64, N>,
    /// Target force residual `f_p - (M_d p'' + B_d p' + K_d p)` (N), `p''` by backward difference.
    pub residual: SVector<f64, N>,
    /// Cartesian position from home `p` (m).
    pub p: SVector<f64, N>,
    /// Joint torque `tau_s` (N m).
    pub tau_s: SVector<f64, N>,
}

/// The replay impedance law on robot model `R` (`M^ = R::mass_matrix`).
#[derive(Debug, Clone, Copy)]
pub struct ReplayImpedance<const N: usize, const P: usize, R: RobotModel<N, P> + Copy> {
    cfg: ReplayConfig<N>,
    model: R,
    p_home: SVector<f64, N>,
    theta_prev: Option<SVector<f64, N>>,
    w: SVector<f64, N>,
    pd_prev: Option<SVector<f64, N>>,
    dob: Option<Ndob<N>>,
    tel: ReplayTelemetry<N>,
    fault: Fault,
}

impl<const N: usize, const P: usize, R: RobotModel<N, P> + Copy> ReplayImpedance<N, P, R> {
    /// The law for `cfg` on the robot model `model`.
    pub fn new(cfg: ReplayConfig<N>, model: R) -> Self {
        let p_home = model.fk(&cfg.home);
        let z = SVector::zeros();
        Self {
            cfg,
            model,
            p_home,
            theta_prev: None,
            w: z,
            pd_prev: None,
            dob: cfg.dob.map(Ndob::new),
            tel: ReplayTelemetry {
                a_p: z,
                tau_d_hat: z,
                residual: z,
                p: z,
                tau_s: z,
            },
            fault: Fault::NONE,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ReplayConfig<N> {
        &self.cfg
    }

    fn fallback(&mut self, fault: Fault) -> SVector<f64, N> {
        self.fault |= fault;
        let w = if self.w.iter().all(|x| x.is_finite()) {
            self.w
        } else {
            SVector::zeros()
        };
        let tau = -w * self.cfg.damping;
        self.tel.tau_s = tau;
        if let Some(d) = self.dob.as_mut() {
            d.applied(&tau);
        }
        tau
    }
}

impl<const N: usize, const P: usize, R: RobotModel<N, P> + Copy> Law for ReplayImpedance<N, P, R> {
    type Input = ReplayInput<N>;
    type Output = SVector<f64, N>;
    type Telemetry = ReplayTelemetry<N>;

    fn step(&mut self, input: &ReplayInput<N>) -> SVector<f64, N> {
        self.fault = Fault::NONE;
        let theta = input.theta;
        let f_p = input.f_p;
        if !(theta.iter().chain(f_p.iter()).all(|x| x.is_finite())) {
            return self.fallback(Fault::NON_FINITE_INPUT);
        }
        let dt = self.cfg.dt;
        self.w = match self.theta_prev {
            Some(prev) => (theta - prev) / dt,
            None => SVector::zeros(),
        };
        self.theta_prev = Some(theta);
        let w = self.w;
        let (j, j_inv) = match checked_jacobian(&self.model, &theta) {
            Ok((j, inv, _)) => (j, inv),
            Err(_) => return self.fallback(Fault::INPUT_OUT_OF_RANGE),
        };
        let p = self.model.fk(&theta) - self.p_home;
        let pd = j * w;
        // [lar] eq. (42) with p_sd = 0
        let a_p = -(self.cfg.m_d_inv * (self.cfg.b_d * pd + self.cfg.k_d * p - f_p));
        // [lar] eq. (40)
        let a_q = j_inv * (a_p - self.model.jacobian_dot(&theta, &w) * w);
        let m_hat = self.model.mass_matrix(&theta);
        let n_hat = self.model.coriolis(&theta, &w) * w + self.model.gravity(&theta);
        let tau_d_hat = match self.dob.as_mut() {
            Some(d) => match d.estimate(&m_hat, &n_hat, &w) {
                Some(t) => t,
                None => return self.fallback(Fault::INPUT_OUT_OF_RANGE),
            },
            None => SVector::zeros(),
        };
        let tau_p = j.transpose() * f_p;
        // [lar] eqs. (38) + (43), corrected: - J^T f_p
        let mut tau_s = m_hat * a_q + n_hat - tau_d_hat;
        if self.cfg.force_feedforward {
            tau_s -= tau_p;
        }
        if !tau_s.iter().all(|x| x.is_finite()) {
            return self.fallback(Fault::NON_FINITE_INPUT);
        }
        if let Some(d) = self.dob.as_mut() {
            d.applied(&(tau_s + tau_p));
        }
        let pdd = self.pd_prev.map_or(SVector::zeros(), |q| (pd - q) / dt);
        self.pd_prev = Some(pd);
        self.tel = ReplayTelemetry {
            a_p,
            tau_d_hat,
            residual: f_p - (self.cfg.m_d * pdd + self.cfg.b_d * pd + self.cfg.k_d * p),
            p,
            tau_s,
        };
        tau_s
    }
    fn telemetry(&self) -> ReplayTelemetry<N> {
        self.tel
    }
    fn fault(&self) -> Fault {
        self.fault
    }
    fn reset(&mut self) {
        *self = Self::new(self.cfg, self.model);
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::robot::{Handle1, Handle1Params};
    use nalgebra::{Matrix1, Vector1};

    const L: f64 = 0.2667;

    fn model(inertia: f64) -> Handle1 {
        Handle1::new(Handle1Params {
            lever: L,
            inertia,
            damping: 0.0,
            coulomb: 0.0,
            v_coulomb: 0.01,
            min_dexterity: 1e-3,
        })
        .unwrap()
    }

    fn law(
        dob: bool,
        feedforward: bool,
        (m_d, b_d, k_d): (f64, f64, f64),
    ) -> ReplayImpedance<1, 3, Handle1> {
        let dob = dob.then(|| NdobConfig::from_bounds(0.0, 1050.0, 0.15, 1e-3).unwrap());
        let mut cfg = ReplayConfig::new(
            Matrix1::new(m_d),
            Matrix1::new(b_d),
            Matrix1::new(k_d),
            1e-3,
            1.0,
            Vector1::zeros(),
            dob,
        )
        .unwrap();
        if !feedforward {
            cfg = cfg.without_force_feedforward();
        }
        ReplayImpedance::new(cfg, model(0.15))
    }

    /// Frictionless joint of inertia `inertia`, pushed at the plate by `f(t)`, 10 substeps of
    /// semi-implicit Euler per 1 ms sample, ZOH torque. Returns the travel trace (m).
    fn run(
        ctl: &mut ReplayImpedance<1, 3, Handle1>,
        inertia: f64,
        f: impl Fn(f64) -> f64,
        seconds: f64,
    ) -> std::vec::Vec<f64> {
        let (mut th, mut w) = (0.0f64, 0.0f64);
        let mut out = std::vec::Vec::new();
        let n = (seconds * 1000.0) as usize;
        for k in 0..n {
            let t = k as f64 * 1e-3;
            let fp = f(t);
            let tau = ctl.step(&ReplayInput {
                theta: Vector1::new(th),
                f_p: Vector1::new(fp),
            })[0];
            for i in 0..10 {
                let fp = f(t + i as f64 * 1e-4);
                let a = (tau + L * libm::cos(th) * fp) / inertia;
                w += a * 1e-4;
                th += w * 1e-4;
            }
            out.push(L * libm::sin(th));
        }
        out
    }

    #[test]
    fn a_static_push_deflects_by_f_over_k_d() {
        let target = (4.2, 107.8, 2505.6);
        let push = |t: f64| if t > 0.1 { 20.0 } else { 0.0 };
        // The real joint (0.086 + hand) differs from the model's 0.15: the DOB absorbs it.
        let mut ctl = law(true, true, target);
        let x = run(&mut ctl, 0.1, push, 3.0);
        let want = 20.0 / target.2;
        let got = *x.last().unwrap();
        assert!((got / want - 1.0).abs() < 5e-3, "{got} {want}");
        // (43) as printed: the patient's force acts twice, the robot gives way much more.
        let mut wrong = law(true, false, target);
        let x = run(&mut wrong, 0.1, push, 3.0);
        let got_wrong = *x.last().unwrap();
        assert!(got_wrong / want > 1.5, "{got_wrong} {want}");
        // A sign error in K_d's term (a_p = -M^-1[B p' - K p - f]) would be unstable: checked by
        // the travel staying bounded here.
        assert!(x.iter().all(|v| v.abs() < 0.1));
    }

    #[test]
    fn perfect_model_tracks_the_ideal_impedance() {
        // Ideal: M_d x'' + B_d x' + K_d x = f, small angles: compare the travel.
        let (m_d, b_d, k_d) = (4.2, 107.8, 2505.6);
        let f = |t: f64| {
            if (0.2..0.8).contains(&t) {
                20.0 * libm::sin(core::f64::consts::PI * (t - 0.2) / 0.6).powi(2)
            } else {
                0.0
            }
        };
        let mut ctl = law(true, true, (m_d, b_d, k_d));
        let x = run(&mut ctl, 0.15, f, 1.5);
        let (mut xi, mut vi) = (0.0f64, 0.0f64);
        let mut worst: f64 = 0.0;
        let mut peak: f64 = 0.0;
        for (k, xs) in x.iter().enumerate() {
            for i in 0..100 {
                let t = k as f64 * 1e-3 + i as f64 * 1e-5;
                let a = (f(t) - b_d * vi - k_d * xi) / m_d;
                vi += a * 1e-5;
                xi += vi * 1e-5;
            }
            worst = worst.max((xs - xi).abs());
            peak = peak.max(xi.abs());
        }
        assert!(peak > 5e-3);
        assert!(worst < 0.05 * peak, "{worst} {peak}");
    }

    #[test]
    fn non_finite_and_singular_inputs_give_the_damped_fallback() {
        let mut ctl = law(true, true, (4.2, 107.8, 2505.6));
        ctl.step(&ReplayInput {
            theta: Vector1::new(0.0),
            f_p: Vector1::new(0.0),
        });
        let tau = ctl.step(&ReplayInput {
            theta: Vector1::new(f64::NAN),
            f_p: Vector1::new(0.0),
        });
        assert!(tau[0] == 0.0 && ctl.fault().contains(Fault::NON_FINITE_INPUT));
        ctl.reset();
        ctl.step(&ReplayInput {
            theta: Vector1::new(core::f64::consts::FRAC_PI_2 - 0.01),
            f_p: Vector1::zeros(),
        });
        let tau = ctl.step(&ReplayInput {
            theta: Vector1::new(core::f64::consts::FRAC_PI_2),
            f_p: Vector1::zeros(),
        });
        assert!(ctl.fault().contains(Fault::INPUT_OUT_OF_RANGE));
        // -D w with w = 10 rad/s: a damping torque against the motion.
        assert!((tau[0] + 10.0).abs() < 1e-6, "{}", tau[0]);
    }
}
