//! Wrappers around an evaluator, each one method: a [`Layer`] says what it adds to a
//! flight call, and [`Wrapped`] makes the pair an [`Evaluator`] whose backend and adapter
//! are the inner one's. Since the hook travels in the batch and the kernel time in the
//! answer, a layer cannot lose either by forgetting to forward something: it sees the
//! batch and returns the answer.

use super::{EvalError, Evaluator, FlightHook, Flights, MixedBatch};

/// What a wrapper does to a flight call: its one method. `inner` is the evaluator it
/// wraps; a layer that only watches calls `inner.fly_mixed(batch)` and returns the answer.
pub trait Layer {
    /// Flies `batch` through `inner`.
    fn fly(
        &mut self,
        inner: &mut dyn Evaluator,
        batch: &MixedBatch<'_>,
    ) -> Result<Flights, EvalError>;
}

/// An evaluator `inner` with a layer around it.
#[derive(Debug)]
pub struct Wrapped<L, E> {
    /// What the wrapper adds (and keeps: counts, say).
    pub layer: L,
    /// The evaluator wrapped.
    pub inner: E,
}

impl<L, E> Wrapped<L, E> {
    /// `inner` wrapped in `layer`.
    pub fn new(layer: L, inner: E) -> Wrapped<L, E> {
        Wrapped { layer, inner }
    }
}

impl<L: Layer, E: Evaluator> Evaluator for Wrapped<L, E> {
    fn backend(&self) -> &'static str {
        self.inner.backend()
    }

    fn adapter(&self) -> String {
        self.inner.adapter()
    }

    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
        self.layer.fly(&mut self.inner, batch)
    }
}

/// Reports the progress of every batch that comes without a hook of its own to one hook:
/// how a command's progress display follows the evaluator a run makes
/// ([`super::progress`]). A batch's own hook, where it has one, wins.
#[derive(Clone, Debug)]
pub struct Reporting(pub FlightHook);

impl Reporting {
    /// `inner`, its batches' progress told to `hook` (`None`: `inner` as it is, boxed).
    pub fn wrap<'a>(
        hook: Option<FlightHook>,
        inner: Box<dyn Evaluator + Send + 'a>,
    ) -> Box<dyn Evaluator + Send + 'a> {
        match hook {
            Some(h) => Box::new(Wrapped::new(Reporting(h), inner)),
            None => inner,
        }
    }
}

impl Layer for Reporting {
    fn fly(
        &mut self,
        inner: &mut dyn Evaluator,
        batch: &MixedBatch<'_>,
    ) -> Result<Flights, EvalError> {
        inner.fly_mixed(&batch.with_hook(batch.hook.or(Some(&self.0))))
    }
}
