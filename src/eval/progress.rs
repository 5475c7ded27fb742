//! Progress of a batch in flight, for a display: an evaluator flying a batch with a
//! [`FlightHook`] ([`super::MixedBatch::hook`]) tells it how many drones of the batch it is
//! flying have landed, after each chunk it evaluates (a rayon chunk on the CPU, a
//! dispatched chunk on a GPU). Nothing else changes: the results are the same with a hook
//! or without, and an evaluator without one does no counting at all.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Called as `hook(done, total)`: `done` drones of the batch of `total` in flight have
/// landed. Calls may come from several threads at once and out of order (a call saying
/// 300 may follow one saying 400), so a display keeps the largest `done` it has seen; each
/// non-empty batch makes exactly one call with `done == total`, its last chunk's; an empty
/// batch makes none.
#[derive(Clone)]
pub struct FlightHook(Arc<dyn Fn(u64, u64) + Send + Sync>);

impl FlightHook {
    /// A hook calling `f(done, total)`.
    pub fn new(f: impl Fn(u64, u64) + Send + Sync + 'static) -> FlightHook {
        FlightHook(Arc::new(f))
    }

    /// The counter of a batch of `total` drones about to fly.
    pub fn batch(&self, total: usize) -> Flown<'_> {
        Flown {
            hook: self,
            done: AtomicU64::new(0),
            total: total as u64,
        }
    }
}

impl fmt::Debug for FlightHook {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("FlightHook")
    }
}

/// The drones of one batch landed so far ([`FlightHook::batch`]).
#[derive(Debug)]
pub struct Flown<'a> {
    hook: &'a FlightHook,
    done: AtomicU64,
    total: u64,
}

impl Flown<'_> {
    /// `n` more drones have landed: tells the hook how many have in all (nothing for 0).
    pub fn add(&self, n: usize) {
        if n == 0 {
            return;
        }
        let n = n as u64;
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        (self.hook.0)(done, self.total);
    }
}

/// [`Flown::add`] on a counter that may be absent.
pub fn add(flown: Option<&Flown<'_>>, n: usize) {
    if let Some(f) = flown {
        f.add(n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn the_total_is_reached_once_whatever_the_order_of_the_chunks() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let s = seen.clone();
        let hook = FlightHook::new(move |d, t| s.lock().unwrap().push((d, t)));
        let flown = hook.batch(10);
        std::thread::scope(|sc| {
            for n in [3, 0, 4, 3] {
                let f = &flown;
                sc.spawn(move || f.add(n));
            }
        });
        let seen = seen.lock().unwrap();
        assert_eq!(seen.len(), 3, "{seen:?}");
        assert!(seen.iter().all(|&(d, t)| t == 10 && d <= 10));
        assert_eq!(seen.iter().filter(|&&(d, _)| d == 10).count(), 1);
    }
}
