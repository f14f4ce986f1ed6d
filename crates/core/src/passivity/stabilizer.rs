//! The variable-damper port stabiliser shared by the one-port TDPC and the M-TDPC.
//!
//! One sample (\[mtdpc\], eqs. 38-41, with the limb credit `c = xi_p - xi_r`; `c = 0` is the
//! one-port TDPC):
//! 1. port power `P_L(n) = c |v_p|^2 + f_p . v_p` with `f_p = -f_th_hat` (eq. 41, 11);
//! 2. observer `LOP_obs(n)` (eq. 40, see [`WindowedEnergyObserver`]);
//! 3. damping `alpha(n) = -LOP_obs(n) / (dT |v_p|^2)` when `LOP_obs(n) < 0`, else 0 (eq. 39);
//! 4. modified force `f_th_mod = f_th_hat - alpha v_p` (eq. 38, sign from energy: the
//!    damper opposes the hand's motion), then the optional force saturation.
//!
//! The observer is fed the power the output *actually* dissipated,
//! `(f_th_hat - f_out) . v_p`, which equals `alpha |v_p|^2` unless the saturation or the
//! damping limit cut the force: then the uncompensated deficit is carried to the next
//! sample instead of being forgotten, and the fault flag says so.

use nalgebra::SVector;

use super::PassivityTelemetry;
use super::observer::WindowedEnergyObserver;
use crate::Fault;
use crate::error::{ConfigError, check_positive};
use crate::math::{check_input, norm};

/// Velocities below this norm (m/s) get no damping: the deficit waits for motion.
pub const MIN_DAMPED_SPEED: f64 = 1e-9;

/// Limits applied by a stabiliser; `None` means no limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilizerLimits {
    /// Saturation of the output force norm (N), applied after modulation. The paper's
    /// experiment uses 30 N.
    pub max_force: Option<f64>,
    /// Upper bound on the injected damping (N s/m).
    pub max_damping: Option<f64>,
    /// Inputs whose velocity component exceeds this (m/s) are refused as absurd.
    pub velocity_sanity: f64,
    /// Inputs whose force component exceeds this (N) are refused as absurd.
    pub force_sanity: f64,
}

impl Default for StabilizerLimits {
    fn default() -> Self {
        Self {
            max_force: None,
            max_damping: None,
            velocity_sanity: 100.0,
            force_sanity: 1.0e5,
        }
    }
}

impl StabilizerLimits {
    /// The default sanity limits with an optional force saturation (N) and damping bound
    /// (N s/m), validated (errors name `max_force` / `max_damping`).
    pub fn new(max_force: Option<f64>, max_damping: Option<f64>) -> Result<Self, ConfigError> {
        let limits = Self {
            max_force,
            max_damping,
            ..Self::default()
        };
        limits.validate()?;
        Ok(limits)
    }

    /// Checks every limit, naming the bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some(f) = self.max_force {
            check_positive("max_force", f)?;
        }
        if let Some(d) = self.max_damping {
            check_positive("max_damping", d)?;
        }
        check_positive("velocity_sanity", self.velocity_sanity)?;
        check_positive("force_sanity", self.force_sanity)?;
        Ok(())
    }
}

/// `v` scaled to norm `limit` given its norm `n > limit` (`saturate_norm`'s scaling), out of
/// line and cold: a saturated sample is the rare one.
#[cold]
#[inline(never)]
fn scaled_to<const N: usize>(v: SVector<f64, N>, limit: f64, n: f64) -> SVector<f64, N> {
    v * (limit / n)
}

/// Observer + variable damper on an N-DOF port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassivityStabilizer<const N: usize> {
    observer: WindowedEnergyObserver,
    credit: f64,
    /// `-1 / dT` (1/s), computed once: eq. (39)'s dissipation `-LOP_obs / dT` is then one
    /// multiplication, `LOP_obs * (-1 / dT)`, the same number as `(-LOP_obs) * (1 / dT)`.
    neg_inv_dt: f64,
    limits: StabilizerLimits,
    /// Telemetry of the last step; its `credited_energy` is the running integral of eq. (44)
    /// and its `credit` is `credit` (both kept here only, not twice).
    telemetry: PassivityTelemetry,
}

impl<const N: usize> PassivityStabilizer<N> {
    /// A stabiliser at sample period `dt` (s) with limb credit `credit` (N s/m) and
    /// forgetting factor `gamma_w`.
    pub fn new(
        dt: f64,
        credit: f64,
        gamma_w: f64,
        limits: StabilizerLimits,
    ) -> Result<Self, ConfigError> {
        if !credit.is_finite() {
            return Err(ConfigError::NonFinite("credit"));
        }
        limits.validate()?;
        let observer = WindowedEnergyObserver::new(dt, gamma_w)?;
        Ok(Self::from_validated(credit, observer, limits))
    }

    /// A stabiliser from parts already validated (crate-internal).
    pub(crate) const fn from_validated(
        credit: f64,
        observer: WindowedEnergyObserver,
        limits: StabilizerLimits,
    ) -> Self {
        Self {
            neg_inv_dt: -(1.0 / observer.dt()),
            observer,
            credit,
            limits,
            telemetry: PassivityTelemetry {
                observed_energy: 0.0,
                alpha: 0.0,
                credit,
                credited_energy: 0.0,
                carried_deficit: 0.0,
                fault: crate::Fault::NONE,
            },
        }
    }

    /// One sample: measured hand velocity `v_p` (m/s) and received therapist force
    /// `f_th_hat` (N) in, force to reflect to the patient (N) out. O(1), no allocation.
    ///
    /// A non-finite or absurd input returns a zero force (the safe output), raises the fault
    /// flag and leaves the observer untouched.
    ///
    /// Always inlined: a caller's sample loop (the Python `run`, the simulator) then keeps
    /// the telemetry in registers instead of reloading the struct this call just stored
    /// (issue 17). The rare paths (refused input, saturation) stay small.
    #[inline(always)]
    pub fn step(&mut self, v_p: &SVector<f64, N>, f_th_hat: &SVector<f64, N>) -> SVector<f64, N> {
        let fault = check_input(v_p, self.limits.velocity_sanity)
            | check_input(f_th_hat, self.limits.force_sanity);
        if fault.input_refused() {
            return self.refuse(fault);
        }
        let dt = self.observer.dt();
        let v2 = v_p.dot(v_p);
        // eq. (41): P_L = (xi_p - xi_r)|v|^2 + f_p . v, with f_p = -f_th_hat (eq. 11).
        let p_l = self.credit * v2 - f_th_hat.dot(v_p);
        // eq. (40)
        let lop = self.observer.observe(p_l);
        let mut fault = Fault::NONE;
        // eq. (39): the damper's alpha and its dissipation `-LOP_obs / dT` when it acts, else
        // 0, written as selections. LLVM still puts the division (and the dissipation's
        // select) under a branch on `damped` in the benches' builds (issue 17); what shortened
        // the step is the division by dT done once, the telemetry written field by field and
        // the refused-input path out of line.
        let damped = lop < 0.0 && v2 > MIN_DAMPED_SPEED * MIN_DAMPED_SPEED;
        let alpha_damped = -lop / (dt * v2);
        let dissipation_damped = lop * self.neg_inv_dt;
        let mut alpha = if damped { alpha_damped } else { 0.0 };
        // Whether the damper delivers exactly the alpha of eq. (39): not when the damping
        // bound, a non-finite alpha or the saturation cut it.
        let mut exact = true;
        if let Some(max_d) = self.limits.max_damping
            && alpha > max_d
        {
            alpha = max_d;
            exact = false;
        }
        if !alpha.is_finite() {
            alpha = 0.0;
            exact = false;
        }
        // eq. (38), sign derived from energy: the damper opposes v_p.
        let f_mod = f_th_hat - v_p * alpha;
        // The saturation of `saturate_norm`, with its scaling on a cold path: the usual,
        // unsaturated sample then carries no data dependency on the norm (the compare only
        // steers a predicted branch), which shortens the loop-carried chain from one sample's
        // observer to the next (issue 17). The same operations, so the same numbers.
        let f_out = match self.limits.max_force {
            Some(limit) => {
                let n = norm(&f_mod);
                if n > limit && n > 0.0 {
                    fault |= Fault::SATURATED;
                    exact = false;
                    scaled_to(f_mod, limit, n)
                } else {
                    f_mod
                }
            }
            None => f_mod,
        };
        // Power the output actually dissipated relative to the received force,
        // `(f_th_hat - f_out) . v_p`. When the damper acts uncut this is `alpha |v_p|^2`,
        // which eq. (39) makes `-LOP_obs / dT`: that form keeps the division of eq. (39) and
        // the force off the chain from one sample's observer to the next (issue 17); it
        // differs from the dot product by rounding only. A cut damper takes the dot product.
        let dissipation = if !exact {
            (f_th_hat - f_out).dot(v_p)
        } else if damped {
            dissipation_damped
        } else {
            0.0
        };
        self.observer.record_dissipation(dissipation);
        let after = lop + dissipation * dt;
        let carried = if after < 0.0 { after } else { 0.0 };
        if carried < -1e-12 {
            fault |= Fault::DEFICIT_CARRIED;
        }
        // eq. (44) with the limb credit in place of the reaction energy. The telemetry is
        // written field by field: `credit` is already there.
        let t = &mut self.telemetry;
        t.credited_energy += (p_l + dissipation) * dt;
        t.observed_energy = lop;
        t.alpha = alpha;
        t.carried_deficit = carried;
        t.fault = fault;
        f_out
    }

    /// A refused (non-finite or absurd) input: the zero force, the fault, the observer
    /// untouched. Out of line and cold, so the inlined `step` stays small.
    #[cold]
    #[inline(never)]
    fn refuse(&mut self, fault: Fault) -> SVector<f64, N> {
        self.observer.record_dissipation(0.0);
        let t = &mut self.telemetry;
        t.observed_energy = self.observer.observed();
        t.alpha = 0.0;
        t.carried_deficit = 0.0;
        t.fault = fault;
        SVector::zeros()
    }

    /// Telemetry of the last step.
    #[inline]
    pub fn telemetry(&self) -> PassivityTelemetry {
        self.telemetry
    }

    /// The limb credit xi_p - xi_r (N s/m).
    pub fn credit(&self) -> f64 {
        self.credit
    }

    /// The observer (read only).
    pub fn observer(&self) -> &WindowedEnergyObserver {
        &self.observer
    }

    /// The limits in force.
    pub fn limits(&self) -> StabilizerLimits {
        self.limits
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.observer.reset();
        self.telemetry = PassivityTelemetry {
            credit: self.credit,
            ..PassivityTelemetry::default()
        };
    }
}

super::port_law!(PassivityStabilizer);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// eqs. (38)-(41) stepped literally, the dissipation always as the dot product
    /// `(f_th_hat - f_out) . v_p`: the reference for the shortened chain of `step`.
    struct Literal {
        lop: f64,
        last: f64,
    }

    impl Literal {
        fn step(
            &mut self,
            c: (f64, f64, f64),
            limits: StabilizerLimits,
            v: Vector2<f64>,
            f: Vector2<f64>,
        ) -> Vector2<f64> {
            let (credit, dt, g) = c;
            let v2 = v.dot(&v);
            let p_l = credit * v2 - f.dot(&v);
            self.lop = g * self.lop + (p_l + g * self.last) * dt;
            let mut alpha = if self.lop < 0.0 && v2 > MIN_DAMPED_SPEED * MIN_DAMPED_SPEED {
                -self.lop / (dt * v2)
            } else {
                0.0
            };
            if let Some(m) = limits.max_damping {
                alpha = alpha.min(m);
            }
            let mut out = f - v * alpha;
            if let Some(m) = limits.max_force
                && out.norm() > m
            {
                out *= m / out.norm();
            }
            self.last = (f - out).dot(&v);
            out
        }
    }

    /// A deterministic, irregular input sequence (no rng in core's tests).
    fn input(k: usize) -> (Vector2<f64>, Vector2<f64>) {
        let x = k as f64;
        let v = Vector2::new((0.37 * x).sin() * 0.4, (0.113 * x).cos() * 0.2);
        // In phase with v (an active, energy-injecting force) plus an irregular part.
        (
            v,
            v * 40.0 + Vector2::new(8.0 * (0.29 * x + 0.4).sin(), 5.0 * (0.07 * x).cos()),
        )
    }

    #[test]
    fn the_shortened_chain_equals_the_literal_dot_product_with_and_without_cuts() {
        let cases = [
            StabilizerLimits::default(),
            StabilizerLimits::new(Some(15.0), None).unwrap(),
            StabilizerLimits::new(None, Some(40.0)).unwrap(),
            StabilizerLimits::new(Some(15.0), Some(40.0)).unwrap(),
        ];
        for limits in cases {
            for (credit, gamma) in [(0.0, 1.0), (2.5, 0.7), (7.0, 0.0)] {
                let dt = 1e-3;
                let mut law = PassivityStabilizer::<2>::new(dt, credit, gamma, limits).unwrap();
                let mut literal = Literal {
                    lop: 0.0,
                    last: 0.0,
                };
                let mut damped = 0;
                for k in 0..5000 {
                    let (v, f) = input(k);
                    let got = law.step(&v, &f);
                    let want = literal.step((credit, dt, gamma), limits, v, f);
                    damped += usize::from(law.telemetry().alpha > 0.0);
                    assert!(
                        (got - want).norm() <= 1e-9 * (1.0 + want.norm()),
                        "{limits:?} credit {credit} sample {k}: {got:?} vs {want:?}"
                    );
                    assert!(
                        (law.telemetry().observed_energy - literal.lop).abs() <= 1e-12,
                        "{limits:?} sample {k}: observer drifted from the literal one"
                    );
                }
                // The case must exercise the damper, or it proves nothing.
                assert!(damped > 100, "{limits:?} credit {credit}: damped {damped}");
            }
        }
    }

    /// The step as it was before issue 17's branch-free form: a branch on eq. (39)'s
    /// condition, `-LOP_obs * (1 / dT)` divided each sample, the telemetry as one struct.
    /// `step` must give the same bits (output and every telemetry field) on every path.
    struct Branchy {
        observer: WindowedEnergyObserver,
        credit: f64,
        limits: StabilizerLimits,
        credited_energy: f64,
        telemetry: PassivityTelemetry,
    }

    impl Branchy {
        fn step(&mut self, v_p: &Vector2<f64>, f_th_hat: &Vector2<f64>) -> Vector2<f64> {
            let fault = check_input(v_p, self.limits.velocity_sanity)
                | check_input(f_th_hat, self.limits.force_sanity);
            if fault.input_refused() {
                self.observer.record_dissipation(0.0);
                self.telemetry = PassivityTelemetry {
                    observed_energy: self.observer.observed(),
                    alpha: 0.0,
                    credit: self.credit,
                    credited_energy: self.credited_energy,
                    carried_deficit: 0.0,
                    fault,
                };
                return Vector2::zeros();
            }
            let dt = self.observer.dt();
            let v2 = v_p.dot(v_p);
            let p_l = self.credit * v2 - f_th_hat.dot(v_p);
            let lop = self.observer.observe(p_l);
            let mut fault = Fault::NONE;
            let damped = lop < 0.0 && v2 > MIN_DAMPED_SPEED * MIN_DAMPED_SPEED;
            let mut alpha = if damped { -lop / (dt * v2) } else { 0.0 };
            let mut exact = true;
            if let Some(max_d) = self.limits.max_damping
                && alpha > max_d
            {
                alpha = max_d;
                exact = false;
            }
            if !alpha.is_finite() {
                alpha = 0.0;
                exact = false;
            }
            let f_mod = f_th_hat - v_p * alpha;
            let f_out = match self.limits.max_force {
                Some(limit) => {
                    let n = norm(&f_mod);
                    if n > limit && n > 0.0 {
                        fault |= Fault::SATURATED;
                        exact = false;
                        f_mod * (limit / n)
                    } else {
                        f_mod
                    }
                }
                None => f_mod,
            };
            let dissipation = if !exact {
                (f_th_hat - f_out).dot(v_p)
            } else if damped {
                -lop * (1.0 / dt)
            } else {
                0.0
            };
            self.observer.record_dissipation(dissipation);
            let after = lop + dissipation * dt;
            let carried = if after < 0.0 { after } else { 0.0 };
            if carried < -1e-12 {
                fault |= Fault::DEFICIT_CARRIED;
            }
            self.credited_energy += (p_l + dissipation) * dt;
            self.telemetry = PassivityTelemetry {
                observed_energy: lop,
                alpha,
                credit: self.credit,
                credited_energy: self.credited_energy,
                carried_deficit: carried,
                fault,
            };
            f_out
        }
    }

    fn bits(t: &PassivityTelemetry) -> [u64; 6] {
        [
            t.observed_energy.to_bits(),
            t.alpha.to_bits(),
            t.credit.to_bits(),
            t.credited_energy.to_bits(),
            t.carried_deficit.to_bits(),
            u64::from(t.fault.bits()),
        ]
    }

    #[test]
    fn the_branch_free_step_gives_the_bits_of_the_branchy_one_on_every_path() {
        let cases = [
            StabilizerLimits::default(),
            StabilizerLimits::new(Some(15.0), None).unwrap(),
            StabilizerLimits::new(None, Some(40.0)).unwrap(),
            StabilizerLimits::new(Some(15.0), Some(40.0)).unwrap(),
        ];
        // Refused inputs, a hand at rest and below the damper's floor, signed zeros, and a
        // sample period small enough for alpha to overflow (its non-finite guard).
        let special = [
            (Vector2::new(f64::NAN, 0.1), Vector2::new(1.0, 0.0)),
            (Vector2::new(0.1, 0.0), Vector2::new(f64::INFINITY, 0.0)),
            (Vector2::new(1e3, 0.0), Vector2::new(1.0, 0.0)),
            (Vector2::new(0.0, 0.0), Vector2::new(3.0, -1.0)),
            (Vector2::new(-0.0, 0.0), Vector2::new(-0.0, 2.0)),
            (Vector2::new(5e-10, -2e-10), Vector2::new(30.0, 30.0)),
            (Vector2::new(0.2, 0.1), Vector2::new(-0.0, -0.0)),
        ];
        for limits in cases {
            for (credit, gamma, dt) in [
                (0.0, 1.0, 1e-3),
                (2.5, 0.7, 1e-2),
                (7.0, 0.0, 1e-3),
                (7.0, 0.7, 1e-310),
            ] {
                let mut law = PassivityStabilizer::<2>::new(dt, credit, gamma, limits).unwrap();
                let mut old = Branchy {
                    observer: WindowedEnergyObserver::new(dt, gamma).unwrap(),
                    credit,
                    limits,
                    credited_energy: 0.0,
                    telemetry: PassivityTelemetry {
                        credit,
                        ..PassivityTelemetry::default()
                    },
                };
                let (mut damped, mut undamped) = (0, 0);
                for k in 0..4000 {
                    let (v, f) = if k % 97 < special.len() {
                        special[k % 97]
                    } else {
                        input(k)
                    };
                    let got = law.step(&v, &f);
                    let want = old.step(&v, &f);
                    assert_eq!(
                        (got[0].to_bits(), got[1].to_bits()),
                        (want[0].to_bits(), want[1].to_bits()),
                        "{limits:?} credit {credit} dt {dt} sample {k}: {got:?} vs {want:?}"
                    );
                    assert_eq!(
                        bits(&law.telemetry()),
                        bits(&old.telemetry),
                        "{limits:?} credit {credit} dt {dt} sample {k}: telemetry"
                    );
                    if law.telemetry().alpha > 0.0 {
                        damped += 1;
                    } else {
                        undamped += 1;
                    }
                }
                // Both values of eq. (39) must be exercised, or the test proves nothing (the
                // subnormal period is there for alpha's non-finite guard).
                if dt >= 1e-6 {
                    assert!(damped > 100 && undamped > 100, "{damped} / {undamped}");
                }
            }
        }
    }
}
