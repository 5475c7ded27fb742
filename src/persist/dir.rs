//! Run directories and atomic file writes.
//!
//! A run directory holds the resolved `config.toml`, `history.csv`, the best chromosome
//! in `best.kexpr`, `summary.json`, the binary `checkpoint.zst` and, unless turned off, PNG plots. Every file is written
//! atomically (a temporary file in the same folder, flushed to disk, then renamed over the
//! target), so a run killed at any instant leaves either the old file or the new one,
//! never a truncated one. An existing run directory is refused unless `--force` is given.
//!
//! One writer at a time: a run (new, `--force` or resumed) holds an exclusive advisory
//! lock on [`LOCK_FILE`] in its directory for as long as it holds its [`RunDir`], taken
//! before anything in the directory is touched; a second writer is refused in one line
//! naming the holder's pid and host. The OS releases the lock when the process ends, so
//! a killed run never leaves it stale. Readers (`plot`) take no lock.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::files::{OTHER_RUN_FILES, RUN_FILES};
use crate::run::RunError;

/// The lock file of a run directory (it holds the holder's pid and host; it is kept
/// between runs).
pub const LOCK_FILE: &str = ".immunooptidrone.lock";

/// Writes `bytes` to `path` atomically: temporary file, flush, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams a file to `path` atomically: `fill` writes the contents through a buffered
/// writer into a temporary file in the same folder, which is then flushed, fsynced and
/// renamed over `path`. If `fill` fails, the temporary file is removed and `path` is left
/// as it was.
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
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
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

/// An exclusive lock on a run directory's [`LOCK_FILE`], released when dropped.
#[derive(Debug)]
struct DirLock {
    _file: fs::File,
}

/// Locks the run directory `dir` (which exists) for this process, or refuses in one line
/// naming the holder.
fn lock(dir: &Path) -> Result<DirLock, RunError> {
    let p = dir.join(LOCK_FILE);
    let mut file = fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&p)
        .map_err(|e| RunError::Output(format!("cannot open lock file {}: {e}", p.display())))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(fs::TryLockError::WouldBlock) => return Err(in_use(dir)),
        Err(fs::TryLockError::Error(e)) => {
            return Err(RunError::Output(format!(
                "cannot lock {}: {e}",
                p.display()
            )))
        }
    }
    // Who holds it, for the message of a second writer.
    let holder = format!("pid {} on {}\n", std::process::id(), host());
    let _ = file
        .set_len(0)
        .and_then(|()| file.write_all(holder.as_bytes()));
    Ok(DirLock { _file: file })
}

/// The refusal of a second writer of `dir`, naming the holder written in its lock file.
fn in_use(dir: &Path) -> RunError {
    let p = dir.join(LOCK_FILE);
    // The holder writes its pid and host just after locking: give it a moment. Until it
    // has, the file may be empty, or still name an earlier holder that has ended (the
    // file outlives its holders; the lock does not).
    let mut holder = String::new();
    for _ in 0..400 {
        holder = fs::read_to_string(&p)
            .unwrap_or_default()
            .trim()
            .to_string();
        if !holder.is_empty() && !names_an_ended_process(&holder) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    if holder.is_empty() {
        holder = "a process that has not said which".into();
    }
    RunError::Output(format!(
        "run directory {} is in use by another run ({holder}); wait for it to end, or choose another directory",
        dir.display()
    ))
}

/// Whether a lock file's `pid N on HOST` names a process of this machine that has ended
/// (known only where `/proc` lists processes; elsewhere, never).
fn names_an_ended_process(holder: &str) -> bool {
    let Some((pid, on)) = holder
        .strip_prefix("pid ")
        .and_then(|rest| rest.split_once(" on "))
    else {
        return false;
    };
    let proc = Path::new("/proc");
    on == host()
        && pid.parse::<u32>().is_ok()
        && proc.join("self").exists()
        && !proc.join(pid).exists()
}

/// Whether another process holds the lock of `dir` (its refusal if so).
fn held_elsewhere(dir: &Path) -> Option<RunError> {
    let file = fs::File::open(dir.join(LOCK_FILE)).ok()?;
    match file.try_lock() {
        Err(fs::TryLockError::WouldBlock) => Some(in_use(dir)),
        _ => None,
    }
}

/// This machine's name.
fn host() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "an unnamed host".into())
}

/// A run directory, checked and created. Opened for a run ([`RunDir::create`],
/// [`RunDir::open_to_write`]), it holds the directory's lock for as long as it (or a
/// clone) lives.
#[derive(Clone, Debug)]
pub struct RunDir {
    path: PathBuf,
    lock: Option<Arc<DirLock>>,
}

impl RunDir {
    /// Opens `path` for a new run: refuses an existing run directory (or any non-empty
    /// folder) unless `force`, creates the folder and locks it (refusing a directory
    /// another run holds). With `force`, every file of the earlier run is removed
    /// (run files, timings, plots, temporaries; other files are kept).
    pub fn create(path: &Path, force: bool) -> Result<RunDir, RunError> {
        if path.exists() {
            if !path.is_dir() {
                return Err(RunError::Output(format!(
                    "output path {} exists and is not a directory",
                    path.display()
                )));
            }
            let non_empty = fs::read_dir(path)
                .map_err(|e| {
                    RunError::Output(format!(
                        "cannot read output directory {}: {e}",
                        path.display()
                    ))
                })?
                .flatten()
                .any(|e| e.file_name() != LOCK_FILE);
            if non_empty && !force {
                if let Some(e) = held_elsewhere(path) {
                    return Err(e);
                }
                return Err(RunError::Output(format!(
                    "output directory {} already exists and is not empty; pass --force to overwrite its run files, or choose another --out",
                    path.display()
                )));
            }
        }
        fs::create_dir_all(path).map_err(|e| {
            RunError::Output(format!(
                "cannot create output directory {}: {e}",
                path.display()
            ))
        })?;
        let dir = RunDir {
            path: path.to_path_buf(),
            lock: Some(Arc::new(lock(path)?)),
        };
        dir.remove_stale_temporaries();
        if force {
            dir.remove_earlier_run()?;
        }
        Ok(dir)
    }

    /// Opens an existing run directory to read it (`plot`): no lock, nothing touched.
    pub fn open(path: &Path) -> Result<RunDir, RunError> {
        if !path.is_dir() {
            return Err(RunError::Output(format!(
                "{} is not a run directory",
                path.display()
            )));
        }
        Ok(RunDir {
            path: path.to_path_buf(),
            lock: None,
        })
    }

    /// Opens an existing run directory to write it (to resume it): locks it (refusing a
    /// directory another run holds), then removes temporary files left by a writer
    /// killed before its rename.
    pub fn open_to_write(path: &Path) -> Result<RunDir, RunError> {
        let mut dir = RunDir::open(path)?;
        dir.lock = Some(Arc::new(lock(path)?));
        dir.remove_stale_temporaries();
        Ok(dir)
    }

    /// Whether this process holds the directory's lock.
    pub fn is_locked(&self) -> bool {
        self.lock.is_some()
    }

    /// Removes temporary files left by a writer killed before its rename (only where
    /// this process holds the lock, so no live writer's file is touched).
    pub fn remove_stale_temporaries(&self) {
        if !self.is_locked() {
            return;
        }
        if let Ok(entries) = fs::read_dir(&self.path) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') && name.contains(".tmp-") {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
    }

    /// Removes every file an earlier run left here (for `--force`).
    fn remove_earlier_run(&self) -> Result<(), RunError> {
        for name in RUN_FILES.iter().chain(&OTHER_RUN_FILES) {
            let p = self.file(name);
            match fs::remove_file(&p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(RunError::Output(format!(
                        "cannot remove {} of the earlier run: {e}",
                        p.display()
                    )))
                }
            }
        }
        Ok(())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path of one of its files.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Writes one file atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), RunError> {
        let p = self.file(name);
        write_atomic(&p, bytes)
            .map_err(|e| RunError::Output(format!("cannot write {}: {e}", p.display())))
    }

    /// Streams one file atomically (see [`write_atomic_with`]), never holding it whole.
    pub fn write_with(
        &self,
        name: &str,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), RunError> {
        let p = self.file(name);
        write_atomic_with(&p, fill)
            .map_err(|e| RunError::Output(format!("cannot write {}: {e}", p.display())))
    }

    /// Appends `bytes` to one file (which exists), in one write; not synced (see
    /// [`RunDir::sync`]).
    pub fn append(&self, name: &str, bytes: &[u8]) -> Result<(), RunError> {
        let p = self.file(name);
        fs::OpenOptions::new()
            .append(true)
            .open(&p)
            .and_then(|mut f| f.write_all(bytes))
            .map_err(|e| RunError::Output(format!("cannot append to {}: {e}", p.display())))
    }

    /// Cuts one file back to its first `len` bytes.
    pub fn truncate(&self, name: &str, len: u64) -> Result<(), RunError> {
        let p = self.file(name);
        fs::OpenOptions::new()
            .write(true)
            .open(&p)
            .and_then(|f| f.set_len(len).and_then(|()| f.sync_all()))
            .map_err(|e| RunError::Output(format!("cannot cut back {}: {e}", p.display())))
    }

    /// Makes what was appended to one file durable.
    pub fn sync(&self, name: &str) -> Result<(), RunError> {
        let p = self.file(name);
        fs::OpenOptions::new()
            .append(true)
            .open(&p)
            .and_then(|f| f.sync_data())
            .map_err(|e| RunError::Output(format!("cannot sync {}: {e}", p.display())))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_435), (2025, 12, 13));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn streamed_writes_are_atomic() {
        let t = tempfile::tempdir().unwrap();
        let d = RunDir::create(&t.path().join("run"), false).unwrap();
        d.write_with("big.bin", |w| {
            for i in 0..1000u32 {
                w.write_all(&i.to_le_bytes())?;
            }
            Ok(())
        })
        .unwrap();
        let full = fs::read(d.file("big.bin")).unwrap();
        assert_eq!(full.len(), 4000);
        assert_eq!(&full[3996..], &999u32.to_le_bytes());
        // A writer failing half-way leaves the old file and no temporary behind.
        let e = d
            .write_with("big.bin", |w| {
                w.write_all(b"partial")?;
                Err(std::io::Error::other("disk on fire"))
            })
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cannot write") && e.contains("disk on fire"),
            "{e}"
        );
        assert_eq!(fs::read(d.file("big.bin")).unwrap(), full);
        assert_eq!(names(d.path()), ["big.bin"]);
    }

    #[test]
    fn existing_directories_are_refused_without_force() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("run");
        RunDir::create(&d, false)
            .unwrap()
            .write("history.csv", b"old")
            .unwrap();
        let e = RunDir::create(&d, false).unwrap_err().to_string();
        assert!(e.contains("--force"), "{e}");
        assert_eq!(fs::read(d.join("history.csv")).unwrap(), b"old");
        RunDir::create(&d, true)
            .unwrap()
            .write("history.csv", b"new")
            .unwrap();
        assert_eq!(fs::read(d.join("history.csv")).unwrap(), b"new");
        // No temporary files are left behind.
        assert_eq!(names(&d), ["history.csv"]);
    }

    /// The files of a folder but its lock file, sorted.
    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n != LOCK_FILE)
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_lock_file_naming_an_ended_process_is_stale() {
        // A shell that prints its pid and ends: by the time its output is read, the pid
        // names an ended process.
        let out = std::process::Command::new("sh")
            .args(["-c", "echo $$"])
            .output()
            .unwrap();
        let ended: u32 = String::from_utf8(out.stdout)
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        let here = host();
        assert!(!names_an_ended_process(&format!(
            "pid {} on {here}",
            std::process::id()
        )));
        assert!(!names_an_ended_process(&format!(
            "pid {ended} on elsewhere"
        )));
        assert!(!names_an_ended_process("a process that has not said which"));
        if Path::new("/proc/self").exists() {
            assert!(names_an_ended_process(&format!("pid {ended} on {here}")));
        }
    }

    #[test]
    fn a_second_writer_is_refused_naming_the_holder() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("run");
        let first = RunDir::create(&p, false).unwrap();
        first.write("config.toml", b"seed = 1").unwrap();
        first.write("x.tmp", b"mine").unwrap();
        fs::write(p.join(".checkpoint.zst.tmp-1"), b"in flight").unwrap();
        let me = format!("pid {} on ", std::process::id());
        for e in [
            RunDir::create(&p, true).unwrap_err(),
            RunDir::create(&p, false).unwrap_err(),
            RunDir::open_to_write(&p).unwrap_err(),
        ] {
            let e = e.to_string();
            assert!(
                e.contains("is in use by another run") && e.contains(&me),
                "{e}"
            );
        }
        // Nothing of the live run was touched; a reader needs no lock.
        assert!(p.join(".checkpoint.zst.tmp-1").exists());
        assert_eq!(fs::read(p.join("config.toml")).unwrap(), b"seed = 1");
        assert!(!RunDir::open(&p).unwrap().is_locked());
        // A clone holds the lock too; once every holder is gone, the next writer gets it.
        let clone = first.clone();
        drop(first);
        assert!(RunDir::open_to_write(&p).is_err());
        drop(clone);
        let again = RunDir::open_to_write(&p).unwrap();
        assert!(!p.join(".checkpoint.zst.tmp-1").exists());
        drop(again);
        // --force removes the earlier run's files (plots too), keeping the others.
        for f in ["history.csv", "fitness.png", "top.kexpr", "notes.txt"] {
            fs::write(p.join(f), b"old").unwrap();
        }
        RunDir::create(&p, true).unwrap();
        assert_eq!(names(&p), ["notes.txt", "x.tmp"]);
    }
}
