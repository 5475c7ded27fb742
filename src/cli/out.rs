//! Standard output and standard error, written by one fallible writer: no write to either
//! can panic (as `println!` and `eprintln!` do when it fails), and a failed one is seen,
//! acted on once, and never tried again.
//!
//! - A command that is not a run (and the main job between its runs): a stream that
//!   closed (EPIPE: `… | head`) ends it quietly with exit 141, the shell's code for
//!   SIGPIPE; a stream that is full (ENOSPC: `/dev/full`) or fails otherwise ends it with
//!   exit 74 (`EX_IOERR`), saying so in one line on standard error if that can still be
//!   written (`error: cannot write to standard output: No space left on device (os error
//!   28)`).
//! - A run (`run`, `run --resume`, each run of the main job): the failure stops the run as
//!   SIGTERM does (the generation in flight finishes, the checkpoint is written, the run
//!   can be resumed); it then exits 141 (closed) or 74 (full, or another error), and the
//!   reason is written into `summary.json` (`stopped`), since the stream cannot carry it.
//! - A command that already fails, and cannot say why because standard error has failed,
//!   keeps its own exit code (1, or clap's 2 for a usage error), never 0.
//! - After a stream fails nothing more is written to it; the other is still used. The
//!   first failure decides the exit code.
//!
//! Everything the command line writes goes through here: [`outln`] and [`errln`] for
//! lines, [`Stderr`] for the logger and progress lines, [`bar`] for progress bars and
//! [`clap_exit`] for clap's help, version and usage errors.

use std::io::{self, Write};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use crate::session::StopFlag;

/// The exit code of a command whose standard output or error closed.
pub(crate) const EXIT_CLOSED: u8 = 141;
/// The exit code of a command that cannot write to standard output or error otherwise
/// (full, say): `EX_IOERR` of `sysexits.h`.
pub(crate) const EXIT_IOERR: u8 = 74;
/// SIGPIPE's number, the signal a run's outcome names when a stream closed.
pub(crate) const SIGPIPE: i32 = 13;

/// Standard output or standard error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stream {
    Out,
    Err,
}

impl Stream {
    fn name(self) -> &'static str {
        match self {
            Stream::Out => "standard output",
            Stream::Err => "standard error",
        }
    }

    fn failed(self) -> &'static AtomicBool {
        static OUT: AtomicBool = AtomicBool::new(false);
        static ERR: AtomicBool = AtomicBool::new(false);
        match self {
            Stream::Out => &OUT,
            Stream::Err => &ERR,
        }
    }
}

/// How a stream failed.
#[derive(Clone, Debug)]
pub(crate) struct Failure {
    /// Closed (a broken pipe), rather than full or failing otherwise.
    pub(crate) closed: bool,
    /// `standard output closed`, or `cannot write to standard error: No space left on
    /// device (os error 28)`.
    pub(crate) reason: String,
}

impl Failure {
    /// The exit code it gives: 141 closed, 74 otherwise.
    pub(crate) fn code(&self) -> u8 {
        if self.closed {
            EXIT_CLOSED
        } else {
            EXIT_IOERR
        }
    }
}

/// The first failure of either stream.
static FIRST: Mutex<Option<Failure>> = Mutex::new(None);
/// The stop flag of the run in progress, if one is.
static IN_RUN: Mutex<Option<StopFlag>> = Mutex::new(None);

/// Writes one line to standard output, as `println!` does, but a failed write ends the
/// command (or stops the run in progress) instead of panicking.
macro_rules! outln {
    () => {
        $crate::cli::out::line($crate::cli::out::Stream::Out, format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::cli::out::line($crate::cli::out::Stream::Out, format_args!($($arg)*))
    };
}
pub(crate) use outln;

/// Writes one line to standard error, as `eprintln!` does, but a failed write ends the
/// command (or stops the run in progress) instead of panicking.
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cli::out::line($crate::cli::out::Stream::Err, format_args!($($arg)*))
    };
}
pub(crate) use errln;

/// Writes `args` and a newline to `stream` (see [`outln`], [`errln`]).
pub(crate) fn line(stream: Stream, args: std::fmt::Arguments<'_>) {
    write(stream, |w| writeln!(w, "{args}"));
}

/// Writes `args` and a newline to `stream` if it works, without ending the command if it
/// fails now (for the last words of a command that fails anyway): whether it was written.
pub(crate) fn try_line(stream: Stream, args: std::fmt::Arguments<'_>) -> bool {
    match attempt(stream, |w| writeln!(w, "{args}")) {
        Ok(written) => written,
        Err(e) => {
            mark(stream, &e);
            false
        }
    }
}

/// Whether `stream` has not failed.
pub(crate) fn works(stream: Stream) -> bool {
    !stream.failed().load(Ordering::SeqCst)
}

/// The first failure of a stream, if one failed.
pub(crate) fn failure() -> Option<Failure> {
    FIRST.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// While `f` runs, a failed stream raises `stop` (a run's) instead of ending the process.
pub(crate) fn during_run<R>(stop: &StopFlag, f: impl FnOnce() -> R) -> R {
    let set = |s: Option<StopFlag>| *IN_RUN.lock().unwrap_or_else(|e| e.into_inner()) = s;
    set(Some(stop.clone()));
    let r = f();
    set(None);
    r
}

/// Writes to `stream` with `f`, flushed, and acts on a failure.
fn write(stream: Stream, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) {
    if let Err(e) = attempt(stream, f) {
        failed(stream, &e);
    }
}

/// Writes to `stream` with `f`, flushed: `Ok(false)` where it failed before (nothing is
/// tried), the error where it fails now.
fn attempt(stream: Stream, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<bool> {
    if !works(stream) {
        return Ok(false);
    }
    match stream {
        Stream::Out => {
            let mut o = io::stdout().lock();
            f(&mut o).and_then(|()| o.flush())?;
        }
        Stream::Err => {
            let mut e = io::stderr().lock();
            f(&mut e).and_then(|()| e.flush())?;
        }
    }
    Ok(true)
}

/// Records that `stream` failed with `e`: the failure, where this is the stream's first
/// (`None` where another thread saw it first).
fn mark(stream: Stream, e: &io::Error) -> Option<Failure> {
    if stream.failed().swap(true, Ordering::SeqCst) {
        return None;
    }
    let closed = e.kind() == io::ErrorKind::BrokenPipe;
    let failure = Failure {
        closed,
        reason: if closed {
            format!("{} closed", stream.name())
        } else {
            format!("cannot write to {}: {e}", stream.name())
        },
    };
    FIRST
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert_with(|| failure.clone());
    Some(failure)
}

/// Acts on `stream`'s failure with `e`: stops the run in progress, or ends the command.
fn failed(stream: Stream, e: &io::Error) {
    let Some(f) = mark(stream, e) else {
        return;
    };
    let run = IN_RUN.lock().unwrap_or_else(|e| e.into_inner()).clone();
    match run {
        // Stopped as on SIGTERM; a closed stream names SIGPIPE.
        Some(stop) => stop.raise_because(f.closed.then_some(SIGPIPE), f.reason.clone()),
        None => end(&f),
    }
}

/// Ends the command on `f`: quietly if the stream closed, else with one line on
/// standard error, if it works.
fn end(f: &Failure) -> ! {
    if !f.closed {
        try_line(Stream::Err, format_args!("error: {}", f.reason));
    }
    std::process::exit(i32::from(f.code()))
}

/// Standard error as a writer, for the logger and progress lines: a write goes through
/// the one writer (a failure is acted on as a line's is; nothing is written after one)
/// and always reports success to its caller.
pub(crate) struct Stderr;

impl Write for Stderr {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        write(Stream::Err, |w| w.write_all(buf));
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// A progress bar of `len` steps drawn on standard error (a terminal) through the one
/// writer: a failed draw is acted on as a failed line is, and nothing is drawn after one.
/// Hidden where `TERM` is unset or `dumb`, as indicatif's own stderr bar is.
pub(crate) fn bar(len: u64) -> indicatif::ProgressBar {
    let dumb = std::env::var("TERM").map_or(true, |t| t == "dumb");
    let target = if dumb {
        indicatif::ProgressDrawTarget::hidden()
    } else {
        let term = Guarded(console::Term::buffered_stderr());
        indicatif::ProgressDrawTarget::term_like_with_hz(Box::new(term), 20)
    };
    indicatif::ProgressBar::with_draw_target(Some(len), target)
}

/// A terminal on standard error whose writes go through [`attempt`] and [`failed`].
#[derive(Debug)]
struct Guarded(console::Term);

impl Guarded {
    fn go(&self, f: impl FnOnce(&console::Term) -> io::Result<()>) -> io::Result<()> {
        if works(Stream::Err) {
            if let Err(e) = f(&self.0) {
                failed(Stream::Err, &e);
            }
        }
        Ok(())
    }
}

impl indicatif::TermLike for Guarded {
    fn width(&self) -> u16 {
        self.0.size().1
    }

    fn height(&self) -> u16 {
        self.0.size().0
    }

    fn move_cursor_up(&self, n: usize) -> io::Result<()> {
        self.go(|t| t.move_cursor_up(n))
    }

    fn move_cursor_down(&self, n: usize) -> io::Result<()> {
        self.go(|t| t.move_cursor_down(n))
    }

    fn move_cursor_right(&self, n: usize) -> io::Result<()> {
        self.go(|t| t.move_cursor_right(n))
    }

    fn move_cursor_left(&self, n: usize) -> io::Result<()> {
        self.go(|t| t.move_cursor_left(n))
    }

    fn write_line(&self, s: &str) -> io::Result<()> {
        self.go(|t| t.write_line(s))
    }

    fn write_str(&self, s: &str) -> io::Result<()> {
        self.go(|t| t.write_str(s))
    }

    fn clear_line(&self) -> io::Result<()> {
        self.go(|t| t.clear_line())
    }

    fn flush(&self) -> io::Result<()> {
        self.go(|t| t.flush())
    }
}

/// Prints clap's help, version or usage error as [`clap::Error::exit`] does, and gives
/// its exit code, but a failed write is not swallowed: help and version (exit 0) then end
/// as any command's output does (141 or 74); a usage error keeps clap's code (2).
pub(crate) fn clap_exit(e: &clap::Error) -> ExitCode {
    let code = u8::try_from(e.exit_code()).unwrap_or(2);
    let stream = if e.use_stderr() {
        Stream::Err
    } else {
        Stream::Out
    };
    let printed = if works(stream) {
        e.print().and_then(|()| match stream {
            Stream::Out => io::stdout().flush(),
            Stream::Err => io::stderr().flush(),
        })
    } else {
        Ok(())
    };
    if let Err(err) = printed {
        if let (Some(f), 0) = (mark(stream, &err), code) {
            end(&f);
        }
    }
    ExitCode::from(code)
}
