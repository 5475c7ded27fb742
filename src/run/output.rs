//! Run directories and atomic file writes.
//!
//! A run directory holds the resolved `config.toml`, `history.csv`, the best chromosome
//! in `best.kexpr`, `summary.json`, the binary `checkpoint.zst` and, unless turned off, PNG plots. Every file is written
//! atomically (a temporary file in the same folder, flushed to disk, then renamed over the
//! target), so a run killed at any instant leaves either the old file or the new one,
//! never a truncated one. An existing run directory is refused unless `--force` is given.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::RunError;

/// Files a run writes; a folder holding any of them is a run directory.
pub const RUN_FILES: [&str; 5] = [
    "config.toml",
    "history.csv",
    "best.kexpr",
    "summary.json",
    "checkpoint.zst",
];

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

/// A run directory, checked and created.
#[derive(Clone, Debug)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// Opens `path` for a new run: refuses an existing run directory (or any non-empty
    /// folder) unless `force`, and creates the folder.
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
                .next()
                .is_some();
            if non_empty && !force {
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
        Ok(RunDir {
            path: path.to_path_buf(),
        })
    }

    /// Opens an existing run directory (to resume or plot it).
    pub fn open(path: &Path) -> Result<RunDir, RunError> {
        if !path.is_dir() {
            return Err(RunError::Output(format!(
                "{} is not a run directory",
                path.display()
            )));
        }
        Ok(RunDir {
            path: path.to_path_buf(),
        })
    }

    /// Removes temporary files left by a writer killed before its rename.
    pub fn remove_stale_temporaries(&self) {
        if let Ok(entries) = fs::read_dir(&self.path) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') && name.contains(".tmp-") {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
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
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 1);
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
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
    }
}
