//! Reading a telerehab MCAP log back with the mcap crate's readers, also a truncated one
//! (a logger killed mid-session): every message of its complete chunks is returned.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use mcap::sans_io::LinearReaderOptions;

use crate::wire::Wire;

/// Why a log could not be read or decoded; names the file, topic or schema line.
#[derive(Debug)]
pub enum ReadError {
    /// The file could not be opened or read.
    Io {
        /// The log file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file is not a complete, valid MCAP file (magic, record, CRC or summary).
    Mcap {
        /// The log file.
        path: PathBuf,
        /// The mcap reader's reason.
        source: mcap::McapError,
    },
    /// A schema line is not `type name`.
    SchemaLine(String),
    /// A field type the decoder does not understand (see [`schema_fields`]).
    SchemaType {
        /// The type as written in the schema.
        ty: String,
        /// The topic whose schema has it.
        topic: String,
    },
    /// A topic's messages name a schema the file does not store.
    NoSchema {
        /// The topic.
        topic: String,
        /// The schema name.
        schema: String,
    },
    /// A message is shorter than its schema says.
    ShortMessage {
        /// The topic.
        topic: String,
    },
    /// A raw payload has the wrong size for its type.
    PayloadSize {
        /// The type's schema name.
        schema: &'static str,
        /// Bytes given.
        got: usize,
        /// The type's size (bytes).
        expected: usize,
    },
}

impl core::fmt::Display for ReadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ReadError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            ReadError::Mcap { path, source } => write!(f, "{}: {source}", path.display()),
            ReadError::SchemaLine(l) => write!(f, "schema line `{l}`"),
            ReadError::SchemaType { ty, topic } => {
                write!(f, "unsupported schema type `{ty}` on `{topic}`")
            }
            ReadError::NoSchema { topic, schema } => {
                write!(f, "no schema text for `{schema}` (topic `{topic}`)")
            }
            ReadError::ShortMessage { topic } => write!(f, "short message on `{topic}`"),
            ReadError::PayloadSize {
                schema,
                got,
                expected,
            } => write!(f, "a `{schema}` payload is {expected} bytes, got {got}"),
        }
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReadError::Io { source, .. } => Some(source),
            ReadError::Mcap { source, .. } => Some(source),
            _ => None,
        }
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReadError + '_ {
    move |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn mcap_error(path: &Path) -> impl Fn(mcap::McapError) -> ReadError + '_ {
    move |source| ReadError::Mcap {
        path: path.to_path_buf(),
        source,
    }
}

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
pub fn read_log(path: &Path) -> Result<LogContents, ReadError> {
    let bytes = std::fs::read(path).map_err(io_error(path))?;
    let mut out = LogContents::default();
    // The linear reader with a record length limit, so that a damaged length field is an
    // error and never an allocation of that size; CRCs checked, the end magic required.
    let reader = mcap::io::MessageReader::new_with_options(
        std::io::Cursor::new(&bytes[..]),
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(bytes_limit(bytes.len())),
    );
    for m in reader {
        let m = m.map_err(mcap_error(path))?;
        push(&mut out, &m);
    }
    if let Some(summary) = mcap::Summary::read(&bytes).map_err(mcap_error(path))? {
        for idx in &summary.metadata_indexes {
            let md = mcap::read::metadata(&bytes, idx).map_err(mcap_error(path))?;
            out.metadata.insert(md.name, md.metadata);
        }
    }
    Ok(out)
}

/// Reads a possibly truncated log linearly, stopping at the first incomplete record;
/// chunk CRCs are checked.
pub fn read_truncated(path: &Path) -> Result<LogContents, ReadError> {
    let file = std::fs::File::open(path).map_err(io_error(path))?;
    let limit = record_limit(&file);
    let mut out = LogContents::default();
    let reader = mcap::io::MessageReader::new_with_options(
        BufReader::new(file),
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    for m in reader {
        match m {
            Ok(m) => push(&mut out, &m),
            Err(_) => break,
        }
    }
    Ok(out)
}

/// The longest record a file can hold ([`bytes_limit`] of its length). A damaged length field
/// beyond it is an error, not an allocation of that size (a generated-input test found a
/// 605 GB allocation and an abort).
fn record_limit(file: &std::fs::File) -> usize {
    bytes_limit(
        file.metadata()
            .map_or(0, |m| usize::try_from(m.len()).unwrap_or(usize::MAX)),
    )
}

/// The record length limit of a file of `len` bytes: 16 times its length (a record inside
/// a compressed chunk may be larger than the file), at least 1 MiB.
fn bytes_limit(len: usize) -> usize {
    len.saturating_mul(16).max(1 << 20)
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
pub fn schema_fields(schema: &str) -> Result<Vec<(String, String)>, ReadError> {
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

fn parse_lines<'a>(
    lines: impl Iterator<Item = &'a str>,
) -> Result<Vec<(String, String)>, ReadError> {
    let mut v = Vec::new();
    for l in lines {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let mut it = l.split_whitespace();
        let (Some(t), Some(n)) = (it.next(), it.next()) else {
            return Err(ReadError::SchemaLine(l.to_string()));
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
) -> Result<BTreeMap<String, Columns>, ReadError> {
    let mut out = BTreeMap::new();
    for (topic, msgs) in &log.topics {
        let Some(first) = msgs.first() else { continue };
        let Some(text) = schemas.get(&first.schema) else {
            return Err(ReadError::NoSchema {
                topic: topic.clone(),
                schema: first.schema.clone(),
            });
        };
        let fields = schema_fields(text)?;
        let mut cols: Columns = BTreeMap::new();
        for m in msgs {
            let mut off = 4usize;
            let b = &m.data;
            let take = |off: &mut usize, n: usize| -> Result<[u8; 8], ReadError> {
                let mut a = [0u8; 8];
                let s = b
                    .get(*off..*off + n)
                    .ok_or_else(|| ReadError::ShortMessage {
                        topic: topic.clone(),
                    })?;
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
                        let n: usize =
                            t[8..t.len() - 1]
                                .parse()
                                .map_err(|_| ReadError::SchemaType {
                                    ty: t.to_string(),
                                    topic: topic.clone(),
                                })?;
                        for i in 0..n {
                            let v = f64::from_le_bytes(take(&mut off, 8)?);
                            cols.entry(format!("{name}[{i}]")).or_default().push(v);
                        }
                    }
                    other => {
                        return Err(ReadError::SchemaType {
                            ty: other.to_string(),
                            topic: topic.clone(),
                        });
                    }
                }
            }
        }
        out.insert(topic.clone(), cols);
    }
    Ok(out)
}

/// Decodes one payload of type `T` as it crosses iceoryx2 or zenoh (its raw bytes, no CDR
/// header) into named fields, by the same schema the logger writes (`header.sequence`,
/// `velocity[0]`, ...). For remote observers that receive the bytes off the wire.
pub fn decode_payload<T: Wire>(payload: &[u8]) -> Result<BTreeMap<String, f64>, ReadError> {
    let Some(value) = T::from_bytes(payload) else {
        return Err(ReadError::PayloadSize {
            schema: T::SCHEMA_NAME,
            got: payload.len(),
            expected: core::mem::size_of::<T>(),
        });
    };
    let mut data = Vec::new();
    value.to_cdr(&mut data);
    let mut log = LogContents::default();
    log.topics.insert(
        T::SCHEMA_NAME.to_string(),
        vec![LoggedMessage {
            sequence: 0,
            log_time: 0,
            data,
            schema: T::SCHEMA_NAME.to_string(),
        }],
    );
    let schemas = BTreeMap::from([(T::SCHEMA_NAME.to_string(), T::ros2msg_schema())]);
    let mut cols = columns(&log, &schemas)?;
    Ok(cols
        .remove(T::SCHEMA_NAME)
        .unwrap_or_default()
        .into_iter()
        .filter_map(|(k, v)| v.first().map(|x| (k, *x)))
        .collect())
}

/// Reads a log (complete, or truncated after a crash) and returns every topic as columns
/// keyed by field name, decoded with the file's own schemas.
pub fn read_columns(path: &Path) -> Result<BTreeMap<String, Columns>, ReadError> {
    let log = read_log(path).or_else(|_| read_truncated(path))?;
    let schemas = read_schemas(path)?;
    columns(&log, &schemas)
}

/// Schema name to schema text, as stored in the file.
pub fn read_schemas(path: &Path) -> Result<BTreeMap<String, String>, ReadError> {
    let file = std::fs::File::open(path).map_err(io_error(path))?;
    let limit = record_limit(&file);
    let reader = mcap::io::MessageReader::new_with_options(
        BufReader::new(file),
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_record_length_limit(limit),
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
    fn a_raw_payload_decodes_to_its_named_fields_and_a_wrong_size_is_refused() {
        let mut s = DeviceState {
            dof: 1,
            ..Default::default()
        };
        s.header.seq = 9;
        s.xdot[0] = -0.5;
        let d = decode_payload::<DeviceState>(s.as_bytes()).unwrap();
        assert_eq!(d["header.seq"], 9.0);
        assert_eq!(d["xdot[0]"], -0.5);
        assert_eq!(d["dof"], 1.0);
        let e = decode_payload::<DeviceState>(&s.as_bytes()[1..]).unwrap_err();
        assert!(e.to_string().contains("DeviceState"), "{e}");
    }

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

        // Errors name the topic, the schema or the schema line.
        let mut short = log.clone();
        short.topics.get_mut("t").unwrap()[0].data.truncate(10);
        let e = columns(&short, &schemas).unwrap_err();
        assert!(matches!(&e, ReadError::ShortMessage { topic } if topic == "t"));
        assert_eq!(e.to_string(), "short message on `t`");
        let e = columns(&log, &BTreeMap::new()).unwrap_err();
        assert!(e.to_string().contains(DeviceState::SCHEMA_NAME) && e.to_string().contains("`t`"));
        let mut odd = BTreeMap::new();
        odd.insert(DeviceState::SCHEMA_NAME.to_string(), "float32 x\n".into());
        let e = columns(&log, &odd).unwrap_err();
        assert_eq!(e.to_string(), "unsupported schema type `float32` on `t`");
        assert!(matches!(
            schema_fields("uint32\n"),
            Err(ReadError::SchemaLine(l)) if l == "uint32"
        ));
    }

    #[test]
    fn a_missing_file_is_named() {
        let path = Path::new("/nonexistent/telerehab/session.mcap");
        for e in [
            read_log(path).unwrap_err(),
            read_truncated(path).unwrap_err(),
            read_columns(path).unwrap_err(),
        ] {
            assert!(matches!(&e, ReadError::Io { path: p, .. } if p == path));
            assert!(
                e.to_string()
                    .starts_with("/nonexistent/telerehab/session.mcap: ")
            );
            assert!(std::error::Error::source(&e).is_some());
        }
    }
}
