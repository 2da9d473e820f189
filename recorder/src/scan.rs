//! A lenient, linear pass over an MCAP file that keeps everything before the first damage.
//!
//! Record framing (`opcode u8 | length u64 | body`) is walked here rather than by the mcap
//! crate's readers so that we know the byte offset of every record: a crash leaves a file that
//! ends mid-record (usually mid-chunk), and the report should say where. Record bodies and
//! chunk contents are parsed by the mcap crate. A chunk is kept only if it decompresses and
//! every record inside parses, so a recovered episode never holds half a chunk.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::{self, Record};

use crate::error::{RecorderError, Result};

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
    pub data: Vec<u8>,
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
}

impl Scan {
    /// The last metadata record called `name`.
    pub fn last_metadata(&self, name: &str) -> Option<&records::Metadata> {
        self.metadata.iter().rev().find(|m| m.name == name)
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
                let skip = self.payloads == Payloads::SkipImages
                    && self
                        .channels
                        .get(&header.channel_id)
                        .and_then(|c| self.schemas.get(&c.schema_id))
                        .and_then(|sc| crate::msg::MsgType::from_name(&sc.name))
                        .is_some_and(|t| t.is_image());
                self.messages.push(ScannedMessage {
                    channel_id: header.channel_id,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: if skip { Vec::new() } else { data.into_owned() },
                })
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
    let mut out = Vec::new();
    let limit = size + 1;
    let res = match header.compression.as_str() {
        "" => {
            out.extend_from_slice(data);
            Ok(0)
        }
        "zstd" => {
            zstd::stream::read::Decoder::new(data).and_then(|d| d.take(limit).read_to_end(&mut out))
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

/// The schema, channel and message records inside a chunk; any damage rejects the chunk.
fn chunk_records(
    header: &records::ChunkHeader,
    data: &[u8],
) -> std::result::Result<Vec<Record<'static>>, String> {
    let buf = decompress_chunk(header, data)?;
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
            out.push(rec.into_owned());
        }
        pos += 9 + len as usize;
    }
    Ok(out)
}

/// Opcodes of header, footer, schema, channel, message, chunk and metadata records.
const WANTED: [u8; 7] = [0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0C];

/// What to keep of message payloads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Payloads {
    /// Every payload (recovery rewrites them all).
    #[default]
    All,
    /// Every payload except those of image channels, which are kept as empty `data` (their
    /// times and sequence numbers stay): the demonstration reader never decodes pixels, and
    /// a minute of 640×480 RGB at 30 fps is 1.6 GB it would otherwise hold in memory.
    SkipImages,
}

/// Scans a file record by record from disk: memory holds one record (at most one chunk,
/// bounded by [`MAX_CHUNK_BYTES`] uncompressed) plus what is kept, never the whole file.
pub(crate) fn scan_file(path: &Path, payloads: Payloads) -> Result<Scan> {
    let file = std::fs::File::open(path).map_err(|e| RecorderError::io(path, "opening", e))?;
    let len = file
        .metadata()
        .map_err(|e| RecorderError::io(path, "reading", e))?
        .len();
    scan_reader(path, std::io::BufReader::new(file), len, payloads)
}

fn scan_reader<R: std::io::Read + std::io::Seek>(
    path: &Path,
    mut r: R,
    len: u64,
    payloads: Payloads,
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
        ..Scan::default()
    };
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
            Record::Chunk { header, data } => match chunk_records(&header, &data) {
                Ok(records) => {
                    for r in records {
                        s.apply(r);
                    }
                    s.chunks_kept += 1;
                }
                Err(e) => {
                    s.damage = Some(format!("chunk at offset {pos} is damaged: {e}"));
                    break;
                }
            },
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
