//! Projection-based force reflection, \[projection\] eqs. (13) (resistive, `Sat[0, 1]`) and (14)
//! (assistive, `Sat[-1, 0]`): `f_r = Sat{ f_th_hat . f_v / max(|f_v|^2, epsilon) } f_v`.

use nalgebra::SVector;

use super::{ReflectionTelemetry, Therapy};
use crate::Fault;
use crate::error::{ConfigError, check_positive};
use crate::math::{all_finite, max_abs};

/// Validated parameters of eqs. (13)/(14).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionConfig {
    therapy: Therapy,
    epsilon: f64,
}

impl ProjectionConfig {
    /// `epsilon` (N^2, > 0) is the floor of the denominator `max(|f_v|^2, epsilon)`.
    pub fn new(therapy: Therapy, epsilon: f64) -> Result<Self, ConfigError> {
        check_positive("epsilon", epsilon)?;
        Ok(Self { therapy, epsilon })
    }
    /// Therapy type.
    pub fn therapy(&self) -> Therapy {
        self.therapy
    }
    /// Denominator floor (N^2).
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
}

/// The projection ratio `f_th_hat . f_v / max(|f_v|^2, epsilon)` of eqs. (13)-(17),
/// computed without spurious overflow: finite inputs give a non-NaN result (possibly
/// infinite for absurd magnitudes, which the saturation then handles). NaN when an input is
/// not finite.
#[inline]
pub fn projection_ratio<const N: usize>(
    f_th_hat: &SVector<f64, N>,
    f_v: &SVector<f64, N>,
    epsilon: f64,
) -> f64 {
    let nv2 = f_v.dot(f_v);
    if nv2.is_finite() {
        let p = f_th_hat.dot(f_v) / nv2.max(epsilon);
        if !p.is_nan() {
            return p;
        }
    }
    ratio_scaled(f_th_hat, f_v, epsilon)
}

#[cold]
fn ratio_scaled<const N: usize>(
    f_th_hat: &SVector<f64, N>,
    f_v: &SVector<f64, N>,
    epsilon: f64,
) -> f64 {
    if !all_finite(f_th_hat) || !all_finite(f_v) {
        return f64::NAN;
    }
    let m = max_abs(f_v);
    let big_m = max_abs(f_th_hat);
    if m == 0.0 || big_m == 0.0 {
        return 0.0;
    }
    let u = f_v / m;
    let w = f_th_hat / big_m;
    let nu2 = u.dot(&u); // in [1, N]
    let q = w.dot(&u); // |q| <= N
    if q == 0.0 {
        return 0.0;
    }
    if m * m * nu2 >= epsilon {
        q * (big_m / m) / nu2
    } else {
        q * (big_m * m) / epsilon
    }
}

/// Shared law of eqs. (13), (14), (16), (17): `beta = 0` gives the plain projection.
/// Eqs. (16)/(17) print `f_r^T f_v` inside the saturation and the sign; `f_r` is the output
/// being defined, so we read it as `f_th_hat^T f_v`, as in (13)/(14).
///
/// The usual sample (finite `|f_v|^2` and a finite ratio) takes a short path with the
/// operations of [`projection_ratio`]'s first branch; every other sample goes to
/// [`reflect_rare`], the full law. Both give the same bits (issue 17; test
/// `the_short_path_gives_the_bits_of_the_former_reflect_on_every_input`).
#[cfg(test)]
pub(crate) fn reflect<const N: usize>(
    therapy: Therapy,
    epsilon: f64,
    beta: f64,
    f_th_hat: &SVector<f64, N>,
    f_v: &SVector<f64, N>,
) -> (SVector<f64, N>, ReflectionTelemetry) {
    let mut t = ReflectionTelemetry::default();
    let f_r = reflect_into(therapy, epsilon, beta, f_th_hat, f_v, &mut t);
    (f_r, t)
}

/// [`reflect`] writing the telemetry into `t` (field by field on the usual path: a
/// telemetry struct assembled on the stack and copied was reloaded with a wider load than
/// its stores, a store-forwarding stall in every step).
#[inline(always)]
pub(crate) fn reflect_into<const N: usize>(
    therapy: Therapy,
    epsilon: f64,
    beta: f64,
    f_th_hat: &SVector<f64, N>,
    f_v: &SVector<f64, N>,
    t: &mut ReflectionTelemetry,
) -> SVector<f64, N> {
    let nv2 = f_v.dot(f_v);
    // `nv2.max(epsilon)` for a non-NaN `nv2` (epsilon > 0: no signed zero to choose; equal
    // operands are the same number): one `maxsd`.
    let den = if nv2 > epsilon { nv2 } else { epsilon };
    let p = f_th_hat.dot(f_v) / den;
    // Both finite (by compares only: `nv2` is a sum of squares, never -inf, and `x < inf` is
    // false for NaN): `projection_ratio`'s first branch returning a finite `p`. No
    // arithmetic is added to the step, so its flop count stays the law's.
    if !(nv2 < f64::INFINITY && p.abs() < f64::INFINITY) {
        return reflect_rare(therapy, epsilon, beta, f_th_hat, f_v, t);
    }
    let (f_r, c, augmented, fault) = saturate(therapy, beta, p, f_v);
    // A finite `p` is its own clamp to +-f64::MAX.
    t.ratio = p;
    t.coefficient = c;
    t.augmented = augmented;
    t.fault = fault;
    f_r
}

/// [`reflect`] for every sample: the ratio of [`projection_ratio`] (with its scaled path),
/// the refusal of non-finite inputs, the ratio clamped for the telemetry.
#[cold]
#[inline(never)]
fn reflect_rare<const N: usize>(
    therapy: Therapy,
    epsilon: f64,
    beta: f64,
    f_th_hat: &SVector<f64, N>,
    f_v: &SVector<f64, N>,
    t: &mut ReflectionTelemetry,
) -> SVector<f64, N> {
    let p = projection_ratio(f_th_hat, f_v, epsilon);
    // A finite ratio implies a finite `f_th_hat`: a NaN component makes the dot product NaN,
    // an infinite one makes it infinite or NaN (over a finite, positive denominator), and the
    // scaled path returns NaN for any non-finite input. So the component check runs only
    // when the ratio is not finite; the same faults.
    if !p.is_finite() && (p.is_nan() || !all_finite(f_th_hat)) {
        *t = ReflectionTelemetry {
            fault: Fault::NON_FINITE_INPUT,
            ..ReflectionTelemetry::default()
        };
        return SVector::zeros();
    }
    let (f_r, c, augmented, fault) = saturate(therapy, beta, p, f_v);
    *t = ReflectionTelemetry {
        ratio: p.clamp(-f64::MAX, f64::MAX),
        coefficient: c,
        augmented,
        fault,
    };
    f_r
}

/// The saturation and augmentation of a non-NaN ratio `p`: the output, the coefficient, the
/// augmentation flag and the fault flags.
#[inline(always)]
fn saturate<const N: usize>(
    therapy: Therapy,
    beta: f64,
    p: f64,
    f_v: &SVector<f64, N>,
) -> (SVector<f64, N>, f64, bool, Fault) {
    let (sat, aug) = match therapy {
        // eq. (13) and eq. (16): beta/2 (1 - sign p) f_v; sign(0) := +1 so that the
        // virtual therapist stays silent while no therapist force arrives.
        Therapy::Resistive => (p.clamp(0.0, 1.0), if p < 0.0 { beta } else { 0.0 }),
        // eq. (14) and eq. (17): -beta/2 (1 + sign p) f_v; sign(0) := -1, likewise.
        Therapy::Assistive => (p.clamp(-1.0, 0.0), if p > 0.0 { -beta } else { 0.0 }),
    };
    let c = sat + aug;
    let fault = if sat != p {
        Fault::SATURATED
    } else {
        Fault::NONE
    };
    (f_v * c, c, aug != 0.0, fault)
}

/// Projection-based reflection, eq. (13) or (14), on an N-DOF port. Stateless apart from
/// the telemetry of the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionReflector<const N: usize> {
    config: ProjectionConfig,
    telemetry: ReflectionTelemetry,
}

impl<const N: usize> ProjectionReflector<N> {
    /// Builds the law.
    pub fn new(config: ProjectionConfig) -> Self {
        Self {
            config,
            telemetry: ReflectionTelemetry::default(),
        }
    }

    /// One sample: received therapist force `f_th_hat` (N) and `f_v = H_s v_p` (N) in,
    /// reflected force `f_r` (N) out. Non-finite input: `f_r = 0` and a fault flag.
    #[inline]
    pub fn step(&mut self, f_th_hat: &SVector<f64, N>, f_v: &SVector<f64, N>) -> SVector<f64, N> {
        let c = &self.config;
        reflect_into(
            c.therapy,
            c.epsilon,
            0.0,
            f_th_hat,
            f_v,
            &mut self.telemetry,
        )
    }

    /// Telemetry of the last step.
    pub fn telemetry(&self) -> ReflectionTelemetry {
        self.telemetry
    }

    /// The configuration.
    pub fn config(&self) -> &ProjectionConfig {
        &self.config
    }
}

super::reflection_law!(ProjectionReflector);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector1, Vector3};
    use proptest::prelude::*;

    fn law<const N: usize>(t: Therapy) -> ProjectionReflector<N> {
        ProjectionReflector::new(ProjectionConfig::new(t, 1e-6).unwrap())
    }

    #[test]
    fn resistive_projection_passes_the_resistive_component_and_cancels_the_assistive_one() {
        let mut r = law::<3>(Therapy::Resistive);
        let f_v = Vector3::new(2.0, 0.0, 0.0);
        // Half of f_v along f_v, plus an orthogonal part that is dropped.
        let f = r.step(&Vector3::new(1.0, 5.0, 0.0), &f_v);
        assert_eq!(f, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(r.telemetry().ratio, 0.5);
        assert!(!r.telemetry().saturated());
        // An assistive (task-inverted) therapist force is cancelled.
        let f = r.step(&Vector3::new(-3.0, 0.0, 0.0), &f_v);
        assert_eq!(f, Vector3::zeros());
        assert!(r.telemetry().saturated());
        // A resistive force larger than f_v is limited to f_v.
        let f = r.step(&Vector3::new(30.0, 0.0, 0.0), &f_v);
        assert_eq!(f, f_v);
        assert_eq!(r.telemetry().coefficient, 1.0);
    }

    #[test]
    fn assistive_projection_passes_assistance_and_cancels_resistance() {
        let mut r = law::<1>(Therapy::Assistive);
        let f_v = Vector1::new(10.0); // H_s = 10 N s/m at v_p = 1 m/s
        // The assistive therapist -40 v: coefficient -4 saturates at -1.
        assert_eq!(r.step(&Vector1::new(-40.0), &f_v), Vector1::new(-10.0));
        assert!(r.telemetry().saturated());
        assert_eq!(r.step(&Vector1::new(-4.0), &f_v), Vector1::new(-4.0));
        // A delayed force now opposing the motion gives no reflection at all (Fig. 1).
        assert_eq!(r.step(&Vector1::new(25.0), &f_v), Vector1::new(0.0));
    }

    #[test]
    fn the_epsilon_floor_limits_the_ratio_for_small_f_v() {
        let mut r =
            ProjectionReflector::<1>::new(ProjectionConfig::new(Therapy::Resistive, 1.0).unwrap());
        // |f_v|^2 = 0.01 < epsilon = 1: ratio = 0.05 * 0.1 / 1.
        let f = r.step(&Vector1::new(0.05), &Vector1::new(0.1));
        assert!((r.telemetry().ratio - 0.005).abs() < 1e-15);
        assert!((f[0] - 0.0005).abs() < 1e-15);
        // Zero f_v: zero output whatever the therapist force.
        assert_eq!(
            r.step(&Vector1::new(1e6), &Vector1::new(0.0)),
            Vector1::new(0.0)
        );
        assert!(ProjectionConfig::new(Therapy::Resistive, 0.0).is_err());
        assert_eq!(
            ProjectionConfig::new(Therapy::Assistive, f64::NAN)
                .unwrap_err()
                .parameter(),
            "epsilon"
        );
    }

    #[test]
    fn non_finite_input_gives_zero_force_and_a_fault() {
        let mut r = law::<3>(Therapy::Assistive);
        let f = r.step(
            &Vector3::new(f64::NAN, 0.0, 0.0),
            &Vector3::new(1.0, 0.0, 0.0),
        );
        assert_eq!(f, Vector3::zeros());
        assert_eq!(r.telemetry().fault, Fault::NON_FINITE_INPUT);
        let f = r.step(
            &Vector3::new(-1.0, 0.0, 0.0),
            &Vector3::new(f64::INFINITY, 0.0, 0.0),
        );
        assert_eq!(f, Vector3::zeros());
        assert!(r.telemetry().fault.input_refused());
        let f = r.step(
            &Vector3::new(f64::INFINITY, 0.0, 0.0),
            &Vector3::new(1.0, 0.0, 0.0),
        );
        assert_eq!(f, Vector3::zeros());
    }

    /// The finite-ratio shortcut of `reflect` (issue 17): every non-finite component of
    /// either input, next to zero, finite, huge or infinite partners, still refuses the
    /// sample, for both therapies and with the augmentation.
    #[test]
    fn every_non_finite_component_is_refused_whatever_its_partners() {
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let partners = [0.0, -0.0, 1.0, -3.0, 1e-300, 1e300, f64::MAX];
        for therapy in [Therapy::Resistive, Therapy::Assistive] {
            for beta in [0.0, 0.6] {
                for (i, b, p, q) in (0..9 * partners.len() * partners.len()).map(|k| {
                    let n = partners.len();
                    (
                        k % 3,
                        bad[k / 3 % 3],
                        partners[k / 9 % n],
                        partners[k / (9 * n) % n],
                    )
                }) {
                    let mut good = Vector3::new(p, q, p);
                    let mut broken = good;
                    broken[i] = b;
                    for (f_th, f_v) in [(broken, good), (good, broken)] {
                        let (f, t) = reflect(therapy, 1e-6, beta, &f_th, &f_v);
                        assert_eq!(f, Vector3::zeros(), "{f_th:?} {f_v:?}");
                        assert_eq!(t.fault, Fault::NON_FINITE_INPUT, "{f_th:?} {f_v:?}");
                    }
                    good[i] = f64::MAX;
                    // Finite inputs are never refused, even with an infinite ratio.
                    let (_, t) = reflect(therapy, 1e-6, beta, &good, &Vector3::new(q, p, q));
                    assert!(!t.fault.input_refused(), "{good:?}");
                }
            }
        }
    }

    /// `reflect` before issue 17's short path, frozen verbatim (with the ratio of
    /// `projection_ratio`): the reference of the bit-identity test below.
    fn former_reflect<const N: usize>(
        therapy: Therapy,
        epsilon: f64,
        beta: f64,
        f_th_hat: &SVector<f64, N>,
        f_v: &SVector<f64, N>,
    ) -> (SVector<f64, N>, ReflectionTelemetry) {
        let p = {
            let nv2 = f_v.dot(f_v);
            let mut r = None;
            if nv2.is_finite() {
                let p = f_th_hat.dot(f_v) / nv2.max(epsilon);
                if !p.is_nan() {
                    r = Some(p);
                }
            }
            r.unwrap_or_else(|| ratio_scaled(f_th_hat, f_v, epsilon))
        };
        if !p.is_finite() && (p.is_nan() || !all_finite(f_th_hat)) {
            return (
                SVector::zeros(),
                ReflectionTelemetry {
                    fault: Fault::NON_FINITE_INPUT,
                    ..ReflectionTelemetry::default()
                },
            );
        }
        let (sat, aug) = match therapy {
            Therapy::Resistive => (p.clamp(0.0, 1.0), if p < 0.0 { beta } else { 0.0 }),
            Therapy::Assistive => (p.clamp(-1.0, 0.0), if p > 0.0 { -beta } else { 0.0 }),
        };
        let c = sat + aug;
        (
            f_v * c,
            ReflectionTelemetry {
                ratio: p.clamp(-f64::MAX, f64::MAX),
                coefficient: c,
                augmented: aug != 0.0,
                fault: if sat != p {
                    Fault::SATURATED
                } else {
                    Fault::NONE
                },
            },
        )
    }

    use crate::edge_values::EDGE_VALUES as EDGES;

    /// Both laws' steps against the frozen former `reflect`, bit for bit on the output and
    /// every telemetry field.
    fn assert_same_bits<const N: usize>(f_th: &SVector<f64, N>, f_v: &SVector<f64, N>) {
        for therapy in [Therapy::Resistive, Therapy::Assistive] {
            for epsilon in [1e-6, 1.0, 5e-324, 1e300] {
                for beta in [0.0, 0.6, 1.0] {
                    let (f0, t0) = former_reflect(therapy, epsilon, beta, f_th, f_v);
                    let (f1, t1) = if beta == 0.0 {
                        let mut l = ProjectionReflector::<N>::new(
                            ProjectionConfig::new(therapy, epsilon).unwrap(),
                        );
                        (l.step(f_th, f_v), l.telemetry())
                    } else {
                        let mut l = crate::reflection::AugmentedReflector::<N>::new(
                            crate::reflection::AugmentedConfig::new(therapy, epsilon, beta)
                                .unwrap(),
                        );
                        (l.step(f_th, f_v), l.telemetry())
                    };
                    let same = (0..N).all(|i| f0[i].to_bits() == f1[i].to_bits())
                        && t0.ratio.to_bits() == t1.ratio.to_bits()
                        && t0.coefficient.to_bits() == t1.coefficient.to_bits()
                        && t0.augmented == t1.augmented
                        && t0.fault.bits() == t1.fault.bits();
                    assert!(
                        same,
                        "{therapy:?} eps {epsilon:e} beta {beta} {f_th:?} {f_v:?}: {f0:?} {t0:?} != {f1:?} {t1:?}"
                    );
                    // The tuple form used by the tests above is the same function.
                    let (f2, t2) = reflect(therapy, epsilon, beta, f_th, f_v);
                    assert!(
                        f2.iter()
                            .zip(f1.iter())
                            .all(|(a, b)| a.to_bits() == b.to_bits())
                    );
                    assert_eq!(t2.ratio.to_bits(), t1.ratio.to_bits());
                    assert_eq!(t2.fault, t1.fault);
                }
            }
        }
    }

    /// Issue 17's short path of `reflect` (finite `|f_v|^2` and ratio, one `maxsd`, the
    /// telemetry written field by field, the rest out of line) against the former code: every
    /// pair of edge components for N = 1 and 2, a deterministic sample of them for N = 3,
    /// and the bench's inputs. Fails, e.g., when the short path tests only the ratio's
    /// finiteness (an overflowing `|f_v|^2` then gives a zero ratio instead of the scaled one).
    #[test]
    fn the_short_path_gives_the_bits_of_the_former_reflect_on_every_input() {
        let n = EDGES.len();
        for a in 0..n * n {
            assert_same_bits(&Vector1::new(EDGES[a % n]), &Vector1::new(EDGES[a / n]));
        }
        for a in 0..n * n * n * n {
            let c = |k: u32| EDGES[a / n.pow(k) % n];
            assert_same_bits(
                &nalgebra::Vector2::new(c(0), c(1)),
                &nalgebra::Vector2::new(c(2), c(3)),
            );
        }
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        let mut pick = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            EDGES[(x % n as u64) as usize]
        };
        for _ in 0..20_000 {
            let f_th = Vector3::new(pick(), pick(), pick());
            let f_v = Vector3::new(pick(), pick(), pick());
            assert_same_bits(&f_th, &f_v);
        }
        for k in 0..64 {
            let s = k as f64 * 0.37;
            assert_same_bits(
                &Vector3::new(s.sin() * 9.0, (s + 1.0).cos() * 4.0, -s),
                &Vector3::new((s - 0.4).sin() * 16.0, 1e-4 * s, (2.0 * s).sin()),
            );
        }
    }

    #[test]
    fn absurd_but_finite_magnitudes_keep_the_law_exact() {
        let mut r = law::<3>(Therapy::Resistive);
        let f_v = Vector3::new(1e200, -1e200, 0.0);
        let f = r.step(&Vector3::new(5e199, -5e199, 0.0), &f_v);
        assert_eq!(r.telemetry().ratio, 0.5);
        assert_eq!(f, f_v * 0.5);
        // f_th . f_v overflows: the ratio is +inf, saturated to 1.
        let f = r.step(&Vector3::new(f64::MAX, -f64::MAX, 0.0), &f_v);
        assert_eq!(f, f_v);
        // Opposite overflows (inf - inf) in the naive dot product.
        let f = r.step(
            &Vector3::new(f64::MAX, f64::MAX, 0.0),
            &Vector3::new(1e300, -0.5e300, 0.0),
        );
        assert!(f.iter().all(|x| x.is_finite()));
        assert!(f.dot(&Vector3::new(1.0, -0.5, 0.0)) >= 0.0);
    }

    fn component() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1e3..1e3f64,
            -1e-6..1e-6f64,
            prop::num::f64::NORMAL,
            Just(0.0),
        ]
    }

    fn vec3() -> impl Strategy<Value = Vector3<f64>> {
        (component(), component(), component()).prop_map(|(a, b, c)| Vector3::new(a, b, c))
    }

    fn norm_le(a: &Vector3<f64>, b: &Vector3<f64>, k: f64) -> bool {
        // Component-wise scaled comparison avoids overflow in |.|^2 for huge vectors.
        let s = max_abs(b).max(max_abs(a));
        if s == 0.0 {
            return true;
        }
        crate::math::norm(&(a / s)) <= k * crate::math::norm(&(b / s)) * (1.0 + 1e-15)
    }

    proptest! {
        #[test]
        fn resistive_output_is_along_f_v_and_no_larger(
            f_th in vec3(), f_v in vec3(), eps in 1e-12..10.0f64
        ) {
            let mut r = ProjectionReflector::<3>::new(
                ProjectionConfig::new(Therapy::Resistive, eps).unwrap());
            let f_r = r.step(&f_th, &f_v);
            prop_assert!(f_r.iter().all(|x| x.is_finite()));
            prop_assert!(f_r.dot(&f_v) >= 0.0);
            prop_assert!(norm_le(&f_r, &f_v, 1.0));
            prop_assert!((0.0..=1.0).contains(&r.telemetry().coefficient));
        }

        #[test]
        fn assistive_output_is_against_f_v_and_no_larger(
            f_th in vec3(), f_v in vec3(), eps in 1e-12..10.0f64
        ) {
            let mut r = ProjectionReflector::<3>::new(
                ProjectionConfig::new(Therapy::Assistive, eps).unwrap());
            let f_r = r.step(&f_th, &f_v);
            prop_assert!(f_r.iter().all(|x| x.is_finite()));
            prop_assert!(f_r.dot(&f_v) <= 0.0);
            prop_assert!(norm_le(&f_r, &f_v, 1.0));
        }

        #[test]
        fn output_is_finite_for_any_input_bits(
            a in any::<f64>(), b in any::<f64>(), c in any::<f64>(), d in any::<f64>()
        ) {
            for t in [Therapy::Resistive, Therapy::Assistive] {
                let mut r = ProjectionReflector::<2>::new(ProjectionConfig::new(t, 1e-9).unwrap());
                let f = r.step(&nalgebra::Vector2::new(a, b), &nalgebra::Vector2::new(c, d));
                prop_assert!(f.iter().all(|x| x.is_finite()));
                if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
                    prop_assert_eq!(f, nalgebra::Vector2::zeros());
                    prop_assert!(r.telemetry().fault.input_refused());
                }
            }
        }

        #[test]
        fn one_dof_projection_matches_the_scalar_formula(
            fth in -1e4..1e4f64, fv in -1e4..1e4f64, eps in 1e-9..1.0f64
        ) {
            let mut r = ProjectionReflector::<1>::new(
                ProjectionConfig::new(Therapy::Resistive, eps).unwrap());
            let f = r.step(&Vector1::new(fth), &Vector1::new(fv))[0];
            let expected = ((fth * fv) / (fv * fv).max(eps)).clamp(0.0, 1.0) * fv;
            prop_assert_eq!(f, expected);
        }
    }
}
