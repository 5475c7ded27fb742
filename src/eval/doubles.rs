//! Evaluators that stand in for another, each a [`Layer`] of one method: the call counter
//! ([`Count`], which `compare` also reports from), the injected device fault ([`FailOn`],
//! which [`super::backend::INJECT_FAULT_ENV`] turns on) and the perturbed result
//! ([`Perturbation`], which `verify` must catch).

use super::layer::{Layer, Wrapped};
use super::{EvalError, Evaluator, Flights, MixedBatch};

/// Counts the calls reaching the evaluator it wraps: single-population batches (one part,
/// no per-drone index: [`super::EvaluatorExt::fly_programs`]) and mixed batches (every
/// drone's part named, as the driver flies several lanes) apart.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Count {
    /// Single-population calls.
    pub single: u64,
    /// Mixed-batch calls.
    pub mixed: u64,
}

impl Count {
    /// Calls of either kind.
    pub fn calls(&self) -> u64 {
        self.single + self.mixed
    }
}

impl Layer for Count {
    fn fly(
        &mut self,
        inner: &mut dyn Evaluator,
        batch: &MixedBatch<'_>,
    ) -> Result<Flights, EvalError> {
        if batch.is_single() {
            self.single += 1;
        } else {
            self.mixed += 1;
        }
        inner.fly_mixed(batch)
    }
}

/// An evaluator whose calls are counted ([`Count`]).
pub type Counting<E> = Wrapped<Count, E>;

impl<E> Wrapped<Count, E> {
    /// Counts `inner`'s calls from zero.
    pub fn counting(inner: E) -> Counting<E> {
        Wrapped::new(Count::default(), inner)
    }

    /// Calls of either kind so far.
    pub fn calls(&self) -> u64 {
        self.layer.calls()
    }
}

/// The device lost on the `n`-th call (counting from 1) and every call after
/// ([`EvalError::DeviceLost`]), the calls before flown by the evaluator wrapped: for
/// testing the fault paths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FailOn {
    /// The failing call.
    pub n: usize,
    /// Calls so far.
    pub calls: usize,
}

impl Layer for FailOn {
    fn fly(
        &mut self,
        inner: &mut dyn Evaluator,
        batch: &MixedBatch<'_>,
    ) -> Result<Flights, EvalError> {
        self.calls += 1;
        if self.calls >= self.n {
            return Err(EvalError::DeviceLost(format!(
                "injected fault: device lost on call {}",
                self.calls
            )));
        }
        inner.fly_mixed(batch)
    }
}

/// An evaluator whose device is lost on its `n`-th call ([`FailOn`]).
pub type FailAfter<E> = Wrapped<FailOn, E>;

impl<E> Wrapped<FailOn, E> {
    /// `inner`, its device lost on call `n` (counting from 1; 0 counts as 1) and after.
    pub fn failing_on(n: usize, inner: E) -> FailAfter<E> {
        Wrapped::new(
            FailOn {
                n: n.max(1),
                calls: 0,
            },
            inner,
        )
    }
}

/// Results that differ from the evaluator's it wraps in drone `drone` (its heading
/// turned by one degree): for testing that a comparison of two evaluators bites.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Perturbation {
    /// The drone whose result is changed.
    pub drone: usize,
}

impl Layer for Perturbation {
    fn fly(
        &mut self,
        inner: &mut dyn Evaluator,
        batch: &MixedBatch<'_>,
    ) -> Result<Flights, EvalError> {
        let mut f = inner.fly_mixed(batch)?;
        if let Some(x) = f.results.get_mut(self.drone) {
            x.heading = (x.heading + 1) % 360;
        }
        Ok(f)
    }
}

/// An evaluator whose results are perturbed in one drone ([`Perturbation`]).
pub type Perturb<E> = Wrapped<Perturbation, E>;
