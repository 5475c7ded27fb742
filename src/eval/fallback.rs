//! Falling back to the CPU: with `--backend auto`, a lost device
//! ([`EvalError::DeviceLost`]: device lost, out of memory, a failed submission) becomes a
//! warning, and the batch that failed and every later one are flown by the CPU reference
//! instead. A bad request ([`EvalError::Request`]: a batch or world the backend refuses)
//! is an error like on any backend, not a reason to fall back: the CPU might accept what
//! the GPU refused, and the run would silently change backends over a bug or a
//! misconfiguration. The failed call returned no results, so no
//! generation is lost or evaluated twice, and since the backends agree bit for bit the run
//! goes on exactly as it would have.

use super::{CpuEvaluator, EvalError, Evaluator, Flights, MixedBatch};

/// A primary evaluator with the CPU reference behind it.
pub struct Fallback {
    primary: Option<Box<dyn Evaluator + Send>>,
    cpu: CpuEvaluator,
    warned: Option<String>,
}

impl Fallback {
    /// Falls back from `primary` to the CPU when its device is lost.
    pub fn new(primary: Box<dyn Evaluator + Send>) -> Fallback {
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

    /// The batch's hook is told by whichever flies it, the primary or the CPU.
    fn fly_mixed(&mut self, batch: &MixedBatch<'_>) -> Result<Flights, EvalError> {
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
    /// Warns (a `log` warning) that the primary backend failed with `e`, and drops it for
    /// the rest of the run.
    fn give_up(&mut self, e: EvalError) {
        if let Some(p) = self.primary.take() {
            log::warn!(
                "the {} backend failed ({e}); evaluating on the CPU for the rest of the run",
                p.backend()
            );
        }
        self.warned = Some(e.to_string());
    }
}
