//! The specification's line "late < early on the slave" of `aan-levels` is ill-posed at level
//! 3; this test shows it, and that the line replacing it is well-posed.
//!
//! With the bounded disturbance `u_s`, the slave's residual error is set by `u_s` inside the
//! tanh boundary layer. Both the early window [0, 10) s and the late one are then dominated by
//! the disturbance. At level 3 the soft reference model gives the smallest start-up
//! transient, so the sign of `late - early` follows the disturbance's phases, not the law.
//! Each run here is level 3 with the disturbances' phases drawn from a seed
//! (`disturbance_seed`; amplitudes, offsets and frequencies unchanged) and the same
//! statistic as the reproduction (`level3.rms_xs_{early,late}_mm`). The runs are shortened:
//! the therapist starts at 12 s, the late window is [20, 40) s (20 s long, as shipped, 8-28 s
//! after the therapist's start instead of 30-50 s). The shipped 100 s runs give the same
//! picture (docs/reproductions.md, aan-levels). The checks:
//! - with the disturbance, `late - early` takes both signs across the seeds;
//! - without it, the law converges: late < early, and late is far inside the disturbance's
//!   bound;
//! - the replacing line (late inside the disturbance's boundary-layer bound) passes for every
//!   seed, and fails for a slave whose estimates and robust gain do not adapt.

use telerehab_sim::report::Report;
use telerehab_sim::reproductions::{self, Check, find};
use telerehab_sim::scenario::{AanScenario, Scenario};

const LINE: &str = "level3: rms_xm_late_mm";

/// Level 3 of `aan-levels`, shortened (see the module's doc), with `seed` for the
/// disturbances' phases.
fn level3(seed: Option<u64>) -> AanScenario {
    let Scenario::Aan(s) = find("aan-levels").unwrap().load().unwrap() else {
        panic!("aan-levels is an aan scenario")
    };
    let mut s = *s;
    s.duration = 40.0;
    s.therapist.start = 12.0;
    s.windows.pre = [7.0, 11.5];
    s.windows.post = [18.0, 40.0];
    s.windows.early = [0.0, 10.0];
    s.windows.late = [20.0, 40.0];
    s.windows.tremor_pre = [6.0, 11.5];
    s.windows.tremor_post = [16.0, 40.0];
    s.runs.retain(|r| r.name == "level3");
    assert_eq!(s.runs.len(), 1);
    s.disturbance_seed = seed;
    s
}

struct Outcome {
    early: f64,
    late: f64,
    bound: Option<f64>,
    line: Check,
}

fn outcome(s: AanScenario) -> Outcome {
    let report: Report = reproductions::run_scenario(&Scenario::Aan(Box::new(s))).unwrap();
    let checks = (find("aan-levels").unwrap().accept)(&report);
    let line = checks
        .into_iter()
        .find(|c| c.line.starts_with(LINE))
        .expect("the level-3 tracking line");
    Outcome {
        early: report.number("level3.rms_xs_early_mm").unwrap(),
        late: report.number("level3.rms_xs_late_mm").unwrap(),
        bound: report.number("level3.rms_xs_late_bound_mm"),
        line,
    }
}

#[test]
fn late_below_early_on_the_slave_is_decided_by_the_disturbance_not_by_the_law() {
    let seeds = [None, Some(1), Some(2), Some(3), Some(4), Some(5)];
    let mut scenarios: Vec<(String, AanScenario)> = seeds
        .iter()
        .map(|&seed| (format!("disturbance seed {seed:?}"), level3(seed)))
        .collect();
    let mut quiet = level3(None);
    quiet.runs[0].disturbance = false;
    scenarios.push(("no disturbance".into(), quiet));
    // a named wrong implementation: nothing adapts (Psi = 0, rho = 0, gamma at gamma_0)
    let mut fixed = level3(None);
    fixed.runs[0].adaptation = false;
    scenarios.push(("no adaptation".into(), fixed));
    let outcomes: Vec<(String, Outcome)> = std::thread::scope(|sc| {
        let handles: Vec<_> = scenarios
            .into_iter()
            .map(|(name, s)| sc.spawn(move || (name, outcome(s))))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (name, o) in &outcomes {
        println!(
            "{name}: early {:.4} late {:.4} late - early {:+.4} mm; bound {:?}; [{}] {}",
            o.early,
            o.late,
            o.late - o.early,
            o.bound,
            if o.line.passed { "ok" } else { "FAIL" },
            o.line.line
        );
    }
    let n = seeds.len();
    let (disturbed, rest) = outcomes.split_at(n);
    let d: Vec<f64> = disturbed.iter().map(|(_, o)| o.late - o.early).collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    println!("late - early over {n} seeds: mean {mean:+.4} mm, standard deviation {sd:.4} mm");
    // the sign of late - early is not the law's: it flips with the disturbance's phases
    assert!(
        d.iter().any(|x| *x > 0.0) && d.iter().any(|x| *x < 0.0),
        "late - early keeps one sign over the seeds: {d:?}"
    );
    // the replacing line holds whatever the phases
    for (name, o) in disturbed {
        assert!(o.line.passed, "{name}: {}", o.line.line);
    }
    let bound = disturbed[0]
        .1
        .bound
        .expect("a disturbed run reports its bound");
    // without the disturbance the law converges: late < early, far inside the bound
    let quiet = &rest[0].1;
    assert!(
        quiet.late < quiet.early,
        "no disturbance: late {} >= early {}",
        quiet.late,
        quiet.early
    );
    assert!(
        quiet.late < 0.02 * bound,
        "no disturbance: late {} mm is not far inside the bound {bound} mm",
        quiet.late
    );
    // without adaptation the slave's late error leaves the bound and the line fails
    let fixed = &rest[1].1;
    assert!(
        !fixed.line.passed,
        "no adaptation passes: {}",
        fixed.line.line
    );
}
