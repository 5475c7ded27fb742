//! The drone world: landscapes, the scenario, drone state, sensors, actions, the step
//! rule and the fitness of equation 4. This layer knows nothing about populations.
//!
//! Everything a flight computes is an integer (see `docs/model.md` and
//! [`crate::layout::FlightParams`]), so the CPU reference and the shader agree bit for bit;
//! only the fitness, computed on the host from a drone's final integers, is a float.

pub mod drone;
pub mod fitness;
pub mod fixed;
pub mod functions;
pub mod geotiff;
pub mod geotiff_meta;
pub mod landscape;
pub mod scenario;
pub mod tiff_chunks;

use std::path::{Path, PathBuf};

pub use fitness::{Components, Weights};

use glam::{DVec3, IVec3};

/// A drone's position in millimetres (the simulation's integer units).
pub fn position_mm(r: &crate::layout::DroneResult) -> IVec3 {
    IVec3::new(r.x, r.y, r.z)
}

/// A position in millimetres, in metres (for fitness, reports and pictures).
pub fn metres(p: IVec3) -> DVec3 {
    p.as_dvec3() / f64::from(crate::layout::MILLI)
}
pub use functions::Builtin;
pub use landscape::Source;
pub use scenario::{Goal, MapInfo, ScenarioConfig, World};

/// Why a landscape or scenario could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// A heightmap file is malformed.
    #[error("bad heightmap {}: {problem}", path.display())]
    Heightmap {
        /// The file.
        path: PathBuf,
        /// What is wrong, in one line.
        problem: String,
    },
    /// The landscape spec names nothing known.
    #[error("unknown landscape '{spec}': expected one of sar, rastrigin, ackley, himmelblau, schwefel, or a .tif/.tiff (GeoTIFF), .png or .csv file")]
    UnknownLandscape {
        /// The spec given.
        spec: String,
    },
    /// A size beyond its limit.
    #[error("{what} {given} exceeds the limit of {limit}")]
    TooLarge {
        /// What was measured.
        what: String,
        /// The size given.
        given: u64,
        /// The limit.
        limit: u64,
    },
    /// A size below its minimum.
    #[error("{what} {given} is below the minimum of {limit}")]
    TooSmall {
        /// What was measured.
        what: String,
        /// The size given.
        given: usize,
        /// The minimum.
        limit: usize,
    },
    /// A scenario setting is out of range or inconsistent.
    #[error("invalid scenario: {0}")]
    Invalid(String),
}

impl WorldError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> WorldError {
        WorldError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
