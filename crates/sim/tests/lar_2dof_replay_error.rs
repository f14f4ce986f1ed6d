//! Where `lar-2dof`'s Y replay error comes from (its provisional line: relative RMS 0.214
//! against the ceiling 0.2; docs/reproductions.md, `lar-2dof`). The reproduction's
//! standalone phase is rerun with one ingredient changed at a time, on the diagonal target
//! the reproduction identifies (its `zd` diagonals). What the runs show:
//! - the law, the 2-DOF kinematics, the joint coupling and the Jacobian at the working point
//!   are exact: frictionless, with a perfect model (no viscous friction, hand or sensor
//!   noise), both axes follow the ideal to under 1 % relative RMS;
//! - the error is the stiction's: without friction Y falls to about 0.06;
//! - it is not the observer's bandwidth: an 8x faster observer (beta 400) leaves Y unchanged
//!   (X improves);
//! - a larger model inertia `M^_s` in the law lowers it (the torque a stuck joint receives
//!   grows by about `(2/3) M^_s a_q` per sample, `a_q` the commanded joint acceleration,
//!   whatever the observer's rate; the soft Y target asks for small `a_q` near a velocity
//!   reversal). The spec fixes `M^_s` = (61), so the reproduction keeps it;
//! - what matters is the ratio `M^_22 / (M_d,y l_2^2)` of the model's to the target's inertia
//!   (0.25 here): equal ratios give equal errors, a doubled ratio about halves it.
//!
//! Where `lar-2dof-tremor`'s replay misses come from (relative RMS 0.478 (X) and 0.891 (Y)
//! against the provisional ceiling 0.2; docs/reproductions.md, `lar-2dof-tremor`). The
//! standalone phase is rerun with one ingredient changed at a time, on the displayed
//! impedance of the sec. V.C therapist (the consistent reading's low-frequency diagonals,
//! close to what the reproduction identifies). What the runs show:
//! - not the tremor: the same replay without it errs as much;
//! - the law and kinematics are exact (perfect model, no friction: under 1 %);
//! - the observer of sec. V.C, (zeta, beta, sigma2) = (3, 50, 0.5), is the cause on X and
//!   most of Y: it is slow (the linearised loop's slow observer mode is about 20 1/s) and
//!   leaves large errors even without stiction; with sec. V.B's sigma2 = 10 instead (twenty
//!   times larger, nothing else changed) X falls below the ceiling and Y more than halves;
//!   what Y keeps is the stiction at reversals, as in `lar-2dof`.

use nalgebra::{Matrix2, Vector2};
use telerehab_core::control::hybrid::DfrLinear;
use telerehab_sim::rng::Rng;
use telerehab_sim::runner::lar::{PlanarReplayPlant, ideal_response, peg_in_hole, replay_profile};
use telerehab_sim::scenario::{Scenario, load_file};

/// Relative RMS error (x, y) of a replay run against the ideal response of its target.
fn rel_rms(
    rp: &PlanarReplayPlant,
    zd: [Vector2<f64>; 3],
    f_star: &[Vector2<f64>],
    seed: u64,
) -> [f64; 2] {
    let mut rng = Rng::new(seed).fork(2);
    let rec = rp.run(zd, true, f_star, &mut rng).unwrap();
    let mut out = [0.0; 2];
    for (axis, o) in out.iter_mut().enumerate() {
        let f: Vec<f64> = rec.f_p.iter().map(|v| v[axis]).collect();
        let p: Vec<f64> = rec.p_s.iter().map(|v| v[axis]).collect();
        let ideal = ideal_response((zd[0][axis], zd[1][axis], zd[2][axis]), &f, rp.dt);
        let e: f64 = p.iter().zip(&ideal).map(|(a, b)| (a - b).powi(2)).sum();
        let r: f64 = ideal.iter().map(|b| b * b).sum();
        *o = (e / r).sqrt();
    }
    out
}

/// The shipped scenario `name` (a lar scenario).
fn lar_scenario(name: &str) -> telerehab_sim::scenario::LarScenario {
    let path = format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    match load_file(std::path::Path::new(&path)).unwrap() {
        Scenario::Lar(s) => *s,
        _ => panic!("{name} is a lar scenario"),
    }
}

/// The identified target of `lar-2dof` (its JSON `zd.<m|b|k>` diagonals: M, B, K per axis).
const LAR_2DOF_ZD: [[f64; 2]; 3] = [
    [13.548143190577008, 4.854926925572152],
    [103.35161250547341, 47.32039238245599],
    [2951.114740614133, 367.7670782938298],
];

/// The standalone phase of scenario `name`: the scenario, the linear model, the replay
/// plant of the reproduction and its patient profile.
fn replay_setup(
    name: &str,
) -> (
    telerehab_sim::scenario::LarScenario,
    DfrLinear<2>,
    PlanarReplayPlant,
    Vec<Vector2<f64>>,
) {
    let s = lar_scenario(name);
    let lin = DfrLinear::<2>::lar_planar();
    let base = PlanarReplayPlant::of_scenario(&s, &lin);
    let f = replay_profile(&s, base.dt);
    (s, lin, base, f)
}

/// `p` without joint friction, hand, sensor noise, quantisation or viscous friction: the
/// law's model is then the plant.
fn perfect(mut p: PlanarReplayPlant) -> PlanarReplayPlant {
    p.friction.f_s = 0.0;
    p.friction.f_c = 0.0;
    p.hand = [0.0, 0.0];
    p.force_noise = 0.0;
    p.encoder_counts = 0.0;
    p.b_s = Matrix2::zeros();
    p
}

#[test]
fn the_2dof_y_replay_error_is_the_stiction_at_reversals_not_the_law_or_the_observer_rate() {
    let (s, lin, base, f) = replay_setup("lar-2dof");
    let d = &s.two_dof;
    let zd = LAR_2DOF_ZD.map(Vector2::from);
    let run = |rp: &PlanarReplayPlant| rel_rms(rp, zd, &f, d.replay_seed);

    let b = run(&base);
    eprintln!("base: x {:.3}, y {:.3}", b[0], b[1]);
    // The reproduction's own numbers (lar-2dof: X 0.117, Y 0.214).
    assert!(
        (0.10..0.13).contains(&b[0]) && (0.20..0.23).contains(&b[1]),
        "{b:?}"
    );

    let p = run(&perfect(base));
    eprintln!("frictionless, perfect model: x {:.4}, y {:.4}", p[0], p[1]);
    assert!(p[0] < 0.01 && p[1] < 0.01, "{p:?}");

    let mut no_friction = base;
    no_friction.friction.f_s = 0.0;
    no_friction.friction.f_c = 0.0;
    let nf = run(&no_friction);
    eprintln!("no friction: x {:.3}, y {:.3}", nf[0], nf[1]);
    assert!(nf[1] < 0.4 * b[1], "{nf:?}");

    let mut fast = base;
    fast.ndob = [d.ndob[0], 8.0 * d.ndob[1], d.ndob[2]];
    let fo = run(&fast);
    eprintln!("beta x 8: x {:.3}, y {:.3}", fo[0], fo[1]);
    assert!((fo[1] / b[1] - 1.0).abs() < 0.02, "{fo:?}");
    assert!(fo[0] < 0.7 * b[0], "{fo:?}");

    let mut heavy = base;
    heavy.model.m_hat = lin.m_s * (0.15 / 0.086);
    let h = run(&heavy);
    eprintln!("law M^ x 1.74: x {:.3}, y {:.3}", h[0], h[1]);
    assert!(h[1] < 0.75 * b[1], "{h:?}");
}

/// The Y error is set by one ratio, `rho = M^_22 / (M_d,y l_2^2)` (\[lar\] spec sec. 6.5
/// names it for 1-DOF: the fraction of the patient's force imbalance that the law passes to
/// the joint). While joint 2 sticks, the ZOH-exact observer (spec sec. 6.4, deadbeat on joint 2
/// at (10, 50, 10)) gives `u_k = M^ a_q + (u_k-1 + u_k-2) / 2`: the torque ramps by about
/// `(2/3) M^_22 a_q` per sample, and `a_q = J^-1 M_d^-1 (f_p - K_d p - B_d p')`, so the time to
/// ramp from `+F_c` to `-F_s` at a reversal scales as `1 / rho`. Here rho = 0.086 / (4.85
/// 0.2667^2) = 0.25 (lar-replay: 0.15 / (4.0 0.2667^2) = 0.53). Halving the model inertia and
/// the target inertia together (rho unchanged) leaves the Y error where it is; halving the
/// target inertia alone (rho 0.5) about halves it. Neither is a change the spec allows: it fixes
/// `M^_s` = (61) and `M_d` = the consistent reading's low-frequency fit.
#[test]
fn the_2dof_y_replay_error_scales_with_the_model_to_target_inertia_ratio() {
    let (s, lin, base, f) = replay_setup("lar-2dof");
    let d = &s.two_dof;
    let zd = LAR_2DOF_ZD.map(Vector2::from);
    let b = rel_rms(&base, zd, &f, d.replay_seed);
    let mut half_md = zd;
    half_md[0][1] *= 0.5;
    let mut half_model = base;
    half_model.model.m_hat = lin.m_s * 0.5;
    let same = rel_rms(&half_model, half_md, &f, d.replay_seed);
    let doubled = rel_rms(&base, half_md, &f, d.replay_seed);
    eprintln!(
        "rho 0.25: y {:.3}; M^ and M_d,y halved (rho 0.25): y {:.3}; M_d,y halved (rho 0.5): y {:.3}",
        b[1], same[1], doubled[1]
    );
    assert!((same[1] / b[1] - 1.0).abs() < 0.1, "{same:?} vs {b:?}");
    let r = doubled[1] / b[1];
    assert!((0.45..0.65).contains(&r), "{doubled:?} vs {b:?}");
}

#[test]
fn the_tremor_replay_error_is_the_slow_observer_of_sec_vc_not_the_tremor() {
    let (s, _, base, f) = replay_setup("lar-2dof-tremor");
    let d = &s.two_dof;
    let zd = [
        Vector2::new(9.317, 3.648),
        Vector2::new(80.28, 25.47),
        Vector2::new(968.9, 621.6),
    ];
    // The same pushes without the tremor.
    let (pushes, _, _) = peg_in_hole(d, &s.patient, d.replay_duration, d.replay_seed, base.dt);
    let run = |rp: &PlanarReplayPlant, f: &[Vector2<f64>]| rel_rms(rp, zd, f, d.replay_seed);
    let b = run(&base, &f);
    eprintln!("NDOB {:?}: x {:.3}, y {:.3}", d.ndob, b[0], b[1]);
    // The reproduction's misses (X 0.478, Y 0.891 on its identified target).
    assert!(
        (0.3..0.55).contains(&b[0]) && (0.8..0.95).contains(&b[1]),
        "{b:?}"
    );

    // Not the tremor: without it in the replay the error stays within 10 %.
    let nt = run(&base, &pushes);
    eprintln!("no tremor in the replay: x {:.3}, y {:.3}", nt[0], nt[1]);
    for a in 0..2 {
        assert!((nt[a] / b[a] - 1.0).abs() < 0.1, "{nt:?} vs {b:?}");
    }

    // The law and the kinematics: exact with a perfect model and no friction.
    let p = run(&perfect(base), &f);
    eprintln!("frictionless, perfect model: x {:.4}, y {:.4}", p[0], p[1]);
    assert!(p[0] < 0.01 && p[1] < 0.01, "{p:?}");

    // Without stiction the same observer still leaves large errors (viscous friction, the
    // hand): it is slow, whatever the friction.
    let mut nf = base;
    nf.friction.f_s = 0.0;
    nf.friction.f_c = 0.0;
    let nfr = run(&nf, &f);
    eprintln!("no joint friction: x {:.3}, y {:.3}", nfr[0], nfr[1]);
    assert!(nfr[0] > 0.1 && nfr[1] > 0.2, "{nfr:?}");

    // The observer: sec. V.B's sigma2 = 10 instead of V.C's 0.5 (nothing else changed).
    let mut s2 = base;
    s2.ndob = [d.ndob[0], d.ndob[1], 10.0];
    let g = run(&s2, &f);
    eprintln!("sigma2 = 10: x {:.3}, y {:.3}", g[0], g[1]);
    assert!(g[0] < 0.2 && g[0] < 0.25 * b[0], "{g:?}");
    assert!(g[1] < 0.6 * b[1], "{g:?}");
}
