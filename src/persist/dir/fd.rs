//! A run directory's own descriptor, and every file operation of a [`super::RunDir`]
//! relative to it: files are opened by [`Handle::open_at`] (the one primitive every
//! read and write goes through), renamed by `renameat` and removed by `unlinkat` in the
//! directory the descriptor names, never by path. Before anything is written, the
//! directory is checked to be still the one at its path ([`Handle::check`]: the path's
//! device and inode are the descriptor's, and the directory has not been removed), so a
//! run whose directory was removed or replaced under it stops, writing nothing into
//! whatever now stands at the path.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use rustix::fs::{AtFlags, Mode, OFlags};

/// How [`Handle::open_at`] opens a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum How {
    /// To read it.
    Read,
    /// To read and write it, as it is (it must exist).
    Update,
    /// To read and write it, created if missing, kept as it is (the lock file).
    Keep,
    /// To write it afresh: created, or emptied (a temporary).
    Fresh,
    /// To append to it (it must exist: a run never makes again a file removed under it,
    /// which would keep `rm -rf` from removing the directory).
    Append,
}

impl How {
    fn flags(self) -> OFlags {
        // A write never follows a symbolic link out of the directory.
        let base = match self {
            How::Read => OFlags::CLOEXEC,
            _ => OFlags::CLOEXEC | OFlags::NOFOLLOW,
        };
        base | match self {
            How::Read => OFlags::RDONLY,
            How::Update => OFlags::RDWR,
            How::Keep => OFlags::RDWR | OFlags::CREATE,
            How::Fresh => OFlags::WRONLY | OFlags::CREATE | OFlags::TRUNC,
            How::Append => OFlags::WRONLY | OFlags::APPEND,
        }
    }

    fn writes(self) -> bool {
        self != How::Read
    }
}

/// The directory is no longer the one at its path: the message, carried in an
/// [`io::Error`] so that the callers' messages can give it alone.
#[derive(Debug)]
pub(super) struct Gone(pub(super) String);

impl std::fmt::Display for Gone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Gone {}

/// The [`Gone`] an error carries, if it does.
pub(super) fn gone(e: &io::Error) -> Option<&Gone> {
    e.get_ref().and_then(|inner| inner.downcast_ref::<Gone>())
}

/// An open directory: its path and its descriptor.
#[derive(Debug)]
pub(super) struct Handle {
    path: PathBuf,
    dir: File,
}

impl Handle {
    /// Opens the directory at `path` (which must be one).
    pub(super) fn open(path: &Path) -> io::Result<Handle> {
        let dir = File::from(rustix::fs::open(
            path,
            OFlags::RDONLY | OFlags::DIRECTORY | OFlags::CLOEXEC,
            Mode::empty(),
        )?);
        Ok(Handle {
            path: path.to_path_buf(),
            dir,
        })
    }

    /// The path it was opened at.
    pub(super) fn path(&self) -> &Path {
        &self.path
    }

    /// The descriptor (to lock it).
    pub(super) fn file(&self) -> &File {
        &self.dir
    }

    /// Whether the directory is still the one at its path: `Err(Gone)` naming the
    /// directory and what happened to it where it is not.
    pub(super) fn check(&self) -> io::Result<()> {
        let mine = self.dir.metadata()?;
        let removed = mine.nlink() == 0;
        let at = std::fs::metadata(&self.path);
        let (what, then) = match &at {
            Ok(m) if m.dev() == mine.dev() && m.ino() == mine.ino() => {
                if !removed {
                    return Ok(());
                }
                // Removed, its entry not yet gone from the path (the kernel clears the
                // link count first): the path names no other directory.
                ("was removed", "; the run stops here")
            }
            Ok(_) if removed => (
                "was removed",
                ", and another directory made at its path; the run stops here, writing nothing into that one",
            ),
            Ok(_) => (
                "was moved away",
                ", and something else now stands at its path; the run stops here, writing nothing into it",
            ),
            Err(e) if e.kind() == io::ErrorKind::NotFound && removed => {
                ("was removed", "; the run stops here")
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                ("was moved away", "; the run stops here, writing nothing more")
            }
            Err(e) => {
                return Err(io::Error::other(Gone(format!(
                    "cannot check run directory {}: {e}",
                    self.path.display()
                ))))
            }
        };
        Err(io::Error::other(Gone(format!(
            "run directory {} {what} while this run was writing it{then}",
            self.path.display()
        ))))
    }

    /// Opens the file `name` of the directory as `how` says, relative to its descriptor;
    /// a write first checks that the directory is still the one at its path
    /// ([`Handle::check`]). Every file access of a run directory goes through here.
    pub(super) fn open_at(&self, name: &str, how: How) -> io::Result<File> {
        plain(name)?;
        if how.writes() {
            self.check()?;
        }
        Ok(File::from(rustix::fs::openat(
            &self.dir,
            name,
            how.flags(),
            Mode::from_raw_mode(0o666),
        )?))
    }

    /// Renames `from` over `to`, both in the directory.
    pub(super) fn rename(&self, from: &str, to: &str) -> io::Result<()> {
        plain(from)?;
        plain(to)?;
        Ok(rustix::fs::renameat(&self.dir, from, &self.dir, to)?)
    }

    /// Removes the file `name` (`Ok` where there is none).
    pub(super) fn remove(&self, name: &str) -> io::Result<()> {
        plain(name)?;
        match rustix::fs::unlinkat(&self.dir, name, AtFlags::empty()) {
            Ok(()) => Ok(()),
            Err(e) if e == rustix::io::Errno::NOENT => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    /// Flushes the directory's entries to disk.
    pub(super) fn sync(&self) -> io::Result<()> {
        self.dir.sync_all()
    }

    /// The names in the directory ("." and ".." left out).
    pub(super) fn names(&self) -> io::Result<Vec<String>> {
        let mut out = Vec::new();
        for entry in rustix::fs::Dir::read_from(&self.dir)? {
            let name = entry?.file_name().to_string_lossy().into_owned();
            if name != "." && name != ".." {
                out.push(name);
            }
        }
        out.sort();
        Ok(out)
    }

    /// Streams the file `name` atomically: `fill` writes it through a buffered writer into
    /// a temporary file in the directory, which is flushed, fsynced and, once `between`
    /// has been called, renamed over `name`; the directory is then fsynced. If anything
    /// fails, the temporary file is removed and `name` is left as it was.
    pub(super) fn write_atomic(
        &self,
        name: &str,
        fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
        between: impl FnOnce(),
    ) -> io::Result<()> {
        plain(name)?;
        let tmp = temporary_name(name);
        let result = (|| {
            let mut w = BufWriter::with_capacity(1 << 20, self.open_at(&tmp, How::Fresh)?);
            fill(&mut w)?;
            let f = w.into_inner().map_err(|e| e.into_error())?;
            f.sync_all()?;
            drop(f);
            between();
            self.check()?;
            self.rename(&tmp, name)?;
            let _ = self.sync();
            Ok(())
        })();
        if result.is_err() {
            let _ = self.remove(&tmp);
        }
        result
    }
}

/// The temporary file a write of `name` goes through: `.NAME.tmp-PID`.
pub(super) fn temporary_name(name: &str) -> String {
    format!(".{name}.tmp-{}", std::process::id())
}

/// Whether `name` is a temporary file of some writer ([`temporary_name`]).
pub(super) fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Refuses a name that is not one plain file name in the directory.
fn plain(name: &str) -> io::Result<()> {
    if name.is_empty() || name == "." || name == ".." || name.contains('/') || name.contains('\0') {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{name:?} is not a file name in the run directory"),
        ));
    }
    Ok(())
}
