//! ImmunoOptiDrone: drone flight controllers evolved with multiple-output Gene Expression
//! Programming (moGEP), and the same drones re-used as the lymphocytes of a
//! clonal-selection optimiser.
//!
//! Layers, top to bottom; each depends only on those below it:
//!
//! ```text
//! cli        the binary: parses flags into requests, prints progress and endings
//! study      the paper's tables, reproduce, compare, statistics, reports, the main job
//! tools      every other command's work as a library call: fly, verify, bench,
//!            inspect, export, decode, plot (beside study)
//! session    the run lifecycle: request, evaluator, single run or islands, outcome, MPI
//! persist    every file a run writes: run directory and lock, checkpoint, history and
//!            timings, writer thread, observers, end files; resume from a directory
//! measure    cross-checks and benchmarks       plot   the pictures (PNG, SVG)
//!            viewer the 3-D flight viewer, one self-contained HTML page
//! run        configs, run state, the driver (ask/tell lanes, the one generation
//!            loop), islands
//! algo       GEP, clonal selection, CLONALG
//! eval       the batch evaluator boundary: CPU reference and GPU (wgpu)
//! world      landscapes, scenarios, fitness
//! sim        the CPU twin of the shaders, file for file: fixed point, drone, flight
//! genome     symbols, K-expressions, Karva, the population store
//! layout     every type shared with the WGSL shaders
//! names      the names of the enums configs and flags choose between
//! ```
//!
//! Nothing below `cli` imports it; [`session`] is the API for driving a run, [`study`]
//! for studies over many runs and [`tools`] for the other commands: the command line
//! parses flags into their requests and prints what they return.

pub mod algo;
pub mod cli;
pub mod eval;
pub mod genome;
pub mod layout;
pub mod measure;
pub mod names;
pub mod persist;
pub mod plot;
pub mod run;
pub mod session;
pub mod sim;
pub mod study;
pub mod tools;
pub mod viewer;
pub mod world;
