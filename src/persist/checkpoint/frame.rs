//! The checkpoint file's framing: its name, the header (magic and format version), the
//! body as one zstd frame of length-prefixed postcard records, and the trailer (the
//! xxh3-64 checksum of header and body, and the record count). What the records hold is
//! `body`'s business; which format versions are read is `legacy`'s.

use std::io::{self, BufReader, Read, Seek, SeekFrom, Write};

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::Xxh3;

pub use crate::persist::files::CHECKPOINT_FILE;

/// The first bytes of a checkpoint.
pub const MAGIC: [u8; 8] = *b"IODCKPT\0";
/// The format version written.
pub const VERSION: u32 = 8;
/// Bytes of the uncompressed header: the magic and the version.
pub const HEADER_LEN: usize = 12;
/// Bytes of the trailer: the checksum and the record count.
pub const TRAILER_LEN: usize = 16;

/// zstd's compression level.
const ZSTD_LEVEL: i32 = 3;
/// The largest zstd window the reader accepts (2^24 bytes); the writer's level uses less.
const ZSTD_WINDOW_LOG_MAX: u32 = 24;
/// Bytes a record may hold beyond its counted fields (postcard's length prefixes).
pub(super) const RECORD_SLACK: usize = 64;

/// A writer that hashes what passes through it.
struct Hashing<W> {
    inner: W,
    hasher: Xxh3,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// Writes records as length-prefixed postcard values, counting them.
pub(super) struct RecordWriter {
    pub(super) buf: Vec<u8>,
    pub(super) count: u64,
}

impl RecordWriter {
    /// Writes `value` as one record to `w`.
    pub(super) fn put<T: Serialize, W: Write + ?Sized>(
        &mut self,
        w: &mut W,
        value: &T,
    ) -> io::Result<()> {
        self.buf.clear();
        self.buf =
            postcard::to_extend(value, std::mem::take(&mut self.buf)).map_err(io::Error::other)?;
        let len = u32::try_from(self.buf.len()).map_err(io::Error::other)?;
        w.write_all(&len.to_le_bytes())?;
        w.write_all(&self.buf)?;
        self.count += 1;
        Ok(())
    }
}

/// Streams a checkpoint to `w`: the header, then the body that `body` writes as records
/// through the zstd encoder it is given, then the trailer.
pub(super) fn write_framed(
    w: &mut dyn Write,
    body: impl FnOnce(&mut dyn Write, &mut RecordWriter) -> io::Result<()>,
) -> io::Result<()> {
    let mut hashed = Hashing {
        inner: w,
        hasher: Xxh3::new(),
    };
    hashed.write_all(&MAGIC)?;
    hashed.write_all(&VERSION.to_le_bytes())?;
    let mut z = zstd::Encoder::new(hashed, ZSTD_LEVEL)?;
    z.include_checksum(true)?;
    let mut records = RecordWriter {
        buf: Vec::new(),
        count: 0,
    };
    body(&mut z, &mut records)?;
    let hashed = z.finish()?;
    let sum = hashed.hasher.digest();
    let w = hashed.inner;
    w.write_all(&sum.to_le_bytes())?;
    w.write_all(&records.count.to_le_bytes())?;
    Ok(())
}

/// Rewrites the trailer's checksum of checkpoint bytes to match their header and body, so
/// that a fuzzer or a test can reach the decoder behind the checksum. Bytes too short to
/// have a trailer are left as they are.
pub fn reseal(bytes: &mut [u8]) {
    if bytes.len() >= HEADER_LEN + TRAILER_LEN {
        let end = bytes.len() - TRAILER_LEN;
        let sum = xxhash_rust::xxh3::xxh3_64(&bytes[..end]);
        bytes[end..end + 8].copy_from_slice(&sum.to_le_bytes());
    }
}

/// Why a read failed: the file could not be read, or its contents are refused.
pub(super) enum Failure {
    Io(io::Error),
    Refused(String),
}

impl From<io::Error> for Failure {
    fn from(e: io::Error) -> Self {
        Failure::Io(e)
    }
}

impl From<String> for Failure {
    fn from(s: String) -> Self {
        Failure::Refused(s)
    }
}

impl From<&str> for Failure {
    fn from(s: &str) -> Self {
        Failure::Refused(s.into())
    }
}

/// Reads as many bytes as fit in `buf` (fewer only at the end of the input).
pub(super) fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// The format version of a checkpoint whose first bytes are `first` (of `len` bytes in
/// all), once the magic is checked; which versions are read is the caller's to decide.
pub(super) fn header_version(first: &[u8], len: u64) -> Result<u32, Failure> {
    let got = first.len();
    if got < HEADER_LEN {
        return Err(if MAGIC.starts_with(&first[..got.min(8)]) {
            format!("it is truncated or not a checkpoint ({len} bytes, shorter than the header)")
                .into()
        } else {
            "it is not an immunooptidrone checkpoint".into()
        });
    }
    if first[..8] != MAGIC {
        return Err("it is not an immunooptidrone checkpoint".into());
    }
    Ok(u32::from_le_bytes([
        first[8], first[9], first[10], first[11],
    ]))
}

/// Reads the trailer of a checkpoint of `len` bytes and checks its checksum over
/// everything before it; returns where the body ends and the record count.
pub(super) fn check_trailer<R: Read + Seek>(r: &mut R, len: u64) -> Result<(u64, u64), Failure> {
    if len < (HEADER_LEN + TRAILER_LEN) as u64 {
        return Err("it is corrupt or truncated (no trailer)".into());
    }
    let body_end = len - TRAILER_LEN as u64;
    // Trailer, then the checksum over everything before it.
    r.seek(SeekFrom::Start(body_end))?;
    let mut trailer = [0u8; TRAILER_LEN];
    r.read_exact(&mut trailer)?;
    let sum = u64::from_le_bytes(trailer[..8].try_into().expect("8 bytes"));
    let count = u64::from_le_bytes(trailer[8..].try_into().expect("8 bytes"));
    r.seek(SeekFrom::Start(0))?;
    let mut hasher = Xxh3::new();
    let mut chunk = vec![0u8; 1 << 16];
    let mut left = body_end;
    {
        let mut limited = (&mut *r).take(body_end);
        while left > 0 {
            let n = limited.read(&mut chunk)?;
            if n == 0 {
                return Err("it is corrupt or truncated (it shrank while being read)".into());
            }
            hasher.update(&chunk[..n]);
            left -= n as u64;
        }
    }
    drop(chunk);
    if hasher.digest() != sum {
        return Err("its checksum does not match: it is corrupt or truncated".into());
    }
    Ok((body_end, count))
}

/// The decompressed body of a checkpoint whose body ends at `body_end`: one zstd frame,
/// its window limited.
pub(super) fn open_body<R: Read + Seek>(
    r: &mut R,
    body_end: u64,
) -> Result<zstd::Decoder<'static, BufReader<io::Take<&mut R>>>, Failure> {
    r.seek(SeekFrom::Start(HEADER_LEN as u64))?;
    let body = BufReader::with_capacity(1 << 16, r.take(body_end - HEADER_LEN as u64));
    let mut z = zstd::Decoder::with_buffer(body)
        .map_err(malformed)?
        .single_frame();
    z.window_log_max(ZSTD_WINDOW_LOG_MAX).map_err(malformed)?;
    Ok(z)
}

/// Reads one record of at most `limit` bytes into `buf`; allocation follows the bytes
/// actually decoded, never the declared length alone.
pub(super) fn next_record<'b>(
    r: &mut impl Read,
    buf: &'b mut Vec<u8>,
    limit: usize,
    what: &str,
) -> Result<&'b [u8], Failure> {
    let mut len = [0u8; 4];
    if read_up_to(r, &mut len).map_err(malformed)? != 4 {
        return Err(format!("its body ends before the {what}").into());
    }
    let len = u32::from_le_bytes(len) as usize;
    if len > limit {
        return Err(format!(
            "its {what} declares {len} bytes, more than the config allows ({limit})"
        )
        .into());
    }
    buf.clear();
    r.take(len as u64).read_to_end(buf).map_err(malformed)?;
    if buf.len() != len {
        return Err(format!("its body ends inside the {what}").into());
    }
    Ok(buf)
}

/// A body that zstd or a record's framing could not read.
pub(super) fn malformed(e: io::Error) -> Failure {
    Failure::Refused(format!("its body is malformed: {e}"))
}

/// A record's postcard value; `what` names the record in the refusal.
pub(super) fn from_postcard<'a, T: Deserialize<'a>>(
    bytes: &'a [u8],
    what: &str,
) -> Result<T, Failure> {
    postcard::from_bytes(bytes)
        .map_err(|e| Failure::Refused(format!("its {what} is malformed: {e}")))
}
