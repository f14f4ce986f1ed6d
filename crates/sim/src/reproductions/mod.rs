//! Named reproductions of the source papers' experiments and the generic scenario runner.
//!
//! A reproduction is a shipped scenario file (`crates/sim/scenarios/NAME.toml`, embedded in
//! the binary) plus the analysis that turns its runs into the paper's numbers, and the
//! acceptance lines of docs/reproductions.md checked against them.

pub mod aan;
pub mod analysis;
pub mod htr;
pub mod lar;
pub mod mirror;
pub mod mtdpc;
pub mod projection;

use crate::SimError;
pub use crate::report::Check;
use crate::report::Report;
use crate::scenario::{self, Scenario};

/// A report's number at `key`, NaN when missing (every comparison with it then fails).
fn num(r: &Report, key: &str) -> f64 {
    r.number(key).unwrap_or(f64::NAN)
}

/// A report's flag at `key`, false when missing.
fn flag(r: &Report, key: &str) -> bool {
    r.flag(key).unwrap_or(false)
}

/// A named reproduction.
pub struct Reproduction {
    /// Name (`mtdpc-sim2`).
    pub name: &'static str,
    /// `[key] short title, place in the paper` (keys and titles: docs/references.md).
    pub source: &'static str,
    /// The scenario file's text.
    pub scenario: &'static str,
    /// Runs the scenario and computes the paper's metrics (without acceptance lines:
    /// [`reproduce`] adds them).
    pub run: fn(&Scenario) -> Result<Report, SimError>,
    /// The acceptance lines of docs/reproductions.md against a report ([`reproduce`] stores
    /// them in [`Report::acceptance`]).
    pub accept: fn(&Report) -> Vec<Check>,
}

impl Reproduction {
    /// The scenario, parsed.
    pub fn load(&self) -> Result<Scenario, SimError> {
        scenario::parse(self.scenario)
    }

    /// Runs `scenario` (normally [`Reproduction::load`]'s) and checks the acceptance
    /// lines: the report is named after the reproduction and carries
    /// `acceptance: Some(..)`.
    pub fn reproduce(&self, scenario: &Scenario) -> Result<Report, SimError> {
        let mut report = (self.run)(scenario)?;
        report.name = self.name.to_string();
        report.acceptance = Some((self.accept)(&report));
        Ok(report)
    }
}

/// Every reproduction, in the order of docs/reproductions.md.
pub fn all() -> &'static [Reproduction] {
    &REPRODUCTIONS
}

static REPRODUCTIONS: [Reproduction; 19] = [
    Reproduction {
        name: "mtdpc-eop",
        source: "[mtdpc] Modulated time-domain passivity control (M-TDPC), sec. VI.A, Remark 6, eq. (31)",
        scenario: include_str!("../../scenarios/mtdpc-eop.toml"),
        run: mtdpc::eop,
        accept: mtdpc::accept_eop,
    },
    Reproduction {
        name: "mtdpc-sim1",
        source: "[mtdpc] Modulated time-domain passivity control (M-TDPC), sec. VII.A, Table I, Fig. 8",
        scenario: include_str!("../../scenarios/mtdpc-sim1.toml"),
        run: mtdpc::sim1,
        accept: mtdpc::accept_sim1,
    },
    Reproduction {
        name: "mtdpc-sim2",
        source: "[mtdpc] Modulated time-domain passivity control (M-TDPC), sec. VII.B, Table II, Fig. 9-11",
        scenario: include_str!("../../scenarios/mtdpc-sim2.toml"),
        run: mtdpc::sim2,
        accept: mtdpc::accept_sim2,
    },
    Reproduction {
        name: "mtdpc-sim3",
        source: "[mtdpc] Modulated time-domain passivity control (M-TDPC), sec. VII.C, Fig. 12",
        scenario: include_str!("../../scenarios/mtdpc-sim3.toml"),
        run: mtdpc::sim3,
        accept: mtdpc::accept_sim3,
    },
    Reproduction {
        name: "mtdpc-htr",
        source: "[mtdpc] Modulated time-domain passivity control (M-TDPC), sec. VIII, Figs. 13-15 (as a 2-DOF simulation)",
        scenario: include_str!("../../scenarios/mtdpc-htr.toml"),
        run: htr::run,
        accept: htr::accept,
    },
    Reproduction {
        name: "projection-experiment",
        source: "[projection] Projection-based force reflection, sec. VI, Fig. 1-2",
        scenario: include_str!("../../scenarios/projection-experiment.toml"),
        run: projection::experiment,
        accept: projection::accept_experiment,
    },
    Reproduction {
        name: "projection-task-inversion",
        source: "[projection] Projection-based force reflection, sec. VI, Fig. 3-5",
        scenario: include_str!("../../scenarios/projection-task-inversion.toml"),
        run: projection::task_inversion,
        accept: projection::accept_task_inversion,
    },
    Reproduction {
        name: "aan-levels",
        source: "[aan] Assist-as-needed with therapist supervision, sec. 6.1.1, Table 1, Figs. 7-12",
        scenario: include_str!("../../scenarios/aan-levels.toml"),
        run: aan::run,
        accept: aan::accept_levels,
    },
    Reproduction {
        name: "aan-nt-mapping",
        source: "[aan] Assist-as-needed with therapist supervision, sec. 6.1.2, Figs. 13-14",
        scenario: include_str!("../../scenarios/aan-nt-mapping.toml"),
        run: aan::run,
        accept: aan::accept_nt,
    },
    Reproduction {
        name: "aan-tremor",
        source: "[aan] Assist-as-needed with therapist supervision, sec. 6.2, Table 3, Figs. 16-20",
        scenario: include_str!("../../scenarios/aan-tremor.toml"),
        run: aan::run,
        accept: aan::accept_tremor,
    },
    Reproduction {
        name: "aan-adaptive-robustness",
        source: "[aan] Assist-as-needed with therapist supervision, sec. 4-5, Fig. 10",
        scenario: include_str!("../../scenarios/aan-adaptive-robustness.toml"),
        run: aan::run,
        accept: aan::accept_robustness,
    },
    Reproduction {
        name: "lar-displayed-impedance",
        source: "[lar] Learn and replay, sec. IV.B, V.A eq. (49), V.B-C eqs. (62)-(67)",
        scenario: include_str!("../../scenarios/lar-displayed-impedance.toml"),
        run: lar::displayed_impedance,
        accept: lar::accept_displayed_impedance,
    },
    Reproduction {
        name: "lar-1dof",
        source: "[lar] Learn and replay, sec. III, V.A, Table II",
        scenario: include_str!("../../scenarios/lar-1dof.toml"),
        run: lar::one_dof,
        accept: lar::accept_one_dof,
    },
    Reproduction {
        name: "lar-replay",
        source: "[lar] Learn and replay, sec. IV.A, V.A, Fig. 6",
        scenario: include_str!("../../scenarios/lar-replay.toml"),
        run: lar::replay,
        accept: lar::accept_replay,
    },
    Reproduction {
        name: "lar-2dof",
        source: "[lar] Learn and replay, sec. V.B, Figs. 9-10",
        scenario: include_str!("../../scenarios/lar-2dof.toml"),
        run: lar::two_dof,
        accept: lar::accept_two_dof,
    },
    Reproduction {
        name: "lar-2dof-tremor",
        source: "[lar] Learn and replay, sec. V.C, Fig. 11 (3 Hz tremor)",
        scenario: include_str!("../../scenarios/lar-2dof-tremor.toml"),
        run: lar::two_dof,
        accept: lar::accept_two_dof,
    },
    Reproduction {
        name: "mirror-til",
        source: "[mirror] Therapist-in-the-loop mirror therapy, sec. IV scenario 1, Figs. 8-10",
        scenario: include_str!("../../scenarios/mirror-til.toml"),
        run: mirror::til,
        accept: mirror::accept_til,
    },
    Reproduction {
        name: "mirror-gvf",
        source: "[mirror] Therapist-in-the-loop mirror therapy, sec. IV scenario 2, Figs. 11-13",
        scenario: include_str!("../../scenarios/mirror-gvf.toml"),
        run: mirror::gvf,
        accept: mirror::accept_gvf,
    },
    Reproduction {
        name: "mirror-stability",
        source: "[mirror] Therapist-in-the-loop mirror therapy, sec. III, eqs. (21)-(27) against simulation",
        scenario: include_str!("../../scenarios/mirror-stability.toml"),
        run: mirror::stability,
        accept: mirror::accept_stability,
    },
];

/// The reproduction called `name`.
pub fn find(name: &str) -> Result<&'static Reproduction, SimError> {
    all()
        .iter()
        .find(|r| r.name == name)
        .ok_or_else(|| SimError::UnknownReproduction(name.to_string()))
}

/// Runs the reproduction called `name`; the report carries its acceptance lines
/// ([`Report::acceptance`], [`Report::accepted`]).
pub fn reproduce(name: &str) -> Result<Report, SimError> {
    let r = find(name)?;
    r.reproduce(&r.load()?)
}

/// Runs any scenario with the generic metrics (`telerehab run FILE.toml`); a plain scenario
/// has no acceptance lines (`acceptance: None`).
pub fn run_scenario(s: &Scenario) -> Result<Report, SimError> {
    match s {
        Scenario::Teleoperation(t) => analysis::teleop_report(t),
        Scenario::EopIdentification(_) => mtdpc::eop(s),
        Scenario::Htr2d(_) => htr::run(s),
        Scenario::Projection(p) => projection::projection_report(p),
        Scenario::Aan(_) => aan::scenario_report(s),
        Scenario::Lar(l) => match l.study {
            scenario::LarStudy::DisplayedImpedance => lar::displayed_impedance(s),
            scenario::LarStudy::OneDof => lar::one_dof(s),
            scenario::LarStudy::Replay => lar::replay(s),
            scenario::LarStudy::TwoDof => lar::two_dof(s),
        },
        Scenario::Mirror(m) => match m.kind {
            scenario::MirrorKind::Til => mirror::til(s),
            scenario::MirrorKind::Gvf => mirror::gvf(s),
            scenario::MirrorKind::Stability => mirror::stability(s),
        },
    }
}
