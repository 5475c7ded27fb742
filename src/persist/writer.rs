//! The output writer: one thread that writes a run's checkpoints and history files while
//! the loop goes on breeding and flying the next generation.
//!
//! Generation g + 1 depends on g's flights, but not on g's files, so the loop hands each
//! generation's output to this thread as one job and goes on. The queue is bounded: a new
//! job first waits for the one before it to land ([`Background::submit`]), so at most one
//! generation's states are held for writing, and a job's files land in the order the
//! generations completed. A job's copy of the population stores costs nothing: it shares
//! the loop's buffers (copy on write), which generation g + 1 only reads (its parents),
//! and lets them go ([`give_back`]) before generation g + 2 breeds into them. Each file is still written atomically (a temporary file renamed
//! into place), so a checkpoint is whole when it appears. The end of a run, a stop and a
//! fault wait for the last job ([`Background::wait`]; dropping the writer waits too), and
//! a job's failure is returned by the next `submit` or `wait`.
//!
//! Where the thread cannot be started, the jobs run at once on the caller's thread.

use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::algo::Population;
use crate::genome::store::Genomes;
use crate::run::{RunError, RunState};

/// One generation's output.
pub(crate) type Job = Box<dyn FnOnce() -> Result<(), RunError> + Send>;

/// The writer thread and the jobs given to it that have not been waited for.
pub(crate) struct Background {
    jobs: Option<SyncSender<Job>>,
    results: Receiver<Result<(), RunError>>,
    thread: Option<JoinHandle<()>>,
    outstanding: usize,
    /// Copies of states written by earlier jobs, whose buffers the next copy reuses.
    spare: Arc<Mutex<Vec<RunState>>>,
}

impl Background {
    /// Starts the thread (or, where it cannot start, a writer that runs jobs at once).
    pub(crate) fn new() -> Background {
        let (jobs, inbox) = sync_channel::<Job>(1);
        let (outbox, results) = channel();
        let thread = std::thread::Builder::new()
            .name("immunooptidrone-writer".into())
            .spawn(move || {
                for job in inbox {
                    if outbox.send(job()).is_err() {
                        break;
                    }
                }
            })
            .ok();
        Background {
            jobs: thread.is_some().then_some(jobs),
            results,
            thread,
            outstanding: 0,
            spare: Arc::new(Mutex::new(Vec::new())),
        }
    }

    /// Waits until every job given so far has landed; the first failure among them.
    pub(crate) fn wait(&mut self) -> Result<(), RunError> {
        let mut first = Ok(());
        while self.outstanding > 0 {
            let r = self.results.recv().unwrap_or_else(|_| {
                self.outstanding = 1;
                Err(RunError::Output(
                    "the output writer stopped before its files were written".into(),
                ))
            });
            self.outstanding -= 1;
            if first.is_ok() {
                first = r;
            }
        }
        first
    }

    /// Waits for the job before (returning its failure, if any), then hands `job` to the
    /// thread.
    pub(crate) fn submit(&mut self, job: Job) -> Result<(), RunError> {
        self.wait()?;
        let Some(jobs) = &self.jobs else {
            return job();
        };
        match jobs.try_send(job) {
            Ok(()) => {
                self.outstanding += 1;
                Ok(())
            }
            // The queue is empty after the wait, so only a stopped thread refuses.
            Err(TrySendError::Full(job) | TrySendError::Disconnected(job)) => {
                self.jobs = None;
                job()
            }
        }
    }

    /// A copy of `states` for a job to write, made in buffers an earlier job gave back
    /// where there are some. Call it after [`Background::wait`] (or [`Background::submit`]
    /// of the job before), so that no job still reads them.
    pub(crate) fn copy(&self, states: &[RunState]) -> Vec<RunState> {
        let mut pool = self.spare.lock().unwrap_or_else(|p| p.into_inner());
        states
            .iter()
            .map(|s| match pool.pop() {
                Some(mut d) => {
                    copy_state(&mut d, s);
                    d
                }
                None => s.clone(),
            })
            .collect()
    }

    /// Where a job gives its copies back for the next copy to reuse.
    pub(crate) fn spare(&self) -> Arc<Mutex<Vec<RunState>>> {
        Arc::clone(&self.spare)
    }
}

impl Drop for Background {
    /// Waits for the last job (its failure, if any, is dropped: a caller that needs it
    /// calls [`Background::wait`] first).
    fn drop(&mut self) {
        let _ = self.wait();
        self.jobs = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Gives a job's written `states` back to `spare` for the next copy to reuse, less their
/// population stores: those share their buffers with the loop's (copy on write,
/// [`Genomes`]'s `Clone`), and are let go here so that the loop finds them its own again
/// when it next breeds into them, and copies nothing.
pub(crate) fn give_back(spare: &Mutex<Vec<RunState>>, mut states: Vec<RunState>) {
    for s in &mut states {
        let shape = s.population.genomes.shape();
        s.population.genomes = Genomes::new(shape);
    }
    spare
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .extend(states);
}

/// Makes `dst` a copy of `src`, reusing `dst`'s buffers; the population store is shared,
/// not copied (copy on write).
pub(crate) fn copy_state(dst: &mut RunState, src: &RunState) {
    // Destructured so that a field added to either type is not forgotten here.
    let RunState {
        generation,
        population,
        history,
        best_ever,
        evaluations,
        node_evaluations,
        timings,
        improvements,
    } = src;
    let Population {
        genomes,
        ids,
        evals,
        next_id,
    } = population;
    dst.generation = *generation;
    dst.population.genomes.clone_from(genomes);
    dst.population.ids.clone_from(ids);
    dst.population.evals.clone_from(evals);
    dst.population.next_id = *next_id;
    dst.history.clone_from(history);
    dst.best_ever.clone_from(best_ever);
    dst.evaluations = *evaluations;
    dst.node_evaluations = *node_evaluations;
    dst.timings.clone_from(timings);
    dst.improvements.clone_from(improvements);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::Duration;

    #[test]
    fn jobs_land_in_order_and_drop_waits_for_the_last() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let landed = Arc::new(AtomicUsize::new(0));
        {
            let mut w = Background::new();
            for k in 0..4 {
                let (mine, done) = (Arc::clone(&seen), Arc::clone(&landed));
                w.submit(Box::new(move || {
                    std::thread::sleep(Duration::from_millis(30));
                    mine.lock().unwrap().push(k);
                    done.fetch_add(1, Ordering::SeqCst);
                    Ok(())
                }))
                .unwrap();
                // Submitting waited for the job before: every earlier one has landed.
                assert!(landed.load(Ordering::SeqCst) >= k);
            }
        }
        assert_eq!(*seen.lock().unwrap(), [0, 1, 2, 3]);
    }

    #[test]
    fn a_failure_comes_back_from_the_next_wait() {
        let mut w = Background::new();
        w.submit(Box::new(|| Err(RunError::Output("disk full".into()))))
            .unwrap();
        let e = w.wait().unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert!(w.wait().is_ok());
        w.submit(Box::new(|| Err(RunError::Output("again".into()))))
            .unwrap();
        let e = w.submit(Box::new(|| Ok(()))).unwrap_err();
        assert_eq!(e.to_string(), "again");
    }

    #[test]
    fn a_job_that_panics_is_a_failure_not_a_hang() {
        let mut w = Background::new();
        w.submit(Box::new(|| panic!("a bug in a job"))).unwrap();
        assert!(w.wait().is_err());
        // Later jobs still run, on the caller's thread.
        let ran = Arc::new(AtomicUsize::new(0));
        let r = Arc::clone(&ran);
        w.submit(Box::new(move || {
            r.fetch_add(1, Ordering::SeqCst);
            Ok(())
        }))
        .unwrap();
        w.wait().unwrap();
        assert_eq!(ran.load(Ordering::SeqCst), 1);
    }
}
