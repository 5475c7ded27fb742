//! Runs: configs (TOML plus flags), the generation loop driver and its observers, run
//! directories. This layer does not know which backend evaluates.

pub mod asktell;
pub mod by_seed;
pub mod checkpoint;
pub mod compare;
pub mod compare_report;
pub mod conclusions;
pub mod config;
pub mod diversity;
pub mod driver;
pub mod estimate;
pub mod execute;
pub mod flights;
pub mod islands;
pub mod output;
pub mod paper;
pub mod reproduce;
pub mod results;
pub mod state;
pub mod stats;
pub mod summary;
pub mod timings;

pub use config::{AlgorithmKind, ConfigError, RunConfig};
pub use execute::execute;
pub use state::{HistoryRow, IslandsState, RunState};
pub use summary::Summary;
pub use timings::Timings;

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
