//! Writing rosbag2 MCAP bags as `ros2 bag record -s mcap` does on Jazzy: a bag directory with
//! `NAME_0.mcap` (`_1`, ... when split) and `metadata.yaml`; profile `ros2`; one `ros2msg` schema per
//! type; `cdr` channels whose `offered_qos_profiles` equal metadata.yaml's; zstd chunks with message
//! indexes, chunk indexes and statistics; the `rosbag2` metadata record.
//!
//! Crash safety: the open chunk is closed (and written through to the OS) at least every
//! `flush_interval_ns` of log time, so a recorder killed with SIGKILL loses at most that interval;
//! `recover` rebuilds such a bag.

use crate::error::{io, BagError};
use crate::metadata::{BagInfo, FileInfo, TopicInfo};
use crate::qos::{qos_yaml, BagVersion};
use agree_msgs::qos::QosSpec;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// How a bag is written.
#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    pub version: BagVersion,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// Close the open chunk at least this often (log time), ns.
    pub flush_interval_ns: u64,
    /// Start a new file beyond this size (bytes); None = never.
    pub max_file_size: Option<u64>,
    /// Start a new file beyond this duration (ns of log time); None = never.
    pub max_file_duration_ns: Option<u64>,
    pub ros_distro: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            version: BagVersion::V9,
            chunk_size: 768 * 1024,
            flush_interval_ns: 1_000_000_000,
            max_file_size: None,
            max_file_duration_ns: None,
            ros_distro: "jazzy".into(),
        }
    }
}

/// Handle of a topic added to a writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicId(usize);

struct TopicState {
    info: TopicInfo,
    schema: String,
    /// Channel id in the current file.
    channel: u16,
}

struct OpenFile {
    writer: Writer<BufWriter<File>>,
    path: PathBuf,
    info: FileInfo,
    last_flush_ns: u64,
}

pub struct BagWriter {
    dir: PathBuf,
    name: String,
    opts: WriterOptions,
    topics: Vec<TopicState>,
    file: Option<OpenFile>,
    files: Vec<FileInfo>,
    first_ns: Option<u64>,
    last_ns: u64,
    count: u64,
    failed: bool,
    custom_data: BTreeMap<String, String>,
}

fn werr(e: impl std::fmt::Display) -> BagError {
    BagError::Write(e.to_string())
}

impl BagWriter {
    /// Create the bag directory `dir` (it must not exist yet, as with `ros2 bag record -o`).
    pub fn create(dir: &Path, opts: WriterOptions) -> Result<BagWriter, BagError> {
        if dir.exists() {
            return Err(BagError::Invalid {
                bag: dir.display().to_string(),
                message: "already exists: choose a new output directory".into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty())
            .unwrap_or_else(|| "bag".into());
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            name,
            opts,
            topics: Vec::new(),
            file: None,
            files: Vec::new(),
            first_ns: None,
            last_ns: 0,
            count: 0,
            failed: false,
            custom_data: BTreeMap::new(),
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Add a topic: its name, ROS type, `ros2msg` schema text and the QoS its publishers offer.
    pub fn add_topic(
        &mut self,
        name: &str,
        ros_type: &str,
        schema: &str,
        qos: Vec<QosSpec>,
    ) -> Result<TopicId, BagError> {
        if let Some(i) = self.topics.iter().position(|t| t.info.name == name) {
            if self.topics[i].info.ros_type != ros_type {
                return Err(BagError::Invalid {
                    bag: self.dir.display().to_string(),
                    message: format!(
                        "topic {name} added as {ros_type}, but it is {}",
                        self.topics[i].info.ros_type
                    ),
                });
            }
            return Ok(TopicId(i));
        }
        self.topics.push(TopicState {
            info: TopicInfo {
                name: name.to_string(),
                ros_type: ros_type.to_string(),
                serialization_format: "cdr".into(),
                offered_qos: qos,
                type_hash: String::new(),
                message_count: 0,
            },
            schema: schema.to_string(),
            channel: 0,
        });
        let i = self.topics.len() - 1;
        if self.file.is_some() {
            self.register(i)?;
        }
        Ok(TopicId(i))
    }

    /// Add a topic of a message type this project defines.
    pub fn add_typed_topic<M: agree_msgs::RosMessage>(
        &mut self,
        name: &str,
        qos: Vec<QosSpec>,
    ) -> Result<TopicId, BagError> {
        self.add_topic(name, M::ROS_TYPE, M::SCHEMA, qos)
    }

    fn register(&mut self, i: usize) -> Result<(), BagError> {
        let f = self.file.as_mut().expect("open file");
        let t = &mut self.topics[i];
        let schema_id = f
            .writer
            .add_schema(&t.info.ros_type, "ros2msg", t.schema.as_bytes())
            .map_err(werr)?;
        let mut meta = BTreeMap::new();
        meta.insert(
            "offered_qos_profiles".to_string(),
            qos_yaml(&t.info.offered_qos, self.opts.version, 0),
        );
        meta.insert("topic_type_hash".to_string(), t.info.type_hash.clone());
        t.channel = f
            .writer
            .add_channel(schema_id, &t.info.name, "cdr", &meta)
            .map_err(werr)?;
        Ok(())
    }

    fn open_file(&mut self, start_ns: u64) -> Result<(), BagError> {
        let file_name = format!(
            "{}_{}.mcap",
            self.name,
            self.files.len() + usize::from(self.file.is_some())
        );
        let path = self.dir.join(&file_name);
        let out = File::create(&path).map_err(|e| io(&path, e))?;
        let writer = WriteOptions::new()
            .profile("ros2")
            .library(concat!("agree_bag ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(self.opts.chunk_size))
            .create(BufWriter::new(out))
            .map_err(werr)?;
        self.file = Some(OpenFile {
            writer,
            path,
            info: FileInfo {
                path: file_name,
                starting_time_ns: start_ns,
                duration_ns: 0,
                message_count: 0,
            },
            last_flush_ns: start_ns,
        });
        for i in 0..self.topics.len() {
            self.register(i)?;
        }
        Ok(())
    }

    fn close_file(&mut self) -> Result<(), BagError> {
        if let Some(mut f) = self.file.take() {
            // The whole bag as known now, as rosbag2 stores it in each file.
            let mut files = self.files.clone();
            files.push(f.info.clone());
            let info = self.info_with(files);
            let mut md = BTreeMap::new();
            md.insert(
                "serialized_metadata".to_string(),
                info.body_yaml(self.opts.version),
            );
            f.writer
                .write_metadata(&Metadata {
                    name: "rosbag2".into(),
                    metadata: md,
                })
                .map_err(werr)?;
            f.writer.finish().map_err(werr)?;
            drop(f.writer);
            self.files.push(f.info);
        }
        Ok(())
    }

    /// Write one serialized message (CDR with its 4-byte header). `log_time_ns` is the receive
    /// time, `publish_time_ns` the source time.
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        if self.failed {
            return Err(BagError::Write(
                "an earlier write failed; the bag is closed for writing".into(),
            ));
        }
        let r = self.write_inner(topic, log_time_ns, publish_time_ns, data);
        if r.is_err() {
            self.failed = true;
        }
        r
    }

    fn write_inner(
        &mut self,
        topic: TopicId,
        log_ns: u64,
        publish_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        if topic.0 >= self.topics.len() {
            return Err(BagError::Write(format!("unknown topic id {}", topic.0)));
        }
        if self.file.is_none() {
            self.open_file(log_ns)?;
        }
        let split = {
            let f = self.file.as_ref().expect("open");
            let by_time = self.opts.max_file_duration_ns.is_some_and(|d| {
                f.info.message_count > 0 && log_ns.saturating_sub(f.info.starting_time_ns) >= d
            });
            let by_size = self.opts.max_file_size.is_some_and(|s| {
                f.info.message_count > 0
                    && std::fs::metadata(&f.path).map(|m| m.len()).unwrap_or(0) >= s
            });
            by_time || by_size
        };
        if split {
            self.close_file()?;
            self.open_file(log_ns)?;
        }
        let channel = self.topics[topic.0].channel;
        let f = self.file.as_mut().expect("open");
        f.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: 0,
                    log_time: log_ns,
                    publish_time: publish_ns,
                },
                data,
            )
            .map_err(werr)?;
        f.info.starting_time_ns = f.info.starting_time_ns.min(log_ns);
        f.info.duration_ns = f
            .info
            .duration_ns
            .max(log_ns.saturating_sub(f.info.starting_time_ns));
        f.info.message_count += 1;
        if log_ns.saturating_sub(f.last_flush_ns) >= self.opts.flush_interval_ns {
            f.writer.flush().map_err(werr)?;
            f.last_flush_ns = log_ns;
        }
        self.topics[topic.0].info.message_count += 1;
        self.first_ns = Some(self.first_ns.map_or(log_ns, |t| t.min(log_ns)));
        self.last_ns = self.last_ns.max(log_ns);
        self.count += 1;
        Ok(())
    }

    /// Set a `custom_data` entry of metadata.yaml (e.g. the recorder's loss counts).
    pub fn set_custom(&mut self, key: &str, value: &str) {
        self.custom_data.insert(key.to_string(), value.to_string());
    }

    /// Close the open chunk now (e.g. on a timer while no messages arrive).
    pub fn flush(&mut self) -> Result<(), BagError> {
        if let Some(f) = self.file.as_mut() {
            f.writer.flush().map_err(werr)?;
        }
        Ok(())
    }

    fn info_with(&self, files: Vec<FileInfo>) -> BagInfo {
        let start = self.first_ns.unwrap_or(0);
        BagInfo {
            version: self.opts.version.number(),
            storage_identifier: "mcap".into(),
            starting_time_ns: start,
            duration_ns: self.last_ns.saturating_sub(start),
            message_count: self.count,
            topics: self.topics.iter().map(|t| t.info.clone()).collect(),
            files,
            ros_distro: self.opts.ros_distro.clone(),
            custom_data: self.custom_data.clone(),
        }
    }

    /// Finish the last file and write metadata.yaml. Always call this: a bag that is dropped
    /// unfinished has no summary (see `recover`).
    pub fn finish(mut self) -> Result<BagInfo, BagError> {
        if self.file.is_none() && self.files.is_empty() {
            // An empty bag is still a valid bag with one (empty) file.
            self.open_file(0)?;
        }
        self.close_file()?;
        let info = self.info_with(self.files.clone());
        let path = self.dir.join("metadata.yaml");
        std::fs::write(&path, info.to_yaml(self.opts.version)).map_err(|e| io(&path, e))?;
        Ok(info)
    }
}
