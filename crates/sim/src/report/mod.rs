//! The result of a run or reproduction: a tree of metrics, traces and, for a reproduction,
//! its acceptance lines; and the JSON objects the CLI's `--json` and the Python bindings
//! print ([`json`] for reports, [`stability`] for the stability tests of core).
//!
//! Metric keys are dotted paths: `frr.mtdpc.resistive` is stored as
//! `{"frr": {"mtdpc": {"resistive": ..}}}`. A non-finite number never reaches a report: it
//! becomes `null`.

pub mod json;
pub mod stability;

use serde_json::{Map, Value};

use crate::trace::Trace;

/// One acceptance line of a reproduction and whether the report satisfies it.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// The acceptance line, with the measured values.
    pub line: String,
    /// Whether it holds.
    pub passed: bool,
}

impl Check {
    /// A check from a condition.
    pub fn new(passed: bool, line: impl Into<String>) -> Self {
        Self {
            line: line.into(),
            passed,
        }
    }
}

/// Metrics, traces and acceptance lines of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Reproduction or scenario name.
    pub name: String,
    /// Nested metrics, always a JSON object.
    pub metrics: Value,
    /// One trace per run of the scenario.
    pub traces: Vec<Trace>,
    /// The acceptance lines checked against the metrics: `Some` for a named reproduction
    /// (set by [`reproduce`](crate::reproductions::reproduce)), `None` for a plain scenario
    /// run, which has no acceptance.
    pub acceptance: Option<Vec<Check>>,
}

impl Report {
    /// An empty report.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            metrics: Value::Object(Map::new()),
            traces: Vec::new(),
            acceptance: None,
        }
    }

    /// Whether every acceptance line holds: `None` without acceptance lines, `Some(false)`
    /// when the list is empty or any line fails.
    pub fn accepted(&self) -> Option<bool> {
        self.acceptance
            .as_ref()
            .map(|lines| !lines.is_empty() && lines.iter().all(|c| c.passed))
    }

    /// The acceptance lines that fail (empty without acceptance lines).
    pub fn failed(&self) -> Vec<&Check> {
        self.acceptance
            .iter()
            .flatten()
            .filter(|c| !c.passed)
            .collect()
    }

    /// Sets the metric at the dotted `path` to `value` (non-finite numbers become null).
    pub fn set(&mut self, path: &str, value: impl Into<Value>) {
        set_path(&mut self.metrics, path, sanitize(value.into()));
    }

    /// Sets an optional number (None becomes null).
    pub fn set_opt(&mut self, path: &str, value: Option<f64>) {
        self.set(path, value.map_or(Value::Null, Value::from));
    }

    /// The metric at the dotted `path`.
    pub fn get(&self, path: &str) -> Option<&Value> {
        let mut v = &self.metrics;
        for part in path.split('.') {
            v = v.get(part)?;
        }
        Some(v)
    }

    /// The number at `path`, if it is one.
    pub fn number(&self, path: &str) -> Option<f64> {
        self.get(path).and_then(Value::as_f64)
    }

    /// The boolean at `path`, if it is one.
    pub fn flag(&self, path: &str) -> Option<bool> {
        self.get(path).and_then(Value::as_bool)
    }

    /// A trace by run name.
    pub fn trace(&self, name: &str) -> Option<&Trace> {
        self.traces.iter().find(|t| t.name == name)
    }

    /// Every leaf as `(dotted path, value)`, in key order: the human-readable table.
    pub fn leaves(&self) -> Vec<(String, Value)> {
        let mut out = Vec::new();
        collect(&self.metrics, String::new(), &mut out);
        out
    }
}

fn sanitize(v: Value) -> Value {
    match v {
        Value::Number(n) if n.as_f64().is_some_and(|x| !x.is_finite()) => Value::Null,
        other => other,
    }
}

fn set_path(root: &mut Value, path: &str, value: Value) {
    let mut node = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        if !node.is_object() {
            *node = Value::Object(Map::new());
        }
        let map = node.as_object_mut().expect("just made an object");
        if i + 1 == parts.len() {
            map.insert(part.to_string(), value);
            return;
        }
        node = map
            .entry(part.to_string())
            .or_insert_with(|| Value::Object(Map::new()));
    }
}

fn collect(v: &Value, prefix: String, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                collect(child, p, out);
            }
        }
        other => out.push((prefix, other.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_paths_nest_and_nan_becomes_null() {
        let mut r = Report::new("x");
        r.set("frr.mtdpc.resistive", 0.98);
        r.set("frr.tdpc.resistive", f64::NAN);
        r.set("bounded.mtdpc", true);
        assert_eq!(r.number("frr.mtdpc.resistive"), Some(0.98));
        assert_eq!(r.get("frr.tdpc.resistive"), Some(&Value::Null));
        assert_eq!(r.flag("bounded.mtdpc"), Some(true));
        let json = serde_json::to_string(&r.metrics).unwrap();
        assert!(json.contains("\"frr\":{\"mtdpc\":{\"resistive\":0.98}"));
        assert_eq!(r.leaves().len(), 3);
    }

    #[test]
    fn acceptance_is_none_for_a_run_and_judged_for_a_reproduction() {
        let mut r = Report::new("x");
        assert_eq!(r.accepted(), None);
        assert!(r.failed().is_empty());
        r.acceptance = Some(Vec::new());
        assert_eq!(r.accepted(), Some(false), "no lines is not accepted");
        r.acceptance = Some(vec![Check::new(true, "a"), Check::new(false, "b")]);
        assert_eq!(r.accepted(), Some(false));
        assert_eq!(r.failed(), vec![&Check::new(false, "b")]);
        r.acceptance = Some(vec![Check::new(true, "a")]);
        assert_eq!(r.accepted(), Some(true));
    }
}
