//! Run directories: what a run writes where, one writer at a time, atomically, through
//! the directory's own descriptor.
//!
//! A run directory holds the resolved `config.toml`, `history.csv`, the best chromosome
//! in `best.kexpr`, `summary.json`, the binary `checkpoint.zst` and, unless turned off,
//! PNG plots. Every file is written atomically (a temporary file in the same folder,
//! flushed to disk, then renamed over the target), so a run killed at any instant leaves
//! either the old file or the new one, never a truncated one. An existing run directory is
//! refused unless `--force` is given.
//!
//! **A run or nothing.** A new run ([`RunDir::create_run`]) creates its directory, locks
//! it, and writes the marker [`INCOMPLETE_FILE`] (naming the version, the process and the
//! command) before anything else; the marker goes once the first checkpoint has landed
//! ([`RunDir::write_checkpoint_with`], the directory fsynced after its removal). A
//! directory holding the marker, whose lock is free, is a run that stopped before its
//! first checkpoint: a new run there, `--force` or not, removes its files and starts
//! afresh (one note says so, [`RunDir::note`]), and a resume is refused in one line saying
//! to run the same command again. A directory an older version left so (a `config.toml`
//! alone, besides the lock file and temporaries) is refused by a new run without
//! `--force` and by a resume, each in one line saying what happened and what to run;
//! nothing is removed, since the file may be the user's.
//!
//! **One writer at a time.** A writer (a new run, `--force` or a resume) holds an
//! exclusive `flock` on the directory's own descriptor for as long as it holds its
//! [`RunDir`], taken before anything in the directory is touched; a second writer is
//! refused in one line naming the holder's pid and host (as `/proc/locks` lists the lock,
//! or as [`LOCK_FILE`], which the holder writes, says). Unlinking the lock file, or any
//! other file, changes nothing; the OS releases the lock when the process ends, so a
//! killed run never leaves it stale. Readers (`plot`, `fly --config RUN/config.toml`)
//! take no lock.
//!
//! **The directory, not its path.** Every file of a [`RunDir`] is opened, renamed and
//! removed relative to the directory's descriptor, through one primitive
//! (`RunDir::open_at`), and before each write the directory is checked to be still the
//! one at its path (same device and inode, not removed). A run whose directory was
//! removed, moved away or replaced under it stops with one line naming the directory and
//! what happened, writing nothing into whatever now stands at the path.
//!
//! **Fault hook, for tests only.** [`fault`]: `IMMUNOOPTIDRONE_FAULT_AT=STEP` kills the
//! process at a named step before a new run's first checkpoint has landed.

pub mod fault;
mod fd;
mod lock;
mod marker;
#[cfg(test)]
mod tests;

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use self::fault::Step;
use self::fd::{gone, is_temporary, Handle, How};
use self::lock::DirLock;
pub use self::lock::LOCK_FILE;
use self::marker::Holds;
pub use self::marker::INCOMPLETE_FILE;
use super::files::{OTHER_RUN_FILES, RUN_FILES};
use crate::run::RunError;

/// Writes `bytes` to `path` atomically: temporary file, flush, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams a file to `path` atomically: `fill` writes the contents through a buffered
/// writer into a temporary file in the same folder, which is then flushed, fsynced and
/// renamed over `path`. If `fill` fails, the temporary file is removed and `path` is left
/// as it was. (By path, for a file outside any run directory; a [`RunDir`]'s files go
/// through its descriptor.)
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let tmp = dir.join(fd::temporary_name(&name));
    let result = (|| {
        let mut w = BufWriter::with_capacity(1 << 20, fs::File::create(&tmp)?);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        if let Ok(d) = fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// What the clones of a [`RunDir`] share.
#[derive(Debug)]
struct Inner {
    handle: Handle,
    /// The lock, held by a writer (`None` for a reader).
    lock: Option<DirLock>,
    /// Whether the directory holds this run's [`INCOMPLETE_FILE`].
    incomplete: AtomicBool,
    /// What the user should hear of the directory as it was found.
    note: Option<String>,
}

/// A run directory, checked and opened. Opened for a run ([`RunDir::create_run`],
/// [`RunDir::open_to_write`]), it holds the directory's lock for as long as it (or a
/// clone) lives.
#[derive(Clone, Debug)]
pub struct RunDir {
    inner: Arc<Inner>,
}

impl RunDir {
    /// Opens `path` for a new run: as [`RunDir::create`], then writes the marker
    /// [`INCOMPLETE_FILE`] before anything else of the run (an earlier run's files are
    /// removed after it); [`RunDir::write_checkpoint_with`] removes it once the first
    /// checkpoint has landed.
    pub fn create_run(path: &Path, force: bool) -> Result<RunDir, RunError> {
        RunDir::create_in(path, force, true)
    }

    /// Opens `path` to write a new directory's files (a report's; a run's is
    /// [`RunDir::create_run`]'s): creates the folder and locks it (refusing a directory
    /// another writer holds), and refuses an existing run directory (or any non-empty
    /// folder) unless `force`. With `force`, every file of the earlier run is removed
    /// (run files, timings, plots, temporaries; other files are kept). An unfinished
    /// run's directory (it holds [`INCOMPLETE_FILE`]) is cleared so with or without
    /// `force`; a `config.toml` alone (an older version's unfinished run) is refused
    /// without `force` in a line of its own.
    pub fn create(path: &Path, force: bool) -> Result<RunDir, RunError> {
        RunDir::create_in(path, force, false)
    }

    fn create_in(path: &Path, force: bool, run: bool) -> Result<RunDir, RunError> {
        let reached = |step| {
            if run {
                fault::reached(step);
            }
        };
        if path.exists() && !path.is_dir() {
            return Err(RunError::Output(format!(
                "output path {} exists and is not a directory",
                path.display()
            )));
        }
        fs::create_dir_all(path).map_err(|e| {
            RunError::Output(format!(
                "cannot create output directory {}: {e}",
                path.display()
            ))
        })?;
        reached(Step::DirCreated);
        let handle = Handle::open(path).map_err(|e| {
            RunError::Output(format!(
                "cannot open output directory {}: {e}",
                path.display()
            ))
        })?;
        let mut lock = lock::lock(&handle)?;
        let found = marker::holds(&handle).map_err(|e| {
            RunError::Output(format!(
                "cannot read output directory {}: {e}",
                path.display()
            ))
        })?;
        let (clear, note) = match found {
            Holds::Nothing => (false, None),
            Holds::Unfinished(_) => (true, Some(marker::cleared(path))),
            Holds::OldUnfinished if !force => {
                return Err(RunError::Output(marker::refuse_old_run(path)))
            }
            Holds::Files if !force => {
                return Err(RunError::Output(format!(
                    "output directory {} already exists and is not empty; pass --force to overwrite its run files, or choose another --out",
                    path.display()
                )))
            }
            Holds::OldUnfinished | Holds::Files => (true, None),
        };
        lock.name_holder(&handle)?;
        reached(Step::DirLocked);
        let dir = RunDir {
            inner: Arc::new(Inner {
                handle,
                lock: Some(lock),
                incomplete: AtomicBool::new(false),
                note,
            }),
        };
        if run {
            dir.inner
                .handle
                .write_atomic(INCOMPLETE_FILE, marker::write, || {})
                .map_err(|e| dir.failed("write", INCOMPLETE_FILE, e))?;
            dir.inner.incomplete.store(true, Ordering::SeqCst);
            reached(Step::MarkerWritten);
        }
        dir.remove_stale_temporaries();
        if clear {
            dir.remove_earlier_run(!run)?;
        }
        Ok(dir)
    }

    /// Opens an existing run directory to read it (`plot`): no lock, nothing touched
    /// (but the files written into it, through its descriptor).
    pub fn open(path: &Path) -> Result<RunDir, RunError> {
        let not_one = || RunError::Output(format!("{} is not a run directory", path.display()));
        if !path.is_dir() {
            return Err(not_one());
        }
        let handle = Handle::open(path).map_err(|_| not_one())?;
        Ok(RunDir {
            inner: Arc::new(Inner {
                handle,
                lock: None,
                incomplete: AtomicBool::new(false),
                note: None,
            }),
        })
    }

    /// Opens an existing run directory to write it (to resume it): locks it (refusing a
    /// directory another run holds), refuses an unfinished run's directory (which has no
    /// checkpoint to resume from) in one line saying what to run instead, then removes
    /// temporary files left by a writer killed before its rename.
    pub fn open_to_write(path: &Path) -> Result<RunDir, RunError> {
        let RunDir { inner } = RunDir::open(path)?;
        let Inner { handle, .. } = Arc::into_inner(inner).expect("just opened");
        let mut lock = lock::lock(&handle)?;
        match marker::holds(&handle) {
            Ok(Holds::Unfinished(command)) => {
                return Err(RunError::Other(marker::refuse_resume(
                    path,
                    command.as_deref(),
                )))
            }
            Ok(Holds::OldUnfinished) => {
                return Err(RunError::Other(marker::refuse_old_resume(path)))
            }
            _ => {}
        }
        lock.name_holder(&handle)?;
        let dir = RunDir {
            inner: Arc::new(Inner {
                handle,
                lock: Some(lock),
                incomplete: AtomicBool::new(false),
                note: None,
            }),
        };
        dir.remove_stale_temporaries();
        Ok(dir)
    }

    /// Whether this process holds the directory's lock.
    pub fn is_locked(&self) -> bool {
        self.inner.lock.is_some()
    }

    /// Whether the directory holds this run's [`INCOMPLETE_FILE`] (its first checkpoint
    /// has not landed yet).
    pub fn is_incomplete(&self) -> bool {
        self.inner.incomplete.load(Ordering::SeqCst)
    }

    /// What the user should hear of the directory as it was found (that an unfinished
    /// run's files were cleared), if anything.
    pub fn note(&self) -> Option<&str> {
        self.inner.note.as_deref()
    }

    /// Removes temporary files left by a writer killed before its rename (only where
    /// this process holds the lock, so no live writer's file is touched).
    pub fn remove_stale_temporaries(&self) {
        if !self.is_locked() {
            return;
        }
        let h = &self.inner.handle;
        for name in h.names().unwrap_or_default() {
            if is_temporary(&name) {
                let _ = h.remove(&name);
            }
        }
    }

    /// Removes every file an earlier run left here (for `--force`, and in an unfinished
    /// run's directory), its marker too if `marker`.
    fn remove_earlier_run(&self, marker: bool) -> Result<(), RunError> {
        let marker = marker.then_some(&INCOMPLETE_FILE);
        for name in RUN_FILES.iter().chain(&OTHER_RUN_FILES).chain(marker) {
            self.inner.handle.remove(name).map_err(|e| {
                RunError::Output(format!(
                    "cannot remove {} of the earlier run: {e}",
                    self.file(name).display()
                ))
            })?;
        }
        Ok(())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        self.inner.handle.path()
    }

    /// The path of one of its files (to name it; reading and writing go through the
    /// directory's descriptor: [`RunDir::open_read`], [`RunDir::write`] and the rest).
    pub fn file(&self, name: &str) -> PathBuf {
        self.path().join(name)
    }

    /// Opens the file `name` relative to the directory's descriptor: the one primitive
    /// every file access of a run directory goes through (a write checks first that the
    /// directory is still the one at its path).
    fn open_at(&self, name: &str, how: How) -> io::Result<fs::File> {
        self.inner.handle.open_at(name, how)
    }

    /// The error of an operation on the file `name`: the directory's own line where it
    /// is gone or replaced, else `cannot WHAT FILE: CAUSE`.
    fn failed(&self, what: &str, name: &str, e: io::Error) -> RunError {
        // A write into a directory removed under it fails as any other: say why.
        let e = match (gone(&e), self.inner.handle.check()) {
            (None, Err(g)) if gone(&g).is_some() => g,
            _ => e,
        };
        match gone(&e) {
            Some(g) => RunError::Output(g.to_string()),
            // A file the run made vanished: the directory is being emptied under it (as
            // `rm -rf` does, files first) or tampered with.
            None if e.kind() == io::ErrorKind::NotFound => RunError::Output(format!(
                "run directory {}: files in it were removed while this run was writing its {name}; the run stops here",
                self.path().display()
            )),
            None => RunError::Output(format!("cannot {what} {}: {e}", self.file(name).display())),
        }
    }

    /// Writes one file atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), RunError> {
        self.write_with(name, |w| w.write_all(bytes))
    }

    /// Streams one file atomically, never holding it whole: `fill` writes it into a
    /// temporary file of the directory, which is flushed, fsynced and renamed over
    /// `name`, the directory fsynced after. If `fill` fails, the temporary file is
    /// removed and the file is left as it was.
    pub fn write_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), RunError> {
        self.inner
            .handle
            .write_atomic(name, fill, || {})
            .map_err(|e| self.failed("write", name, e))
    }

    /// Streams the checkpoint `name` atomically, as [`RunDir::write_with`]; the first to
    /// land completes the directory ([`RunDir::mark_complete`]). The fault hook's steps
    /// `checkpoint-temporary` and `checkpoint-renamed` are on this path.
    pub fn write_checkpoint_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), RunError> {
        let first = self.is_incomplete();
        self.inner
            .handle
            .write_atomic(name, fill, || {
                if first {
                    fault::reached(Step::CheckpointTemporary);
                }
            })
            .map_err(|e| self.failed("write", name, e))?;
        if first {
            fault::reached(Step::CheckpointRenamed);
            self.mark_complete()?;
        }
        Ok(())
    }

    /// Removes this run's [`INCOMPLETE_FILE`] and fsyncs the directory: the run has a
    /// checkpoint to resume from. Nothing where the marker is already gone.
    pub fn mark_complete(&self) -> Result<(), RunError> {
        if !self.is_incomplete() {
            return Ok(());
        }
        let h = &self.inner.handle;
        h.check()
            .and_then(|()| h.remove(INCOMPLETE_FILE))
            .and_then(|()| h.sync())
            .map_err(|e| self.failed("remove", INCOMPLETE_FILE, e))?;
        self.inner.incomplete.store(false, Ordering::SeqCst);
        Ok(())
    }

    /// Appends `bytes` to the file `name` (which must exist) in one write. Not fsynced:
    /// a crash may lose what was appended since the last atomic write of the run (its
    /// checkpoint), which a resume writes again.
    pub fn append(&self, name: &str, bytes: &[u8]) -> Result<(), RunError> {
        self.open_at(name, How::Append)
            .and_then(|mut f| f.write_all(bytes))
            .map_err(|e| self.failed("append to", name, e))
    }

    /// Opens the file `name` to read it, relative to the directory's descriptor.
    pub fn open_read(&self, name: &str) -> std::io::Result<std::fs::File> {
        self.open_at(name, How::Read)
    }

    /// Makes what was appended to the file `name` durable (fsync).
    pub fn sync(&self, name: &str) -> Result<(), RunError> {
        self.open_at(name, How::Update)
            .and_then(|f| f.sync_data())
            .map_err(|e| self.failed("sync", name, e))
    }

    /// Cuts the file `name` (which must exist) to `len` bytes, and fsyncs it.
    pub fn truncate(&self, name: &str, len: u64) -> Result<(), RunError> {
        self.open_at(name, How::Update)
            .and_then(|f| f.set_len(len).and_then(|()| f.sync_all()))
            .map_err(|e| self.failed("truncate", name, e))
    }
}

/// A fresh directory under `runs/` for a run without `--out`:
/// `runs/<algorithm>-seed<seed>-<UTC date>-<time>`, with a suffix if taken.
pub fn default_run_dir(algorithm: &str, seed: u64) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let (y, m, d) = civil_from_days(days);
    let stamp = format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    );
    let base = PathBuf::from("runs").join(format!("{algorithm}-seed{seed}-{stamp}"));
    let mut p = base.clone();
    let mut k = 2;
    while p.exists() {
        p = PathBuf::from(format!("{}-{k}", base.display()));
        k += 1;
    }
    p
}

/// Year, month and day of a count of days since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}
