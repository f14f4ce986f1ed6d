//! `telerehab list`, `telerehab reproduce NAME`, `telerehab run FILE.toml`.

use std::path::{Path, PathBuf};

use serde_json::json;
use telerehab_sim::reproductions;
use telerehab_sim::{Report, scenario};

use super::CliError;
use super::output::{table, write_out, wrote_lines};

/// How to print a result.
#[derive(Debug, Clone, Default)]
pub struct OutputOptions {
    /// One JSON object on stdout instead of the table.
    pub json: bool,
    /// Directory for `metrics.json` and the per-run CSV traces.
    pub out: Option<PathBuf>,
}

/// The reproductions: name, paper key and short title with the place in the paper, and
/// the shipped scenario file (`crates/sim/scenarios`) that `telerehab run` takes.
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
                        scenario::Scenario::Aan(a) => a.description,
                        scenario::Scenario::Lar(l) => l.description,
                        scenario::Scenario::Mirror(m) => m.description,
                    })
                    .unwrap_or_default();
                // `source` is "[key] short title, place in the paper".
                let (paper, place) = r.source.split_once(", ").unwrap_or((r.source, ""));
                let (key, title) = paper.split_once("] ").unwrap_or(("", paper));
                json!({
                    "name": r.name,
                    "source": r.source,
                    "paper": key.trim_start_matches('['),
                    "title": title,
                    "place": place,
                    "scenario": format!("crates/sim/scenarios/{}.toml", r.name),
                    "description": description,
                })
            })
            .collect();
        return json!({ "reproductions": items }).to_string();
    }
    let all = reproductions::all();
    // `source` is "[key] short title, place in the paper".
    let split = |src: &'static str| src.split_once(", ").unwrap_or((src, ""));
    let nw = all.iter().map(|r| r.name.len()).max().unwrap_or(0);
    let mut out = String::from(
        "reproductions (telerehab reproduce NAME), by paper (titles in docs/references.md):\n",
    );
    let mut paper = "";
    for r in all {
        let (p, place) = split(r.source);
        if p != paper {
            out.push_str(&format!("  {p}\n"));
            paper = p;
        }
        out.push_str(&format!("    {:<nw$}  {place}\n", r.name));
    }
    out.push_str("shipped scenarios (telerehab run FILE.toml):\n");
    for r in all {
        out.push_str(&format!("  crates/sim/scenarios/{}.toml\n", r.name));
    }
    out
}

fn emit(report: &Report, opts: &OutputOptions) -> Result<String, CliError> {
    if let Some(dir) = &opts.out {
        // On stderr, so that stdout stays the table or the one JSON object.
        eprint!("{}", wrote_lines(&write_out(dir, report)?));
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
