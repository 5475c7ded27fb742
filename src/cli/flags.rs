//! The flags several commands share, each declared once and flattened into the commands
//! that take it (`#[command(flatten)]`), so that they read, parse and behave alike.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::session::BackendKind;

/// `--backend`: where a command flies its drones.
#[derive(Clone, Copy, Debug, Default, Args)]
pub struct BackendFlag {
    /// Where to evaluate: `auto`, a hardware GPU if there is one (falling back to the CPU,
    /// with a warning, if it fails mid-run), else the CPU; `cpu`, the reference; `gpu`, a
    /// hardware GPU (an error without one); `software`, the shader on a CPU adapter
    /// (lavapipe, llvmpipe). Every backend gives the same results.
    #[arg(
        id = "backend",
        long = "backend",
        value_name = "BACKEND",
        value_parser = super::named::<BackendKind>(),
        default_value = "auto"
    )]
    pub kind: BackendKind,
}

/// `--out` and `--force`: the directory a command writes, and whether it may overwrite
/// the files it writes there.
#[derive(Clone, Debug, Default, Args)]
pub struct OutFlags {
    /// The directory to write (the run's, or the report's); default: a new folder under
    /// `runs/`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite the files this command writes in an existing directory (nothing else in
    /// it is touched).
    #[arg(long)]
    pub force: bool,
}

/// `--json`: the result as JSON on stdout.
#[derive(Clone, Copy, Debug, Default, Args)]
pub struct JsonFlag {
    /// Print the result as JSON on stdout (progress, notes and logs go to stderr); the
    /// command's help says what it holds.
    #[arg(long)]
    pub json: bool,
}

/// Physical constraints on or off (`verify`, `run`, `fly`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    /// Collisions damage the drone.
    On,
    /// Drones fly through the terrain.
    Off,
}
