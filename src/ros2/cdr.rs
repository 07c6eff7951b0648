//! OMG CDR (XCDR version 1, "plain CDR"), the serialisation ROS 2 messages travel in: a 4-byte
//! encapsulation header (`00 01 00 00` little-endian, `00 00 00 00` big-endian), then each field
//! aligned to its own size counted from the end of the header; strings as a `u32` length
//! including the terminating NUL, sequences as a `u32` count, fixed arrays as their elements.
//!
//! The writer always writes little-endian (what every ROS 2 middleware on x86 and ARM sends); the
//! reader reads either byte order. Every length is checked against the bytes that are left before
//! anything is allocated, so a payload can never make the reader allocate more than its own size.

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a payload could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    #[error("payload of {len} bytes is shorter than the 4-byte CDR encapsulation header")]
    NoHeader { len: usize },
    #[error("encapsulation {0:#06x} is not plain CDR (0x0000 big-endian or 0x0001 little-endian)")]
    Encapsulation(u16),
    #[error("{what}: payload ends at byte {len}, {need} more bytes needed at byte {at}")]
    Truncated {
        what: &'static str,
        at: usize,
        need: usize,
        len: usize,
    },
    #[error("{what}: string is not NUL-terminated UTF-8")]
    BadString { what: &'static str },
    #[error("{what}: {reason}")]
    Invalid { what: &'static str, reason: String },
}

/// Reads one CDR payload, field by field, in the order the message declares them.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    /// The payload after the encapsulation header (alignment counts from here).
    body: &'a [u8],
    pos: usize,
    big_endian: bool,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header of `payload`.
    pub fn new(payload: &'a [u8]) -> Result<Self, CdrError> {
        let Some((header, body)) = payload.split_first_chunk::<4>() else {
            return Err(CdrError::NoHeader { len: payload.len() });
        };
        let big_endian = match u16::from_be_bytes([header[0], header[1]]) {
            0x0000 => true,
            0x0001 => false,
            other => return Err(CdrError::Encapsulation(other)),
        };
        Ok(Self {
            body,
            pos: 0,
            big_endian,
        })
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.body.len() - self.pos
    }

    fn align(&mut self, n: usize) {
        let pad = (n - self.pos % n) % n;
        // Past the end the next read fails with Truncated.
        self.pos = (self.pos + pad).min(self.body.len());
    }

    fn take(&mut self, what: &'static str, n: usize) -> Result<&'a [u8], CdrError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.body.len());
        let Some(end) = end else {
            return Err(CdrError::Truncated {
                what,
                at: self.pos + 4,
                need: n - self.remaining(),
                len: self.body.len() + 4,
            });
        };
        let out = &self.body[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], CdrError> {
        self.align(N);
        let b = self.take(what, N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(b);
        if self.big_endian {
            out.reverse();
        }
        Ok(out)
    }

    pub fn u8(&mut self, what: &'static str) -> Result<u8, CdrError> {
        Ok(self.take(what, 1)?[0])
    }

    pub fn bool(&mut self, what: &'static str) -> Result<bool, CdrError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(CdrError::Invalid {
                what,
                reason: format!("boolean byte {v}"),
            }),
        }
    }

    pub fn u32(&mut self, what: &'static str) -> Result<u32, CdrError> {
        self.array::<4>(what).map(u32::from_le_bytes)
    }

    pub fn i32(&mut self, what: &'static str) -> Result<i32, CdrError> {
        self.array::<4>(what).map(i32::from_le_bytes)
    }

    pub fn f64(&mut self, what: &'static str) -> Result<f64, CdrError> {
        self.array::<8>(what).map(f64::from_le_bytes)
    }

    /// A string, borrowed from the payload.
    pub fn str(&mut self, what: &'static str) -> Result<&'a str, CdrError> {
        let len = self.u32(what)? as usize;
        if len == 0 {
            // Some writers send an empty string as length 0 (no NUL).
            return Ok("");
        }
        let bytes = self.take(what, len)?;
        let (nul, text) = bytes.split_last().ok_or(CdrError::BadString { what })?;
        if *nul != 0 {
            return Err(CdrError::BadString { what });
        }
        std::str::from_utf8(text).map_err(|_| CdrError::BadString { what })
    }

    /// A sequence's element count, checked against the bytes left (`elem_min` bytes at least per
    /// element), so that a caller may allocate `count` elements.
    pub fn seq_len(&mut self, what: &'static str, elem_min: usize) -> Result<usize, CdrError> {
        let n = self.u32(what)? as usize;
        let need = n.saturating_mul(elem_min.max(1));
        if need > self.remaining() {
            return Err(CdrError::Truncated {
                what,
                at: self.pos + 4,
                need: need - self.remaining(),
                len: self.body.len() + 4,
            });
        }
        Ok(n)
    }

    /// A `uint8[]` sequence, borrowed from the payload.
    pub fn bytes(&mut self, what: &'static str) -> Result<&'a [u8], CdrError> {
        let n = self.seq_len(what, 1)?;
        self.take(what, n)
    }

    /// A `float64[]` sequence.
    pub fn f64_seq(&mut self, what: &'static str) -> Result<Vec<f64>, CdrError> {
        let n = self.seq_len(what, 8)?;
        (0..n).map(|_| self.f64(what)).collect()
    }

    /// A `float64[N]` array.
    pub fn f64_array<const N: usize>(&mut self, what: &'static str) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(what)?;
        }
        Ok(out)
    }

    /// Whether multi-byte values in the payload are big-endian (the bytes of a `uint8[]` image
    /// are not affected: its own `is_bigendian` says).
    pub fn big_endian(&self) -> bool {
        self.big_endian
    }
}

/// Writes one little-endian CDR payload into a reusable buffer.
#[derive(Debug)]
pub struct CdrWriter<'b> {
    buf: &'b mut Vec<u8>,
}

impl<'b> CdrWriter<'b> {
    /// Clears `buf` and writes the encapsulation header.
    pub fn new(buf: &'b mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&CDR_LE);
        Self { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A sequence's element count (saturating at `u32::MAX`, more than any message holds).
    pub fn seq_len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    pub fn str(&mut self, s: &str) {
        self.seq_len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    pub fn bytes(&mut self, b: &[u8]) {
        self.seq_len(b.len());
        self.buf.extend_from_slice(b);
    }

    pub fn f64_seq(&mut self, v: &[f64]) {
        self.seq_len(v.len());
        for &x in v {
            self.f64(x);
        }
    }

    pub fn f64_array(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_aligned_from_the_end_of_the_header() {
        let mut buf = Vec::new();
        let mut w = CdrWriter::new(&mut buf);
        w.u8(7);
        w.f64(1.5);
        w.str("ab");
        w.u32(9);
        assert_eq!(
            buf,
            [
                0, 1, 0, 0, // header
                7, 0, 0, 0, 0, 0, 0, 0, // u8 + padding to 8
                0, 0, 0, 0, 0, 0, 0xf8, 0x3f, // 1.5
                3, 0, 0, 0, b'a', b'b', 0, // "ab\0"
                0, // padding to 4
                9, 0, 0, 0,
            ]
        );
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), 1.5);
        assert_eq!(r.str("c").unwrap(), "ab");
        assert_eq!(r.u32("d").unwrap(), 9);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn big_endian_payloads_read_the_same_values() {
        let payload = [
            0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0x3f, 0xf8, 0, 0, 0, 0, 0, 0,
        ];
        let mut r = CdrReader::new(&payload).unwrap();
        assert!(r.big_endian());
        assert_eq!(r.u32("n").unwrap(), 2);
        assert_eq!(r.f64("x").unwrap(), 1.5);
    }

    #[test]
    fn lengths_beyond_the_payload_are_refused_before_allocating() {
        let mut payload = CDR_LE.to_vec();
        payload.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = CdrReader::new(&payload).unwrap().f64_seq("d").unwrap_err();
        assert!(matches!(e, CdrError::Truncated { what: "d", .. }), "{e}");
        let e = CdrReader::new(&payload).unwrap().bytes("data").unwrap_err();
        assert!(
            e.to_string().starts_with("data: payload ends at byte 8"),
            "{e}"
        );
        assert_eq!(
            CdrReader::new(&[0, 1]).unwrap_err(),
            CdrError::NoHeader { len: 2 }
        );
        assert_eq!(
            CdrReader::new(&[0, 7, 0, 0]).unwrap_err(),
            CdrError::Encapsulation(7)
        );
        let mut s = CDR_LE.to_vec();
        s.extend_from_slice(&[2, 0, 0, 0, b'a', b'b']);
        assert_eq!(
            CdrReader::new(&s).unwrap().str("frame_id").unwrap_err(),
            CdrError::BadString { what: "frame_id" }
        );
    }

    proptest::proptest! {
        #[test]
        fn any_bytes_read_as_any_field_never_panic(bytes in proptest::collection::vec(0u8..=255, 0..64)) {
            if let Ok(mut r) = CdrReader::new(&bytes) {
                let _ = r.str("s");
                let _ = r.f64_seq("d");
                let _ = r.bytes("b");
                let _ = r.f64_array::<9>("k");
                let _ = r.bool("b");
            }
        }
    }
}
