//! Rewrites a crashed `NNNN.mcap.partial` (or a truncated `.mcap`) into a valid MCAP.
//!
//! Everything of every complete chunk is kept (see [`crate::scan`]); the half-written chunk
//! at the end is lost, which the writer bounds to [`crate::writer::CHUNK_INTERVAL_NS`] of
//! log time. The `dynamac_episode` record written when recording started is kept, and a
//! final one with `status = recovered` and the stop time set to the last log time is added;
//! the `rosbag2` record is regenerated from the messages actually kept. The input file is
//! never modified: callers decide whether to discard it.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};

use crate::error::{RecorderError, Result};
use crate::msg::MsgType;
use crate::rosbag2::{self, BagSummary, TopicSummary};
use crate::scan;
use crate::writer::{EPISODE_METADATA, EpisodeMeta, PARTIAL_SUFFIX, ROSBAG2_METADATA};

/// What recovery kept.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoveryReport {
    /// Messages written to the output.
    pub messages_kept: usize,
    /// Complete chunks the input held.
    pub chunks_kept: usize,
    /// The recovered file.
    pub output: PathBuf,
    /// Where the input's damage starts (`None` if the input was in fact complete).
    pub damage: Option<String>,
}

/// The output path for `input`: `NNNN.mcap.partial` → `NNNN.mcap`, anything else →
/// `<stem>.recovered.mcap`.
pub fn recovered_path(input: &Path) -> PathBuf {
    let s = input.to_string_lossy();
    if let Some(base) = s.strip_suffix(PARTIAL_SUFFIX) {
        return PathBuf::from(base);
    }
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "episode".into());
    input.with_file_name(format!("{stem}.recovered.mcap"))
}

/// Recovers `path` into [`recovered_path`]`(path)`; refuses to overwrite an existing file.
pub fn recover(path: &Path) -> Result<RecoveryReport> {
    recover_to(path, &recovered_path(path))
}

/// Recovers `path` into `output`; refuses to overwrite an existing file.
pub fn recover_to(path: &Path, output: &Path) -> Result<RecoveryReport> {
    let s = scan::scan_file(path, scan::Payloads::All, scan::Predecode::Off)?;
    if s.channels.is_empty() {
        return Err(RecorderError::Unrecoverable {
            path: path.to_path_buf(),
            problem: format!(
                "no channel record survived ({})",
                s.damage
                    .clone()
                    .unwrap_or_else(|| "file holds no channels".into())
            ),
        });
    }
    if output.exists() {
        return Err(RecorderError::io(
            output,
            "writing recovered episode",
            std::io::Error::new(std::io::ErrorKind::AlreadyExists, "output exists"),
        ));
    }
    // Not `partial_path(output)`: for `NNNN.mcap.partial` that is the input itself.
    let mut tmp = output.as_os_str().to_owned();
    tmp.push(".recovering");
    let tmp = PathBuf::from(tmp);
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| RecorderError::io(&tmp, "creating recovered episode", e))?;
    let tmp_ref = tmp.as_path();
    let m = |action| move |e| RecorderError::mcap(tmp_ref, action, e);
    let profile = if s.profile.is_empty() {
        "ros2".to_string()
    } else {
        s.profile.clone()
    };
    let mut w = mcap::WriteOptions::new()
        .profile(profile)
        .library(crate::RECORDER_VERSION)
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::new(file))
        .map_err(m("writing header"))?;

    let mut schema_ids = BTreeMap::new();
    for (id, sc) in &s.schemas {
        let new = w
            .add_schema(&sc.name, &sc.encoding, &sc.data)
            .map_err(m("writing schema"))?;
        schema_ids.insert(*id, new);
    }
    let mut channel_ids = BTreeMap::new();
    for (id, c) in &s.channels {
        let schema = if c.schema_id == 0 {
            Some(0)
        } else {
            schema_ids.get(&c.schema_id).copied()
        };
        let Some(schema) = schema else {
            tracing::warn!(path = %path.display(), topic = %c.topic, "channel's schema was lost; dropping the channel");
            continue;
        };
        let new = w
            .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
            .map_err(m("writing channel"))?;
        channel_ids.insert(*id, new);
    }

    let mut kept = 0usize;
    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let mut bounds: Option<(u64, u64)> = None;
    for msg in &s.messages {
        let Some(&channel_id) = channel_ids.get(&msg.channel_id) else {
            continue;
        };
        let header = MessageHeader {
            channel_id,
            sequence: msg.sequence,
            log_time: msg.log_time,
            publish_time: msg.publish_time,
        };
        w.write_to_known_channel(&header, &msg.data)
            .map_err(m("writing message"))?;
        kept += 1;
        *counts.entry(msg.channel_id).or_insert(0) += 1;
        bounds = Some(bounds.map_or((msg.log_time, msg.log_time), |(a, b)| {
            (a.min(msg.log_time), b.max(msg.log_time))
        }));
    }

    for md in s.metadata.iter().filter(|md| md.name != ROSBAG2_METADATA) {
        w.write_metadata(md).map_err(m("writing metadata"))?;
    }
    let (start, end) = bounds.unwrap_or((0, 0));
    if let Some(md) = s.last_metadata(EPISODE_METADATA)
        && s.damage.is_some()
    {
        match EpisodeMeta::from_record(path, &md.metadata) {
            Ok((mut meta, topics, _)) => {
                meta.stop_wall_time_ns
                    .get_or_insert(i64::try_from(end).unwrap_or(i64::MAX));
                let record = Metadata {
                    name: EPISODE_METADATA.into(),
                    metadata: meta.to_record(&topics, "recovered"),
                };
                w.write_metadata(&record).map_err(m("writing metadata"))?;
            }
            Err(e) => {
                tracing::warn!(path = %path.display(), error = %e, "episode metadata unreadable; kept as it was")
            }
        }
    }
    let file_name = output
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let topics = s
        .channels
        .iter()
        .filter(|(id, _)| channel_ids.contains_key(id))
        .map(|(id, c)| {
            let type_name = s
                .schemas
                .get(&c.schema_id)
                .map(|sc| sc.name.clone())
                .unwrap_or_default();
            let type_hash = MsgType::from_name(&type_name)
                .map(|t| t.type_hash().to_string())
                .unwrap_or_default();
            TopicSummary {
                topic: c.topic.clone(),
                type_name,
                type_hash,
                count: counts.get(id).copied().unwrap_or(0),
            }
        })
        .collect();
    let summary = BagSummary {
        file_name,
        start_ns: start,
        duration_ns: end - start,
        topics,
        custom_data: BTreeMap::new(),
    };
    let record = Metadata {
        name: ROSBAG2_METADATA.into(),
        metadata: BTreeMap::from([(
            "serialized_metadata".to_string(),
            rosbag2::serialized_metadata(&summary),
        )]),
    };
    w.write_metadata(&record).map_err(m("writing metadata"))?;
    w.finish().map_err(m("writing summary"))?;
    let file = w
        .into_inner()
        .into_inner()
        .map_err(|e| RecorderError::io(&tmp, "flushing", e.into_error()))?;
    file.sync_all()
        .map_err(|e| RecorderError::io(&tmp, "syncing", e))?;
    drop(file);
    // The rename and the folder synced: the recovered episode survives a power cut.
    dynamac_core::atomic::rename_durable(&tmp, output)
        .map_err(|e| RecorderError::io(&tmp, "renaming recovered episode", e.into()))?;
    let report = RecoveryReport {
        messages_kept: kept,
        chunks_kept: s.chunks_kept,
        output: output.to_path_buf(),
        damage: s.damage,
    };
    tracing::warn!(
        input = %path.display(),
        output = %output.display(),
        messages = kept,
        chunks = report.chunks_kept,
        "episode recovered"
    );
    Ok(report)
}
