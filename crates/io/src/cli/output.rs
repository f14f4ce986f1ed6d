//! Rendering of reports: the human-readable table and the files of `--out`. The JSON
//! object of `--json` is sim's ([`Report::to_json`]).

use std::path::Path;

use serde_json::Value;
use telerehab_sim::Report;

use super::CliError;

fn render(v: &Value) -> String {
    match v {
        Value::Null => "-".into(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() && x != 0.0 && x.abs() < 1e-4 => format!("{x:.3e}"),
            Some(x) if n.is_f64() => format!("{x:.6}"),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// The human-readable table: one metric per line, then the acceptance lines (if the report
/// has them).
pub fn table(report: &Report) -> String {
    let leaves = report.leaves();
    let width = leaves.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    let mut out = format!("{}\n", report.name);
    for (k, v) in &leaves {
        out.push_str(&format!("  {k:<width$}  {}\n", render(v)));
    }
    if let Some(checks) = &report.acceptance {
        out.push_str("acceptance:\n");
        for c in checks {
            out.push_str(&format!(
                "  [{}] {}\n",
                if c.passed { "ok" } else { "FAIL" },
                c.line
            ));
        }
    }
    out
}

/// Writes `metrics.json` (the `--json` object, pretty-printed) and one `<run>.csv` per trace
/// into `dir` (created if needed).
pub fn write_out(dir: &Path, report: &Report) -> Result<(), CliError> {
    let io = |e: std::io::Error, what: &Path| {
        CliError::new(format!("cannot write `{}`: {e}", what.display()))
    };
    std::fs::create_dir_all(dir).map_err(|e| io(e, dir))?;
    let metrics = dir.join("metrics.json");
    let text = serde_json::to_string_pretty(&report.to_json())
        .map_err(|e| CliError::new(e.to_string()))?;
    std::fs::write(&metrics, text).map_err(|e| io(e, &metrics))?;
    for trace in &report.traces {
        let path = dir.join(format!("{}.csv", trace.name));
        let file = std::fs::File::create(&path).map_err(|e| io(e, &path))?;
        let mut w = std::io::BufWriter::new(file);
        trace.write_csv(&mut w).map_err(|e| io(e, &path))?;
    }
    Ok(())
}
