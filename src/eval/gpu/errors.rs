//! The device's errors: wgpu's error scopes around each request, the faults it reports
//! outside them (an uncaptured error, a lost device), and their translation into an
//! [`EvalError`] of one line that says whether the request was refused or the device is
//! unusable.

use std::fmt;

use super::GpuEvaluator;
use crate::eval::EvalError;

/// One line, whatever wgpu's message holds.
pub(super) fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// [`EvalError::DeviceLost`] with `text` on one line.
pub(super) fn lost(text: impl fmt::Display) -> EvalError {
    EvalError::DeviceLost(one_line(&text.to_string()))
}

/// [`EvalError::Request`] with `text` on one line.
pub(super) fn request(text: impl fmt::Display) -> EvalError {
    EvalError::Request(one_line(&text.to_string()))
}

/// What a validation error inside [`scoped`] means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ErrorKind {
    /// The request was refused (a buffer, binding or texture the device does not allow,
    /// a pipeline it cannot build): [`EvalError::Request`].
    Request,
    /// The device failed (a write or submission of a request already validated):
    /// [`EvalError::DeviceLost`].
    DeviceLost,
}

/// Runs `f` inside out-of-memory, validation and internal error scopes and turns what
/// they catch into an error that says `what` failed: running out of memory and internal
/// errors leave the device unusable ([`EvalError::DeviceLost`]); a validation error is
/// what `validation` says.
pub(super) fn scoped<T>(
    device: &wgpu::Device,
    what: &str,
    validation_kind: ErrorKind,
    f: impl FnOnce() -> T,
) -> Result<T, EvalError> {
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let value = f();
    let oom = pollster::block_on(oom.pop());
    let validation = pollster::block_on(validation.pop());
    let internal = pollster::block_on(internal.pop());
    match (oom, validation, internal) {
        (Some(e), _, _) => Err(lost(format!("{what}: the GPU is out of memory ({e})"))),
        (None, Some(e), _) if validation_kind == ErrorKind::Request => {
            Err(request(format!("{what}: {e}")))
        }
        (None, Some(e), _) | (None, None, Some(e)) => Err(lost(format!("{what}: {e}"))),
        (None, None, None) => Ok(value),
    }
}

/// The first error the device reported outside an error scope (and whether it was a
/// validation error), and whether the device was lost.
#[derive(Debug, Default)]
pub(super) struct Faults {
    pub(super) uncaptured: Option<(String, ErrorKind)>,
    pub(super) lost: Option<String>,
}

impl GpuEvaluator {
    /// The first fault the device reported outside an error scope since the last check
    /// (a validation error is a refused request), or its loss.
    pub(super) fn check_faults(&self) -> Result<(), EvalError> {
        let mut f = self.faults.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(lost) = &f.lost {
            return Err(EvalError::DeviceLost(format!(
                "the GPU device ({}) was lost: {lost}",
                self.info.name
            )));
        }
        match f.uncaptured.take() {
            Some((e, ErrorKind::Request)) => {
                return Err(EvalError::Request(format!("GPU error: {e}")))
            }
            Some((e, ErrorKind::DeviceLost)) => {
                return Err(EvalError::DeviceLost(format!("GPU error: {e}")))
            }
            None => {}
        }
        Ok(())
    }
}
