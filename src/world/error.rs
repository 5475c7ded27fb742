//! [`WorldError`]: why a landscape or scenario could not be built. In a file of its own
//! so that every part of the world layer can name it without importing another.

use std::path::{Path, PathBuf};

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
