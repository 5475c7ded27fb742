//! The work of every command but `run` and the studies, as library calls: each module
//! takes a request (a config, controllers, a run directory, flags' values) and returns
//! what the command prints or writes, so that the command line only parses and prints,
//! and a script can do what the binary does without it.

pub mod bench;
pub mod controller;
pub mod fly;
pub mod fly_scenarios;
pub mod gene_trace;
pub mod gpu;
pub mod inspect;
pub mod plot;
pub mod verify;

/// Why a tool could not do its work: one line for the user.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ToolError(pub String);

impl ToolError {
    /// An error saying `e`.
    pub fn of(e: impl std::fmt::Display) -> ToolError {
        ToolError(e.to_string())
    }
}
