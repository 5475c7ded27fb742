//! One writer per run directory: an exclusive `flock` on the directory's own descriptor,
//! so that neither unlinking [`LOCK_FILE`] nor anything else done to the directory's
//! entries lets a second writer in. [`LOCK_FILE`] only names the holder (`pid N on
//! HOST`) for a second writer's refusal; it is locked too, as older versions lock it, so
//! that a writer of either version refuses the other.

use std::fs::{File, TryLockError};
use std::io::{self, Write};
use std::os::unix::fs::MetadataExt;
use std::path::Path;

use super::fd::{Handle, How};
use crate::run::RunError;

/// The file naming a run directory's writer (its pid and host; it is kept between runs).
pub const LOCK_FILE: &str = ".immunooptidrone.lock";

/// The lock of a run directory, held until dropped (with the [`Handle`] whose descriptor
/// it locks).
#[derive(Debug)]
pub(super) struct DirLock {
    /// [`LOCK_FILE`], locked as older versions lock it.
    file: Option<File>,
}

/// Locks the directory `handle` opens for this process, or refuses in one line naming
/// the holder. Nothing is written: [`DirLock::name_holder`] does that, once the caller
/// has checked what the directory holds.
pub(super) fn lock(handle: &Handle) -> Result<DirLock, RunError> {
    let cannot = |e: io::Error| {
        RunError::Output(format!(
            "cannot lock run directory {}: {e}",
            handle.path().display()
        ))
    };
    match handle.file().try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => return Err(in_use(handle, handle.file())),
        Err(TryLockError::Error(e)) => return Err(cannot(e)),
    }
    // The directory may have been replaced between its opening and its lock.
    handle
        .check()
        .map_err(|e| RunError::Output(e.to_string()))?;
    // An older version's writer locks the lock file alone.
    let file = match handle.open_at(LOCK_FILE, How::Update) {
        Ok(f) => Some(f),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(cannot(e)),
    };
    if let Some(f) = &file {
        match f.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(in_use(handle, f)),
            Err(TryLockError::Error(e)) => return Err(cannot(e)),
        }
    }
    Ok(DirLock { file })
}

impl DirLock {
    /// Writes this process's pid and host into [`LOCK_FILE`] (created if missing), for
    /// the message of a second writer.
    pub(super) fn name_holder(&mut self, handle: &Handle) -> Result<(), RunError> {
        let cannot = |e: io::Error| {
            RunError::Output(format!(
                "cannot write lock file {}: {e}",
                handle.path().join(LOCK_FILE).display()
            ))
        };
        if self.file.is_none() {
            let f = handle.open_at(LOCK_FILE, How::Keep).map_err(cannot)?;
            // (An older version's writer that made it since is refused by the directory's
            // lock only where it is of this version; the lock file's is best effort.)
            let _ = f.try_lock();
            self.file = Some(f);
        }
        let f = self.file.as_mut().expect("opened");
        let holder = format!("pid {} on {}\n", std::process::id(), host());
        let _ = f.set_len(0).and_then(|()| f.write_all(holder.as_bytes()));
        Ok(())
    }
}

/// The refusal of a second writer of the directory `handle` opens, whose lock on
/// `locked` (the directory, or an older version's lock file) is held: it names the
/// holder as the system's table of locks gives it, or as [`LOCK_FILE`] does.
fn in_use(handle: &Handle, locked: &File) -> RunError {
    let dir = handle.path();
    let listed = || locked.metadata().ok().and_then(|m| listed_holder(&m));
    // The holder writes its pid and host just after locking: give it a moment. Until it
    // has, the file may be empty, or still name an earlier holder that has ended (the
    // file outlives its holders; the lock does not).
    let mut holder = listed().unwrap_or_default();
    for _ in 0..400 {
        if !holder.is_empty() {
            break;
        }
        let named = handle
            .open_at(LOCK_FILE, How::Read)
            .and_then(io::read_to_string)
            .unwrap_or_default()
            .trim()
            .to_string();
        if !named.is_empty() && !names_an_ended_process(&named) {
            holder = named;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
        holder = listed().unwrap_or_default();
    }
    if holder.is_empty() {
        holder = "a process that has not said which".into();
    }
    RunError::Output(format!(
        "run directory {} is in use by another run ({holder}); wait for it to end, or choose another directory",
        dir.display()
    ))
}

/// The holder of the `flock` on the file of `meta`, as `/proc/locks` lists it (`pid N on
/// HOST`, this host), where the system has that table.
fn listed_holder(meta: &std::fs::Metadata) -> Option<String> {
    let table = std::fs::read_to_string("/proc/locks").ok()?;
    let dev = meta.dev() as rustix::fs::Dev;
    let id = format!(
        "{:02x}:{:02x}:{}",
        rustix::fs::major(dev),
        rustix::fs::minor(dev),
        meta.ino()
    );
    let pid = held_in(&table, &id)?;
    Some(format!("pid {pid} on {}", host()))
}

/// The pid holding a `FLOCK` on the file `id` (`MAJOR:MINOR:INODE`, hex device numbers)
/// in a `/proc/locks` table; a waiter's `->` line is no holder.
fn held_in(table: &str, id: &str) -> Option<u32> {
    table.lines().find_map(|line| {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.as_slice() {
            [_, "FLOCK", _, _, pid, file, ..] if *file == id => pid.parse().ok(),
            _ => None,
        }
    })
}

/// Whether a lock file's `pid N on HOST` names a process of this machine that has ended
/// (known only where `/proc` lists processes; elsewhere, never).
pub(super) fn names_an_ended_process(holder: &str) -> bool {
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

/// This machine's name.
pub(super) fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "an unnamed host".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_of_locks_names_the_holder() {
        let table = "1: FLOCK  ADVISORY  WRITE 8477 fe:00:5481027 0 EOF\n\
                     1: -> FLOCK  ADVISORY  WRITE 9000 fe:00:77 0 EOF\n\
                     2: POSIX  ADVISORY  WRITE 8433 fe:00:77 0 EOF\n\
                     3: FLOCK  ADVISORY  WRITE 8401 fe:00:77 0 EOF\n";
        assert_eq!(held_in(table, "fe:00:5481027"), Some(8477));
        assert_eq!(held_in(table, "fe:00:77"), Some(8401));
        assert_eq!(held_in(table, "fe:01:77"), None);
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
}
