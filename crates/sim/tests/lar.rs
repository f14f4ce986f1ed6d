//! \[lar\]: the reproductions' acceptance, and the tests of the spec's sec. 10 that need the
//! simulated teleoperator or replay robot.

use nalgebra::{Matrix2, Vector1, Vector2};
use proptest::prelude::*;
use telerehab_core::control::hybrid::{Convention, DfrLinear, Mbk};
use telerehab_core::control::ndob::Discretisation;
use telerehab_core::ident::IdentConfig;
use telerehab_sim::reproductions;
use telerehab_sim::rng::Rng;
use telerehab_sim::runner::lar::{
    DfrPlant, Push, ReplayMode, ReplayPlant, ideal_response, identify, push_force,
    replay_spectral_radius,
};
use telerehab_sim::scenario::LarReplay;

fn assert_accepted(name: &str) {
    let r = reproductions::reproduce(name).unwrap();
    let failed: Vec<_> = r.failed().iter().map(|c| c.line.clone()).collect();
    assert!(r.accepted() == Some(true), "{name} failed: {failed:#?}");
}

#[test]
fn lar_displayed_impedance_acceptance() {
    assert_accepted("lar-displayed-impedance");
}

#[test]
fn lar_1dof_acceptance_and_the_prefilter_matters() {
    let r = reproductions::reproduce("lar-1dof").unwrap();
    assert_eq!(r.accepted(), Some(true), "{:#?}", r.failed());
    // Wrong implementation: no pre-filter. M comes out far too low.
    let e = r.number("no_prefilter.error_m").unwrap();
    assert!(e < -0.3, "no pre-filter error on M {e}");
}

#[test]
fn lar_replay_acceptance() {
    assert_accepted("lar-replay");
}

fn plant<const N: usize>(lin: &DfrLinear<N>, arm: [nalgebra::SVector<f64, N>; 3]) -> DfrPlant<N> {
    DfrPlant {
        j_m: lin.j_m,
        j_s: lin.j_s,
        q: lin.q,
        k_f: lin.k_f,
        k_p: lin.k_p,
        k_v: lin.k_v,
        m_m: lin.m_m,
        b_m: lin.b_m,
        m_s: lin.m_s,
        b_s: lin.b_s,
        arm,
        hand: [nalgebra::SVector::zeros(), nalgebra::SVector::zeros()],
        dt: 1e-3,
        delay: 1,
        substeps: 10,
        force_noise: 0.0,
        encoder_counts: 0.0,
    }
}

fn step_force(k: usize, dt: f64) -> f64 {
    Push {
        start: 0.05,
        rise: 0.2,
        hold: 1e9,
        fall: 1.0,
        force: 1.0,
    }
    .at(k as f64 * dt)
}

/// The closed loop of the DFR law (linear plants) has the static stiffness of the consistent
/// Z_d for random stable 1-DOF sets (to 1e-6 relative), and not that of the printed one.
#[test]
fn dfr_static_stiffness_is_the_consistent_k_d_1dof() {
    let mut rng = Rng::new(7);
    for _ in 0..5 {
        let u = |rng: &mut Rng, a: f64, b: f64| a + (b - a) * rng.uniform();
        let mut lin = DfrLinear::<1>::lar_table1();
        lin.k_f[0] = u(&mut rng, 0.2, 0.8);
        lin.k_p[0] = u(&mut rng, 500.0, 3000.0);
        lin.k_v[0] = u(&mut rng, 20.0, 60.0);
        let arm = [
            Vector1::new(u(&mut rng, 0.5, 3.0)),
            Vector1::new(u(&mut rng, 30.0, 150.0)),
            Vector1::new(u(&mut rng, 300.0, 3000.0)),
        ];
        let th = Mbk::diagonal(arm[0], arm[1], arm[2]);
        let kd = lin
            .fit_low_frequency(&th, Convention::Consistent, 1.0)
            .unwrap()
            .k[(0, 0)];
        let n = 15000;
        let f: Vec<Vector1<f64>> = (0..n)
            .map(|k| Vector1::new(20.0 * step_force(k, 1e-3)))
            .collect();
        let rec = plant(&lin, arm)
            .run(&f, &vec![Vector1::zeros(); n], &mut rng)
            .unwrap();
        let k_sim = rec.f_p[n - 1][0] / rec.p_s[n - 1][0];
        assert!((k_sim / kd - 1.0).abs() < 1e-6, "{k_sim} {kd}");
        if let Ok(p) = lin.fit_low_frequency(&th, Convention::AsPrinted, 1.0) {
            assert!((k_sim / p.k[(0, 0)] - 1.0).abs() > 1e-2);
        }
    }
}

#[test]
fn dfr_static_stiffness_is_the_consistent_k_d_2dof() {
    let lin = DfrLinear::<2>::lar_planar();
    let arm = [
        Vector2::new(1.883, 0.182),
        Vector2::new(22.235, 5.847),
        Vector2::new(294.599, 194.156),
    ];
    let kd = lin
        .fit_low_frequency(
            &Mbk::diagonal(arm[0], arm[1], arm[2]),
            Convention::Consistent,
            1.0,
        )
        .unwrap()
        .k;
    let mut c = Matrix2::zeros();
    let mut rng = Rng::new(1);
    for col in 0..2 {
        let n = 20000;
        let mut dir = Vector2::zeros();
        dir[col] = 10.0;
        let f: Vec<Vector2<f64>> = (0..n).map(|k| dir * step_force(k, 1e-3)).collect();
        let rec = plant(&lin, arm)
            .run(&f, &vec![Vector2::zeros(); n], &mut rng)
            .unwrap();
        c.set_column(col, &(rec.p_s[n - 1] / rec.f_p[n - 1][col]));
    }
    let k_sim = c.try_inverse().unwrap();
    for i in 0..2 {
        for j in 0..2 {
            let (a, b) = (k_sim[(i, j)], kd[(i, j)]);
            assert!((a - b).abs() <= 1e-6 * kd.amax(), "{k_sim} {kd}");
        }
    }
}

fn replay_plant(f_s: f64, f_c: f64, inertia: f64, b_s: f64, hand: [f64; 2]) -> ReplayPlant {
    ReplayPlant {
        l: 0.2667,
        inertia,
        b_s,
        hand,
        friction: LarReplay {
            f_s,
            f_c,
            ..LarReplay::default()
        },
        force_noise: 0.0,
        encoder_counts: 0.0,
        dt: 1e-3,
    }
}

/// Frictionless, perfect-model, noise-free replay tracks the ideal impedance; (43) as printed
/// (no `-J^T f_p`) gives about 3x the travel.
#[test]
fn perfect_model_replay_tracks_the_ideal_and_printed_43_does_not() {
    let zd = (4.2, 107.8, 2505.6);
    let l: f64 = 0.2667;
    // Joint + hand inertia equal to the model's 0.15, no damping: the model is exact.
    let p = replay_plant(0.0, 0.0, 0.15 - 0.5 * l * l, 0.0, [0.5, 0.0]);
    let push = [Push {
        start: 0.2,
        rise: 0.15,
        hold: 0.4,
        fall: 0.3,
        force: 30.0,
    }];
    let f = push_force(&push, 1e-3, 2000);
    let mut rng = Rng::new(3);
    let rec = p
        .run(zd, ReplayMode::Dob(Discretisation::ZohExact), &f, &mut rng)
        .unwrap();
    let ideal = ideal_response(zd, &rec.f_p, 1e-3);
    let rms = (rec
        .p_s
        .iter()
        .zip(&ideal)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / ideal.len() as f64)
        .sqrt();
    let peak = rec.p_s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(rms < 2e-5, "RMS {rms} m");
    let wrong = p.run(zd, ReplayMode::DobPrinted43, &f, &mut rng).unwrap();
    let peak_wrong = wrong.p_s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(peak_wrong > 2.0 * peak, "{peak_wrong} vs {peak}");
}

#[test]
fn without_the_observer_the_stiction_robot_does_not_move() {
    let zd = (4.2, 107.8, 2505.6);
    let p = replay_plant(9.0, 6.0, 0.086, 7.92, [0.5, 5.0]);
    let push = [Push {
        start: 0.2,
        rise: 0.15,
        hold: 0.4,
        fall: 0.3,
        force: 30.0,
    }];
    let f = push_force(&push, 1e-3, 2000);
    let mut rng = Rng::new(3);
    let none = p.run(zd, ReplayMode::None, &f, &mut rng).unwrap();
    assert!(none.p_s.iter().all(|x| x.abs() < 1e-9));
    let dob = p
        .run(zd, ReplayMode::Dob(Discretisation::ZohExact), &f, &mut rng)
        .unwrap();
    let peak = dob.p_s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!((peak / (30.0 / zd.2) - 1.0).abs() < 0.15, "{peak}");
}

#[test]
fn the_corrected_observer_loop_is_stable() {
    let p = replay_plant(0.0, 0.0, 0.086, 7.92, [0.5, 5.0]);
    let rho = replay_spectral_radius(&p, (4.2, 107.8, 2505.6), Discretisation::ZohExact).unwrap();
    assert!(rho < 1.0, "{rho}");
}

/// A continuous-time therapist arm driven through the DFR loop: noise-free identification of
/// random therapists is within 10 %, and their consistent Z_d fit is all-positive.
fn identify_noise_free(m: f64, b: f64, k: f64) -> [f64; 3] {
    let lin = DfrLinear::<1>::lar_table1();
    let arm = [Vector1::new(m), Vector1::new(b), Vector1::new(k)];
    let pushes: Vec<Push> = (0..6)
        .map(|i| Push {
            start: 1.0 + 2.5 * i as f64,
            rise: 0.12,
            hold: 0.3,
            fall: 0.3,
            force: 25.0,
        })
        .collect();
    let n = 17000;
    let f: Vec<Vector1<f64>> = push_force(&pushes, 1e-3, n)
        .into_iter()
        .map(Vector1::new)
        .collect();
    let mut rng = Rng::new(5);
    let rec = plant(&lin, arm)
        .run(&f, &vec![Vector1::zeros(); n], &mut rng)
        .unwrap();
    let p: Vec<f64> = rec.p_m.iter().map(|v| v[0]).collect();
    let fth: Vec<f64> = rec.f_th.iter().map(|v| v[0]).collect();
    let out = identify(&p, &fth, &IdentConfig::paper(1e-3).unwrap());
    out.result.unwrap().theta()
}

/// The consistent Z_d of `therapist` (M, B, K) through the Table I teleoperator, fitted
/// M_d s + B_d + K_d/s at 1 Hz (eq. 49).
fn consistent_zd(m: f64, b: f64, k: f64) -> (f64, f64, f64) {
    let z = DfrLinear::<1>::lar_table1()
        .fit_low_frequency(
            &Mbk::diagonal(Vector1::new(m), Vector1::new(b), Vector1::new(k)),
            Convention::Consistent,
            1.0,
        )
        .unwrap();
    (z.m[(0, 0)], z.b[(0, 0)], z.k[(0, 0)])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    /// Over arm-like therapists (0.5-5 kg, natural frequency 1-5 Hz, damping ratio 0.1-1;
    /// a 9261-point grid of this box was all-positive too), the consistent Z_d fit is
    /// all-positive.
    #[test]
    fn arm_like_therapists_have_an_all_positive_consistent_z_d(
        m in 0.5f64..5.0, hz in 1.0f64..5.0, zeta in 0.1f64..1.0
    ) {
        let w = 2.0 * std::f64::consts::PI * hz;
        let k = m * w * w;
        let b = 2.0 * zeta * (k * m).sqrt();
        let (md, bd, kd) = consistent_zd(m, b, k);
        prop_assert!(md > 0.0 && bd > 0.0 && kd > 0.0, "{:?} for {:?}", (md, bd, kd), (m, b, k));
    }
}

/// Our specification claims an all-positive consistent Z_d fit for every therapist in
/// [0.2, 5] kg x [5, 200] N s/m x [100, 5000] N/m. It does not hold at the light corners:
/// a light, heavily damped therapist (0.2 kg, 200 N s/m) or a light, stiff one (0.2 kg,
/// 5000 N/m, 25 Hz natural frequency) gets a negative fitted mass M_d, while B_d and K_d
/// stay positive. A 1 Hz M-B-K fit of an impedance that is far from M-B-K form there.
#[test]
fn the_consistent_z_d_fit_has_a_negative_mass_for_light_heavily_damped_or_stiff_therapists() {
    for (m, b, k) in [(0.2, 200.0, 100.0), (0.2, 5.0, 5000.0)] {
        let (md, bd, kd) = consistent_zd(m, b, k);
        assert!(
            md < 0.0 && bd > 0.0 && kd > 0.0,
            "{:?} for {:?}",
            (md, bd, kd),
            (m, b, k)
        );
    }
    // An arm-like therapist of the same mass range is all-positive.
    let (md, bd, kd) = consistent_zd(0.2, 100.0, 100.0);
    assert!(md > 0.0 && bd > 0.0 && kd > 0.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]
    /// Over arm-like impedances (natural frequency and damping ratio of human arms). Outside
    /// it the 100 ms window the search picks first does not pin every parameter: a soft,
    /// heavily damped arm (K = 100 N/m, B = 95 N s/m, M = 3.7 kg) comes out with K 40 % low,
    /// a lightly damped one (B = 5 N s/m) with B 50 % high (the spec's sec. 4.8 sampling bias
    /// of a few N s/m). Both are reported, not hidden.
    #[test]
    fn random_arm_like_therapists_are_identified_within_10_percent(
        m in 0.5f64..3.0, b in 20.0f64..150.0, k in 500.0f64..5000.0
    ) {
        let th = identify_noise_free(m, b, k);
        for (got, want) in th.iter().zip([m, b, k]) {
            prop_assert!((got / want - 1.0).abs() < 0.10, "{:?} vs {:?}", th, (m, b, k));
        }
    }
}

/// `lar-2dof`: every identification line holds. The replay lines are the spec's provisional
/// ceilings; their numbers are reported (README), and the observer must help on both axes.
#[test]
fn lar_2dof_identification_lines_hold_and_the_observer_helps() {
    let r = reproductions::reproduce("lar-2dof").unwrap();
    let failed: Vec<_> = r
        .failed()
        .iter()
        .filter(|c| !c.line.starts_with("replay"))
        .map(|c| c.line.clone())
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
    for a in ["x", "y"] {
        let b = r.number(&format!("replay.dob_benefit.{a}")).unwrap();
        assert!(b >= 3.0, "{a}: {b}");
    }
}

/// `lar-2dof-tremor` (sec. V.C): the identification means hold their bands under the 3 Hz
/// tremor; the lines the tremor breaks are the known misses (docs/reproductions.md), which
/// must still fail: when one passes, remove it here, in python/tests and in the docs.
#[test]
fn lar_2dof_tremor_identification_means_hold_and_the_known_misses_still_fail() {
    let r = reproductions::reproduce("lar-2dof-tremor").unwrap();
    let known = [
        "session 1 x:",
        "session 2 x:",
        "replay x (provisional)",
        "replay y (provisional)",
    ];
    let failed: Vec<_> = r
        .failed()
        .iter()
        .filter(|c| !known.iter().any(|k| c.line.starts_with(k)))
        .map(|c| c.line.clone())
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
    for k in known {
        assert!(
            r.failed().iter().any(|c| c.line.starts_with(k)),
            "`{k}` passes now: remove it from the known misses"
        );
    }
    // The tremor is in the record: V.C's arm identified, not V.B's.
    for (axis, truth) in [("x", 294.599), ("y", 194.156)] {
        let k = r.number(&format!("identified.{axis}.k")).unwrap();
        assert!((k / truth - 1.0).abs() < 0.15, "{axis}: K {k} vs {truth}");
    }
    let period = r.number("tremor.period_ms").unwrap();
    assert!((period - 1e3 / 3.0).abs() < 1e-9, "{period}");
}

/// The 2-DOF replay robot's force sensor reads the hand's force of the motion the robot
/// actually made (spec sec. 7.2: sampled from the state at the end of the last interval),
/// also right after a Karnopp stop (spec sec. 6.5: "crossing zero within a step: stop
/// there"). With one substep per sample the joint acceleration of the last interval is the
/// second difference of the sampled motion, so the measured force must equal
/// `f* - m_h p'' - b_h p'` with `p''`, `p'` the backward differences of the recorded travel.
/// Wrong implementation caught: a stopped joint's sensor using the acceleration it would have
/// had without the stop (the one friction was about to apply), which reads a hand force of
/// up to a few N that the hand never applied, at every stop.
#[test]
fn the_2dof_replay_sensor_reads_the_hand_force_of_the_motion_also_after_a_stop() {
    let path = format!("{}/scenarios/lar-2dof.toml", env!("CARGO_MANIFEST_DIR"));
    let s = match telerehab_sim::scenario::load_file(std::path::Path::new(&path)).unwrap() {
        telerehab_sim::scenario::Scenario::Lar(s) => *s,
        _ => panic!("lar-2dof is a lar scenario"),
    };
    let lin = DfrLinear::<2>::lar_planar();
    let mut rp = telerehab_sim::runner::lar::PlanarReplayPlant::of_scenario(&s, &lin);
    rp.friction.substeps = 1;
    rp.force_noise = 0.0;
    rp.encoder_counts = 0.0;
    let mut f = telerehab_sim::runner::lar::replay_profile(&s, rp.dt);
    f.truncate(12_000);
    let zd = [
        Vector2::new(13.5, 4.85),
        Vector2::new(103.0, 47.3),
        Vector2::new(2950.0, 368.0),
    ];
    let rec = rp.run(zd, true, &f, &mut Rng::new(1)).unwrap();
    let (hm, hb, h) = (rp.hand[0], rp.hand[1], rp.dt);
    let mut worst: f64 = 0.0;
    for (k, fk) in f.iter().enumerate().skip(2) {
        let (p0, p1, p2) = (rec.p_s[k], rec.p_s[k - 1], rec.p_s[k - 2]);
        let want = fk - ((p0 - p1 * 2.0 + p2) / (h * h)) * hm - ((p0 - p1) / h) * hb;
        worst = worst.max((rec.f_p[k] - want).amax());
    }
    // The plate moved (stick-slip at many reversals) and the sensor agrees with its motion.
    let peak = rec.p_s.iter().map(|p| p.amax()).fold(0.0, f64::max);
    assert!(peak > 5e-3, "{peak}");
    assert!(worst < 0.02, "sensor vs motion: {worst} N");
}
