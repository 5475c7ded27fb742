//! The drone world: landscapes, the scenario and the fitness of equation 4; the drone's
//! state, sensors, actions and step rule are the flight's, in [`crate::sim`]. This layer
//! knows nothing about populations.
//!
//! Everything a flight computes is an integer (see `docs/model.md` and
//! [`crate::layout::FlightParams`]), so the CPU reference and the shader agree bit for bit;
//! only the fitness, computed on the host from a drone's final integers, is a float.
//!
//! This file only declares and re-exports: the files below import one another by their
//! own paths, never through it.

pub mod controller;
pub mod controller_code;
pub mod controller_eval;
pub mod crs;
pub mod epsg;
pub mod error;
pub mod fitness;
pub mod functions;
pub mod geotiff;
pub mod geotiff_meta;
pub mod geotiff_sidecar;
pub mod landscape;
pub mod scenario;
pub mod terminals;
pub mod tiff_chunks;
pub mod units;
pub mod wkt;

pub use error::WorldError;
pub use fitness::Components;
pub use functions::Builtin;
pub use landscape::Source;
pub use scenario::{
    Aggregate, Goal, MapInfo, RandomDraw, Scenario, ScenarioConfig, ScenarioSets, SetConfig,
    Weights, World,
};
pub use units::{metres, position_mm};
