//! Standard output that may close: `immunooptidrone … | head` is not an error. A line that
//! cannot be written because the reader has gone (a broken pipe) ends a command quietly
//! with exit 141, the shell's code for SIGPIPE, never a panic. A `run` instead stops as on
//! SIGTERM (the generation in flight finishes, the checkpoint is written, the run can be
//! resumed) and then exits 141, so that nothing is lost.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use crate::session::StopFlag;

/// The exit code of a command whose standard output closed.
pub(crate) const EXIT_CLOSED: u8 = 141;
/// SIGPIPE's number, the signal a run's outcome names when its output closed.
pub(crate) const SIGPIPE: i32 = 13;

static CLOSED: AtomicBool = AtomicBool::new(false);
/// The stop flag of the run in progress, if one is.
static IN_RUN: Mutex<Option<StopFlag>> = Mutex::new(None);

/// Writes one line to standard output, as `println!` does, but a closed output ends the
/// command (or stops the run in progress) instead of panicking.
macro_rules! outln {
    () => {
        $crate::cli::out::line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::cli::out::line(format_args!($($arg)*))
    };
}
pub(crate) use outln;

/// Writes `args` and a newline to standard output (see [`outln`]).
pub(crate) fn line(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::SeqCst) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{args}") {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: cannot write to standard output: {e}");
            std::process::exit(1);
        }
        CLOSED.store(true, Ordering::SeqCst);
        let run = IN_RUN.lock().unwrap_or_else(|e| e.into_inner()).clone();
        match run {
            // Stopped as on SIGTERM, naming SIGPIPE.
            Some(stop) => stop.raise(Some(SIGPIPE)),
            None => std::process::exit(i32::from(EXIT_CLOSED)),
        }
    }
}

/// Whether standard output has closed.
pub(crate) fn closed() -> bool {
    CLOSED.load(Ordering::SeqCst)
}

/// While `f` runs, a closed output raises `stop` (a run's) instead of ending the process.
pub(crate) fn during_run<R>(stop: &StopFlag, f: impl FnOnce() -> R) -> R {
    let set = |s: Option<StopFlag>| *IN_RUN.lock().unwrap_or_else(|e| e.into_inner()) = s;
    set(Some(stop.clone()));
    let r = f();
    set(None);
    r
}
