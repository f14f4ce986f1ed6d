//! Robot rendering of the \[mirror\] session (spec section 5, "robot mode"): admittance
//! control with the handle force measured one sample late. A rendered mass below the hand's
//! oscillates at half the sampling rate unless the force is filtered; with a low-pass on the
//! force the session tracks the ideal rendering. The reproductions keep the ideal plant.

use nalgebra::Vector2;
use telerehab_sim::reproductions::find;
use telerehab_sim::reproductions::mirror::{accept_til, til_report};
use telerehab_sim::runner::mirror::{
    MirrorOutcome, MirrorSim, Rendering, RobotRendering, run_mirror,
};
use telerehab_sim::scenario::{MirrorScenario, PilLimb, Scenario};

fn scenario() -> MirrorScenario {
    match find("mirror-til").unwrap().load().unwrap() {
        Scenario::Mirror(m) => *m,
        _ => panic!("mirror-til is a mirror scenario"),
    }
}

fn robot(force_filter_hz: Option<f64>) -> Rendering {
    Rendering::Robot(RobotRendering { force_filter_hz })
}

/// `mirror-til` for `duration` s with `rendering`, the dead-zone radius optionally replaced.
fn session(duration: f64, rendering: Rendering, radius: Option<f64>) -> (MirrorSim, MirrorOutcome) {
    let mut sim = MirrorSim::from_scenario(&scenario());
    if let Some(r) = radius {
        sim.radius = r;
    }
    sim.duration = duration;
    sim.rendering = rendering;
    let out = run_mirror(&sim).unwrap();
    (sim, out)
}

/// The x acceleration per sample of a site's positions: semi-implicit Euler makes the second
/// difference of the positions exactly `a_k dt^2`.
fn accel_x(x: &[Vector2<f64>], dt: f64) -> Vec<f64> {
    (1..x.len() - 1)
        .map(|k| (x[k + 1][0] - 2.0 * x[k][0] + x[k - 1][0]) / (dt * dt))
        .collect()
}

/// Share of the signal's power in its sample-to-sample alternation (the fs/2 component):
/// `sum |a_k - a_{k-1}|^2 / sum 2 (a_k^2 + a_{k-1}^2)`, 1 for a pure fs/2 tone, ~0 for
/// motion slow against the sampling rate.
fn alternating_share(a: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for w in a.windows(2) {
        num += (w[1] - w[0]).powi(2);
        den += 2.0 * (w[1] * w[1] + w[0] * w[0]);
    }
    num / den
}

#[test]
fn the_default_is_the_ideal_plant() {
    let sim = MirrorSim::from_scenario(&scenario());
    assert_eq!(sim.rendering, Rendering::Ideal);
}

#[test]
fn without_the_force_filter_a_rendered_mass_below_the_hands_oscillates_at_half_the_sampling_rate() {
    let s = scenario();
    let (m_h, m_r) = match s.pil_limb {
        PilLimb::Arm(z) => (z.m, s.pil_local.m),
        PilLimb::SpringArray(_) => unreachable!("scenario 1 has a passive arm"),
    };
    assert!(
        m_r < m_h,
        "the section-5 PIL renders {m_r} kg under a {m_h} kg hand"
    );
    let (sim, out) = session(2.0, robot(None), None);
    let at = out.diverged_at.expect("the unfiltered admittance diverges");
    assert!(at < 1.0, "diverged at {at} s");
    // The last samples before the divergence: the acceleration flips sign every sample and
    // grows by M_h/M_r per sample (a_k = -(M_h/M_r) a_{k-1} + ...).
    let a = accel_x(&out.x_pil, sim.dt);
    let tail = &a[a.len().saturating_sub(12)..];
    assert!(tail.len() >= 8);
    assert!(
        tail.windows(2).all(|w| w[0] * w[1] < 0.0),
        "alternates: {tail:?}"
    );
    let ratio: Vec<f64> = tail.windows(2).map(|w| -w[1] / w[0]).collect();
    let mean = ratio.iter().sum::<f64>() / ratio.len() as f64;
    assert!(
        (mean - m_h / m_r).abs() < 0.1 * m_h / m_r,
        "growth per sample {mean} vs M_h/M_r = {}",
        m_h / m_r
    );
}

#[test]
fn with_the_force_filter_there_is_no_oscillation_at_half_the_sampling_rate() {
    // Without the dead zone the GVF is linear and the ideal plant has no fs/2 content, so
    // any left in the robot mode would be the rendering's.
    let (sim, robot) = session(40.0, robot(Some(20.0)), Some(0.0));
    let (_, ideal) = session(40.0, Rendering::Ideal, Some(0.0));
    assert_eq!(robot.diverged_at, None);
    for (name, r, i) in [
        ("therapist", &robot.x_t, &ideal.x_t),
        ("pfl", &robot.x_pfl, &ideal.x_pfl),
        ("pil", &robot.x_pil, &ideal.x_pil),
    ] {
        let share = alternating_share(&accel_x(r, sim.dt));
        let ideal_share = alternating_share(&accel_x(i, sim.dt));
        println!("{name}: fs/2 share {share:.2e} (ideal {ideal_share:.2e})");
        assert!(share < 0.02, "{name}: fs/2 share {share}");
    }
}

#[test]
fn with_the_force_filter_the_session_tracks_the_ideal_one() {
    // The paper's hard dead zone: the PIL slides on the boundary in both renderings.
    let (_, robot) = session(40.0, robot(Some(20.0)), None);
    let (_, ideal) = session(40.0, Rendering::Ideal, None);
    assert_eq!(robot.diverged_at, None);
    let amp = ideal
        .x_pil
        .iter()
        .map(Vector2::norm)
        .fold(0.0_f64, f64::max);
    for (name, r, i) in [
        ("therapist", &robot.x_t, &ideal.x_t),
        ("pfl", &robot.x_pfl, &ideal.x_pfl),
        ("pil", &robot.x_pil, &ideal.x_pil),
    ] {
        let dev = r
            .iter()
            .zip(i)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0_f64, f64::max);
        println!("{name}: max |robot - ideal| = {dev:.2e} m (PIL amplitude {amp:.3} m)");
        assert!(dev < 0.02 * amp, "{name}: deviation {dev} m");
    }
}

#[test]
fn the_filtered_robot_mode_keeps_the_mirror_til_acceptance_lines() {
    let s = scenario();
    let mut sim = MirrorSim::from_scenario(&s);
    sim.rendering = robot(Some(20.0));
    let r = til_report(&s, &sim).unwrap();
    let failed: Vec<_> = accept_til(&r).into_iter().filter(|c| !c.passed).collect();
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn a_filter_too_fast_for_the_mass_ratio_still_alternates() {
    // The filtered pole alpha - (1 - alpha) M_h/M_r: with f_c = 200 Hz at 1 kHz
    // (alpha = 0.285) it is -1.15 for the PIL (M_h/M_r = 2): still unstable at fs/2.
    let (sim, out) = session(2.0, robot(Some(200.0)), None);
    assert!(out.diverged_at.is_some());
    let a = accel_x(&out.x_pil, sim.dt);
    let tail = &a[a.len().saturating_sub(12)..];
    assert!(tail.windows(2).all(|w| w[0] * w[1] < 0.0), "{tail:?}");
}
