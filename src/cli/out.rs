//! Standard output that may close: `immunooptidrone … | head` is not an error. A line that
//! cannot be written because the reader has gone (a broken pipe) ends a command quietly
//! with exit 141, the shell's code for SIGPIPE, never a panic. A `run` instead stops as on
//! SIGTERM (the generation in flight finishes, the checkpoint is written, the run can be
//! resumed) and then exits 141, so that nothing is lost.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// The exit code of a command whose standard output closed.
pub(crate) const EXIT_CLOSED: u8 = 141;
/// SIGPIPE's number, the signal a run's outcome names when its output closed.
pub(crate) const SIGPIPE: i32 = 13;

static CLOSED: AtomicBool = AtomicBool::new(false);
static IN_RUN: AtomicBool = AtomicBool::new(false);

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
        if IN_RUN.load(Ordering::SeqCst) {
            super::run::stop_for_closed_output();
        } else {
            std::process::exit(i32::from(EXIT_CLOSED));
        }
    }
}

/// Whether standard output has closed.
pub(crate) fn closed() -> bool {
    CLOSED.load(Ordering::SeqCst)
}

/// While `f` runs, a closed output stops the run instead of ending the process.
pub(crate) fn during_run<R>(f: impl FnOnce() -> R) -> R {
    IN_RUN.store(true, Ordering::SeqCst);
    let r = f();
    IN_RUN.store(false, Ordering::SeqCst);
    r
}
