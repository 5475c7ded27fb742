//! The samples of one TIFF image, decoded chunk by chunk (strips or tiles) from the file's
//! bytes, the way GDAL reads them: uncompressed, LZW (with `weezl`, each chunk whole, so
//! the small tiles GDAL writes over flat ground read where the `tiff` crate's streaming
//! reader stops), deflate or PackBits; predictors 1, 2 and 3; either byte order; samples
//! of 1 (masks), 8, 16, 32 or 64 bits. A sparse chunk (offset or byte count 0, as GDAL
//! writes with `SPARSE_OK=TRUE`) holds the fill value it is given, as GDAL reads it.
//!
//! The tags that place the chunks are read with the `tiff` crate; a file whose tags do
//! not fit in it is named by [`corrupt_entry`].

use std::io::{Cursor, Read};

use tiff::decoder::Decoder;
use tiff::tags::Tag;

/// The most bytes one chunk (a strip or a tile) may decode to.
pub const MAX_CHUNK_BYTES: usize = 256 << 20;

/// Where and how the chunks of an image are stored.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Image width, pixels.
    pub w: usize,
    /// Image height, pixels.
    pub h: usize,
    /// Bits per sample: 1, 8, 16, 32 or 64.
    pub bits: u16,
    /// TIFF SampleFormat: 1 unsigned, 2 signed, 3 floating point.
    pub format: u16,
    /// TIFF Compression code.
    pub compression: u16,
    /// TIFF Predictor code.
    pub predictor: u16,
    /// Chunk width (the tile's, or the image's for strips), pixels.
    pub chunk_w: usize,
    /// Chunk height (the tile's, or rows per strip), pixels.
    pub chunk_h: usize,
    /// Whether the chunks are tiles (padded to whole tiles) rather than strips.
    pub tiled: bool,
    /// Byte offset of each chunk.
    pub offsets: Vec<u64>,
    /// Byte length of each chunk.
    pub counts: Vec<u64>,
    /// Whether the file is big-endian (`MM`).
    pub big_endian: bool,
}

/// A one-line description of a `tiff` crate error.
pub fn tiff_error(e: tiff::TiffError) -> String {
    let text = e.to_string().replace('\n', " ");
    match e {
        tiff::TiffError::IoError(_) => format!("truncated or unreadable TIFF: {text}"),
        tiff::TiffError::UnsupportedError(_) => format!("unsupported TIFF: {text}"),
        tiff::TiffError::LimitsExceeded => "the raster exceeds the decoder's memory limit".into(),
        _ => format!("corrupt TIFF: {text}"),
    }
}

fn unsigned(d: &mut Decoder<Cursor<&[u8]>>, tag: Tag) -> Result<Option<u64>, String> {
    d.find_tag_unsigned::<u64>(tag)
        .map_err(|e| format!("corrupt {tag:?} tag: {}", tiff_error(e)))
}

fn list(d: &mut Decoder<Cursor<&[u8]>>, tag: Tag) -> Result<Vec<u64>, String> {
    match d.find_tag(tag).map_err(tiff_error)? {
        None => Err(format!("corrupt TIFF: no {tag:?} tag")),
        Some(v) => v
            .into_u64_vec()
            .map_err(|_| format!("corrupt {tag:?} tag (not offsets)")),
    }
}

/// Reads the layout of the decoder's current image.
pub fn layout(d: &mut Decoder<Cursor<&[u8]>>, big_endian: bool) -> Result<Layout, String> {
    let (w, h) = d.dimensions().map_err(tiff_error)?;
    let (w, h) = (w as usize, h as usize);
    let bits = unsigned(d, Tag::BitsPerSample)?.unwrap_or(1);
    let format = unsigned(d, Tag::SampleFormat)?.unwrap_or(1);
    let compression = unsigned(d, Tag::Compression)?.unwrap_or(1);
    let predictor = unsigned(d, Tag::Predictor)?.unwrap_or(1);
    let tile = (unsigned(d, Tag::TileWidth)?, unsigned(d, Tag::TileLength)?);
    let (chunk_w, chunk_h, tiled, offsets, counts) = match tile {
        (Some(tw), Some(th)) => (
            tw as usize,
            th as usize,
            true,
            list(d, Tag::TileOffsets)?,
            list(d, Tag::TileByteCounts)?,
        ),
        _ => {
            let rows = unsigned(d, Tag::RowsPerStrip)?.unwrap_or(h as u64);
            (
                w,
                rows.min(h as u64) as usize,
                false,
                list(d, Tag::StripOffsets)?,
                list(d, Tag::StripByteCounts)?,
            )
        }
    };
    // Tiles of any size TIFF allows (a side of at most 65 535; GDAL writes tiles larger
    // than a small image, `-co BLOCKXSIZE=4096` on a 40 × 30 one), as long as one chunk
    // decodes within MAX_CHUNK_BYTES.
    if chunk_w == 0 || chunk_h == 0 || chunk_w > 65_535 || chunk_h > 65_535 {
        return Err(format!(
            "corrupt TIFF: chunks of {chunk_w} × {chunk_h} pixels on a {w} × {h} image"
        ));
    }
    let chunk_bytes = (chunk_w * chunk_h)
        .saturating_mul(bits as usize)
        .div_ceil(8);
    if chunk_bytes > MAX_CHUNK_BYTES {
        return Err(format!(
            "unsupported TIFF: its chunks of {chunk_w} × {chunk_h} pixels take {} MiB each, more than the {} MiB this reader decodes at once; rewrite it in smaller tiles (gdal_translate -co TILED=YES in.tif out.tif)",
            chunk_bytes >> 20,
            MAX_CHUNK_BYTES >> 20
        ));
    }
    let l = Layout {
        w,
        h,
        bits: bits as u16,
        format: format as u16,
        compression: compression as u16,
        predictor: predictor as u16,
        chunk_w,
        chunk_h,
        tiled,
        offsets,
        counts,
        big_endian,
    };
    let n = l.across() * h.div_ceil(chunk_h);
    if l.offsets.len() < n || l.counts.len() < n {
        return Err(format!(
            "corrupt TIFF: {} chunk offsets and {} byte counts for the {n} chunks of a {w} × {h} image",
            l.offsets.len(),
            l.counts.len()
        ));
    }
    Ok(l)
}

impl Layout {
    fn across(&self) -> usize {
        self.w.div_ceil(self.chunk_w)
    }
}

fn compression_name(c: u16) -> String {
    match c {
        6 | 7 => "JPEG".into(),
        34887 => "LERC".into(),
        34925 => "LZMA".into(),
        50000 => "ZSTD".into(),
        50001 => "WebP".into(),
        c => format!("code {c}"),
    }
}

/// Decompresses one chunk into at most `expected` bytes.
fn decompress(l: &Layout, raw: &[u8], expected: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    match l.compression {
        1 => out.extend_from_slice(&raw[..raw.len().min(expected)]),
        5 => {
            let mut lzw = weezl::decode::Decoder::with_tiff_size_switch(weezl::BitOrder::Msb, 8);
            out = vec![0; expected];
            let (mut read, mut written) = (0, 0);
            while written < expected {
                let r = lzw.decode_bytes(&raw[read..], &mut out[written..]);
                read += r.consumed_in;
                written += r.consumed_out;
                match r.status {
                    Ok(weezl::LzwStatus::Ok) if r.consumed_in + r.consumed_out > 0 => {}
                    Ok(_) => break,
                    Err(e) => return Err(format!("corrupt LZW data: {e}")),
                }
            }
            out.truncate(written);
        }
        8 | 32946 => {
            flate2::read::ZlibDecoder::new(raw)
                .take(expected as u64)
                .read_to_end(&mut out)
                .map_err(|e| format!("corrupt deflate data: {e}"))?;
        }
        32773 => {
            let mut i = 0;
            while i < raw.len() && out.len() < expected {
                let n = raw[i] as i8;
                i += 1;
                if n >= 0 {
                    let end = (i + n as usize + 1).min(raw.len());
                    out.extend_from_slice(&raw[i..end]);
                    i = end;
                } else if n != -128 {
                    if let Some(&b) = raw.get(i) {
                        out.extend(std::iter::repeat_n(b, (1 - i32::from(n)) as usize));
                    }
                    i += 1;
                }
            }
            out.truncate(expected);
        }
        c => {
            return Err(format!(
                "unsupported compression {}; rewrite the file with gdal_translate -co COMPRESS=DEFLATE IN.tif OUT.tif",
                compression_name(c)
            ))
        }
    }
    Ok(out)
}

/// Undoes predictor 2 (horizontal differencing of samples, as libtiff does it: of the
/// samples' words as unsigned integers, floating-point samples included) or 3 (of the
/// bytes of floating-point samples, stored most significant byte plane first) on one
/// row; after predictor 3 the samples are big-endian whatever the file's order.
fn unpredict(l: &Layout, row: &mut [u8]) -> Result<(), String> {
    let size = usize::from(l.bits / 8);
    match l.predictor {
        1 => {}
        2 if l.bits >= 8 => {
            let get = |b: &[u8]| {
                let mut v = 0u64;
                for k in 0..size {
                    let byte = if l.big_endian { b[k] } else { b[size - 1 - k] };
                    v = (v << 8) | u64::from(byte);
                }
                v
            };
            let mut prev = get(&row[..size]);
            for s in row.chunks_exact_mut(size).skip(1) {
                prev = prev.wrapping_add(get(s));
                for k in 0..size {
                    let byte = (prev >> (8 * k)) as u8;
                    s[if l.big_endian { size - 1 - k } else { k }] = byte;
                }
            }
        }
        3 if l.format == 3 => {
            for i in 1..row.len() {
                row[i] = row[i].wrapping_add(row[i - 1]);
            }
            let n = row.len() / size;
            let planes = row.to_vec();
            for i in 0..n {
                for k in 0..size {
                    row[i * size + k] = planes[k * n + i];
                }
            }
        }
        p => {
            return Err(format!(
                "unsupported predictor {p} for {}-bit samples of format {}",
                l.bits, l.format
            ))
        }
    }
    Ok(())
}

/// The `i`th sample of a decoded row as a number.
fn sample(l: &Layout, row: &[u8], i: usize, big_endian: bool) -> f64 {
    if l.bits == 1 {
        return f64::from((row[i / 8] >> (7 - i % 8)) & 1);
    }
    let size = usize::from(l.bits / 8);
    let mut b = [0u8; 8];
    b[..size].copy_from_slice(&row[i * size..(i + 1) * size]);
    if !big_endian {
        b[..size].reverse();
    }
    // b[..size] is big-endian now.
    match (l.format, l.bits) {
        (3, 32) => f64::from(f32::from_be_bytes([b[0], b[1], b[2], b[3]])),
        (3, 64) => f64::from_be_bytes(b),
        (2, 8) => f64::from(b[0] as i8),
        (2, 16) => f64::from(i16::from_be_bytes([b[0], b[1]])),
        (2, 32) => f64::from(i32::from_be_bytes([b[0], b[1], b[2], b[3]])),
        (_, 8) => f64::from(b[0]),
        (_, 16) => f64::from(u16::from_be_bytes([b[0], b[1]])),
        (_, 32) => f64::from(u32::from_be_bytes([b[0], b[1], b[2], b[3]])),
        _ => f64::NAN,
    }
}

/// Decodes every chunk into the image's samples, rows north (first stored) first; a
/// sparse chunk is `fill`. Returns the samples and how many came from sparse chunks.
pub fn decode(bytes: &[u8], l: &Layout, fill: f64) -> Result<(Vec<f64>, usize), String> {
    if !matches!(l.bits, 1 | 8 | 16 | 32 | 64) {
        return Err(format!("unsupported TIFF: {}-bit samples", l.bits));
    }
    let row_bytes = (l.chunk_w * usize::from(l.bits)).div_ceil(8);
    let mut out = vec![0.0; l.w * l.h];
    let mut sparse = 0;
    let down = l.h.div_ceil(l.chunk_h);
    for i in 0..l.across() * down {
        let (x0, y0) = ((i % l.across()) * l.chunk_w, (i / l.across()) * l.chunk_h);
        let (cols, rows) = (l.chunk_w.min(l.w - x0), l.chunk_h.min(l.h - y0));
        let (offset, count) = (l.offsets[i], l.counts[i]);
        if offset == 0 || count == 0 {
            for y in y0..y0 + rows {
                out[y * l.w + x0..y * l.w + x0 + cols].fill(fill);
            }
            sparse += cols * rows;
            continue;
        }
        let raw = usize::try_from(offset)
            .ok()
            .zip(usize::try_from(count).ok())
            .and_then(|(o, n)| bytes.get(o..o.checked_add(n)?))
            .ok_or_else(|| format!("truncated TIFF: chunk {i} lies beyond the end of the file"))?;
        let stored_rows = if l.tiled { l.chunk_h } else { rows };
        let data = decompress(l, raw, row_bytes * stored_rows)?;
        if data.len() < row_bytes * rows {
            return Err(format!(
                "corrupt TIFF: chunk {i} holds {} bytes, {} expected",
                data.len(),
                row_bytes * stored_rows
            ));
        }
        let big_endian = l.big_endian || l.predictor == 3;
        for (y, stored) in data.chunks(row_bytes).take(rows).enumerate() {
            let mut row = stored.to_vec();
            unpredict(l, &mut row)?;
            let at = (y0 + y) * l.w + x0;
            for (x, v) in out[at..at + cols].iter_mut().enumerate() {
                *v = sample(l, &row, x, big_endian);
            }
        }
    }
    Ok((out, sparse))
}

/// The first entry of the file's first directory whose values lie beyond the end of the
/// file, described in one line naming its tag: the cause when the `tiff` crate fails on
/// a corrupt count.
pub fn corrupt_entry(bytes: &[u8]) -> Option<String> {
    let big = bytes.starts_with(b"MM");
    let num = |at: usize, n: usize| -> Option<u64> {
        let b = bytes.get(at..at + n)?;
        let mut v = 0u64;
        for k in 0..n {
            v = (v << 8) | u64::from(if big { b[k] } else { b[n - 1 - k] });
        }
        Some(v)
    };
    let bigtiff = num(2, 2)? == 43;
    let (word, ifd) = if bigtiff {
        (8, usize::try_from(num(8, 8)?).ok()?)
    } else {
        (4, num(4, 4)? as usize)
    };
    let (entries, start, size) = if bigtiff {
        (num(ifd, 8)?, ifd + 8, 20)
    } else {
        (num(ifd, 2)?, ifd + 2, 12)
    };
    for e in 0..entries.min(4096) as usize {
        let at = start + e * size;
        let (id, kind) = (num(at, 2)? as u16, num(at + 2, 2)?);
        let count = num(at + 4, word)?;
        let unit: u64 = match kind {
            1 | 2 | 6 | 7 => 1,
            3 | 8 => 2,
            4 | 9 | 11 | 13 => 4,
            5 | 10 | 12 | 16 | 17 | 18 => 8,
            _ => continue,
        };
        let len = count.saturating_mul(unit);
        if len <= word as u64 {
            continue;
        }
        let offset = num(at + 4 + word, word)?;
        if offset.saturating_add(len) > bytes.len() as u64 {
            let name = match id {
                42112 => "GDAL_METADATA".to_string(),
                42113 => "GDAL_NODATA".to_string(),
                _ => format!("{:?}", Tag::from_u16_exhaustive(id)),
            };
            return Some(format!(
                "corrupt TIFF: its {name} tag ({id}) declares {count} values ({len} bytes from byte {offset}), beyond the end of the {}-byte file",
                bytes.len()
            ));
        }
    }
    None
}
