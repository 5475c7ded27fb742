//! The command line: clap subcommands, exit codes, progress and output directories.
//!
//! Exit codes: 0 on success, 2 on usage errors (clap's), 1 with one line on stderr for
//! any other error, 130 when a run is interrupted by Ctrl-C (143 for SIGTERM) after its
//! checkpoint is written, 141 when standard output or standard error closes and 74
//! (`EX_IOERR`) when either is full or cannot be written otherwise (a run stops as on
//! SIGTERM first; `src/cli/out.rs` has the details). A command that fails and cannot say
//! so on stderr keeps its own code.

mod bench;
mod compare;
mod decode;
mod export;
mod flags;
mod fly;
mod fly_sets;
mod gpu;
mod inspect;
mod main_job;
pub(crate) mod out;
mod plot;
mod progress;
mod reproduce;
mod run;
mod run_bar;
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A clap value parser for an enum of a lower layer, from its names
/// ([`crate::names::Named`]): `--help` lists them, and the layer's own parse reads them.
pub(crate) fn named<T: crate::names::Named + Send + Sync>(
) -> impl clap::builder::TypedValueParser<Value = T> {
    named_of(T::ALL)
}

/// [`named`] for the values a command takes, where it refuses others.
pub(crate) fn named_of<T: crate::names::Named + Send + Sync>(
    values: &'static [T],
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(values.iter().map(|v| v.name()))
        .map(|s| crate::names::parse::<T>(&s).expect("a listed name parses"))
}

/// An error for the user: one line, and the exit code.
#[derive(Debug)]
pub struct CliError {
    /// The message (one line).
    pub message: String,
    /// The process exit code.
    pub code: u8,
}

impl CliError {
    /// A failure with exit code 1.
    pub fn new(message: impl std::fmt::Display) -> CliError {
        CliError {
            message: message.to_string().replace('\n', " "),
            code: 1,
        }
    }
}

impl<E: std::error::Error> From<E> for CliError {
    fn from(e: E) -> Self {
        CliError::new(e)
    }
}

/// Evolves drone controllers with moGEP and re-uses the drones as lymphocytes of a
/// clonal-selection optimiser. With no subcommand, runs the default experiment.
#[derive(Debug, Parser)]
#[command(
    name = "immunooptidrone",
    version,
    about,
    long_about = None,
    after_help = "With no command, runs the default experiment (as `cargo run --release` does): Table 2's Test 6 (GEP) and Table 3's Test 2 (ImmunoOptiDrone) on the built-in terrain, seed 1 with run directories, then both over seeds 1 to 10 in the paper's design and in a fair replicate, with the paper's conclusions tested."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Runs one experiment (GEP, clonal selection or CLONALG) and writes a run directory.
    ///
    /// With `--json`, prints the summary (what `summary.json` holds) on stdout.
    Run(run::RunArgs),
    /// Flies chromosomes (a K-expression, or a file of one per line) and reports each
    /// flight; writes its path and a picture on request.
    ///
    /// With `--json`, prints `{"drones": [{"fitness", "components", "end", "position"},
    /// …]}`. The trajectory, picture and viewer always come from the CPU reference,
    /// whatever `--backend` flies the reported flights.
    Fly(fly::FlyArgs),
    /// Prints what the project makes of a map: grid, extent and heights in metres,
    /// nodata filled, CRS and origin, whether it fits the GPU.
    Inspect(inspect::InspectArgs),
    /// Decodes a K-expression: open reading frame, its length and the expression tree.
    Decode(decode::DecodeArgs),
    /// Writes a controller readably: each gene's tree with sensor and action names, as
    /// text, Python, JSON or Graphviz; genes that cannot change any action dropped.
    Export(export::ExportArgs),
    /// Flies random chromosomes on the CPU reference and on a wgpu backend and compares
    /// every result bit for bit.
    ///
    /// With `--json`, prints the comparison: the counts, the adapters and every mismatch.
    Verify(verify::VerifyArgs),
    /// Measures drone, node and drone-cycle evaluations per second on every backend.
    ///
    /// With `--json`, prints the rates, one row per backend, and the host's figures.
    Bench(bench::BenchArgs),
    /// Lists the adapters wgpu sees.
    Adapters,
    /// Draws a run directory's pictures: fitness per generation and the landscape with the
    /// best drones' flights.
    Plot(plot::PlotArgs),
    /// Runs the paper's Tables 2 and 3 over several seeds and checks its conclusions.
    ///
    /// Writes report.md, report.csv and report.json in `--out`; with `--json`, prints the
    /// report on stdout too.
    Reproduce(reproduce::ReproduceArgs),
    /// Compares algorithms on one scenario (or whole configs, `--configs`): every run in
    /// lockstep to the same budget of drones flown, tested pairwise by seed; writes
    /// runs.csv, report.md, report.json and convergence.png.
    ///
    /// With `--json`, prints the report on stdout too.
    Compare(compare::CompareArgs),
}

/// Parses the arguments and runs the command.
pub fn main() -> ExitCode {
    init_logging();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return out::clap_exit(&e),
    };
    let result = match cli.command {
        None => main_job::default_experiment(),
        Some(Command::Run(args)) => run::run(&args),
        Some(Command::Fly(args)) => fly::fly(&args),
        Some(Command::Inspect(args)) => inspect::inspect(&args),
        Some(Command::Decode(args)) => decode::decode(&args),
        Some(Command::Export(args)) => export::export(&args),
        Some(Command::Verify(args)) => verify::verify(&args),
        Some(Command::Bench(args)) => bench::bench(&args),
        Some(Command::Adapters) => gpu::adapters(),
        Some(Command::Plot(args)) => plot::plot(&args),
        Some(Command::Reproduce(args)) => reproduce::reproduce(&args),
        Some(Command::Compare(args)) => compare::compare(&args),
    };
    // The last words go out if stderr still works; the command's code stands either way.
    match result {
        // A stream that failed after the work was done (a run's MPI rank but 0, say).
        Ok(()) => out::failure().map_or(ExitCode::SUCCESS, |f| ExitCode::from(f.code())),
        Err(e) if e.code == 130 || e.code == 143 || e.code == out::EXIT_CLOSED => {
            if !e.message.is_empty() {
                out::try_line(out::Stream::Err, format_args!("{}", e.message));
            }
            ExitCode::from(e.code)
        }
        Err(e) => {
            out::try_line(out::Stream::Err, format_args!("error: {}", e.message));
            ExitCode::from(e.code)
        }
    }
}

/// Logs go to stderr at `warn`, with wgpu and naga quiet unless `RUST_LOG` asks for them,
/// through the one writer ([`out::Stderr`]: env_logger itself drops a failed write
/// unseen), in colour on a terminal unless `NO_COLOR` is set or `RUST_LOG_STYLE` says
/// otherwise.
fn init_logging() {
    use std::io::IsTerminal;
    let mut b = env_logger::Builder::new();
    b.target(env_logger::Target::Pipe(Box::new(out::Stderr)));
    let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    b.write_style(if colour {
        env_logger::WriteStyle::Always
    } else {
        env_logger::WriteStyle::Never
    });
    if let Ok(style) = std::env::var("RUST_LOG_STYLE") {
        b.parse_write_style(&style);
    }
    b.filter_level(log::LevelFilter::Warn)
        .filter_module("wgpu", log::LevelFilter::Error)
        .filter_module("wgpu_core", log::LevelFilter::Error)
        .filter_module("wgpu_hal", log::LevelFilter::Off)
        .filter_module("naga", log::LevelFilter::Error);
    if let Ok(spec) = std::env::var("RUST_LOG") {
        b.parse_filters(&spec);
    }
    let _ = b.try_init();
}
