//! The body of a checkpoint: a run's state as records. The islands record (the island
//! count), then per island its head record ([`Head`]: config identity, generation, id
//! counter, population length, history, evaluation counts, landscape fingerprint, timing
//! rows), one member record per member (the member codec, `member`), its best_ever's
//! record and its improvements record (format 6 on: the run's
//! [`RunState::improvements`], a postcard sequence of (varint, f64) pairs). Everything read is checked against the config's limits before it is used.

use std::borrow::Cow;
use std::io::{self, Read, Write};

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::Xxh3;

use super::frame::{
    from_postcard, malformed, next_record, read_up_to, Failure, RecordWriter, RECORD_SLACK,
};
use super::legacy::{
    has_improvements_record, has_islands_record, holds_latest_rows, rows_have_diversity,
    rows_have_tests, OldRow, UntestedRow,
};
use super::member::{
    member_record, population_of, record_alleles, record_member, stored_record, MemberRecord,
    ResultRecord,
};
use crate::persist::ledger::Marks;
use crate::run::config::RunConfig;
use crate::run::driver::{HistoryRow, RunState};
use crate::run::rows::Rows;
use crate::run::timings::{TimingRow, TimingRows, Timings};
use crate::world::World;

/// Most bytes one history row takes in postcard: three varints, seven f64, the two
/// diversity options (a tag and a varint, a tag and an f64) and the two test options
/// (each a tag and an f64).
const HISTORY_ROW_MAX: usize = 3 * 10 + 7 * 8 + (1 + 10) + (1 + 8) + 2 * (1 + 8);
/// Most bytes one timings row takes in postcard: a varint and three f64.
const TIMING_ROW_MAX: usize = 10 + 3 * 8;

/// The head record of formats 7 and 8: everything but the members. Its rows are those
/// the state holds (every row, or generation 0's and the latest, [`crate::run::Keep`])
/// with the count of every row, the sum of every timing row, and where the run
/// directory's `history.csv` and `timings.csv` stood ([`Marks`]; none in a checkpoint
/// written elsewhere than a run directory). Its history rows are `R`: [`HistoryRow`] in
/// format 8, [`UntestedRow`] (no test columns) in format 7.
#[derive(Serialize, Deserialize)]
pub(super) struct Head<'a, R: Clone = HistoryRow> {
    pub(super) config: Cow<'a, str>,
    pub(super) generation: u64,
    pub(super) next_id: u64,
    pub(super) population: u64,
    pub(super) history: Cow<'a, [R]>,
    pub(super) history_rows: u64,
    pub(super) evaluations: u64,
    pub(super) node_evaluations: u64,
    pub(super) landscape: u64,
    pub(super) timings: Cow<'a, [TimingRow]>,
    pub(super) timing_rows: u64,
    pub(super) timing_total: Timings,
    pub(super) marks: Option<Marks>,
}

/// The head record of formats 3 to 6, holding every row. Its history rows are `R`:
/// [`UntestedRow`] in formats 5 and 6, [`OldRow`] in formats 3 and 4.
#[derive(Serialize, Deserialize)]
pub(super) struct WholeHead<'a, R: Clone> {
    pub(super) config: Cow<'a, str>,
    pub(super) generation: u64,
    pub(super) next_id: u64,
    pub(super) population: u64,
    pub(super) history: Cow<'a, [R]>,
    pub(super) evaluations: u64,
    pub(super) node_evaluations: u64,
    pub(super) landscape: u64,
    pub(super) timings: Cow<'a, [TimingRow]>,
}

impl<R: Clone> WholeHead<'static, R> {
    /// The head in today's form, its rows made today's by `row`.
    fn upgrade(self, row: impl Fn(&R) -> HistoryRow) -> Head<'static> {
        let history: Vec<HistoryRow> = self.history.iter().map(row).collect();
        let timings = TimingRows::from(self.timings.into_owned());
        Head {
            config: self.config,
            generation: self.generation,
            next_id: self.next_id,
            population: self.population,
            history_rows: history.len() as u64,
            history: Cow::Owned(history),
            evaluations: self.evaluations,
            node_evaluations: self.node_evaluations,
            landscape: self.landscape,
            timing_rows: timings.len() as u64,
            timing_total: timings.total(),
            timings: Cow::Owned(timings.rows().held().to_vec()),
            marks: None,
        }
    }
}

impl Head<'static, UntestedRow> {
    /// The head of format 7 in today's form, its rows' test columns empty.
    fn upgrade(self) -> Head<'static> {
        Head {
            config: self.config,
            generation: self.generation,
            next_id: self.next_id,
            population: self.population,
            history: Cow::Owned(self.history.iter().map(UntestedRow::upgrade).collect()),
            history_rows: self.history_rows,
            evaluations: self.evaluations,
            node_evaluations: self.node_evaluations,
            landscape: self.landscape,
            timings: self.timings,
            timing_rows: self.timing_rows,
            timing_total: self.timing_total,
            marks: self.marks,
        }
    }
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
    for v in world.heights.iter() {
        h.update(&v.to_le_bytes());
    }
    h.digest()
}

/// The config as compared between a checkpoint and a run: everything but the count of
/// generations and the budget of evaluations, which `--resume --generations M
/// --max-evaluations N` may change.
pub(super) fn identity(cfg: &RunConfig) -> String {
    RunConfig {
        generations: 0,
        max_evaluations: None,
        ..cfg.clone()
    }
    .to_toml()
}

/// Writes the body of an island run's checkpoint (or, with one island, of a single
/// population) as records to `z`: each island's state, and the run's timing rows and the
/// files' `marks` in island 0's head.
pub(super) fn write_body(
    z: &mut dyn Write,
    records: &mut RecordWriter,
    cfg: &RunConfig,
    world: &World,
    islands: &[&RunState],
    timings: &TimingRows,
    marks: Option<Marks>,
) -> io::Result<()> {
    let none = TimingRows::default();
    records.put(z, &(islands.len() as u64))?;
    let config = identity(cfg);
    let landscape = landscape_fingerprint(world);
    let mut rec = MemberRecord::default();
    // A drone evaluated over a set of scenarios keeps its evaluation: its one flight
    // result does not give it again.
    let over_set = cfg.scenarios.train.is_some();
    for (i, state) in islands.iter().enumerate() {
        let head = Head {
            config: Cow::Borrowed(&config),
            generation: state.generation,
            next_id: state.population.next_id,
            population: state.population.len() as u64,
            history: Cow::Borrowed(state.history.held()),
            history_rows: state.history.len() as u64,
            evaluations: state.evaluations,
            node_evaluations: state.node_evaluations,
            landscape,
            timings: Cow::Borrowed(if i == 0 { timings } else { &none }.rows().held()),
            timing_rows: if i == 0 { timings } else { &none }.len() as u64,
            timing_total: if i == 0 { timings } else { &none }.total(),
            marks: if i == 0 { marks } else { None },
        };
        records.put(z, &head)?;
        for i in 0..state.population.len() {
            stored_record(&state.population, i, &mut rec, over_set);
            records.put(z, &rec)?;
        }
        member_record(&state.best_ever, &mut rec);
        records.put(z, &rec)?;
        records.put(z, &state.improvements)?;
    }
    Ok(())
}

/// Refuses a record count (from the trailer) that the config cannot give in format
/// `version`.
pub(super) fn check_count(count: u64, version: u32, cfg: &RunConfig) -> Result<(), Failure> {
    let max_population = (cfg.population as u64).saturating_mul(2);
    let tail = 2 + u64::from(has_improvements_record(version));
    let per_island = tail + 1..=max_population.saturating_add(tail);
    let islands = cfg.islands.count as u64;
    let (lead, most) = if has_islands_record(version) {
        (
            1,
            islands.saturating_mul(*per_island.end()).saturating_add(1),
        )
    } else {
        (0, *per_island.end())
    };
    if count < lead + per_island.start() || count > most {
        return Err(format!(
            "it holds {count} records; the config allows {} to {most}",
            lead + per_island.start()
        )
        .into());
    }
    Ok(())
}

/// Reads the `count` records of a body of format `version` from `z` (decompressed) for
/// `cfg` in `world`: every island's state (the run's timing rows in island 0's). With
/// `all_islands`, the body must hold every island of the config.
pub(super) fn read_body(
    z: &mut impl Read,
    version: u32,
    count: u64,
    cfg: &RunConfig,
    world: &World,
    all_islands: bool,
) -> Result<(Vec<RunState>, Option<Marks>), Failure> {
    let islands = cfg.islands.count as u64;
    let lead = u64::from(has_islands_record(version));
    let mut buf = Vec::new();
    let n = if has_islands_record(version) {
        from_postcard::<u64>(
            next_record(z, &mut buf, RECORD_SLACK, "islands record")?,
            "islands record",
        )?
    } else {
        1
    };
    if n == 0 || n > islands || (all_islands && n != islands) {
        return Err(format!(
            "it holds {n} island(s); the run directory's config.toml has {islands}"
        )
        .into());
    }
    let mut left = count - lead;
    let mut states = Vec::with_capacity(n as usize);
    let mut marks = None;
    for i in 0..n {
        let (island, marked, records) =
            read_island(z, &mut buf, version, cfg, world, i == 0, left)?;
        left -= records;
        states.push(island);
        marks = marks.or(marked);
    }
    let mut extra = [0u8; 1];
    if left != 0 || read_up_to(z, &mut extra).map_err(malformed)? != 0 {
        return Err("its body has more records than its trailer counts".into());
    }
    Ok((states, marks))
}

/// Refuses islands at different generations.
pub(super) fn check_islands_agree(states: &[RunState]) -> Result<(), Failure> {
    let first = &states[0];
    if states
        .iter()
        .any(|s| s.generation != first.generation || s.history.len() != first.history.len())
    {
        return Err("its islands are at different generations".into());
    }
    Ok(())
}

/// Reads one island's records (its head, members and best) of the `left` records still
/// in the body of format `version`; returns its state, the files' marks its head holds
/// and the records read. `first`: island 0, whose head may hold the run's timing rows and
/// the marks.
fn read_island(
    z: &mut impl Read,
    buf: &mut Vec<u8>,
    version: u32,
    cfg: &RunConfig,
    world: &World,
    first: bool,
    left: u64,
) -> Result<(RunState, Option<Marks>, u64), Failure> {
    let max_population = (cfg.population as u64).saturating_mul(2);
    let config = identity(cfg);
    let timing_rows = if first { TIMING_ROW_MAX } else { 0 };
    let head_limit = config.len()
        + RECORD_SLACK
        + 10 * 8
        + usize::try_from(cfg.generations.saturating_add(1))
            .unwrap_or(usize::MAX)
            .saturating_mul(HISTORY_ROW_MAX + timing_rows);
    let bytes = next_record(z, buf, head_limit, "head record")?;
    let head: Head<'static> = if rows_have_tests(version) {
        from_postcard(bytes, "head record")?
    } else if holds_latest_rows(version) {
        from_postcard::<Head<'static, UntestedRow>>(bytes, "head record")?.upgrade()
    } else if rows_have_diversity(version) {
        from_postcard::<WholeHead<'static, UntestedRow>>(bytes, "head record")?
            .upgrade(UntestedRow::upgrade)
    } else {
        from_postcard::<WholeHead<'static, OldRow>>(bytes, "head record")?.upgrade(OldRow::upgrade)
    };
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
    let history = rows_of(
        head.history.into_owned(),
        head.history_rows,
        head.generation,
        true,
    )
    .ok_or("its history and generation disagree")?;
    let timing_rows = rows_of(
        head.timings.into_owned(),
        head.timing_rows,
        head.generation,
        false,
    )
    .filter(|r| first || r.is_empty())
    .ok_or("its timing rows and generation disagree")?;
    if head.marks.is_some() && !first {
        return Err("an island other than the first marks the run's files".into());
    }
    let last = history.last().expect("generation + 1 rows");
    let tail = 2 + u64::from(has_improvements_record(version));
    if head.population == 0
        || head.population > max_population
        || head.population != last.population as u64
        || head.population + tail > left
    {
        return Err(format!(
            "its population length {} disagrees with its history, its record count or the config",
            head.population
        )
        .into());
    }
    let shape = cfg.shape();
    // The stored evaluation: a tag, five f64 and two varints.
    let member_limit =
        RECORD_SLACK + 10 + shape.len().div_ceil(2) + 5 * shape.len() + 10 * 5 + 1 + 5 * 8 + 20;
    let over_set = cfg.scenarios.train.is_some();
    let mut read_record = |what: &str| -> Result<MemberRecord, Failure> {
        let bytes = next_record(z, buf, member_limit, what)?;
        let rec: MemberRecord = if rows_have_tests(version) {
            from_postcard(bytes, what)?
        } else {
            from_postcard::<ResultRecord>(bytes, what)?.into()
        };
        // Checked as it is read, so that nothing is built from a bad record.
        record_alleles(&rec, shape, &mut Vec::new())?;
        match &rec.eval {
            Some(e) => drop(e.evaluation(rec.result)?),
            None if over_set && what == "member record" => {
                return Err("a member of a run over a scenario set has no stored evaluation".into())
            }
            None => {}
        }
        Ok(rec)
    };
    // The records are compact (about as large as the store); the store is built from them
    // in parallel once all are read.
    let mut records = Vec::with_capacity(head.population as usize);
    for _ in 0..head.population {
        records.push(read_record("member record")?);
    }
    let best_ever = record_member(&read_record("best member record")?, shape, world)?;
    let improvements = if has_improvements_record(version) {
        // A varint place and an f64 fitness each, at most one per drone flown.
        let limit = usize::try_from(head.evaluations)
            .unwrap_or(usize::MAX)
            .saturating_mul(10 + 8)
            .saturating_add(RECORD_SLACK + 10);
        let what = "improvements record";
        let v: Vec<(u64, f64)> = from_postcard(next_record(z, buf, limit, what)?, what)?;
        let ordered = v.windows(2).all(|w| w[0].0 < w[1].0 && w[1].1 < w[0].1);
        if !ordered
            || v.first().is_some_and(|f| f.0 == 0)
            || v.last().is_some_and(|l| l.0 > head.evaluations)
        {
            return Err(
                "its improvements record is out of order or beyond the drones it has flown".into(),
            );
        }
        v
    } else {
        RunState::improvements_of(history.held())
    };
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
            history,
            best_ever,
            evaluations: head.evaluations,
            node_evaluations: head.node_evaluations,
            timings: TimingRows::from_parts(timing_rows, head.timing_total),
            improvements,
        },
        head.marks,
        head.population + tail,
    ))
}

/// A row of either kind read back, with its generation.
pub(super) trait Generation {
    fn generation(&self) -> u64;
}

impl Generation for HistoryRow {
    fn generation(&self) -> u64 {
        self.generation
    }
}

impl Generation for TimingRow {
    fn generation(&self) -> u64 {
        self.generation
    }
}

/// The rows `held` of `total` read back at generation `generation`: every row, or
/// generation 0's and the latest, ascending and ending at `generation`; none if they are
/// not. `one_each`: one row per generation from 0 (history rows; timing rows may be fewer,
/// none in an untimed island's, and older formats' may start later).
fn rows_of<T: Generation>(
    held: Vec<T>,
    total: u64,
    generation: u64,
    one_each: bool,
) -> Option<Rows<T>> {
    let total = usize::try_from(total).ok()?;
    let ascending = held
        .windows(2)
        .all(|w| w[0].generation() < w[1].generation());
    let ends = held.last().is_none_or(|l| l.generation() == generation);
    let starts = !one_each || held.first().is_some_and(|f| f.generation() == 0);
    if !(ascending && ends && starts && total as u64 <= generation + 1) {
        return None;
    }
    if held.len() == total {
        let each = held
            .iter()
            .enumerate()
            .all(|(i, r)| r.generation() == i as u64);
        return (each || !one_each).then(|| held.into());
    }
    Rows::latest_of(held, total)
}
