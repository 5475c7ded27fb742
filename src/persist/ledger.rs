//! `history.csv` and `timings.csv`, appended as generations complete, never rewritten.
//!
//! The loop hands every generation's snapshot to [`Ledger::take`], which queues the new
//! lines (a history line per island for the generation just completed; the timing line
//! of the generation before, whose output time is complete only now). The writer thread
//! appends what is queued ([`Ledger::flush`]) whenever the history or the checkpoint is
//! due, and at the end; each file's running xxh3-64 digest and length go into the
//! checkpoint ([`Marks`]), so that a resume checks that the files are still those the
//! checkpoint continues (refusing an edited or shortened file in one line), cuts off the
//! lines appended after it, and continues them: the resumed `history.csv` is byte for
//! byte the uninterrupted run's. Nothing of the history is held in memory but the lines
//! not yet appended, so the output time of a generation and the memory of the run stay
//! flat however long it runs.
//!
//! A checkpoint of format 6 or before holds every row instead: a run resumed from one
//! rewrites both files from its rows ([`Ledger::rebuilt`]) and appends from there.

use std::io::Read;
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::Xxh3;

use super::dir::RunDir;
use super::files::{
    HISTORY_FILE, HISTORY_HEADER, ISLAND_HISTORY_HEADER, TEST_COLUMNS, TIMINGS_FILE, TIMINGS_HEADER,
};
use crate::run::timings::{TimingRow, TimingRows};
use crate::run::{HistoryRow, RunError, RunState};

/// Where one appended file stood when a checkpoint was written: its data lines, its
/// length in bytes and the xxh3-64 digest of those bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileMark {
    /// Lines after the header.
    pub rows: u64,
    /// Bytes, header included.
    pub bytes: u64,
    /// xxh3-64 of those bytes.
    pub digest: u64,
}

/// Where `history.csv` and `timings.csv` stood when a checkpoint was written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Marks {
    /// `history.csv`'s.
    pub history: FileMark,
    /// `timings.csv`'s.
    pub timings: FileMark,
}

/// One appended file: its name and where it stands.
#[derive(Clone)]
struct Appended {
    name: &'static str,
    rows: u64,
    bytes: u64,
    hash: Xxh3,
}

impl Appended {
    /// The file written anew with `text` (a header, and any lines).
    fn written(
        dir: &RunDir,
        name: &'static str,
        text: &str,
        rows: u64,
    ) -> Result<Appended, RunError> {
        dir.write(name, text.as_bytes())?;
        let mut hash = Xxh3::new();
        hash.update(text.as_bytes());
        Ok(Appended {
            name,
            rows,
            bytes: text.len() as u64,
            hash,
        })
    }

    /// The file as a checkpoint left it: its first `mark.bytes` bytes checked against the
    /// mark's digest, and any lines after them cut off.
    fn resumed(dir: &RunDir, name: &'static str, mark: FileMark) -> Result<Appended, RunError> {
        let refuse = |why: String| {
            RunError::Checkpoint(format!(
                "cannot resume {}: its {name} {why}; restore it, or start the run again with --force",
                dir.path().display()
            ))
        };
        let file = dir
            .open_read(name)
            .map_err(|e| refuse(format!("cannot be read ({e})")))?;
        let mut hash = Xxh3::new();
        let mut buf = vec![0u8; 1 << 16];
        let mut left = mark.bytes;
        let mut r = file.take(mark.bytes);
        while left > 0 {
            let n = r
                .read(&mut buf)
                .map_err(|e| refuse(format!("cannot be read ({e})")))?;
            if n == 0 {
                return Err(refuse(format!(
                    "is shorter than the {} bytes the checkpoint continues",
                    mark.bytes
                )));
            }
            hash.update(&buf[..n]);
            left -= n as u64;
        }
        if hash.digest() != mark.digest {
            return Err(refuse(
                "is not the one the checkpoint continues (it was changed since)".into(),
            ));
        }
        dir.truncate(name, mark.bytes)?;
        Ok(Appended {
            name,
            rows: mark.rows,
            bytes: mark.bytes,
            hash,
        })
    }

    /// Appends `text` (`rows` lines).
    fn append(&mut self, dir: &RunDir, text: &str, rows: u64) -> Result<(), RunError> {
        if text.is_empty() {
            return Ok(());
        }
        dir.append(self.name, text.as_bytes())?;
        self.hash.update(text.as_bytes());
        self.bytes += text.len() as u64;
        self.rows += rows;
        Ok(())
    }

    fn mark(&self) -> FileMark {
        FileMark {
            rows: self.rows,
            bytes: self.bytes,
            digest: self.hash.digest(),
        }
    }
}

/// Lines queued, not yet appended.
#[derive(Default)]
struct Queued {
    history: String,
    history_rows: u64,
    timings: String,
    timing_rows: u64,
}

/// The two appended files of a run directory, and the lines queued for them.
pub struct Ledger {
    dir: RunDir,
    files: Arc<Mutex<(Appended, Appended)>>,
    queued: Queued,
    /// The next generation whose history lines are to be queued.
    next_history: u64,
    /// The next generation whose timing line is to be queued.
    next_timing: u64,
    /// Whether the history has a line per island (an island run's).
    by_island: bool,
}

impl Ledger {
    /// The files of a new run: headers only. `islands`: the run's island count;
    /// `tested`: whether it has a test set (its history has the test columns).
    pub fn create(dir: &RunDir, islands: usize, tested: bool) -> Result<Ledger, RunError> {
        Ledger::rebuilt(dir, islands, tested, &[], &[])
    }

    /// The files rewritten from every row (a new run's, with none; a run resumed from a
    /// checkpoint of format 6 or before, which holds every row): `histories`, one per
    /// island, and the run's timing rows.
    pub fn rebuilt(
        dir: &RunDir,
        islands: usize,
        tested: bool,
        histories: &[&[HistoryRow]],
        timings: &[TimingRow],
    ) -> Result<Ledger, RunError> {
        let by_island = islands > 1;
        let mut history = String::from(if by_island {
            ISLAND_HISTORY_HEADER
        } else {
            HISTORY_HEADER
        });
        if tested {
            history.push_str(TEST_COLUMNS);
        }
        history.push('\n');
        let generations = histories.iter().map(|h| h.len()).min().unwrap_or(0);
        for g in 0..generations {
            for (i, h) in histories.iter().enumerate() {
                push_history_line(&mut history, by_island.then_some(i), &h[g]);
            }
        }
        let mut text = format!("{TIMINGS_HEADER}\n");
        for r in timings {
            text.push_str(&r.csv_line());
        }
        let h = Appended::written(
            dir,
            HISTORY_FILE,
            &history,
            (generations * histories.len()) as u64,
        )?;
        let t = Appended::written(dir, TIMINGS_FILE, &text, timings.len() as u64)?;
        Ok(Ledger {
            dir: dir.clone(),
            files: Arc::new(Mutex::new((h, t))),
            queued: Queued::default(),
            next_history: generations as u64,
            next_timing: timings.last().map_or(0, |r| r.generation + 1),
            by_island,
        })
    }

    /// The files of a run resumed from a checkpoint that marks them ([`Marks`]), at
    /// generation `generation`: checked, and cut back to where the checkpoint left them.
    pub fn resumed(
        dir: &RunDir,
        islands: usize,
        generation: u64,
        marks: Marks,
    ) -> Result<Ledger, RunError> {
        let h = Appended::resumed(dir, HISTORY_FILE, marks.history)?;
        let t = Appended::resumed(dir, TIMINGS_FILE, marks.timings)?;
        if marks.history.rows != (generation + 1) * islands as u64
            || marks.timings.rows > generation + 1
        {
            return Err(RunError::Checkpoint(format!(
                "cannot resume {}: its checkpoint's record of history.csv and timings.csv disagrees with its generation {generation}",
                dir.path().display()
            )));
        }
        Ok(Ledger {
            dir: dir.clone(),
            files: Arc::new(Mutex::new((h, t))),
            queued: Queued::default(),
            next_history: generation + 1,
            // The timing line of the checkpoint's own generation is appended with the next.
            next_timing: marks.timings.rows,
            by_island: islands > 1,
        })
    }

    /// Queues the lines a run at `generation` completes (its `islands`' states and its
    /// `timings`): each island's history line of `generation` (if not queued yet), and
    /// the timing lines of the generations before it; with `last`, `generation`'s timing
    /// line too (the run is over: its output time is complete).
    pub fn take(
        &mut self,
        generation: u64,
        islands: &[RunState],
        timings: &TimingRows,
        last: bool,
    ) -> Result<(), RunError> {
        while self.next_history <= generation {
            let g = self.next_history as usize;
            for (i, island) in islands.iter().enumerate() {
                let row = island.history.get(g).ok_or_else(|| {
                    RunError::Output(format!(
                        "the history line of generation {g} was let go before it was written"
                    ))
                })?;
                push_history_line(&mut self.queued.history, self.by_island.then_some(i), row);
                self.queued.history_rows += 1;
            }
            self.next_history += 1;
        }
        let upto = generation + u64::from(last);
        for r in timings.rows().held() {
            if r.generation >= self.next_timing && r.generation < upto {
                self.queued.timings.push_str(&r.csv_line());
                self.queued.timing_rows += 1;
                self.next_timing = r.generation + 1;
            }
        }
        Ok(())
    }

    /// The appending of what is queued, to run on the writer thread: it appends the lines
    /// and returns where the files then stand.
    pub fn flush(&mut self) -> impl FnOnce() -> Result<Marks, RunError> + Send + 'static {
        let q = std::mem::take(&mut self.queued);
        let (dir, files) = (self.dir.clone(), Arc::clone(&self.files));
        move || {
            let mut f = files.lock().unwrap_or_else(|p| p.into_inner());
            f.0.append(&dir, &q.history, q.history_rows)?;
            f.1.append(&dir, &q.timings, q.timing_rows)?;
            Ok(Marks {
                history: f.0.mark(),
                timings: f.1.mark(),
            })
        }
    }

    /// Makes the appended lines durable (before a checkpoint that marks them lands).
    pub fn sync(dir: &RunDir) -> Result<(), RunError> {
        dir.sync(HISTORY_FILE)?;
        dir.sync(TIMINGS_FILE)
    }
}

/// Appends one history line (an island run's with its island first).
fn push_history_line(text: &mut String, island: Option<usize>, row: &HistoryRow) {
    if let Some(i) = island {
        text.push_str(&i.to_string());
        text.push(',');
    }
    text.push_str(&row.csv_line());
}
