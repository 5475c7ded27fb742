//! Falling back to the CPU: with `--backend auto`, a lost device
//! ([`EvalError::DeviceLost`]: device lost, out of memory, a failed submission) becomes a
//! warning, and the batch that failed and every later one are flown by the CPU reference
//! instead. A bad request ([`EvalError::Request`]: a batch or world the backend refuses)
//! is an error like on any backend, not a reason to fall back: the CPU might accept what
//! the GPU refused, and the run would silently change backends over a bug or a
//! misconfiguration. The failed call returned no results, so no
//! generation is lost or evaluated twice, and since the backends agree bit for bit the run
//! goes on exactly as it would have.

use super::{CpuEvaluator, EvalError, Evaluator, FlightHook, MixedBatch};
use crate::layout::DroneResult;

/// A primary evaluator with the CPU reference behind it.
pub struct Fallback {
    primary: Option<Box<dyn Evaluator>>,
    cpu: CpuEvaluator,
    warned: Option<String>,
}

impl Fallback {
    /// Falls back from `primary` to the CPU when its device is lost.
    pub fn new(primary: Box<dyn Evaluator>) -> Fallback {
        Fallback {
            primary: Some(primary),
            cpu: CpuEvaluator::new(),
            warned: None,
        }
    }

    /// The error that caused the fall back, if one happened.
    pub fn fault(&self) -> Option<&str> {
        self.warned.as_deref()
    }
}

impl Evaluator for Fallback {
    fn backend(&self) -> &'static str {
        match &self.primary {
            Some(p) => p.backend(),
            None => self.cpu.backend(),
        }
    }

    fn adapter(&self) -> String {
        match &self.primary {
            Some(p) => p.adapter(),
            None => format!("{} (after a GPU fault)", self.cpu.adapter()),
        }
    }

    fn kernel_seconds(&self) -> Option<f64> {
        self.primary.as_ref().and_then(|p| p.kernel_seconds())
    }

    /// The primary evaluator and the CPU behind it both report.
    fn set_flight_hook(&mut self, hook: Option<FlightHook>) {
        if let Some(p) = &mut self.primary {
            p.set_flight_hook(hook.clone());
        }
        self.cpu.set_flight_hook(hook);
    }

    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        if let Some(p) = &mut self.primary {
            match p.fly_mixed(batch) {
                Ok(r) => return Ok(r),
                Err(e) if !e.is_device_lost() => return Err(e),
                Err(e) => self.give_up(e),
            }
        }
        self.cpu.fly_mixed(batch)
    }
}

impl Fallback {
    /// Warns that the primary backend failed with `e`, and drops it for the rest of the run.
    fn give_up(&mut self, e: EvalError) {
        if let Some(p) = self.primary.take() {
            eprintln!(
                "warning: the {} backend failed ({e}); evaluating on the CPU for the rest of the run",
                p.backend()
            );
        }
        self.warned = Some(e.to_string());
    }
}

/// An evaluator that counts the calls reaching its inner one: single-population batches
/// (one part, no per-drone index: [`super::EvaluatorExt::fly_programs`]) and mixed
/// batches (every drone's part named, as lockstep flies them) apart.
pub struct Counting<E> {
    /// The evaluator.
    pub inner: E,
    /// Single-population calls.
    pub single: u64,
    /// Mixed-batch calls.
    pub mixed: u64,
}

impl<E> Counting<E> {
    /// Counts `inner`'s calls from zero.
    pub fn new(inner: E) -> Counting<E> {
        Counting {
            inner,
            single: 0,
            mixed: 0,
        }
    }

    /// Calls of either kind.
    pub fn calls(&self) -> u64 {
        self.single + self.mixed
    }
}

impl<E: Evaluator> Evaluator for Counting<E> {
    fn backend(&self) -> &'static str {
        self.inner.backend()
    }

    fn adapter(&self) -> String {
        self.inner.adapter()
    }

    fn kernel_seconds(&self) -> Option<f64> {
        self.inner.kernel_seconds()
    }

    fn set_flight_hook(&mut self, hook: Option<FlightHook>) {
        self.inner.set_flight_hook(hook)
    }

    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        if batch.is_single() {
            self.single += 1;
        } else {
            self.mixed += 1;
        }
        self.inner.fly_mixed(batch)
    }
}

/// An evaluator whose device is lost on its `n`-th call (counting from 1) and every call
/// after ([`EvalError::DeviceLost`]), delegating to an inner one before: for testing the
/// fault paths.
pub struct FailAfter<E> {
    /// The evaluator before the fault.
    pub inner: E,
    /// The failing call.
    pub n: usize,
    /// Calls so far.
    pub calls: usize,
}

impl<E: Evaluator> Evaluator for FailAfter<E> {
    fn backend(&self) -> &'static str {
        self.inner.backend()
    }

    fn adapter(&self) -> String {
        self.inner.adapter()
    }

    fn kernel_seconds(&self) -> Option<f64> {
        self.inner.kernel_seconds()
    }

    fn set_flight_hook(&mut self, hook: Option<FlightHook>) {
        self.inner.set_flight_hook(hook)
    }

    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        self.fail_now()?;
        self.inner.fly_mixed(batch)
    }
}

impl<E> FailAfter<E> {
    /// Counts a call, failing it from the `n`-th on.
    fn fail_now(&mut self) -> Result<(), EvalError> {
        self.calls += 1;
        if self.calls >= self.n {
            return Err(EvalError::DeviceLost(format!(
                "injected fault: device lost on call {}",
                self.calls
            )));
        }
        Ok(())
    }
}

/// An evaluator whose results differ from its inner one's in drone `drone` (its heading
/// turned by one degree): for testing that a comparison of two evaluators bites.
pub struct Perturb<E> {
    /// The evaluator whose results are perturbed.
    pub inner: E,
    /// The drone whose result is changed.
    pub drone: usize,
}

impl<E: Evaluator> Evaluator for Perturb<E> {
    fn backend(&self) -> &'static str {
        self.inner.backend()
    }

    fn adapter(&self) -> String {
        self.inner.adapter()
    }

    fn kernel_seconds(&self) -> Option<f64> {
        self.inner.kernel_seconds()
    }

    fn set_flight_hook(&mut self, hook: Option<FlightHook>) {
        self.inner.set_flight_hook(hook)
    }

    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Vec<DroneResult>, EvalError> {
        let r = self.inner.fly_mixed(batch)?;
        Ok(self.perturbed(r))
    }
}

impl<E> Perturb<E> {
    /// `r` with drone `self.drone`'s heading turned by one degree.
    fn perturbed(&self, mut r: Vec<DroneResult>) -> Vec<DroneResult> {
        if let Some(x) = r.get_mut(self.drone) {
            x.heading = (x.heading + 1) % 360;
        }
        r
    }
}
