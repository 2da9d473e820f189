//! A lenient, linear pass over an MCAP file that keeps everything before the first damage.
//!
//! Record framing (`opcode u8 | length u64 | body`) is walked here rather than by the mcap
//! crate's readers so that we know the byte offset of every record: a crash leaves a file that
//! ends mid-record (usually mid-chunk), and the report should say where. Record bodies and
//! chunk contents are parsed by the mcap crate. A chunk is kept only if it decompresses and
//! every record inside parses, so a recovered episode never holds half a chunk.

use std::collections::BTreeMap;
use std::path::Path;

use bytes::Bytes;
use mcap::records::{self, Record};

use crate::error::{RecorderError, Result};
use crate::predecode::{TopicDecoders, Want};

/// A schema record.
#[derive(Debug, Clone)]
pub(crate) struct ScannedSchema {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A channel record.
#[derive(Debug, Clone)]
pub(crate) struct ScannedChannel {
    pub topic: String,
    pub schema_id: u16,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

/// A message record.
#[derive(Debug, Clone)]
pub(crate) struct ScannedMessage {
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    /// A slice of one buffer per chunk: a lab-scale episode holds ~450k messages, and one
    /// allocation each was a fifth of the time it took to open.
    pub data: Bytes,
}

/// What a pass over the file found.
#[derive(Debug, Default)]
pub(crate) struct Scan {
    pub profile: String,
    pub library: String,
    pub schemas: BTreeMap<u16, ScannedSchema>,
    pub channels: BTreeMap<u16, ScannedChannel>,
    pub messages: Vec<ScannedMessage>,
    pub metadata: Vec<records::Metadata>,
    /// Chunks read whole.
    pub chunks_kept: usize,
    /// Whether the file ended properly (footer and closing magic).
    pub complete: bool,
    /// Where and why reading stopped early, when it did.
    pub damage: Option<String>,
    /// What of message payloads is kept.
    pub payloads: Payloads,
    /// Per channel, whether its payloads are dropped (decided once, not per message).
    skipped_channels: BTreeMap<u16, bool>,
    /// Whether pose and gripper topics are decoded as they are read.
    predecode: Predecode,
    /// Messages per channel as the file's statistics state them (a capacity hint).
    stated_counts: BTreeMap<u16, u64>,
    /// The file, for the errors decoding names.
    path: std::path::PathBuf,
}

/// Whether and how a scan decodes the pose and gripper topics as it reads them
/// ([`crate::predecode`]), instead of keeping their payloads.
#[derive(Default)]
pub(crate) enum Predecode {
    /// Every payload is kept.
    #[default]
    Off,
    /// With the topic map of the episode record that precedes the first message, as our
    /// writer puts it (a file without one keeps every payload).
    EpisodeRecord,
    /// With these topics.
    Wants(Vec<Want>),
    /// Decoding since the first message.
    Active {
        decoders: TopicDecoders,
        /// Indexed by channel id: the decoders' slot or `None` (kept), decided at the
        /// channel's first message (a table, not a map: it is read for every message).
        slots: Vec<Option<Option<usize>>>,
        /// A message of a decoded topic was kept (a channel of the wrong type, or a message
        /// before its channel): the decoded samples are not the whole topic.
        spoiled: bool,
    },
}

impl std::fmt::Debug for Predecode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Predecode::Off => "Off",
            Predecode::EpisodeRecord => "EpisodeRecord",
            Predecode::Wants(_) => "Wants",
            Predecode::Active { .. } => "Active",
        })
    }
}

/// What a scan's decoding gives the reader ([`Scan::take_decoded`]).
pub(crate) enum Decoding {
    /// Nothing was decoded while scanning: the payloads are in [`Scan::messages`].
    Kept,
    /// The wanted topics, decoded.
    Done(TopicDecoders),
    /// Decoded for other topics than wanted, or incompletely: the file must be read again
    /// keeping payloads.
    Unusable,
}

impl Scan {
    /// The ids of the channels that carry `topic` (a topic may have several, one per
    /// writer's schema or QoS).
    pub fn channel_ids(&self, topic: &str) -> Vec<u16> {
        self.channels
            .iter()
            .filter(|(_, c)| c.topic == topic)
            .map(|(id, _)| *id)
            .collect()
    }

    /// Messages read, whether kept or decoded.
    pub fn message_count(&self) -> usize {
        let fed = match &self.predecode {
            Predecode::Active { decoders, .. } => decoders.fed(),
            _ => 0,
        };
        self.messages.len() + fed
    }

    /// What was decoded while scanning, for a reader that wants `wants`.
    pub fn take_decoded(&mut self, wants: &[Want]) -> Decoding {
        match std::mem::take(&mut self.predecode) {
            Predecode::Active {
                decoders, spoiled, ..
            } => {
                if spoiled || decoders.wants() != wants {
                    Decoding::Unusable
                } else {
                    Decoding::Done(decoders)
                }
            }
            _ => Decoding::Kept,
        }
    }

    /// Decodes the message if its topic is decoded while scanning; `false`: keep it.
    fn decode(&mut self, header: &records::MessageHeader, data: &[u8]) -> bool {
        let Some(slot) = self.route(header.channel_id) else {
            return false;
        };
        if let Predecode::Active { decoders, .. } = &mut self.predecode {
            decoders.feed(slot, header.log_time, data);
        }
        true
    }

    /// Where a message of `channel_id` goes: `Some(slot)` to the decoders, `None` kept.
    /// The first message starts the decoding.
    fn route(&mut self, channel_id: u16) -> Option<usize> {
        if matches!(
            self.predecode,
            Predecode::EpisodeRecord | Predecode::Wants(_)
        ) {
            self.start_decoding();
        }
        let Predecode::Active {
            decoders,
            slots,
            spoiled,
        } = &mut self.predecode
        else {
            return None;
        };
        let id = usize::from(channel_id);
        if let Some(Some(s)) = slots.get(id) {
            return *s;
        }
        let Some(c) = self.channels.get(&channel_id) else {
            // A message before its channel: its topic is unknown, so no decoded topic can be
            // trusted to be whole.
            *spoiled = true;
            return None;
        };
        let schema = self
            .schemas
            .get(&c.schema_id)
            .map_or("", |s| s.name.as_str());
        let slot = decoders.accepts(&c.topic, schema, &c.message_encoding);
        if slot.is_none() && decoders.slot(&c.topic).is_some() {
            *spoiled = true;
        }
        if let Some(s) = slot {
            let n = self.stated_counts.get(&channel_id).copied().unwrap_or(0);
            decoders.reserve(s, usize::try_from(n).unwrap_or(0));
        }
        if slots.len() <= id {
            slots.resize(id + 1, None);
        }
        slots[id] = Some(slot);
        slot
    }

    fn start_decoding(&mut self) {
        let wants = match std::mem::take(&mut self.predecode) {
            Predecode::Wants(w) => Some(w),
            Predecode::EpisodeRecord => self
                .last_metadata(crate::writer::EPISODE_METADATA)
                .and_then(|m| crate::writer::EpisodeMeta::from_record(&self.path, &m.metadata).ok())
                .map(|(_, map, _)| crate::predecode::wants_of(&map)),
            other => {
                self.predecode = other;
                return;
            }
        };
        self.predecode = match wants {
            Some(w) => Predecode::Active {
                decoders: TopicDecoders::new(&self.path, w),
                slots: Vec::new(),
                spoiled: false,
            },
            // No topic map before the first message: every payload is kept.
            None => Predecode::Off,
        };
    }

    /// The last metadata record called `name`.
    pub fn last_metadata(&self, name: &str) -> Option<&records::Metadata> {
        self.metadata.iter().rev().find(|m| m.name == name)
    }

    /// Whether payloads of `channel_id` are dropped under [`Payloads::SkipImages`] or
    /// [`Payloads::Only`].
    fn skips(&mut self, channel_id: u16) -> bool {
        if self.payloads == Payloads::All {
            return false;
        }
        if let Some(s) = self.skipped_channels.get(&channel_id) {
            return *s;
        }
        let Some(channel) = self.channels.get(&channel_id) else {
            // Not known yet (a message before its channel): decide again later.
            return false;
        };
        let skip = match &self.payloads {
            Payloads::All => false,
            Payloads::Only(topics) => !topics.contains(&channel.topic),
            Payloads::SkipImages => self
                .schemas
                .get(&channel.schema_id)
                .and_then(|sc| crate::msg::MsgType::from_name(&sc.name))
                .is_some_and(|t| t.is_image()),
        };
        self.skipped_channels.insert(channel_id, skip);
        skip
    }

    /// Applies one decompressed chunk, or nothing of it if any record inside is damaged.
    ///
    /// The kept payloads are copied into one buffer per chunk that its messages slice: a
    /// lab-scale episode holds ~500k messages, and an allocation each was a fifth of the time
    /// it took to open. Slicing the decompressed chunk itself would save the copy but keep
    /// record framing, unused topics and dropped images alive (measured: 240 -> 390 MB).
    fn apply_chunk(&mut self, buf: &[u8]) -> std::result::Result<(), String> {
        let records = chunk_records(buf)?;
        let mut kept = Vec::with_capacity(buf.len());
        let mut spans = Vec::with_capacity(records.len());
        for r in records {
            match r {
                InChunk::Message { header, body } => {
                    let data = &buf[body];
                    if self.decode(&header, data) {
                        continue;
                    }
                    let span = (!self.skips(header.channel_id)).then(|| {
                        let start = kept.len();
                        kept.extend_from_slice(data);
                        start..kept.len()
                    });
                    spans.push((header, span));
                }
                InChunk::Other(other) => self.apply(other),
            }
        }
        kept.shrink_to_fit();
        let kept = Bytes::from(kept);
        self.messages.reserve(spans.len());
        for (header, span) in spans {
            let data = span.map_or_else(Bytes::new, |r| kept.slice(r));
            self.push_message(header, data);
        }
        Ok(())
    }

    fn push_message(&mut self, header: records::MessageHeader, data: Bytes) {
        self.messages.push(ScannedMessage {
            channel_id: header.channel_id,
            sequence: header.sequence,
            log_time: header.log_time,
            publish_time: header.publish_time,
            data,
        })
    }

    fn apply(&mut self, rec: Record<'_>) {
        match rec {
            Record::Header(h) => {
                self.profile = h.profile;
                self.library = h.library;
            }
            Record::Schema { header, data } => {
                self.schemas.entry(header.id).or_insert(ScannedSchema {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                });
            }
            Record::Channel(c) => {
                self.channels.entry(c.id).or_insert(ScannedChannel {
                    topic: c.topic,
                    schema_id: c.schema_id,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                });
            }
            Record::Message { header, data } => {
                if self.decode(&header, &data) {
                    return;
                }
                let data = if self.skips(header.channel_id) {
                    Bytes::new()
                } else {
                    Bytes::copy_from_slice(&data)
                };
                self.push_message(header, data);
            }
            Record::Metadata(m) => self.metadata.push(m),
            _ => {}
        }
    }
}

/// Largest uncompressed chunk we accept; real chunks are ~1 MiB (ours) up to a few hundred
/// MiB (bags with large images).
const MAX_CHUNK_BYTES: u64 = 512 * 1024 * 1024;

/// Decompresses a chunk and checks its size and CRC.
///
/// Done here rather than by `mcap::read::ChunkReader` because that reader trusts the length
/// of every record inside the chunk and allocates it up front: one flipped bit in a length
/// aborts the whole process with an out-of-memory error. Here output is bounded by the
/// header's `uncompressed_size`, itself bounded by [`MAX_CHUNK_BYTES`].
fn decompress_chunk(
    header: &records::ChunkHeader,
    data: &[u8],
) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    let size = header.uncompressed_size;
    if size > MAX_CHUNK_BYTES {
        return Err(format!(
            "chunk header claims {size} uncompressed bytes (limit {MAX_CHUNK_BYTES})"
        ));
    }
    // Sized up front (bounded by the check above): grown by doubling, the copies were a
    // tenth of reading a file.
    let mut out = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    let limit = size + 1;
    let res = match header.compression.as_str() {
        "" => {
            out.extend_from_slice(data);
            Ok(0)
        }
        // One-shot into the sized buffer: the streaming decoder's window copies cost a fifth
        // of the decompression. Output beyond `size` is an error, not an allocation.
        "zstd" => {
            zstd::bulk::Decompressor::new().and_then(|mut d| d.decompress_to_buffer(data, &mut out))
        }
        "lz4" => lz4::Decoder::new(data).and_then(|d| d.take(limit).read_to_end(&mut out)),
        other => return Err(format!("unsupported chunk compression {other:?}")),
    };
    res.map_err(|e| format!("{} decompression failed: {e}", header.compression))?;
    if out.len() as u64 != size {
        return Err(format!(
            "chunk decompresses to {} bytes, header says {size}",
            out.len()
        ));
    }
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != header.uncompressed_crc {
            return Err(format!(
                "chunk CRC {crc:08x} does not match {:08x}",
                header.uncompressed_crc
            ));
        }
    }
    Ok(out)
}

/// A record inside a chunk: messages as their header and where their payload lies (a
/// `Record` each, ~150 bytes, made the list a second copy of the chunk).
enum InChunk<'a> {
    Message {
        header: records::MessageHeader,
        body: std::ops::Range<usize>,
    },
    Other(Record<'a>),
}

/// Bytes of a message record's header (channel id, sequence, log and publish time) before
/// its payload.
const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

/// The schema, channel and message records inside a decompressed chunk, borrowed from it;
/// any damage rejects the chunk.
fn chunk_records(buf: &[u8]) -> std::result::Result<Vec<InChunk<'_>>, String> {
    let mut out = Vec::new();
    let mut pos = 0usize;
    while pos < buf.len() {
        let rest = &buf[pos..];
        if rest.len() < 9 {
            return Err(format!(
                "chunk ends inside a record header at chunk offset {pos}"
            ));
        }
        let op = rest[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&rest[1..9]);
        let len = u64::from_le_bytes(len_bytes);
        if len > (rest.len() - 9) as u64 {
            return Err(format!(
                "record at chunk offset {pos} claims {len} bytes, past the chunk's end"
            ));
        }
        let body = &rest[9..9 + len as usize];
        if matches!(op, 0x03..=0x05) {
            let rec = mcap::parse_record(op, body).map_err(|e| {
                format!("record at chunk offset {pos} (opcode 0x{op:02x}) does not parse: {e}")
            })?;
            out.push(match rec {
                Record::Message { header, data } => {
                    debug_assert_eq!(data.len(), body.len() - MESSAGE_HEADER_LEN);
                    let start = pos + 9 + MESSAGE_HEADER_LEN;
                    InChunk::Message {
                        header,
                        body: start..pos + 9 + len as usize,
                    }
                }
                other => InChunk::Other(other),
            });
        }
        pos += 9 + len as usize;
    }
    Ok(out)
}

/// Opcodes of header, footer, schema, channel, message, chunk and metadata records.
const WANTED: [u8; 7] = [0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0C];

/// What to keep of message payloads.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub(crate) enum Payloads {
    /// Every payload (recovery rewrites them all).
    #[default]
    All,
    /// Every payload except those of image channels, which are kept as empty `data` (their
    /// times and sequence numbers stay): the demonstration reader never decodes pixels, and
    /// a minute of 640×480 RGB at 30 fps is 1.6 GB it would otherwise hold in memory.
    SkipImages,
    /// Only the payloads of these topics (an export that reads the arms' joints after the
    /// demonstration came from the resample cache needs nothing else of the file).
    Only(std::collections::BTreeSet<String>),
}

/// Scans a file record by record from disk: memory holds one record (at most one chunk,
/// bounded by [`MAX_CHUNK_BYTES`] uncompressed) plus what is kept, never the whole file.
pub(crate) fn scan_file(path: &Path, payloads: Payloads, predecode: Predecode) -> Result<Scan> {
    let mut file = std::fs::File::open(path).map_err(|e| RecorderError::io(path, "opening", e))?;
    let len = file
        .metadata()
        .map_err(|e| RecorderError::io(path, "reading", e))?
        .len();
    let stated = stated_statistics(&mut file, len);
    let mut r = std::io::BufReader::new(file);
    std::io::Seek::rewind(&mut r).map_err(|e| RecorderError::io(path, "reading", e))?;
    scan_reader(path, r, len, payloads, predecode, stated)
}

/// The statistics record a complete file states in its summary, if it has one; a hint only
/// (the scan trusts what it reads, not this).
///
/// With it the message list (or a decoded topic's samples) is allocated once: grown by
/// doubling, a 550k-message episode's list reached room for 1M (30 MB more per episode
/// being read).
fn stated_statistics<R: std::io::Read + std::io::Seek>(
    r: &mut R,
    len: u64,
) -> Option<records::Statistics> {
    use std::io::SeekFrom;
    /// Footer record (opcode, length, two offsets and a CRC) and the closing magic.
    const TAIL: u64 = 1 + 8 + 8 + 8 + 4 + 8;
    /// Summaries larger than this are not read for a hint.
    const MAX_SUMMARY: u64 = 16 * 1024 * 1024;
    let footer_at = len.checked_sub(TAIL)?;
    r.seek(SeekFrom::Start(footer_at)).ok()?;
    let mut tail = [0u8; TAIL as usize];
    r.read_exact(&mut tail).ok()?;
    if tail[0] != 0x02 || tail[TAIL as usize - 8..] != mcap::MAGIC[..] {
        return None;
    }
    let Ok(Record::Footer(footer)) = mcap::parse_record(0x02, &tail[9..29]) else {
        return None;
    };
    let start = footer.summary_start;
    if start == 0 || start >= footer_at || footer_at - start > MAX_SUMMARY {
        return None;
    }
    r.seek(SeekFrom::Start(start)).ok()?;
    let mut summary = vec![0u8; usize::try_from(footer_at - start).ok()?];
    r.read_exact(&mut summary).ok()?;
    let mut pos = 0usize;
    while pos + 9 <= summary.len() {
        let op = summary[pos];
        let mut l = [0u8; 8];
        l.copy_from_slice(&summary[pos + 1..pos + 9]);
        let end = usize::try_from(u64::from_le_bytes(l))
            .ok()
            .and_then(|n| (pos + 9).checked_add(n))
            .filter(|e| *e <= summary.len())?;
        if op == 0x0B
            && let Ok(Record::Statistics(st)) = mcap::parse_record(op, &summary[pos + 9..end])
        {
            return Some(st);
        }
        pos = end;
    }
    None
}

fn scan_reader<R: std::io::Read + std::io::Seek>(
    path: &Path,
    mut r: R,
    len: u64,
    payloads: Payloads,
    predecode: Predecode,
    stated: Option<records::Statistics>,
) -> Result<Scan> {
    use std::io::{Read, SeekFrom};
    let io = |e| RecorderError::io(path, "reading", e);
    let magic_len = mcap::MAGIC.len() as u64;
    let mut magic = [0u8; 8];
    if len < magic_len || r.read_exact(&mut magic).is_err() || magic[..] != mcap::MAGIC[..] {
        return Err(RecorderError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut s = Scan {
        payloads,
        predecode,
        path: path.to_path_buf(),
        ..Scan::default()
    };
    // A damaged file may state anything: the hints are capped (a message record is at least
    // 31 bytes before compression) and only tried, so a wrong one costs nothing but the
    // growth it was meant to save. Reserved pages are not touched until used. Decoded
    // topics reserve their own samples, so the list is then only for the others.
    let cap = len / 4;
    if let Some(st) = stated {
        if matches!(s.predecode, Predecode::Off)
            && st.message_count <= cap
            && let Ok(n) = usize::try_from(st.message_count)
        {
            let _ = s.messages.try_reserve_exact(n);
        }
        s.stated_counts = st
            .channel_message_counts
            .into_iter()
            .filter(|(_, n)| *n <= cap)
            .collect();
    }
    let mut pos = magic_len;
    let mut saw_footer = false;
    let mut body = Vec::new();
    loop {
        let left = len - pos;
        if saw_footer {
            let mut rest = Vec::new();
            r.by_ref()
                .take(magic_len + 1)
                .read_to_end(&mut rest)
                .map_err(io)?;
            if left == magic_len && rest == mcap::MAGIC {
                s.complete = true;
            } else {
                s.damage = Some(format!(
                    "footer at offset {pos} is not followed by exactly the closing magic"
                ));
            }
            break;
        }
        if left == 0 {
            s.damage = Some(format!(
                "file ends at offset {pos} without a footer (truncated between records)"
            ));
            break;
        }
        if left < 9 {
            s.damage = Some(format!("file ends inside a record header at offset {pos}"));
            break;
        }
        let mut head = [0u8; 9];
        r.read_exact(&mut head).map_err(io)?;
        let op = head[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&head[1..9]);
        let rec_len = u64::from_le_bytes(len_bytes);
        let avail = left - 9;
        if rec_len > avail {
            s.damage = Some(format!(
                "record at offset {pos} (opcode 0x{op:02x}) needs {rec_len} bytes but the file ends after {avail}: truncated"
            ));
            break;
        }
        // Only the records we use are parsed: indexes, statistics and attachments are
        // rebuilt or not needed, and skipping them keeps damage there from stopping the scan.
        if !WANTED.contains(&op) {
            let skip = i64::try_from(rec_len).map_err(|_| {
                io(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    "record length overflows",
                ))
            })?;
            r.seek(SeekFrom::Current(skip)).map_err(io)?;
            pos += 9 + rec_len;
            continue;
        }
        body.clear();
        // `rec_len <= avail` (the file's size), so this cannot over-allocate.
        r.by_ref()
            .take(rec_len)
            .read_to_end(&mut body)
            .map_err(io)?;
        if body.len() as u64 != rec_len {
            s.damage = Some(format!(
                "record at offset {pos} (opcode 0x{op:02x}) could not be read whole"
            ));
            break;
        }
        let rec = match mcap::parse_record(op, &body) {
            Ok(r) => r,
            Err(e) => {
                s.damage = Some(format!(
                    "record at offset {pos} (opcode 0x{op:02x}) does not parse: {e}"
                ));
                break;
            }
        };
        match rec {
            Record::Chunk { header, data } => {
                match decompress_chunk(&header, &data).and_then(|buf| s.apply_chunk(&buf)) {
                    Ok(()) => s.chunks_kept += 1,
                    Err(e) => {
                        s.damage = Some(format!("chunk at offset {pos} is damaged: {e}"));
                        break;
                    }
                }
            }
            Record::Footer(_) => saw_footer = true,
            other => s.apply(other),
        }
        pos += 9 + rec_len;
    }
    if let Some(d) = &s.damage {
        tracing::debug!(path = %path.display(), damage = %d, "MCAP scan stopped early");
    }
    Ok(s)
}
