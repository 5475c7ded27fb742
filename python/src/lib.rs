//! The `immunooptidrone` Python module (`immunooptidrone._native`, re-exported by the
//! package): worlds, flying populations with NumPy arrays in and out, random genomes,
//! runs over the library's run lifecycle (`session::run`) and ask/tell over
//! `run::asktell`. Every error is a `ValueError` carrying the command line's one-line
//! message (a `FileNotFoundError` where a file does not exist); the GIL is released
//! while drones fly and while a run steps, and every lock is taken with it released.

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;

mod arrays;
mod chunks;
mod config;
mod fly;
mod optimizer;
mod run;

/// The allele codes: `ALPHABET[code]` is the letter of opcode `code` (`layout::OP_*`).
pub const ALPHABET: &str = "lfkabcdeghijxIG";

/// The end reasons, by code (`layout::END_*`).
pub const END_REASONS: [&str; 6] = [
    "flying",
    "lifespan",
    "power exhausted",
    "destroyed",
    "target reached",
    "left the domain",
];

/// A `ValueError` of a one-line message.
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Whether an error, or one it comes of, is a file or directory that does not exist.
pub(crate) fn is_not_found(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut at = Some(e);
    while let Some(e) = at {
        if e.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound)
        {
            return true;
        }
        at = e.source();
    }
    false
}

/// An engine error as Python's: `FileNotFoundError` (an `OSError`) where a file it needs
/// does not exist, else `ValueError`; the one-line message either way.
pub(crate) fn error(e: impl std::error::Error + 'static) -> PyErr {
    if is_not_found(&e) {
        PyFileNotFoundError::new_err(e.to_string())
    } else {
        value_error(e)
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<config::PyWorld>()?;
    m.add_class::<fly::PyEvaluator>()?;
    m.add_class::<fly::PyPrograms>()?;
    m.add_class::<run::PyRun>()?;
    m.add_class::<optimizer::PyOptimizer>()?;
    m.add_function(wrap_pyfunction!(fly::random_genomes, m)?)?;
    m.add_function(wrap_pyfunction!(fly::compile, m)?)?;
    m.add_function(wrap_pyfunction!(fly::kexpr, m)?)?;
    m.add("ALPHABET", ALPHABET)?;
    m.add("END_REASONS", END_REASONS.to_vec())?;
    m.add(
        "MAX_TOTAL_ALLELES",
        immunooptidrone::run::config::MAX_TOTAL_ALLELES,
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
