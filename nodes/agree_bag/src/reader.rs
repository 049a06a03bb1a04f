//! Reading rosbag2 MCAP bags, ours or other tools' (rosbags, ros2 bag): topics, types, counts and
//! time ranges from the MCAP summaries, messages in log-time order with topic and time filters
//! applied through the chunk indexes.

use crate::error::{io, mcap_err, BagError};
use crate::metadata::{BagInfo, FileInfo, TopicInfo};
use crate::qos::parse_qos_list;
use mcap::read::Summary;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest MCAP file read into memory; bigger bags should be split by the recorder.
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// Largest uncompressed chunk accepted. The MCAP reader allocates what a chunk header claims, so a
/// corrupt header must be caught before it is decompressed.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

fn corrupt(path: &Path, message: String) -> BagError {
    BagError::Mcap {
        file: path.display().to_string(),
        message,
    }
}

/// Decompress a chunk and check it against its header, without trusting anything it claims
/// beyond [`MAX_CHUNK_BYTES`]. (mcap's own chunk reader allocates whatever a corrupt record length
/// inside a chunk asks for; parsing the checked buffer with a length-limited reader avoids that.)
fn decode_chunk(
    path: &Path,
    header: &mcap::records::ChunkHeader,
    data: &[u8],
    at: u64,
) -> Result<Vec<u8>, BagError> {
    let size = header.uncompressed_size;
    if size > MAX_CHUNK_BYTES {
        return Err(corrupt(
            path,
            format!(
                "chunk at byte {at} claims {size} bytes uncompressed (limit {MAX_CHUNK_BYTES})"
            ),
        ));
    }
    let out = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => zstd::bulk::decompress(data, size as usize)
            .map_err(|e| corrupt(path, format!("chunk at byte {at}: zstd: {e}")))?,
        "lz4" => {
            use std::io::Read;
            let mut d = lz4::Decoder::new(data)
                .map_err(|e| corrupt(path, format!("chunk at byte {at}: lz4: {e}")))?;
            let mut out = Vec::with_capacity(size as usize);
            (&mut d)
                .take(size + 1)
                .read_to_end(&mut out)
                .map_err(|e| corrupt(path, format!("chunk at byte {at}: lz4: {e}")))?;
            out
        }
        other => {
            return Err(corrupt(
                path,
                format!("chunk at byte {at}: unknown compression `{other}`"),
            ))
        }
    };
    if out.len() as u64 != size {
        return Err(corrupt(
            path,
            format!(
                "chunk at byte {at}: {} bytes after decompression, header says {size}",
                out.len()
            ),
        ));
    }
    if header.uncompressed_crc != 0 && crc32fast::hash(&out) != header.uncompressed_crc {
        return Err(corrupt(path, format!("chunk at byte {at}: CRC mismatch")));
    }
    Ok(out)
}

/// A message record: (channel, log time, publish time, data).
type RawRecord = (u16, u64, u64, Vec<u8>);

/// Message records of a decoded chunk.
fn chunk_messages(path: &Path, decoded: &[u8]) -> Result<Vec<RawRecord>, BagError> {
    let mut out = Vec::new();
    for rec in mcap::read::LinearReader::sans_magic(decoded) {
        if let mcap::records::Record::Message { header, data } =
            rec.map_err(|e| mcap_err(path, e))?
        {
            out.push((
                header.channel_id,
                header.log_time,
                header.publish_time,
                data.into_owned(),
            ));
        }
    }
    Ok(out)
}

/// Every record of a file in order, the records inside chunks included (chunks decoded with the
/// checks of [`decode_chunk`]). Stops at the first unreadable record and returns its error, so a
/// file cut off mid-chunk yields everything before that chunk.
pub(crate) fn scan_records(
    path: &Path,
    bytes: &[u8],
    mut f: impl FnMut(mcap::records::Record<'_>),
) -> Result<(), BagError> {
    let reader = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(|e| mcap_err(path, e))?;
    for rec in reader {
        match rec.map_err(|e| mcap_err(path, e))? {
            mcap::records::Record::Chunk { header, data } => {
                let decoded = decode_chunk(path, &header, &data, 0)?;
                for inner in mcap::read::LinearReader::sans_magic(&decoded) {
                    f(inner.map_err(|e| mcap_err(path, e))?);
                }
            }
            other => f(other),
        }
    }
    Ok(())
}

/// The chunk an index entry points at, decoded.
fn indexed_chunk(
    path: &Path,
    bytes: &[u8],
    idx: &mcap::records::ChunkIndex,
) -> Result<Vec<u8>, BagError> {
    let start = idx.chunk_start_offset;
    let end = start
        .checked_add(idx.chunk_length)
        .filter(|&e| e <= bytes.len() as u64 && idx.chunk_length >= 9);
    let Some(end) = end else {
        return Err(corrupt(
            path,
            format!("chunk index points past the end (offset {start})"),
        ));
    };
    match mcap::read::parse_record(
        mcap::records::op::CHUNK,
        &bytes[start as usize + 9..end as usize],
    ) {
        Ok(mcap::records::Record::Chunk { header, data }) => {
            decode_chunk(path, &header, &data, start)
        }
        Ok(_) => Err(corrupt(path, format!("no chunk at byte {start}"))),
        Err(e) => Err(mcap_err(path, e)),
    }
}

/// One message from a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    pub topic: Arc<str>,
    pub ros_type: Arc<str>,
    /// Receive time, ns.
    pub log_time: u64,
    /// Source time, ns.
    pub publish_time: u64,
    /// CDR with its encapsulation header.
    pub data: Vec<u8>,
}

/// Which messages to read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Filter {
    /// Topic names; empty = all.
    pub topics: Vec<String>,
    /// Log-time range [start, end], ns; None = open.
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
}

impl Filter {
    fn time_ok(&self, t: u64) -> bool {
        self.start_ns.is_none_or(|s| t >= s) && self.end_ns.is_none_or(|e| t <= e)
    }
}

struct McapFile {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: Summary,
}

/// An open bag (a rosbag2 directory or one `.mcap` file).
pub struct BagReader {
    path: PathBuf,
    files: Vec<McapFile>,
    /// metadata.yaml when the bag has one.
    yaml: Option<BagInfo>,
}

fn check_header(path: &Path, bytes: &[u8]) -> Result<(), BagError> {
    let mut reader = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(|e| mcap_err(path, e))?;
    match reader.next() {
        Some(Ok(mcap::records::Record::Header(h))) => {
            if h.profile != "ros2" {
                return Err(BagError::NotRos2 {
                    file: path.display().to_string(),
                    profile: h.profile,
                });
            }
            Ok(())
        }
        Some(Err(e)) => Err(mcap_err(path, e)),
        _ => Err(BagError::Mcap {
            file: path.display().to_string(),
            message: "no header record".into(),
        }),
    }
}

impl McapFile {
    fn from_bytes(path: PathBuf, bytes: Vec<u8>) -> Result<McapFile, BagError> {
        check_header(&path, &bytes)?;
        // A file that ends without its footer was not finished: that is a case for `recover`.
        let finished = bytes.len() >= 8 && bytes[bytes.len() - 8..] == *mcap::MAGIC;
        let summary = match Summary::read(&bytes) {
            Ok(Some(s)) => s,
            Ok(None) => {
                return Err(BagError::NoSummary {
                    file: path.display().to_string(),
                })
            }
            Err(_) if !finished => {
                return Err(BagError::NoSummary {
                    file: path.display().to_string(),
                })
            }
            Err(e) => return Err(mcap_err(&path, e)),
        };
        Ok(McapFile {
            path,
            bytes,
            summary,
        })
    }
}

impl BagReader {
    /// Open a bag directory (with or without metadata.yaml) or a single `.mcap` file.
    pub fn open(path: &Path) -> Result<BagReader, BagError> {
        let mut yaml = None;
        let paths: Vec<PathBuf> = if path.is_dir() {
            let meta = path.join("metadata.yaml");
            if meta.exists() {
                let text = std::fs::read_to_string(&meta).map_err(|e| io(&meta, e))?;
                let info = BagInfo::from_yaml(&text, &meta.display().to_string())?;
                if !info.storage_identifier.is_empty() && info.storage_identifier != "mcap" {
                    return Err(BagError::Invalid {
                        bag: path.display().to_string(),
                        message: format!(
                            "storage `{}` is not supported (only mcap)",
                            info.storage_identifier
                        ),
                    });
                }
                let files = info.files.iter().map(|f| path.join(&f.path)).collect();
                yaml = Some(info);
                files
            } else {
                let mut v: Vec<PathBuf> = std::fs::read_dir(path)
                    .map_err(|e| io(path, e))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                    .collect();
                v.sort();
                v
            }
        } else {
            vec![path.to_path_buf()]
        };
        if paths.is_empty() {
            return Err(BagError::Invalid {
                bag: path.display().to_string(),
                message: "no .mcap file in the bag".into(),
            });
        }
        let mut files = Vec::new();
        for p in paths {
            let len = std::fs::metadata(&p).map_err(|e| io(&p, e))?.len();
            if len > MAX_FILE_BYTES {
                return Err(BagError::Invalid {
                    bag: p.display().to_string(),
                    message: format!("{len} bytes is larger than {MAX_FILE_BYTES}"),
                });
            }
            let bytes = std::fs::read(&p).map_err(|e| io(&p, e))?;
            files.push(McapFile::from_bytes(p, bytes)?);
        }
        Ok(BagReader {
            path: path.to_path_buf(),
            files,
            yaml,
        })
    }

    /// Open MCAP bytes held in memory (tests, fuzzing).
    pub fn from_bytes(name: &str, bytes: Vec<u8>) -> Result<BagReader, BagError> {
        let file = McapFile::from_bytes(PathBuf::from(name), bytes)?;
        Ok(BagReader {
            path: PathBuf::from(name),
            files: vec![file],
            yaml: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The bag's metadata.yaml, if it had one.
    pub fn metadata_yaml(&self) -> Option<&BagInfo> {
        self.yaml.as_ref()
    }

    /// Topics, types, counts, QoS and time range, from the MCAP summaries.
    pub fn info(&self) -> BagInfo {
        let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
        let mut files = Vec::new();
        let (mut start, mut end, mut total) = (u64::MAX, 0u64, 0u64);
        for f in &self.files {
            let stats = f.summary.stats.as_ref();
            for (id, ch) in &f.summary.channels {
                let count = stats
                    .and_then(|s| s.channel_message_counts.get(id))
                    .copied()
                    .unwrap_or(0);
                let entry = topics.entry(ch.topic.clone()).or_insert_with(|| TopicInfo {
                    name: ch.topic.clone(),
                    ros_type: ch
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    serialization_format: ch.message_encoding.clone(),
                    offered_qos: ch
                        .metadata
                        .get("offered_qos_profiles")
                        .map(|q| parse_qos_list(&serde_yaml_ng::Value::String(q.clone())))
                        .unwrap_or_default(),
                    type_hash: ch
                        .metadata
                        .get("topic_type_hash")
                        .cloned()
                        .unwrap_or_default(),
                    message_count: 0,
                });
                entry.message_count += count;
            }
            let (s, e, n) = stats.map_or((0, 0, 0), |s| {
                (s.message_start_time, s.message_end_time, s.message_count)
            });
            if n > 0 {
                start = start.min(s);
                end = end.max(e);
            }
            total += n;
            files.push(FileInfo {
                path: f
                    .path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                starting_time_ns: s,
                duration_ns: e.saturating_sub(s),
                message_count: n,
            });
        }
        if total == 0 {
            start = 0;
        }
        BagInfo {
            version: self.yaml.as_ref().map_or(0, |y| y.version),
            storage_identifier: "mcap".into(),
            starting_time_ns: start,
            duration_ns: end.saturating_sub(start),
            message_count: total,
            topics: topics.into_values().collect(),
            files,
            ros_distro: self
                .yaml
                .as_ref()
                .map(|y| y.ros_distro.clone())
                .unwrap_or_default(),
            custom_data: self
                .yaml
                .as_ref()
                .map(|y| y.custom_data.clone())
                .unwrap_or_default(),
        }
    }

    /// Messages that pass `filter`, in log-time order (stable for equal times).
    pub fn messages(&self, filter: &Filter) -> Result<Vec<BagMessage>, BagError> {
        let mut out = Vec::new();
        for f in &self.files {
            let wanted: BTreeSet<u16> = f
                .summary
                .channels
                .iter()
                .filter(|(_, c)| {
                    filter.topics.is_empty() || filter.topics.iter().any(|t| *t == c.topic)
                })
                .map(|(id, _)| *id)
                .collect();
            if wanted.is_empty() {
                continue;
            }
            let channels = &f.summary.channels;
            let mut push = |(channel, log_time, publish_time, data): RawRecord| {
                let Some(c) = channels.get(&channel) else {
                    return;
                };
                if wanted.contains(&channel) && filter.time_ok(log_time) {
                    out.push(BagMessage {
                        topic: Arc::from(c.topic.as_str()),
                        ros_type: Arc::from(c.schema.as_ref().map_or("", |s| s.name.as_str())),
                        log_time,
                        publish_time,
                        data,
                    });
                }
            };
            if f.summary.chunk_indexes.is_empty() {
                // No index: scan the file; chunks come whole and are decoded here.
                let reader = mcap::read::LinearReader::new_with_options(
                    &f.bytes,
                    mcap::read::Options::IgnoreEndMagic.into(),
                )
                .map_err(|e| mcap_err(&f.path, e))?;
                for rec in reader {
                    match rec.map_err(|e| mcap_err(&f.path, e))? {
                        mcap::records::Record::Chunk { header, data } => {
                            let decoded = decode_chunk(&f.path, &header, &data, 0)?;
                            chunk_messages(&f.path, &decoded)?
                                .into_iter()
                                .for_each(&mut push);
                        }
                        mcap::records::Record::Message { header, data } => push((
                            header.channel_id,
                            header.log_time,
                            header.publish_time,
                            data.into_owned(),
                        )),
                        _ => {}
                    }
                }
                continue;
            }
            for idx in &f.summary.chunk_indexes {
                // The index says which chunks can hold wanted messages: skip the others unread.
                let in_time = filter.start_ns.is_none_or(|s| idx.message_end_time >= s)
                    && filter.end_ns.is_none_or(|e| idx.message_start_time <= e);
                let has_topic = idx.message_index_offsets.is_empty()
                    || idx.message_index_offsets.keys().any(|c| wanted.contains(c));
                if !in_time || !has_topic {
                    continue;
                }
                let decoded = indexed_chunk(&f.path, &f.bytes, idx)?;
                chunk_messages(&f.path, &decoded)?
                    .into_iter()
                    .for_each(&mut push);
            }
        }
        out.sort_by_key(|m| m.log_time);
        Ok(out)
    }
}
