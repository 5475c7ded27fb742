//! The stop a run's caller asks for, and why ([`StopFlag`]).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// A stop asked for by the caller (Ctrl-C, SIGTERM, a binding's interrupt, a failed
/// output stream): the run finishes the generation in flight, persists it and returns
/// [`Outcome::Interrupted`](super::Outcome::Interrupted). Clones share the flag.
#[derive(Clone, Debug, Default)]
pub struct StopFlag {
    raised: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
    reason: Arc<Mutex<Option<String>>>,
}

impl StopFlag {
    /// A flag not raised.
    pub fn new() -> StopFlag {
        StopFlag::default()
    }

    /// Raises the flag, naming the signal that asked for it, if one did.
    pub fn raise(&self, signal: Option<i32>) {
        if let Some(s) = signal {
            self.signal.store(s as usize, Ordering::SeqCst);
        }
        self.raised.store(true, Ordering::SeqCst);
    }

    /// Raises the flag for `reason`, which an interrupted run's `summary.json` records as
    /// `stopped` (the first reason given stays).
    pub fn raise_because(&self, signal: Option<i32>, reason: String) {
        self.reason
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get_or_insert(reason);
        self.raise(signal);
    }

    /// The reason the flag was raised for, if one was given.
    pub fn reason(&self) -> Option<String> {
        self.reason
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Whether a stop was asked for.
    pub fn is_raised(&self) -> bool {
        self.raised.load(Ordering::SeqCst)
    }

    /// The signal that asked for the stop, if one did.
    pub fn signal(&self) -> Option<i32> {
        match self.signal.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }

    /// The flag and the signal number it shares, for a signal handler to set
    /// (`signal_hook::flag::register` and `register_usize`).
    pub fn handles(&self) -> (Arc<AtomicBool>, Arc<AtomicUsize>) {
        (Arc::clone(&self.raised), Arc::clone(&self.signal))
    }

    pub(super) fn flag(&self) -> &AtomicBool {
        &self.raised
    }
}
