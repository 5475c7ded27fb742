//! A fault hook, **for tests only**: with the environment variable [`FAULT_ENV`]
//! (`IMMUNOOPTIDRONE_FAULT_AT`) set to the name of a [`Step`], the process kills itself
//! (SIGKILL, as abruptly as a power cut; `abort` where there is no such signal) when it
//! reaches that step of a new run, each a moment before the run's first checkpoint has
//! landed. `tests/rundir.rs` kills a run at each step and checks that the same command,
//! run again without `--force`, gives the uninterrupted run's files.
//!
//! The variable is read once per process; unset (or naming no step), the hook costs one
//! load of a settled `OnceLock` per step reached and does nothing.

use std::sync::OnceLock;

/// The environment variable naming the step to die at.
pub const FAULT_ENV: &str = "IMMUNOOPTIDRONE_FAULT_AT";

/// A step of a new run before its first checkpoint has landed, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// `dir-created`: the run directory exists (made, or found).
    DirCreated,
    /// `dir-locked`: it is locked and the lock file names this process.
    DirLocked,
    /// `marker-written`: its `.immunooptidrone.incomplete` marker has landed (an earlier
    /// run's files, if any, are not yet removed).
    MarkerWritten,
    /// `config-written`: `config.toml` has landed.
    ConfigWritten,
    /// `generation-0-flown`: generation 0's drones have flown (no file of theirs
    /// written yet).
    Generation0Flown,
    /// `checkpoint-temporary`: the first checkpoint's temporary file is written and
    /// fsynced, not yet renamed.
    CheckpointTemporary,
    /// `checkpoint-renamed`: the first checkpoint has been renamed into place; the
    /// marker is not yet removed.
    CheckpointRenamed,
}

impl Step {
    /// Every step, in the order a run reaches them.
    pub const ALL: [Step; 7] = [
        Step::DirCreated,
        Step::DirLocked,
        Step::MarkerWritten,
        Step::ConfigWritten,
        Step::Generation0Flown,
        Step::CheckpointTemporary,
        Step::CheckpointRenamed,
    ];

    /// Its name, as [`FAULT_ENV`] gives it.
    pub fn name(self) -> &'static str {
        match self {
            Step::DirCreated => "dir-created",
            Step::DirLocked => "dir-locked",
            Step::MarkerWritten => "marker-written",
            Step::ConfigWritten => "config-written",
            Step::Generation0Flown => "generation-0-flown",
            Step::CheckpointTemporary => "checkpoint-temporary",
            Step::CheckpointRenamed => "checkpoint-renamed",
        }
    }
}

/// The step [`FAULT_ENV`] names, read once.
fn armed() -> Option<Step> {
    static AT: OnceLock<Option<Step>> = OnceLock::new();
    *AT.get_or_init(|| {
        let v = std::env::var(FAULT_ENV).ok()?;
        Step::ALL.into_iter().find(|s| s.name() == v.trim())
    })
}

/// The run has reached `step`: the process dies here if [`FAULT_ENV`] names it.
pub fn reached(step: Step) {
    if armed() == Some(step) {
        die();
    }
}

fn die() -> ! {
    #[cfg(unix)]
    {
        let _ = signal_hook::low_level::raise(signal_hook::consts::SIGKILL);
    }
    std::process::abort()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_step_has_its_own_name() {
        let names: std::collections::BTreeSet<&str> = Step::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(names.len(), Step::ALL.len());
        // Unset in the test process: reaching any step does nothing.
        if std::env::var_os(FAULT_ENV).is_none() {
            for s in Step::ALL {
                reached(s);
            }
        }
    }
}
