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
