//! Reading a telerehab MCAP log back with the mcap crate's readers, also a truncated one
//! (a logger killed mid-session): every message of its complete chunks is returned.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::Path;

use mcap::sans_io::LinearReaderOptions;

use crate::wire::Wire;

/// One logged message.
#[derive(Debug, Clone)]
pub struct LoggedMessage {
    /// MCAP sequence (the wire sequence, truncated to 32 bits).
    pub sequence: u32,
    /// Log time (ns since the Unix epoch).
    pub log_time: u64,
    /// CDR bytes.
    pub data: Vec<u8>,
    /// Schema name.
    pub schema: String,
}

/// A log read back: messages per topic, metadata records by name.
#[derive(Debug, Clone, Default)]
pub struct LogContents {
    /// Messages per topic, in file order.
    pub topics: BTreeMap<String, Vec<LoggedMessage>>,
    /// Metadata records by name (empty for a truncated file without them).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl LogContents {
    /// Decodes every message of `topic` as `T`; `None` if a message does not decode.
    pub fn decode<T: Wire>(&self, topic: &str) -> Option<Vec<T>> {
        self.topics.get(topic).map_or(Some(Vec::new()), |v| {
            v.iter().map(|m| T::from_cdr(&m.data)).collect()
        })
    }

    /// Number of messages of all topics.
    pub fn total(&self) -> usize {
        self.topics.values().map(Vec::len).sum()
    }
}

/// Reads a complete log: messages (CRC-checked) and metadata from the summary.
pub fn read_log(path: &Path) -> Result<LogContents, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = LogContents::default();
    for m in mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())? {
        let m = m.map_err(|e| e.to_string())?;
        push(&mut out, &m);
    }
    if let Some(summary) = mcap::Summary::read(&bytes).map_err(|e| e.to_string())? {
        for idx in &summary.metadata_indexes {
            let md = mcap::read::metadata(&bytes, idx).map_err(|e| e.to_string())?;
            out.metadata.insert(md.name, md.metadata);
        }
    }
    Ok(out)
}

/// Reads a possibly truncated log linearly, stopping at the first incomplete record;
/// chunk CRCs are checked.
pub fn read_truncated(path: &Path) -> Result<LogContents, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = LogContents::default();
    let reader = mcap::io::MessageReader::new_with_options(
        BufReader::new(file),
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true),
    );
    for m in reader {
        match m {
            Ok(m) => push(&mut out, &m),
            Err(_) => break,
        }
    }
    Ok(out)
}

fn push(out: &mut LogContents, m: &mcap::Message<'_>) {
    out.topics
        .entry(m.channel.topic.clone())
        .or_default()
        .push(LoggedMessage {
            sequence: m.sequence,
            log_time: m.log_time,
            data: m.data.to_vec(),
            schema: m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
        });
}

/// One topic as columns: field name (`header.seq`, `xdot[0]`, ...) to one value per message.
/// Integers are converted to f64 (exact below 2^53; ids such as `header.epoch` are not).
pub type Columns = BTreeMap<String, Vec<f64>>;

/// Field list of a `ros2msg` schema as written by the logger: `(type, name)` in order, with
/// the header's dependent type expanded as `header.<field>`. Only the primitive types of the
/// wire protocol are understood (`uint32`, `uint64`, `int64`, `float64`, `float64[N]`).
pub fn schema_fields(schema: &str) -> Result<Vec<(String, String)>, String> {
    let mut sections = schema.split("\n=").collect::<Vec<_>>().into_iter();
    let main = sections.next().unwrap_or_default();
    let mut deps: BTreeMap<String, Vec<(String, String)>> = BTreeMap::new();
    for sec in sections {
        let sec = sec.trim_start_matches('=');
        let mut lines = sec.lines().filter(|l| !l.trim().is_empty());
        let Some(head) = lines.next() else { continue };
        let Some(name) = head.trim().strip_prefix("MSG: ") else {
            continue;
        };
        deps.insert(name.trim().to_string(), parse_lines(lines)?);
    }
    let mut out = Vec::new();
    for (ty, name) in parse_lines(main.lines())? {
        match deps.get(&ty) {
            Some(sub) => {
                for (t, n) in sub {
                    out.push((t.clone(), format!("{name}.{n}")));
                }
            }
            None => out.push((ty, name)),
        }
    }
    Ok(out)
}

fn parse_lines<'a>(lines: impl Iterator<Item = &'a str>) -> Result<Vec<(String, String)>, String> {
    let mut v = Vec::new();
    for l in lines {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let mut it = l.split_whitespace();
        let (Some(t), Some(n)) = (it.next(), it.next()) else {
            return Err(format!("schema line `{l}`"));
        };
        v.push((t.to_string(), n.to_string()));
    }
    Ok(v)
}

/// Decodes every topic of a log into columns using the schemas stored in the file, so any
/// reader (e.g. the Python bindings) gets named numeric fields without knowing the types.
pub fn columns(
    log: &LogContents,
    schemas: &BTreeMap<String, String>,
) -> Result<BTreeMap<String, Columns>, String> {
    let mut out = BTreeMap::new();
    for (topic, msgs) in &log.topics {
        let Some(first) = msgs.first() else { continue };
        let Some(text) = schemas.get(&first.schema) else {
            return Err(format!("no schema text for `{}`", first.schema));
        };
        let fields = schema_fields(text)?;
        let mut cols: Columns = BTreeMap::new();
        for m in msgs {
            let mut off = 4usize;
            let b = &m.data;
            let take = |off: &mut usize, n: usize| -> Result<[u8; 8], String> {
                let mut a = [0u8; 8];
                let s = b
                    .get(*off..*off + n)
                    .ok_or_else(|| format!("short message on `{topic}`"))?;
                a[..n].copy_from_slice(s);
                *off += n;
                Ok(a)
            };
            for (ty, name) in &fields {
                match ty.as_str() {
                    "uint32" => {
                        let v = u32::from_le_bytes(
                            take(&mut off, 4)?[..4].try_into().unwrap_or([0; 4]),
                        );
                        cols.entry(name.clone()).or_default().push(f64::from(v));
                    }
                    "uint64" => {
                        let v = u64::from_le_bytes(take(&mut off, 8)?);
                        cols.entry(name.clone()).or_default().push(v as f64);
                    }
                    "int64" => {
                        let v = i64::from_le_bytes(take(&mut off, 8)?);
                        cols.entry(name.clone()).or_default().push(v as f64);
                    }
                    "float64" => {
                        let v = f64::from_le_bytes(take(&mut off, 8)?);
                        cols.entry(name.clone()).or_default().push(v);
                    }
                    t if t.starts_with("float64[") && t.ends_with(']') => {
                        let n: usize = t[8..t.len() - 1]
                            .parse()
                            .map_err(|_| format!("schema type `{t}`"))?;
                        for i in 0..n {
                            let v = f64::from_le_bytes(take(&mut off, 8)?);
                            cols.entry(format!("{name}[{i}]")).or_default().push(v);
                        }
                    }
                    other => return Err(format!("unsupported schema type `{other}` on `{topic}`")),
                }
            }
        }
        out.insert(topic.clone(), cols);
    }
    Ok(out)
}

/// Reads a log (complete, or truncated after a crash) and returns every topic as columns
/// keyed by field name, decoded with the file's own schemas.
pub fn read_columns(path: &Path) -> Result<BTreeMap<String, Columns>, String> {
    let log = read_log(path).or_else(|_| read_truncated(path))?;
    let schemas = read_schemas(path)?;
    columns(&log, &schemas)
}

/// Schema name to schema text, as stored in the file.
pub fn read_schemas(path: &Path) -> Result<BTreeMap<String, String>, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let reader = mcap::io::MessageReader::new_with_options(
        BufReader::new(file),
        LinearReaderOptions::default().with_skip_end_magic(true),
    );
    let mut out = BTreeMap::new();
    for m in reader {
        let Ok(m) = m else { break };
        if let Some(s) = &m.channel.schema
            && !out.contains_key(&s.name)
        {
            out.insert(
                s.name.clone(),
                String::from_utf8_lossy(&s.data).into_owned(),
            );
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DeviceState, Wire};

    #[test]
    fn columns_decode_a_payload_by_its_own_schema() {
        let mut s = DeviceState {
            dof: 1,
            ..Default::default()
        };
        s.header.seq = 7;
        s.xdot[0] = 0.25;
        s.device_time = 1.5;
        let mut data = Vec::new();
        s.to_cdr(&mut data);
        let mut log = LogContents::default();
        log.topics.insert(
            "t".into(),
            vec![LoggedMessage {
                sequence: 7,
                log_time: 0,
                data,
                schema: DeviceState::SCHEMA_NAME.into(),
            }],
        );
        let mut schemas = BTreeMap::new();
        schemas.insert(
            DeviceState::SCHEMA_NAME.to_string(),
            DeviceState::ros2msg_schema(),
        );
        let c = &columns(&log, &schemas).unwrap()["t"];
        assert_eq!(c["header.seq"], vec![7.0]);
        assert_eq!(c["header.version"], vec![1.0 * f64::from(s.header.version)]);
        assert_eq!(c["xdot[0]"], vec![0.25]);
        assert_eq!(c["device_time"], vec![1.5]);
        assert_eq!(c["dof"], vec![1.0]);
    }
}
