//! ImmunoOptiDrone: drone flight controllers evolved with multiple-output Gene Expression
//! Programming (moGEP), and the same drones re-used as the lymphocytes of a
//! clonal-selection optimiser.
//!
//! Layers, top to bottom; each depends only on those below it:
//!
//! ```text
//! cli        the binary: parses flags into requests, prints progress and endings
//! session    the run lifecycle: request, run directory, resume, observers, end files, MPI
//! measure    cross-checks and benchmarks       plot, plot_compare   the pictures (PNG, SVG)
//!            viewer the 3-D flight viewer, one self-contained HTML page
//! run        configs, the paper's tables, generation loops, islands, lockstep,
//!            checkpoints, statistics
//! algo       GEP, clonal selection, CLONALG
//! eval       the batch evaluator boundary: CPU reference and GPU (wgpu)
//! world      landscapes, drones, fitness
//! genome     symbols, K-expressions, Karva, the population store
//! layout     every type shared with the WGSL shaders
//! names      the names of the enums configs and flags choose between
//! ```
//!
//! Nothing below `cli` imports it; [`session`] is the API for driving a run.

pub mod algo;
pub mod cli;
pub mod eval;
pub mod genome;
pub mod layout;
pub mod measure;
pub mod names;
pub mod plot;
pub mod plot_compare;
pub mod run;
pub mod session;
pub mod viewer;
pub mod world;
