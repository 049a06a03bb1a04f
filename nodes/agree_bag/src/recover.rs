//! Rebuild a bag whose recorder died: keep every complete chunk of every file, then write a
//! finished file (summary, indexes, `rosbag2` record) and metadata.yaml. The damaged files are kept
//! next to the new ones as `*.mcap.orig`.

use crate::error::{io, BagError};
use crate::metadata::BagInfo;
use crate::qos::{parse_qos_list, BagVersion};
use crate::reader::scan_records;
use crate::writer::{BagWriter, TopicId, WriterOptions};
use mcap::records::Record;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What recovery found.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovery {
    pub info: BagInfo,
    /// Files that had no summary and were rebuilt, with the messages saved from each.
    pub rebuilt: Vec<(String, u64)>,
}

struct Salvaged {
    /// (topic, type, schema, qos yaml) by channel id.
    channels: HashMap<u16, (String, String, String, String)>,
    messages: Vec<(u16, u64, u64, Vec<u8>)>,
}

fn salvage(path: &Path, bytes: &[u8]) -> Result<Salvaged, BagError> {
    let mut schemas: HashMap<u16, (String, String)> = HashMap::new();
    let mut s = Salvaged {
        channels: HashMap::new(),
        messages: Vec::new(),
    };
    let mut profile = None;
    // The first unreadable record is where the recorder died; everything before it is kept.
    let _ = scan_records(path, bytes, |rec| match rec {
        Record::Header(h) => profile = Some(h.profile),
        Record::Schema { header, data } => {
            schemas.insert(
                header.id,
                (
                    header.name.clone(),
                    String::from_utf8_lossy(&data).into_owned(),
                ),
            );
        }
        Record::Channel(c) => {
            let (ty, schema) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
            let qos = c
                .metadata
                .get("offered_qos_profiles")
                .cloned()
                .unwrap_or_default();
            s.channels.insert(c.id, (c.topic.clone(), ty, schema, qos));
        }
        Record::Message { header, data } => {
            s.messages.push((
                header.channel_id,
                header.log_time,
                header.publish_time,
                data.into_owned(),
            ));
        }
        _ => {}
    });
    match profile {
        Some(p) if p == "ros2" => Ok(s),
        Some(p) => Err(BagError::NotRos2 {
            file: path.display().to_string(),
            profile: p,
        }),
        None => Err(BagError::Mcap {
            file: path.display().to_string(),
            message: "no MCAP header: nothing to recover".into(),
        }),
    }
}

/// Recover the bag at `dir` (a bag directory). Finished files are kept as they are.
pub fn recover(dir: &Path, version: BagVersion) -> Result<Recovery, BagError> {
    if !dir.is_dir() {
        return Err(BagError::Invalid {
            bag: dir.display().to_string(),
            message: "not a bag directory".into(),
        });
    }
    let mut mcaps: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    mcaps.sort();
    if mcaps.is_empty() {
        return Err(BagError::Invalid {
            bag: dir.display().to_string(),
            message: "no .mcap file to recover".into(),
        });
    }
    let tmp = dir.with_extension("recovering");
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| io(&tmp, e))?;
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    let mut writer = BagWriter::create(
        &tmp.join(&name),
        WriterOptions {
            version,
            ..WriterOptions::default()
        },
    )?;
    let mut rebuilt = Vec::new();
    let mut topic_ids: HashMap<String, TopicId> = HashMap::new();
    for path in &mcaps {
        let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
        let complete = mcap::read::Summary::read(&bytes).ok().flatten().is_some();
        let s = salvage(path, &bytes)?;
        if !complete {
            let file = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            rebuilt.push((file, s.messages.len() as u64));
        }
        for (channel, log, publish, data) in s.messages {
            let Some((topic, ty, schema, qos)) = s.channels.get(&channel) else {
                continue;
            };
            let id = match topic_ids.get(topic) {
                Some(id) => *id,
                None => {
                    let q = parse_qos_list(&serde_yaml_ng::Value::String(qos.clone()));
                    let id = writer.add_topic(topic, ty, schema, q)?;
                    topic_ids.insert(topic.clone(), id);
                    id
                }
            };
            writer.write(id, log, publish, &data)?;
        }
    }
    let info = writer.finish()?;
    // Swap the rebuilt files in; keep the originals.
    for path in &mcaps {
        let orig = path.with_extension("mcap.orig");
        std::fs::rename(path, &orig).map_err(|e| io(path, e))?;
    }
    let built = tmp.join(&name);
    for entry in std::fs::read_dir(&built).map_err(|e| io(&built, e))? {
        let p = entry.map_err(|e| io(&built, e))?.path();
        let target = dir.join(p.file_name().expect("file name"));
        std::fs::rename(&p, &target).map_err(|e| io(&p, e))?;
    }
    std::fs::remove_dir_all(&tmp).map_err(|e| io(&tmp, e))?;
    Ok(Recovery { info, rebuilt })
}
