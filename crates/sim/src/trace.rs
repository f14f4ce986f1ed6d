//! Columnar traces of a run: one column per signal, each with its unit.
//!
//! On disk (`--out DIR`) a trace is a CSV file: the first line holds `name[unit]` per
//! column, every further line one sample; numbers use Rust's shortest round-trip form, so
//! a reader recovers the exact f64 values.

use std::io::Write;

/// One signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Signal name (`v_p`).
    pub name: String,
    /// Unit (`m/s`).
    pub unit: String,
    /// Samples.
    pub data: Vec<f64>,
}

/// The signals of one run, all of the same length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Run name (`mtdpc`, `tdpc`, ...).
    pub name: String,
    /// Columns, time first.
    pub columns: Vec<Column>,
}

impl Trace {
    /// An empty trace with the given column names and units.
    pub fn with_columns(name: &str, spec: &[(&str, &str)]) -> Self {
        Self {
            name: name.to_string(),
            columns: spec
                .iter()
                .map(|(n, u)| Column {
                    name: n.to_string(),
                    unit: u.to_string(),
                    data: Vec::new(),
                })
                .collect(),
        }
    }

    /// Reserves room for `n` samples per column.
    pub fn reserve(&mut self, n: usize) {
        for c in &mut self.columns {
            c.data.reserve(n);
        }
    }

    /// Appends one sample; `row` must have one value per column.
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        for (c, &x) in self.columns.iter_mut().zip(row) {
            c.data.push(x);
        }
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.data.as_slice())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |c| c.data.len())
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes the trace as CSV.
    pub fn write_csv(&self, w: &mut impl Write) -> std::io::Result<()> {
        let header: Vec<String> = self
            .columns
            .iter()
            .map(|c| format!("{}[{}]", c.name, c.unit))
            .collect();
        writeln!(w, "{}", header.join(","))?;
        let mut line = String::new();
        for i in 0..self.len() {
            line.clear();
            for (j, c) in self.columns.iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                line.push_str(&format!("{}", c.data[i]));
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}
