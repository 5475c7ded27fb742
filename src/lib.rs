//! ImmunoOptiDrone: drone flight controllers evolved with multiple-output Gene Expression
//! Programming (moGEP), and the same drones re-used as the lymphocytes of a
//! clonal-selection optimiser.
//!
//! Layers, top to bottom (each depends only on those below it): `cli` (the binary), [`run`]
//! (configs, the generation loop, run directories), [`algo`] (GEP and clonal selection),
//! [`eval`] (the batch evaluator boundary; CPU reference and GPU), [`world`] (landscapes,
//! drones, fitness), [`genome`] (symbols, K-expressions, Karva, flat layout), with
//! [`layout`] holding every type shared with the WGSL shaders.

pub mod algo;
pub mod cli;
pub mod eval;
pub mod genome;
pub mod layout;
pub mod measure;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod paper;
pub mod plot;
pub mod run;
pub mod world;
