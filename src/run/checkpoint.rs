//! Checkpoints: everything needed to continue a run exactly, in `checkpoint.zst`.
//!
//! The random streams are keyed by generation, individual and operator, so a run's whole
//! future is fixed by its resolved config, its generation counter, its population (with
//! each member's id and flight result) and its id counter. A checkpoint holds those, the
//! history so far, the best member seen, the run's per-generation timing rows and a fingerprint of
//! the landscape it flew over.
//!
//! ## Format (version 4)
//!
//! ```text
//! header   8 bytes  magic "IODCKPT\0"
//!          4 bytes  format version, u32 little-endian (4)
//! body     one zstd frame (with zstd's own content checksum) of records, each a u32
//!          little-endian length and a postcard value: the islands record (the island
//!          count, 1 for a single-population run), then per island its head record, one
//!          member record per member and its best_ever's record
//! trailer  8 bytes  xxh3-64 of the header and the body, u64 little-endian
//!          8 bytes  the number of records, u64 little-endian
//! ```
//!
//! Version 3, the single-population format before islands, is version 4's body without
//! the islands record; this build still reads it. Version 2, whose history rows lack the
//! running count of drones flown, is refused. An island run's timing rows (one per
//! generation for the whole run) are in island 0's head record; the other islands' are
//! empty.
//!
//! The head record holds the config identity (the resolved config without its generation
//! count and evaluation budget, as TOML), the generation, the id counter, the population
//! length, the history rows (with each row's running count of drone evaluations, new in
//! version 3), the drone and node evaluation counts, the landscape fingerprint
//! ([`landscape_fingerprint`]) and the per-generation timing rows ([`TimingRow`]). A
//! member record holds the id, the alleles' symbol opcodes packed two per byte (low nibble
//! first, the population store's own packing), the constants of the `x` alleles in order
//! (zigzag varints) and the flight result; see [`stored_record`], [`member_record`] and
//! [`record_alleles`].
//!
//! Writing streams the records through a buffered zstd encoder into a temporary file that
//! is fsynced and renamed over the checkpoint; nothing is built whole in memory. Reading
//! streams too: a first pass checks the magic, the version and the checksum; a second pass
//! decodes the records, checking every length against the config's limits before
//! allocating. A checkpoint that is corrupt, truncated, of another format version (such as
//! the JSON `checkpoint.json` of format version 1) or written for another config or
//! another landscape is refused whole with one line, never half-loaded.

use std::borrow::Cow;
use std::io::{self, BufRead, BufReader, Read, Seek, SeekFrom, Write};

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::Xxh3;

use super::driver::{HistoryRow, RunState};
use super::output::RunDir;
use super::timings::TimingRow;
use super::{RunConfig, RunError};
use rayon::prelude::*;

use crate::algo::{Member, Population};
use crate::eval::Evaluation;
use crate::genome::program::Programs;
use crate::genome::store::{all_changed, Genomes, SEGMENT};
use crate::genome::{Allele, Chromosome, Shape, Symbol};
use crate::layout::DroneResult;
use crate::world::World;

/// The checkpoint's file name in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.zst";
/// The file name of format version 1's JSON checkpoints, which this build refuses.
pub const OLD_CHECKPOINT_FILE: &str = "checkpoint.json";
/// The first bytes of a checkpoint.
pub const MAGIC: [u8; 8] = *b"IODCKPT\0";
/// The format version written.
pub const VERSION: u32 = 4;
/// The single-population format before islands (version 3, whose history rows already
/// count the drones flown), still read.
pub const SINGLE_VERSION: u32 = 3;
/// Bytes of the uncompressed header: the magic and the version.
pub const HEADER_LEN: usize = 12;
/// Bytes of the trailer: the checksum and the record count.
pub const TRAILER_LEN: usize = 16;

/// The first word of format version 1's text header.
const V1_MAGIC: &[u8] = b"immunooptidrone-checkpoint ";
/// What wrote format version 1.
const V1_WRITER: &str = "the JSON checkpoints of immunooptidrone 0.1.0";
/// zstd's compression level.
const ZSTD_LEVEL: i32 = 3;
/// The largest zstd window the reader accepts (2^24 bytes); the writer's level uses less.
const ZSTD_WINDOW_LOG_MAX: u32 = 24;
/// Bytes a record may hold beyond its counted fields (postcard's length prefixes).
const RECORD_SLACK: usize = 64;
/// Most bytes one history row takes in postcard: three varints and seven f64.
const HISTORY_ROW_MAX: usize = 3 * 10 + 7 * 8;
/// Most bytes one timings row takes in postcard: a varint and three f64.
const TIMING_ROW_MAX: usize = 10 + 3 * 8;

/// The head record: everything but the members.
#[derive(Serialize, Deserialize)]
struct Head<'a> {
    config: Cow<'a, str>,
    generation: u64,
    next_id: u64,
    population: u64,
    history: Cow<'a, [HistoryRow]>,
    evaluations: u64,
    node_evaluations: u64,
    landscape: u64,
    timings: Cow<'a, [TimingRow]>,
}

/// One member as stored: id, packed symbol opcodes, the constants of its `x` alleles, and
/// its flight result.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MemberRecord {
    /// The member's id.
    pub id: u64,
    /// The alleles' symbol opcodes, two per byte, allele `2k` in the low nibble of byte
    /// `k`; a spare high nibble is 0.
    pub symbols: Vec<u8>,
    /// The constants of the `x` alleles, in allele order.
    pub constants: Vec<i32>,
    /// The member's flight.
    pub result: DroneResult,
}

/// Fills `rec` with member `m` (reusing its buffers).
pub fn member_record(m: &Member, rec: &mut MemberRecord) {
    let alleles = m.chromosome.alleles();
    rec.id = m.id;
    rec.symbols.clear();
    rec.symbols.extend(alleles.chunks(2).map(|pair| {
        let lo = pair[0].symbol.opcode() as u8;
        let hi = pair.get(1).map_or(0, |a| a.symbol.opcode() as u8);
        lo | hi << 4
    }));
    rec.constants.clear();
    rec.constants.extend(
        alleles
            .iter()
            .filter(|a| a.symbol == Symbol::X)
            .map(|a| a.constant),
    );
    rec.result = m.eval.result;
}

/// Fills `rec` with member `i` of a population, straight from its store (whose allele
/// codes are packed the same way).
pub fn stored_record(pop: &Population, i: usize, rec: &mut MemberRecord) {
    rec.id = pop.ids[i];
    rec.symbols.clear();
    rec.symbols.extend_from_slice(pop.genomes.codes(i));
    rec.constants.clear();
    rec.constants.extend_from_slice(pop.genomes.constants(i));
    rec.result = pop.evals[i].result;
}

/// The member a record holds, checked against `shape` (length, tails terminal-only,
/// constant range) and evaluated in `world`.
pub fn record_member(rec: &MemberRecord, shape: Shape, world: &World) -> Result<Member, String> {
    let mut alleles = Vec::with_capacity(shape.len());
    record_alleles(rec, shape, &mut alleles)?;
    let chromosome = Chromosome::from_alleles(shape, alleles).ok_or(
        "a member's chromosome is invalid (a function in a tail or a constant out of range)",
    )?;
    let eval = Evaluation::of(world, &chromosome, rec.result);
    Ok(Member {
        id: rec.id,
        chromosome,
        eval,
    })
}

/// The alleles a record holds, into `alleles`, checked against `shape` (length, tails
/// terminal-only, constant range).
pub fn record_alleles(
    rec: &MemberRecord,
    shape: Shape,
    alleles: &mut Vec<Allele>,
) -> Result<(), String> {
    let n = shape.len();
    if rec.symbols.len() != n.div_ceil(2) {
        return Err("a member does not have the config's chromosome length".into());
    }
    if n % 2 == 1 && rec.symbols[n / 2] >> 4 != 0 {
        return Err("a member's spare nibble is not zero".into());
    }
    let table: [Option<Symbol>; 16] = std::array::from_fn(|op| Symbol::from_opcode(op as u32));
    let mut constants = rec.constants.iter();
    alleles.clear();
    for i in 0..n {
        let byte = rec.symbols[i / 2];
        let op = if i % 2 == 0 { byte & 0x0f } else { byte >> 4 };
        let symbol = table[usize::from(op)]
            .ok_or_else(|| format!("a member has an unknown symbol opcode {op}"))?;
        let constant = if symbol == Symbol::X {
            *constants
                .next()
                .ok_or("a member has fewer constants than x alleles")?
        } else {
            0
        };
        alleles.push(Allele { symbol, constant });
    }
    if constants.next().is_some() {
        return Err("a member has more constants than x alleles".into());
    }
    let valid = alleles.iter().enumerate().all(|(i, a)| {
        (shape.is_head(i) || !a.symbol.is_function())
            && a.constant.abs() <= crate::layout::MAX_CONST_MILLI
    });
    if !valid {
        return Err(
            "a member's chromosome is invalid (a function in a tail or a constant out of range)"
                .into(),
        );
    }
    Ok(())
}

/// A 64-bit fingerprint of the landscape's contents: the grid's dimensions, cell size and
/// extent, and every height (xxh3-64). An edited map gives another fingerprint.
pub fn landscape_fingerprint(world: &World) -> u64 {
    let p = &world.params;
    let mut h = Xxh3::new();
    h.update(b"landscape");
    for v in [p.grid_w, p.grid_h] {
        h.update(&v.to_le_bytes());
    }
    for v in [p.cell_x, p.cell_y, p.domain_x, p.domain_y] {
        h.update(&v.to_le_bytes());
    }
    for v in &world.heights {
        h.update(&v.to_le_bytes());
    }
    h.digest()
}

/// The config as compared between a checkpoint and a run: everything but the count of
/// generations and the budget of evaluations, which `--resume --generations M
/// --max-evaluations N` may change.
fn identity(cfg: &RunConfig) -> String {
    RunConfig {
        generations: 0,
        max_evaluations: None,
        ..cfg.clone()
    }
    .to_toml()
}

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
struct RecordWriter {
    buf: Vec<u8>,
    count: u64,
}

impl RecordWriter {
    fn put<T: Serialize>(&mut self, w: &mut impl Write, value: &T) -> io::Result<()> {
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

/// Streams the checkpoint of a run's state to `w`.
pub fn write_to(
    w: &mut dyn Write,
    cfg: &RunConfig,
    world: &World,
    state: &RunState,
) -> io::Result<()> {
    write_islands_to(w, cfg, world, &[state], &state.timings)
}

/// Streams the checkpoint of an island run (or, with one island, of a single
/// population) to `w`: each island's state, and the run's timing rows.
pub fn write_islands_to(
    w: &mut dyn Write,
    cfg: &RunConfig,
    world: &World,
    islands: &[&RunState],
    timings: &[TimingRow],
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
    records.put(&mut z, &(islands.len() as u64))?;
    let config = identity(cfg);
    let landscape = landscape_fingerprint(world);
    let mut rec = MemberRecord::default();
    for (i, state) in islands.iter().enumerate() {
        let head = Head {
            config: Cow::Borrowed(&config),
            generation: state.generation,
            next_id: state.population.next_id,
            population: state.population.len() as u64,
            history: Cow::Borrowed(&state.history),
            evaluations: state.evaluations,
            node_evaluations: state.node_evaluations,
            landscape,
            timings: Cow::Borrowed(if i == 0 { timings } else { &[] }),
        };
        records.put(&mut z, &head)?;
        for i in 0..state.population.len() {
            stored_record(&state.population, i, &mut rec);
            records.put(&mut z, &rec)?;
        }
        member_record(&state.best_ever, &mut rec);
        records.put(&mut z, &rec)?;
    }
    let hashed = z.finish()?;
    let sum = hashed.hasher.digest();
    let w = hashed.inner;
    w.write_all(&sum.to_le_bytes())?;
    w.write_all(&records.count.to_le_bytes())?;
    Ok(())
}

/// The checkpoint's bytes for a run's state (for tests and fuzz seeds; [`save`] streams).
pub fn encode(cfg: &RunConfig, world: &World, state: &RunState) -> Vec<u8> {
    let mut out = Vec::new();
    write_to(&mut out, cfg, world, state).expect("writing to memory does not fail");
    out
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

/// Writes the checkpoint of an island run atomically, streaming it to disk.
pub fn save_islands(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
    islands: &[&RunState],
    timings: &[TimingRow],
) -> Result<(), RunError> {
    dir.write_with(CHECKPOINT_FILE, |w| {
        write_islands_to(w, cfg, world, islands, timings)
    })
}

/// Writes the checkpoint atomically, streaming it to disk.
pub fn save(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
    state: &RunState,
) -> Result<(), RunError> {
    dir.write_with(CHECKPOINT_FILE, |w| write_to(w, cfg, world, state))
}

fn refuse(path: &str, why: impl std::fmt::Display) -> RunError {
    RunError::Checkpoint(format!("refusing checkpoint {path}: {why}"))
}

/// Why a text (format version 1, JSON) checkpoint whose first line is `line` is refused.
fn old_format(line: &[u8]) -> String {
    let version = line
        .get(V1_MAGIC.len()..)
        .and_then(|rest| rest.split(|&b| b == b' ' || b == b'\n').next())
        .map(String::from_utf8_lossy)
        .unwrap_or_default();
    let writer = if version == "1" {
        format!("format version 1, {V1_WRITER}")
    } else {
        format!("text format version {version}")
    };
    format!(
        "it is a checkpoint of {writer}; it cannot be resumed by this build, which reads format version {VERSION} ({CHECKPOINT_FILE})"
    )
}

/// Why a read failed: the file could not be read, or its contents are refused.
enum Failure {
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
fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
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

/// Reads one record of at most `limit` bytes into `buf`; allocation follows the bytes
/// actually decoded, never the declared length alone.
fn next_record<'b>(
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

fn malformed(e: io::Error) -> Failure {
    Failure::Refused(format!("its body is malformed: {e}"))
}

fn from_postcard<'a, T: Deserialize<'a>>(bytes: &'a [u8], what: &str) -> Result<T, Failure> {
    postcard::from_bytes(bytes)
        .map_err(|e| Failure::Refused(format!("its {what} is malformed: {e}")))
}

/// Reads and checks a checkpoint from `r` for `cfg` in `world`: every island's state
/// (the run's timing rows in island 0's).
fn read_checked<R: Read + Seek>(
    r: &mut R,
    cfg: &RunConfig,
    world: &World,
    all_islands: bool,
) -> Result<Vec<RunState>, Failure> {
    let len = r.seek(SeekFrom::End(0))?;
    r.seek(SeekFrom::Start(0))?;
    // Header: magic and version.
    let mut first = [0u8; 64];
    let got = read_up_to(r, &mut first)?;
    let first = &first[..got];
    if first.starts_with(V1_MAGIC) {
        return Err(old_format(first).into());
    }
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
    let version = u32::from_le_bytes([first[8], first[9], first[10], first[11]]);
    if version != VERSION && version != SINGLE_VERSION {
        return Err(format!(
            "it has format version {version}, this build reads versions {SINGLE_VERSION} and {VERSION}; it cannot be resumed by this build"
        )
        .into());
    }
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
    // Body: the records.
    let max_population = (cfg.population as u64).saturating_mul(2);
    let per_island = 3..=max_population.saturating_add(2);
    let islands = cfg.islands.count as u64;
    let (lead, most) = if version == SINGLE_VERSION {
        (0, *per_island.end())
    } else {
        (
            1,
            islands.saturating_mul(*per_island.end()).saturating_add(1),
        )
    };
    if count < lead + 3 || count > most {
        return Err(format!(
            "it holds {count} records; the config allows {} to {most}",
            lead + 3
        )
        .into());
    }
    r.seek(SeekFrom::Start(HEADER_LEN as u64))?;
    let body = BufReader::with_capacity(1 << 16, (&mut *r).take(body_end - HEADER_LEN as u64));
    let mut z = zstd::Decoder::with_buffer(body)
        .map_err(malformed)?
        .single_frame();
    z.window_log_max(ZSTD_WINDOW_LOG_MAX).map_err(malformed)?;
    let mut buf = Vec::new();
    let n = if version == SINGLE_VERSION {
        1
    } else {
        from_postcard::<u64>(
            next_record(&mut z, &mut buf, RECORD_SLACK, "islands record")?,
            "islands record",
        )?
    };
    if n == 0 || n > islands || (all_islands && n != islands) {
        return Err(format!(
            "it holds {n} island(s); the run directory's config.toml has {islands}"
        )
        .into());
    }
    let mut left = count - lead;
    let mut states = Vec::with_capacity(n as usize);
    for i in 0..n {
        let (island, records) = read_island(&mut z, &mut buf, cfg, world, i == 0, left)?;
        left -= records;
        states.push(island);
    }
    let mut extra = [0u8; 1];
    if left != 0 || read_up_to(&mut z, &mut extra).map_err(malformed)? != 0 {
        return Err("its body has more records than its trailer counts".into());
    }
    let mut rest = z.finish();
    if !rest.fill_buf()?.is_empty() {
        return Err("it has bytes between its body and its trailer".into());
    }
    let first = &states[0];
    if states
        .iter()
        .any(|s| s.generation != first.generation || s.history.len() != first.history.len())
    {
        return Err("its islands are at different generations".into());
    }
    Ok(states)
}

/// Reads one island's records (its head, members and best) of the `left` records still
/// in the body; returns its state and the records read. `first`: island 0, whose head
/// may hold the run's timing rows.
fn read_island(
    z: &mut impl Read,
    buf: &mut Vec<u8>,
    cfg: &RunConfig,
    world: &World,
    first: bool,
    left: u64,
) -> Result<(RunState, u64), Failure> {
    let max_population = (cfg.population as u64).saturating_mul(2);
    let config = identity(cfg);
    let timing_rows = if first { TIMING_ROW_MAX } else { 0 };
    let head_limit = config.len()
        + RECORD_SLACK
        + 10 * 8
        + usize::try_from(cfg.generations.saturating_add(1))
            .unwrap_or(usize::MAX)
            .saturating_mul(HISTORY_ROW_MAX + timing_rows);
    let head: Head<'static> = from_postcard(
        next_record(z, buf, head_limit, "head record")?,
        "head record",
    )?;
    if head.config != config {
        return Err(
            "it was written for a different config than the run directory's config.toml".into(),
        );
    }
    if head.generation > cfg.generations {
        return Err(format!(
            "it is at generation {}, beyond the {} generations asked for",
            head.generation, cfg.generations
        )
        .into());
    }
    if head.history.len() as u64 != head.generation + 1 {
        return Err("its history and generation disagree".into());
    }
    let last = head.history.last().expect("generation + 1 rows");
    if head.population == 0
        || head.population > max_population
        || head.population != last.population as u64
        || head.population + 2 > left
    {
        return Err(format!(
            "its population length {} disagrees with its history, its record count or the config",
            head.population
        )
        .into());
    }
    let shape = cfg.shape();
    let member_limit = RECORD_SLACK + 10 + shape.len().div_ceil(2) + 5 * shape.len() + 10 * 5;
    let mut read_record = |what: &str| -> Result<MemberRecord, Failure> {
        let bytes = next_record(z, buf, member_limit, what)?;
        let rec: MemberRecord = from_postcard(bytes, what)?;
        // Checked as it is read, so that nothing is built from a bad record.
        record_alleles(&rec, shape, &mut Vec::new())?;
        Ok(rec)
    };
    // The records are compact (about as large as the store); the store is built from them
    // in parallel once all are read.
    let mut records = Vec::with_capacity(head.population as usize);
    for _ in 0..head.population {
        records.push(read_record("member record")?);
    }
    let best_ever = record_member(&read_record("best member record")?, shape, world)?;
    // Checked once the whole island has decoded (and zstd's content checksum has held up
    // to here), so that damage behind a forged checksum is not taken for an edited map.
    if head.landscape != landscape_fingerprint(world) {
        return Err(format!(
            "the landscape {} has changed since it was written (its contents differ); it cannot be resumed over another map",
            world.source
        )
        .into());
    }
    Ok((
        RunState {
            generation: head.generation,
            population: population_of(&records, shape, world, head.next_id),
            history: head.history.into_owned(),
            best_ever,
            evaluations: head.evaluations,
            node_evaluations: head.node_evaluations,
            timings: head.timings.into_owned(),
        },
        head.population + 2,
    ))
}

/// The population of checked member records, compiled into a store in parallel.
fn population_of(
    records: &[MemberRecord],
    shape: Shape,
    world: &World,
    next_id: u64,
) -> Population {
    let mut genomes = Genomes::new(shape);
    let origins = all_changed(shape.genes());
    genomes.rebuild(&Genomes::segment_lens(records.len()), |_, first, w| {
        let mut alleles = Vec::with_capacity(shape.len());
        let len = (records.len() - first).min(SEGMENT);
        for rec in &records[first..first + len] {
            record_alleles(rec, shape, &mut alleles).expect("checked as read");
            w.push(&alleles, &origins, None);
        }
    });
    let evals = records
        .par_iter()
        .enumerate()
        .map(|(i, r)| Evaluation::with_nodes(world, r.result, genomes.nodes(i)))
        .collect();
    Population {
        genomes,
        ids: records.iter().map(|r| r.id).collect(),
        evals,
        next_id,
    }
}

fn finish<T>(result: Result<T, Failure>, path: &str) -> Result<T, RunError> {
    result.map_err(|f| match f {
        Failure::Io(e) => RunError::Checkpoint(format!("cannot read checkpoint {path}: {e}")),
        Failure::Refused(why) => refuse(path, why),
    })
}

/// Reads a checkpoint from `r` for `cfg` in `world`, checking everything before using
/// anything; `path` names it in errors.
pub fn read_from<R: Read + Seek>(
    r: &mut R,
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<RunState, RunError> {
    let mut states = read_islands_from(r, path, cfg, world)?;
    if states.len() != 1 {
        return Err(refuse(
            path,
            format!("it holds {} islands, not one population", states.len()),
        ));
    }
    Ok(states.pop().expect("one"))
}

/// Reads an island run's checkpoint from `r` for `cfg` in `world`: every island's state,
/// the run's timing rows in island 0's.
pub fn read_islands_from<R: Read + Seek>(
    r: &mut R,
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<Vec<RunState>, RunError> {
    finish(read_checked(r, cfg, world, true), path)
}

/// Reads checkpoint bytes holding some of an island run's islands (one MPI rank's, as
/// gathered), checking everything before using anything.
pub fn decode_islands(
    bytes: &[u8],
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<Vec<RunState>, RunError> {
    finish(
        read_checked(&mut io::Cursor::new(bytes), cfg, world, false),
        path,
    )
}

/// Reads checkpoint bytes for `cfg` in `world`, checking everything before using anything.
pub fn decode(
    bytes: &[u8],
    path: &str,
    cfg: &RunConfig,
    world: &World,
) -> Result<RunState, RunError> {
    read_from(&mut io::Cursor::new(bytes), path, cfg, world)
}

/// Loads the checkpoint of a run directory. A directory holding only a format version 1
/// `checkpoint.json` is refused with a line naming that version.
pub fn load(dir: &RunDir, cfg: &RunConfig, world: &World) -> Result<RunState, RunError> {
    let mut states = load_islands(dir, cfg, world)?;
    if states.len() != 1 {
        return Err(RunError::Checkpoint(format!(
            "refusing checkpoint {}: it holds {} islands, not one population",
            dir.file(CHECKPOINT_FILE).display(),
            states.len()
        )));
    }
    Ok(states.pop().expect("one"))
}

/// Loads the checkpoint of an island run's directory: every island's state, the run's
/// timing rows in island 0's.
pub fn load_islands(
    dir: &RunDir,
    cfg: &RunConfig,
    world: &World,
) -> Result<Vec<RunState>, RunError> {
    let p = dir.file(CHECKPOINT_FILE);
    let path = p.display().to_string();
    let file = match std::fs::File::open(&p) {
        Ok(f) => f,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let old = dir.file(OLD_CHECKPOINT_FILE);
            if let Ok(f) = std::fs::File::open(&old) {
                let mut first = [0u8; 64];
                let n = read_up_to(&mut BufReader::new(f), &mut first).unwrap_or(0);
                if first[..n].starts_with(V1_MAGIC) {
                    return Err(refuse(&old.display().to_string(), old_format(&first[..n])));
                }
            }
            return Err(RunError::Checkpoint(format!(
                "cannot read checkpoint {path}: {e}"
            )));
        }
        Err(e) => {
            return Err(RunError::Checkpoint(format!(
                "cannot read checkpoint {path}: {e}"
            )))
        }
    };
    read_islands_from(
        &mut BufReader::with_capacity(1 << 20, file),
        &path,
        cfg,
        world,
    )
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use super::*;
    use crate::eval::CpuEvaluator;
    use crate::run::timings::Timings;
    use crate::run::{execute, AlgorithmKind};

    fn small(algorithm: AlgorithmKind, genes: usize, head: usize) -> (RunConfig, World) {
        let cfg = RunConfig {
            algorithm,
            population: 8,
            genes,
            head,
            generations: 4,
            seed: 3,
            ..RunConfig::default()
        };
        let world = World::build(
            &cfg.scenario,
            cfg.default_constraints(),
            cfg.weights().unwrap(),
        )
        .unwrap();
        (cfg, world)
    }

    fn run(cfg: &RunConfig, world: &World) -> RunState {
        let mut eval = CpuEvaluator::with_threads(1).unwrap();
        let mut nothing = |_: &RunState| -> Result<(), RunError> { Ok(()) };
        let mut s = execute(
            cfg,
            world,
            &mut eval,
            None,
            &AtomicBool::new(false),
            &mut nothing,
        )
        .unwrap();
        s.timings[0].timings = Timings {
            evaluation_s: 1.25,
            host_s: 0.5,
            output_s: 0.125,
        };
        s
    }

    fn refusal(bytes: &[u8], cfg: &RunConfig, world: &World) -> String {
        match decode(bytes, "ck", cfg, world) {
            Ok(_) => panic!("accepted"),
            Err(e) => {
                let m = e.to_string();
                assert!(!m.contains('\n'), "{m}");
                assert!(m.starts_with("refusing checkpoint ck: "), "{m}");
                m
            }
        }
    }

    #[test]
    fn round_trips_exactly_with_timings() {
        for (alg, genes, head) in [
            (AlgorithmKind::Gep, 3, 5),
            (AlgorithmKind::Clonal, 2, 4),
            (AlgorithmKind::Clonalg, 2, 4),
            // A gene of 9 alleles: an odd count leaves a spare nibble.
            (AlgorithmKind::Gep, 1, 2),
        ] {
            let (cfg, world) = small(alg, genes, head);
            let state = run(&cfg, &world);
            let bytes = encode(&cfg, &world, &state);
            assert_eq!(&bytes[..8], b"IODCKPT\0");
            assert_eq!(&bytes[8..12], &VERSION.to_le_bytes());
            let count = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().unwrap());
            assert_eq!(count, state.population.len() as u64 + 3);
            let back = decode(&bytes, "ck", &cfg, &world).unwrap();
            assert_eq!(back, state);
            assert_eq!(back.timings[0].timings.evaluation_s, 1.25);
            // Writing what was read gives the same bytes.
            assert_eq!(encode(&cfg, &world, &back), bytes);
        }
    }

    #[test]
    fn member_records_pack_two_symbols_per_byte() {
        let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
        let state = run(&cfg, &world);
        let m = &state.population.member(0);
        let mut rec = MemberRecord::default();
        member_record(m, &mut rec);
        let n = cfg.shape().len();
        assert_eq!(rec.symbols.len(), n.div_ceil(2));
        let xs = m
            .chromosome
            .alleles()
            .iter()
            .filter(|a| a.symbol == Symbol::X)
            .count();
        assert_eq!(rec.constants.len(), xs);
        assert_eq!(
            u32::from(rec.symbols[0] & 0x0f),
            m.chromosome.alleles()[0].symbol.opcode()
        );
        assert_eq!(
            u32::from(rec.symbols[0] >> 4),
            m.chromosome.alleles()[1].symbol.opcode()
        );
        assert_eq!(&record_member(&rec, cfg.shape(), &world).unwrap(), m);
    }

    #[test]
    fn bad_member_records_are_refused() {
        let (cfg, world) = small(AlgorithmKind::Gep, 1, 2);
        let shape = cfg.shape();
        let state = run(&cfg, &world);
        let mut good = MemberRecord::default();
        member_record(&state.population.member(0), &mut good);
        let check = |rec: &MemberRecord, needle: &str| {
            let e = record_member(rec, shape, &world).unwrap_err();
            assert!(e.contains(needle), "{needle:?} not in {e}");
        };
        let mut r = good.clone();
        r.symbols.pop();
        check(&r, "chromosome length");
        let mut r = good.clone();
        *r.symbols.last_mut().unwrap() |= 0x30;
        check(&r, "spare nibble");
        let mut r = good.clone();
        r.symbols[0] = (r.symbols[0] & 0xf0) | 15;
        check(&r, "unknown symbol opcode 15");
        let mut r = good.clone();
        r.constants.push(1);
        check(&r, "more constants");
        // A function (I, opcode 13) in the tail (allele 8 is the last of the gene).
        let mut r = good.clone();
        let last = r.symbols.len() - 1;
        r.symbols[last] = 13;
        // (The constants follow the x's left, whatever the last allele was.)
        let xs = (0..shape.len())
            .filter(|&i| r.symbols[i / 2] >> (4 * (i % 2)) & 0xf == 12)
            .count();
        r.constants.resize(xs, 0);
        check(&r, "invalid");
        // Every symbol a constant, one of them out of range.
        let mut r = good.clone();
        r.symbols = vec![0xcc; r.symbols.len()];
        *r.symbols.last_mut().unwrap() = 0x0c;
        r.constants = vec![0; shape.len()];
        assert!(record_member(&r, shape, &world).is_ok());
        r.constants[3] = crate::layout::MAX_CONST_MILLI + 1;
        check(&r, "invalid");
        r.constants.pop();
        check(&r, "fewer constants");
    }

    #[test]
    fn every_flipped_byte_and_every_truncation_is_refused() {
        let (cfg, world) = small(AlgorithmKind::Clonal, 2, 3);
        let state = run(&cfg, &world);
        let bytes = encode(&cfg, &world, &state);
        for i in 0..bytes.len() {
            for mask in [0x01u8, 0x80, 0xff] {
                let mut b = bytes.clone();
                b[i] ^= mask;
                refusal(&b, &cfg, &world);
                // Behind a repaired checksum the decoder meets the damage itself: it
                // refuses it or (a flipped history float, say) reads some other state,
                // never panics.
                reseal(&mut b);
                if let Err(e) = decode(&b, "ck", &cfg, &world) {
                    assert!(!e.to_string().contains('\n'), "{e}");
                }
            }
        }
        for len in 0..bytes.len() {
            let m = refusal(&bytes[..len], &cfg, &world);
            if len < HEADER_LEN {
                assert!(m.contains("truncated"), "{len}: {m}");
            }
            let mut b = bytes[..len].to_vec();
            reseal(&mut b);
            refusal(&b, &cfg, &world);
        }
        let mut longer = bytes.clone();
        longer.push(0);
        refusal(&longer, &cfg, &world);
    }

    /// Checkpoint bytes with a hand-made head record and `members` member records.
    fn crafted(
        head: &Head<'_>,
        member: &MemberRecord,
        members: u64,
        frame_len: Option<u32>,
    ) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&SINGLE_VERSION.to_le_bytes());
        let mut z = zstd::Encoder::new(&mut out, 1).unwrap();
        let mut w = RecordWriter {
            buf: Vec::new(),
            count: 0,
        };
        match frame_len {
            Some(len) => {
                z.write_all(&len.to_le_bytes()).unwrap();
                w.count += 1;
            }
            None => w.put(&mut z, head).unwrap(),
        }
        for _ in 0..members {
            w.put(&mut z, member).unwrap();
        }
        z.finish().unwrap();
        out.extend_from_slice(&[0; 8]);
        out.extend_from_slice(&w.count.to_le_bytes());
        reseal(&mut out);
        out
    }

    #[test]
    fn lengths_are_checked_against_the_config() {
        let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
        let state = run(&cfg, &world);
        let mut rec = MemberRecord::default();
        member_record(&state.best_ever, &mut rec);
        let head = |population: u64| Head {
            config: Cow::Owned(identity(&cfg)),
            generation: state.generation,
            next_id: state.population.next_id,
            population,
            history: Cow::Borrowed(&state.history),
            evaluations: 0,
            node_evaluations: 0,
            landscape: landscape_fingerprint(&world),
            timings: Cow::Owned(Vec::new()),
        };
        // The crafted form of a real state is accepted.
        let n = state.population.len() as u64;
        assert!(decode(&crafted(&head(n), &rec, n + 1, None), "ck", &cfg, &world).is_ok());
        // A population beyond twice pSize, with as many records, is refused before any
        // member is read.
        let big = 2 * cfg.population as u64 + 1;
        let m = refusal(&crafted(&head(big), &rec, big + 1, None), &cfg, &world);
        assert!(m.contains("records; the config allows"), "{m}");
        // A population that disagrees with the history.
        let m = refusal(&crafted(&head(n - 1), &rec, n, None), &cfg, &world);
        assert!(m.contains("population length"), "{m}");
        // A head record declaring 4 GiB.
        let m = refusal(
            &crafted(&head(n), &rec, n + 1, Some(u32::MAX)),
            &cfg,
            &world,
        );
        assert!(m.contains("declares 4294967295 bytes"), "{m}");
        // A member record too long for the shape.
        let mut long = rec.clone();
        long.constants = vec![0; 10_000];
        let m = refusal(&crafted(&head(n), &long, n + 1, None), &cfg, &world);
        assert!(m.contains("member record declares"), "{m}");
        // One record fewer than the head says.
        let m = refusal(&crafted(&head(n), &rec, n, None), &cfg, &world);
        assert!(
            m.contains("records") || m.contains("population length"),
            "{m}"
        );
    }

    #[test]
    fn other_versions_configs_and_landscapes_are_refused() {
        let (cfg, world) = small(AlgorithmKind::Gep, 3, 5);
        let state = run(&cfg, &world);
        let bytes = encode(&cfg, &world, &state);
        let mut v4 = bytes.clone();
        v4[8] = 5;
        let m = refusal(&v4, &cfg, &world);
        assert!(
            m.contains("format version 5, this build reads versions 3 and 4"),
            "{m}"
        );
        let m = refusal(b"not a checkpoint at all", &cfg, &world);
        assert!(m.contains("not an immunooptidrone checkpoint"), "{m}");
        let m = refusal(
            b"immunooptidrone-checkpoint 1 0123456789abcdef\n{\"config\": \"\"}\n",
            &cfg,
            &world,
        );
        assert!(
            m.contains("format version 1, the JSON checkpoints of immunooptidrone 0.1.0")
                && m.contains("cannot be resumed by this build"),
            "{m}"
        );
        let other = RunConfig {
            seed: 4,
            ..cfg.clone()
        };
        let m = refusal(&bytes, &other, &world);
        assert!(m.contains("different config"), "{m}");
        // More generations asked for is fine (`--resume --generations M`), fewer is not.
        let more = RunConfig {
            generations: 9,
            ..cfg.clone()
        };
        assert!(decode(&bytes, "ck", &more, &world).is_ok());
        let fewer = RunConfig {
            generations: 2,
            ..cfg.clone()
        };
        assert!(refusal(&bytes, &fewer, &world).contains("beyond the 2 generations"));
        let mut edited = World::build(
            &cfg.scenario,
            cfg.default_constraints(),
            cfg.weights().unwrap(),
        )
        .unwrap();
        assert_eq!(
            landscape_fingerprint(&edited),
            landscape_fingerprint(&world)
        );
        edited.heights[17] += 1;
        assert_ne!(
            landscape_fingerprint(&edited),
            landscape_fingerprint(&world)
        );
        let m = refusal(&bytes, &cfg, &edited);
        assert!(m.contains("the landscape sar has changed"), "{m}");
    }
}
