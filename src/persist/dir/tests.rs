//! The run directory's unit tests: atomic writes, refusals, the marker of an unfinished
//! run, the lock on the directory itself, and writes through its descriptor.

use std::io::Read;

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
    // A name is one file of the directory, never a path out of it.
    for bad in ["../escape", "a/b", "", ".."] {
        assert!(d.write(bad, b"x").is_err(), "{bad:?}");
    }
    assert!(!t.path().join("escape").exists());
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
        RunDir::create_run(&p, true).unwrap_err(),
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

#[test]
fn the_lock_is_on_the_directory_not_on_the_lock_file() {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("run");
    let live = RunDir::create_run(&p, false).unwrap();
    live.write("config.toml", b"seed = 1").unwrap();
    let me = format!("(pid {} on ", std::process::id());
    // Unlinked, or replaced by a file naming nobody: the lock is where it was, and the
    // refusal still names the holder (as the system's table of locks lists it).
    fs::remove_file(p.join(LOCK_FILE)).unwrap();
    for _ in 0..2 {
        for e in [
            RunDir::create_run(&p, true).unwrap_err(),
            RunDir::open_to_write(&p).unwrap_err(),
        ] {
            let e = e.to_string();
            assert!(e.contains("is in use by another run"), "{e}");
            if Path::new("/proc/locks").exists() {
                assert!(e.contains(&me), "{e}");
            }
        }
        fs::write(p.join(LOCK_FILE), b"").unwrap();
    }
    assert_eq!(fs::read(p.join("config.toml")).unwrap(), b"seed = 1");
    drop(live);
    let next = RunDir::open_to_write(&p);
    assert!(next.is_err(), "an unfinished run is no run to resume");
    RunDir::create_run(&p, false).unwrap();
}

#[test]
fn a_new_run_is_marked_until_its_first_checkpoint_lands() {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("run");
    let d = RunDir::create_run(&p, false).unwrap();
    assert!(d.is_incomplete() && d.note().is_none());
    let text = fs::read_to_string(p.join(INCOMPLETE_FILE)).unwrap();
    assert!(
        text.contains(&format!(
            "version: immunooptidrone {}",
            env!("CARGO_PKG_VERSION")
        )) && text.contains(&format!("pid: {} on ", std::process::id())),
        "{text}"
    );
    d.write("config.toml", b"seed = 1").unwrap();
    d.write("checkpoint.zst", b"not through the checkpoint path")
        .unwrap();
    assert!(
        p.join(INCOMPLETE_FILE).exists(),
        "only a checkpoint lands it"
    );
    let failed = d.write_checkpoint_with("checkpoint.zst", |w| {
        w.write_all(b"half")?;
        Err(io::Error::other("disk on fire"))
    });
    assert!(failed.is_err() && d.is_incomplete());
    assert!(p.join(INCOMPLETE_FILE).exists(), "a failed one does not");
    d.write_checkpoint_with("checkpoint.zst", |w| w.write_all(b"ck"))
        .unwrap();
    assert!(!d.is_incomplete());
    assert_eq!(names(&p), ["checkpoint.zst", "config.toml"]);
    // A report's directory is never marked.
    let r = RunDir::create(&t.path().join("report"), false).unwrap();
    assert!(!r.is_incomplete());
    assert!(names(r.path()).is_empty());
}

#[test]
fn an_unfinished_run_is_started_afresh_and_never_resumed() {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("run");
    let d = RunDir::create_run(&p, false).unwrap();
    d.write("config.toml", b"seed = 1").unwrap();
    d.write("history.csv", b"rows").unwrap();
    fs::write(p.join("notes.txt"), b"mine").unwrap();
    fs::write(p.join(".history.csv.tmp-999999"), b"half").unwrap();
    // Its lock held, it is in use, as any run's.
    let e = RunDir::create_run(&p, false).unwrap_err().to_string();
    assert!(e.contains("is in use by another run"), "{e}");
    drop(d);
    let before = names(&p);
    let e = RunDir::open_to_write(&p).unwrap_err().to_string();
    assert!(
        e.contains("its run stopped before its first checkpoint, so there is nothing to resume")
            && e.contains("no --force needed"),
        "{e}"
    );
    assert_eq!(names(&p), before, "a refused resume changes nothing");
    // A new run there, without --force, clears the earlier run's files and says so.
    let again = RunDir::create_run(&p, false).unwrap();
    let note = again.note().unwrap();
    assert!(
        note.contains("held a run that stopped before its first checkpoint"),
        "{note}"
    );
    assert_eq!(names(&p), [INCOMPLETE_FILE, "notes.txt"]);
    drop(again);
    // A report's directory there clears its marker too.
    RunDir::create(&p, false).unwrap();
    assert_eq!(names(&p), ["notes.txt"]);
}

#[test]
fn a_config_alone_is_an_older_versions_unfinished_run() {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("run");
    fs::create_dir(&p).unwrap();
    fs::write(p.join("config.toml"), b"seed = 7").unwrap();
    fs::write(p.join(LOCK_FILE), b"pid 1 on elsewhere\n").unwrap();
    fs::write(p.join(".checkpoint.zst.tmp-4242"), b"half").unwrap();
    let before = names(&p);
    let e = RunDir::create_run(&p, false).unwrap_err().to_string();
    assert!(
        e.contains("holds a config.toml but no checkpoint or history.csv")
            && e.contains("older version")
            && e.contains("nothing was removed: pass --force"),
        "{e}"
    );
    let e = RunDir::open_to_write(&p).unwrap_err().to_string();
    assert!(
        e.contains("cannot resume")
            && e.contains(&format!(
                "immunooptidrone run --config {}/config.toml --out {} --force",
                p.display(),
                p.display()
            )),
        "{e}"
    );
    assert_eq!(names(&p), before, "nothing touched");
    RunDir::create_run(&p, true).unwrap();
    assert_eq!(names(&p), [INCOMPLETE_FILE]);
    // With a history, it is a run's directory as any other.
    fs::write(p.join("history.csv"), b"rows").unwrap();
    fs::remove_file(p.join(INCOMPLETE_FILE)).unwrap();
    fs::write(p.join("config.toml"), b"seed = 7").unwrap();
    let e = RunDir::create_run(&p, false).unwrap_err().to_string();
    assert!(e.contains("already exists and is not empty"), "{e}");
}

#[test]
fn a_directory_removed_or_replaced_is_never_written() {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("run");
    let d = RunDir::create_run(&p, false).unwrap();
    d.write("config.toml", b"seed = 1").unwrap();
    let old = t.path().join("run.old");
    fs::rename(&p, &old).unwrap();
    let moved = d.write("history.csv", b"rows").unwrap_err().to_string();
    assert!(
        moved.contains(&format!("run directory {} was moved away", p.display())),
        "{moved}"
    );
    fs::create_dir(&p).unwrap();
    for e in [
        d.write("history.csv", b"rows").unwrap_err(),
        d.append("history.csv", b"rows").unwrap_err(),
        d.truncate("config.toml", 0).unwrap_err(),
        d.write_checkpoint_with("checkpoint.zst", |w| w.write_all(b"ck"))
            .unwrap_err(),
    ] {
        let e = e.to_string();
        assert!(
            e.contains("was moved away while this run was writing it, and something else now stands at its path")
                && e.contains("the run stops here, writing nothing into it"),
            "{e}"
        );
    }
    assert!(names(&p).is_empty(), "nothing written into the new one");
    assert_eq!(names(&old), [INCOMPLETE_FILE, "config.toml"]);
    // Removed: the same, in its own words.
    fs::remove_dir(&p).unwrap();
    fs::remove_dir_all(&old).unwrap();
    let e = d.write("history.csv", b"rows").unwrap_err().to_string();
    assert!(e.contains("was removed while this run"), "{e}");
    fs::create_dir(&p).unwrap();
    let e = d.write("history.csv", b"rows").unwrap_err().to_string();
    assert!(
        e.contains(
            "was removed while this run was writing it, and another directory made at its path"
        ),
        "{e}"
    );
    assert!(names(&p).is_empty());
    // A second writer gets the new directory, free.
    drop(RunDir::create_run(&p, false).unwrap());
}

#[test]
fn append_read_and_truncate_go_through_the_descriptor() {
    let t = tempfile::tempdir().unwrap();
    let d = RunDir::create(&t.path().join("run"), false).unwrap();
    let e = d.append("history.csv", b"row 1\n").unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "run directory {}: files in it were removed while this run was writing its history.csv; the run stops here",
            d.path().display()
        ),
        "an append never makes the file"
    );
    assert!(!d.file("history.csv").exists());
    d.write("history.csv", b"header\n").unwrap();
    d.append("history.csv", b"row 1\n").unwrap();
    let mut text = String::new();
    d.open_read("history.csv")
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    assert_eq!(text, "header\nrow 1\n");
    d.truncate("history.csv", 7).unwrap();
    assert_eq!(fs::read(d.file("history.csv")).unwrap(), b"header\n");
    let e = d.truncate("missing.csv", 0).unwrap_err().to_string();
    assert!(
        e.ends_with("writing its missing.csv; the run stops here"),
        "{e}"
    );
    assert!(d.open_read("missing.csv").is_err());
}
