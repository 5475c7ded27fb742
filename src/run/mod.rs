//! Runs: configs (TOML plus flags), what a run has so far (its state, history rows,
//! timings, summary), and the driver that steps any number of lanes through the one
//! generation loop (a single run, islands, many runs side by side, ask/tell). This layer
//! does not know which backend evaluates, and writes no file: [`crate::persist`] does.

pub mod asktell;
pub mod config;
pub mod diversity;
pub mod driver;
pub mod execute;
pub mod flights;
pub mod islands;
pub mod rows;
pub mod scenario_sets;
pub mod state;
pub mod summary;
pub mod timings;

pub use config::{AlgorithmKind, ConfigError, RunConfig};
pub use execute::execute;
pub use rows::{Keep, Rows};
pub use state::{HistoryRow, IslandsState, RunState};
pub use summary::Summary;
pub use timings::{TimingRows, Timings};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The config is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The world could not be built.
    #[error(transparent)]
    World(#[from] crate::world::WorldError),
    /// The backend failed.
    #[error(transparent)]
    Eval(#[from] crate::eval::EvalError),
    /// The run directory could not be written.
    #[error("{0}")]
    Output(String),
    /// A checkpoint is unusable.
    #[error("{0}")]
    Checkpoint(String),
    /// Anything else, in one line.
    #[error("{0}")]
    Other(String),
}
