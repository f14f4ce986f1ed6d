//! `telerehab list`, `telerehab reproduce NAME`, `telerehab run FILE.toml`.

use std::path::{Path, PathBuf};

use serde_json::json;
use telerehab_sim::reproductions;
use telerehab_sim::{Report, scenario};

use super::CliError;
use super::output::{table, write_out};

/// How to print a result.
#[derive(Debug, Clone, Default)]
pub struct OutputOptions {
    /// One JSON object on stdout instead of the table.
    pub json: bool,
    /// Directory for `metrics.json` and the per-run CSV traces.
    pub out: Option<PathBuf>,
}

/// The shipped scenario files (`crates/sim/scenarios`), by reproduction.
pub fn list(json_out: bool) -> String {
    if json_out {
        let items: Vec<_> = reproductions::all()
            .iter()
            .map(|r| {
                let description = r
                    .load()
                    .ok()
                    .map(|s| match s {
                        scenario::Scenario::Teleoperation(t) => t.description,
                        scenario::Scenario::EopIdentification(e) => e.description,
                        scenario::Scenario::Htr2d(h) => h.description,
                        scenario::Scenario::Projection(p) => p.description,
                    })
                    .unwrap_or_default();
                json!({
                    "name": r.name,
                    "source": r.source,
                    "scenario": format!("crates/sim/scenarios/{}.toml", r.name),
                    "description": description,
                })
            })
            .collect();
        return json!({ "reproductions": items }).to_string();
    }
    let mut out = String::from("reproductions (telerehab reproduce NAME):\n");
    for r in reproductions::all() {
        out.push_str(&format!("  {:<12}  {}\n", r.name, r.source));
    }
    out.push_str("shipped scenarios (telerehab run FILE.toml):\n");
    for r in reproductions::all() {
        out.push_str(&format!("  crates/sim/scenarios/{}.toml\n", r.name));
    }
    out
}

fn emit(report: &Report, opts: &OutputOptions) -> Result<String, CliError> {
    if let Some(dir) = &opts.out {
        write_out(dir, report)?;
    }
    Ok(if opts.json {
        report.to_json().to_string()
    } else {
        table(report)
    })
}

/// Runs a named reproduction and renders it with its acceptance lines.
pub fn reproduce(name: &str, opts: &OutputOptions) -> Result<String, CliError> {
    emit(&reproductions::reproduce(name)?, opts)
}

/// Runs a scenario file with the generic metrics (no acceptance lines) and renders it.
pub fn run_file(path: &Path, opts: &OutputOptions) -> Result<String, CliError> {
    let s = scenario::load_file(path)?;
    emit(&reproductions::run_scenario(&s)?, opts)
}
