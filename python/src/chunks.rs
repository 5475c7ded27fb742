//! A long flight in chunks: the drones fly a chunk at a time, the GIL released and the
//! backend's lock taken inside the release (so that no thread ever waits on a lock while
//! holding the GIL), with `py.check_signals()` between chunks, so that Ctrl-C stops a
//! long `fly` within a chunk. The engine's results do not depend on how the drones are
//! split, so a chunked flight equals one call, bit for bit.

use std::ops::Range;
use std::time::{Duration, Instant};

use immunooptidrone::eval::EvalError;
use immunooptidrone::genome::program::{Nodes, Programs};
use immunooptidrone::layout::DroneResult;
use pyo3::prelude::*;

use crate::value_error;

/// Drones of the first chunk: small, so that even drones of the longest lives answer
/// Ctrl-C within a second or so.
const FIRST_CHUNK: usize = 64;

/// A chunk that flew faster than this doubles the next; one slower than
/// [`SLOW_CHUNK`] halves it.
const FAST_CHUNK: Duration = Duration::from_millis(150);
const SLOW_CHUNK: Duration = Duration::from_millis(600);

/// Drones `range` of a batch, as a batch of their own.
pub struct Part<'a> {
    pub batch: &'a dyn Programs,
    pub range: Range<usize>,
}

impl Programs for Part<'_> {
    fn len(&self) -> usize {
        self.range.len()
    }
    fn program(&self, d: usize) -> &[u32] {
        self.batch.program(self.range.start + d)
    }
    fn nodes(&self, d: usize) -> Nodes {
        self.batch.nodes(self.range.start + d)
    }
}

/// Flies the `n` drones of a batch in chunks with `fly_part` (called with the GIL
/// released, once per chunk, on drones `range`), checking for signals between chunks;
/// returns the results in order and the seconds spent in `fly_part`.
pub fn fly_in_chunks(
    py: Python<'_>,
    n: usize,
    fly_part: &(dyn Fn(Range<usize>) -> Result<Vec<DroneResult>, EvalError> + Sync),
) -> PyResult<(Vec<DroneResult>, f64)> {
    let mut results = Vec::with_capacity(n);
    let mut at: usize = 0;
    let mut chunk = FIRST_CHUNK;
    let mut flight = Duration::ZERO;
    loop {
        let range = at..n.min(at.saturating_add(chunk));
        let (r, took) = py.detach(|| {
            let t = Instant::now();
            let r = fly_part(range.clone());
            (r, t.elapsed())
        });
        let r = r.map_err(value_error)?;
        if r.len() != range.len() {
            return Err(value_error(format!(
                "the backend returned {} results for {} drones",
                r.len(),
                range.len()
            )));
        }
        results.extend(r);
        flight += took;
        at = range.end;
        if at >= n {
            break;
        }
        py.check_signals()?;
        if took < FAST_CHUNK {
            chunk = chunk.saturating_mul(2);
        } else if took > SLOW_CHUNK {
            chunk = (chunk / 2).max(1);
        }
    }
    Ok((results, flight.as_secs_f64()))
}
