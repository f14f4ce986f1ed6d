//! The JSON object of a report: what `telerehab reproduce NAME --json`, `telerehab run
//! FILE --json`, the `metrics.json` of `--out` and the Python `metrics_json` contain.

use serde_json::{Value, json};

use super::Report;

impl Report {
    /// The report's metrics at the top level, plus `reproduction` (the name) and, when the
    /// report has acceptance lines, `acceptance`: `[{"line": str, "passed": bool}, ..]` in
    /// the order of the reproduction's checks.
    pub fn to_json(&self) -> Value {
        let mut obj = self.metrics.clone();
        if let Value::Object(map) = &mut obj {
            map.insert("reproduction".into(), Value::String(self.name.clone()));
            if let Some(checks) = &self.acceptance {
                map.insert(
                    "acceptance".into(),
                    Value::Array(
                        checks
                            .iter()
                            .map(|c| json!({"line": c.line, "passed": c.passed}))
                            .collect(),
                    ),
                );
            }
        }
        obj
    }
}

#[cfg(test)]
mod tests {
    use super::super::Check;
    use super::*;

    #[test]
    fn acceptance_appears_only_with_acceptance_lines() {
        let mut r = Report::new("demo");
        r.set("a.b", 1.5);
        let v = r.to_json();
        assert_eq!(v["reproduction"], "demo");
        assert_eq!(v["a"]["b"], 1.5);
        assert!(v.get("acceptance").is_none());
        r.acceptance = Some(vec![Check::new(true, "a.b is 1.5")]);
        let v = r.to_json();
        assert_eq!(v["acceptance"][0]["line"], "a.b is 1.5");
        assert_eq!(v["acceptance"][0]["passed"], true);
        assert_eq!(
            v.to_string(),
            r#"{"a":{"b":1.5},"acceptance":[{"line":"a.b is 1.5","passed":true}],"reproduction":"demo"}"#
        );
    }
}
