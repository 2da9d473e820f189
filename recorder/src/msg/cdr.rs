//! OMG CDR (version 1, "plain CDR") as ROS 2's default RMW middlewares put it on the wire.
//!
//! A serialized message starts with a 4-byte encapsulation header (`00 01 00 00` for
//! little-endian, `00 00 00 00` for big-endian); primitives are then aligned to their own
//! size (8 for `float64`), counted from the byte *after* the header. Strings are a `uint32`
//! length that includes a terminating NUL, then the bytes and the NUL; sequences are a
//! `uint32` count then the elements.
//!
//! The reader checks every length against the bytes that remain before allocating, so a
//! corrupted count can neither panic nor allocate gigabytes: it is a [`CdrError`] with the
//! offset where it happened.

use thiserror::Error;

/// Encapsulation header of little-endian plain CDR, the only one we write.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Malformed CDR, with the byte offset (from the start of the message, header included).
#[derive(Debug, Clone, Error, PartialEq, Eq)]
#[error("malformed CDR at byte {offset}: {problem}")]
pub struct CdrError {
    /// Offset from the start of the serialized message, encapsulation header included.
    pub offset: usize,
    /// What is wrong there.
    pub problem: String,
}

/// Appends CDR-encoded values to a buffer.
#[derive(Debug)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A writer holding just the little-endian encapsulation header.
    pub fn new() -> Self {
        let mut buf = Vec::with_capacity(128);
        buf.extend_from_slice(&CDR_LE_HEADER);
        Self { buf }
    }

    /// The serialized message.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    #[inline]
    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// A `uint8` (no alignment).
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// A `uint8[]`: count, then the bytes as they are (one copy, no per-element work: camera
    /// frames are megabytes).
    pub fn bytes(&mut self, v: &[u8]) {
        self.seq_len(v.len());
        self.buf.extend_from_slice(v);
    }

    /// Reserves room for `n` more bytes (one allocation for a camera frame).
    pub fn reserve(&mut self, n: usize) {
        self.buf.reserve(n);
    }

    /// A `uint32`.
    #[inline]
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    #[inline]
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float32[]`.
    pub fn f32_seq(&mut self, v: &[f32]) {
        self.seq_len(v.len());
        for x in v {
            self.f32(*x);
        }
    }

    /// An `int32[]`.
    pub fn i32_seq(&mut self, v: &[i32]) {
        self.seq_len(v.len());
        for x in v {
            self.i32(*x);
        }
    }

    /// A `string` (length with NUL, bytes, NUL).
    pub fn string(&mut self, s: &str) {
        self.seq_len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// The element count of a sequence.
    ///
    /// ROS messages cannot hold more than `u32::MAX` elements; a longer slice is a programming
    /// error upstream, so the count saturates rather than wraps.
    #[inline]
    pub fn seq_len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// A `float64[]`.
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.seq_len(v.len());
        for x in v {
            self.f64(*x);
        }
    }

    /// A `string[]`.
    pub fn string_seq(&mut self, v: &[String]) {
        self.seq_len(v.len());
        for s in v {
            self.string(s);
        }
    }
}

/// Reads CDR-encoded values from a serialized message, bounds-checked.
#[derive(Debug)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    /// Position in `data`, encapsulation header included.
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header; accepts plain CDR in either byte order.
    pub fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        if data.len() < 4 {
            return Err(CdrError {
                offset: 0,
                problem: format!(
                    "{} bytes, too short for the 4-byte encapsulation header",
                    data.len()
                ),
            });
        }
        let little = match (data[0], data[1]) {
            (0x00, 0x01) => true,
            (0x00, 0x00) => false,
            (a, b) => {
                return Err(CdrError {
                    offset: 0,
                    problem: format!(
                        "unsupported encapsulation {a:02x} {b:02x} (expected 00 01, plain little-endian CDR)"
                    ),
                });
            }
        };
        Ok(Self {
            data,
            pos: 4,
            little,
        })
    }

    fn err(&self, problem: impl Into<String>) -> CdrError {
        CdrError {
            offset: self.pos,
            problem: problem.into(),
        }
    }

    fn align(&mut self, n: usize) -> Result<(), CdrError> {
        let rel = self.pos - 4;
        let pad = (n - rel % n) % n;
        if self.pos + pad > self.data.len() {
            return Err(self.err("message ends inside alignment padding"));
        }
        self.pos += pad;
        Ok(())
    }

    #[inline]
    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], CdrError> {
        self.align(N)?;
        let end = self.pos + N;
        let bytes = self.data.get(self.pos..end).ok_or_else(|| {
            self.err(format!(
                "message ends inside {what} ({} bytes left, need {N})",
                self.remaining()
            ))
        })?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        self.pos = end;
        Ok(out)
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    /// A `uint8`.
    pub fn u8(&mut self, what: &str) -> Result<u8, CdrError> {
        Ok(self.take::<1>(what)?[0])
    }

    /// A `uint8[]`, copied out in one piece.
    pub fn bytes(&mut self, what: &str) -> Result<Vec<u8>, CdrError> {
        let n = self.seq_len(what, 1)?;
        let v = self.data[self.pos..self.pos + n].to_vec();
        self.pos += n;
        Ok(v)
    }

    /// A `uint32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    /// An `int32`.
    pub fn i32(&mut self, what: &str) -> Result<i32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little {
            i32::from_le_bytes(b)
        } else {
            i32::from_be_bytes(b)
        })
    }

    /// A `float32`.
    pub fn f32(&mut self, what: &str) -> Result<f32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        })
    }

    /// A `float32[]`.
    pub fn f32_seq(&mut self, what: &str) -> Result<Vec<f32>, CdrError> {
        let n = self.seq_len(what, 4)?;
        (0..n).map(|_| self.f32(what)).collect()
    }

    /// An `int32[]`.
    pub fn i32_seq(&mut self, what: &str) -> Result<Vec<i32>, CdrError> {
        let n = self.seq_len(what, 4)?;
        (0..n).map(|_| self.i32(what)).collect()
    }

    /// A `float64`.
    pub fn f64(&mut self, what: &str) -> Result<f64, CdrError> {
        let b = self.take::<8>(what)?;
        Ok(if self.little {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    /// `N` consecutive `float64`s (a point, a quaternion), with one bounds check.
    #[inline]
    pub fn f64s<const N: usize>(&mut self, what: &str) -> Result<[f64; N], CdrError> {
        self.align(8)?;
        let end = self.pos + 8 * N;
        let bytes = self.data.get(self.pos..end).ok_or_else(|| {
            self.err(format!(
                "message ends inside {what} ({} bytes left, need {})",
                self.remaining(),
                8 * N
            ))
        })?;
        let mut out = [0.0; N];
        for (o, b) in out.iter_mut().zip(bytes.chunks_exact(8)) {
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            *o = if self.little {
                f64::from_le_bytes(a)
            } else {
                f64::from_be_bytes(a)
            };
        }
        self.pos = end;
        Ok(out)
    }

    /// A sequence count, checked against the bytes left given each element's minimum size.
    pub fn seq_len(&mut self, what: &str, min_elem_size: usize) -> Result<usize, CdrError> {
        let n = self.u32(what)? as usize;
        if n.saturating_mul(min_elem_size.max(1)) > self.remaining() {
            return Err(self.err(format!(
                "{what}: count {n} needs at least {} bytes but only {} remain",
                n.saturating_mul(min_elem_size.max(1)),
                self.remaining()
            )));
        }
        Ok(n)
    }

    /// A `string`: length with NUL, UTF-8 bytes, NUL.
    pub fn string(&mut self, what: &str) -> Result<String, CdrError> {
        self.str(what).map(str::to_string)
    }

    /// A `string` borrowed from the message, for readers that only compare it.
    pub fn str(&mut self, what: &str) -> Result<&'a str, CdrError> {
        let n = self.seq_len(what, 1)?;
        if n == 0 {
            // Some writers encode the empty string as length 0 without the NUL.
            return Ok("");
        }
        let start = self.pos;
        let data: &'a [u8] = self.data;
        let bytes = &data[start..start + n];
        if bytes[n - 1] != 0 {
            return Err(self.err(format!(
                "{what}: string of length {n} is not NUL-terminated"
            )));
        }
        let s = std::str::from_utf8(&bytes[..n - 1])
            .map_err(|e| self.err(format!("{what}: string is not UTF-8: {e}")))?;
        self.pos += n;
        Ok(s)
    }

    /// A `float64[]`.
    pub fn f64_seq(&mut self, what: &str) -> Result<Vec<f64>, CdrError> {
        let n = self.seq_len(what, 8)?;
        (0..n).map(|_| self.f64(what)).collect()
    }

    /// A `string[]`.
    pub fn string_seq(&mut self, what: &str) -> Result<Vec<String>, CdrError> {
        let n = self.seq_len(what, 4)?;
        (0..n).map(|_| self.string(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_is_relative_to_after_the_header() {
        let mut w = CdrWriter::new();
        w.u32(7);
        w.f64(1.5);
        let b = w.into_bytes();
        // header(4) + u32(4) + f64(8): the u32 leaves the body at offset 4, so 4 pad bytes.
        assert_eq!(b.len(), 4 + 4 + 4 + 8);
        let mut r = CdrReader::new(&b).expect("header");
        assert_eq!(r.u32("a").expect("u32"), 7);
        assert_eq!(r.f64("b").expect("f64"), 1.5);
    }

    #[test]
    fn huge_counts_are_errors_not_allocations() {
        let mut w = CdrWriter::new();
        w.u32(u32::MAX);
        let b = w.into_bytes();
        let mut r = CdrReader::new(&b).expect("header");
        let e = r.f64_seq("position").expect_err("must fail");
        assert_eq!(e.offset, 8);
    }

    #[test]
    fn strings_round_trip_and_must_be_terminated() {
        let mut w = CdrWriter::new();
        w.string("world");
        let mut b = w.into_bytes();
        let mut r = CdrReader::new(&b).expect("header");
        assert_eq!(r.string("frame_id").expect("string"), "world");
        let last = b.len() - 1;
        b[last] = b'x';
        let mut r = CdrReader::new(&b).expect("header");
        assert!(r.string("frame_id").is_err());
    }
}
