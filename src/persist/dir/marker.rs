//! What a run directory holds when a writer opens it, and the marker of an unfinished
//! run: [`INCOMPLETE_FILE`], written before anything else of a new run and removed once
//! its first checkpoint has landed. A directory holding it is a run that never got that
//! far, which the same `run` command starts afresh; a directory an older version left
//! in that state (no marker) holds a `config.toml` alone.

use std::io::{self, Write};
use std::path::Path;

use super::fd::{is_temporary, Handle, How};
use super::lock::{host, LOCK_FILE};
use crate::persist::files::CONFIG_FILE;

/// The marker of a run directory whose run has not yet written its first checkpoint
/// (its text names the version, the process and the command that wrote it).
pub const INCOMPLETE_FILE: &str = ".immunooptidrone.incomplete";

/// What a directory holds, but for its lock file and temporaries.
#[derive(Debug, PartialEq, Eq)]
pub(super) enum Holds {
    /// Nothing.
    Nothing,
    /// The marker of an unfinished run, and whatever that run wrote; the command that
    /// started it, where the marker records one.
    Unfinished(Option<String>),
    /// A `config.toml` alone: an older version's run that stopped before its first
    /// checkpoint (or a file of the user's).
    OldUnfinished,
    /// Anything else (a run, or files of the user's).
    Files,
}

/// What the directory `handle` opens holds.
pub(super) fn holds(handle: &Handle) -> io::Result<Holds> {
    let names: Vec<String> = handle
        .names()?
        .into_iter()
        .filter(|n| n != LOCK_FILE && !is_temporary(n))
        .collect();
    if names.iter().any(|n| n == INCOMPLETE_FILE) {
        let text = handle
            .open_at(INCOMPLETE_FILE, How::Read)
            .and_then(io::read_to_string)
            .unwrap_or_default();
        return Ok(Holds::Unfinished(command_in(&text)));
    }
    Ok(match names.as_slice() {
        [] => Holds::Nothing,
        [only] if only == CONFIG_FILE => Holds::OldUnfinished,
        _ => Holds::Files,
    })
}

/// The marker's text: what it is, the version, this process and, where this process is
/// the command line's `run`, its command.
pub(super) fn text() -> String {
    let mut t = format!(
        "This run directory's run has not yet written its first checkpoint.\n\
         Running the same command again (no --force needed) starts it afresh here;\n\
         run --resume cannot continue it. This file is removed once the first checkpoint has landed.\n\
         version: immunooptidrone {}\n\
         pid: {} on {}\n",
        env!("CARGO_PKG_VERSION"),
        std::process::id(),
        host()
    );
    if let Some(c) = command_line() {
        t.push_str(&format!("command: {c}\n"));
    }
    t
}

/// Writes the marker's text.
pub(super) fn write(w: &mut dyn Write) -> io::Result<()> {
    w.write_all(text().as_bytes())
}

/// The command a marker's text records.
fn command_in(text: &str) -> Option<String> {
    text.lines()
        .find_map(|l| l.strip_prefix("command: "))
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(String::from)
}

/// This process's command line as a shell would take it, where it is the command line's
/// `immunooptidrone run` (a library caller's process is not).
fn command_line() -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    let program = Path::new(args.first()?).file_name()?.to_str()?;
    let binary = matches!(program, "immunooptidrone" | "immunooptidrone.exe");
    if !binary || args.get(1).map(String::as_str) != Some("run") {
        return None;
    }
    let rest: Vec<String> = args[1..].iter().map(|a| quoted(a)).collect();
    Some(format!("immunooptidrone {}", rest.join(" ")))
}

/// `arg` quoted for a POSIX shell where it needs it.
fn quoted(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./,:=@%+".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

/// The note of a run that found an unfinished run's directory and starts afresh there.
pub(super) fn cleared(dir: &Path) -> String {
    format!(
        "{} held a run that stopped before its first checkpoint; its files were removed and this run starts afresh there",
        dir.display()
    )
}

/// The refusal of a resume of an unfinished run's directory, with the command to run.
pub(super) fn refuse_resume(dir: &Path, command: Option<&str>) -> String {
    let how = match command {
        Some(c) => format!("run the command that started it again, no --force needed: {c}"),
        None => format!(
            "run the `immunooptidrone run` command that started it again (the same --out {}), no --force needed",
            dir.display()
        ),
    };
    format!(
        "cannot resume {}: its run stopped before its first checkpoint, so there is nothing to resume; {how}",
        dir.display()
    )
}

/// What a `config.toml` alone means.
const OLD_UNFINISHED: &str =
    "a run of an older version stopped there before its first checkpoint (or the file is your own)";

/// The refusal of a new run (without `--force`) in an older version's unfinished run's
/// directory (a `config.toml` alone).
pub(super) fn refuse_old_run(dir: &Path) -> String {
    format!(
        "output directory {} holds a config.toml but no checkpoint or history.csv: {OLD_UNFINISHED}; nothing was removed: pass --force to start the run afresh there (replacing that config.toml), or choose another --out",
        dir.display()
    )
}

/// The refusal of a resume of an older version's unfinished run's directory.
pub(super) fn refuse_old_resume(dir: &Path) -> String {
    let d = quoted(&dir.display().to_string());
    let config = quoted(&dir.join(CONFIG_FILE).display().to_string());
    format!(
        "cannot resume {}: it holds a config.toml but no checkpoint or history.csv, so there is nothing to resume: {OLD_UNFINISHED}; start that run afresh with: immunooptidrone run --config {config} --out {d} --force",
        dir.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_marker_records_the_command_quoted() {
        assert_eq!(quoted("--out"), "--out");
        assert_eq!(quoted("my runs/a"), "'my runs/a'");
        assert_eq!(quoted("it's"), r"'it'\''s'");
        assert_eq!(quoted(""), "''");
        let t =
            "first line\nversion: immunooptidrone 0.1.0\ncommand: immunooptidrone run --out x\n";
        assert_eq!(
            command_in(t).as_deref(),
            Some("immunooptidrone run --out x")
        );
        assert_eq!(command_in("version: 1\n"), None);
        // A test binary is no `immunooptidrone run`.
        assert!(!text().contains("command: "));
        assert!(text().contains(&format!("pid: {} on ", std::process::id())));
    }
}
