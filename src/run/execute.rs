//! The driver's two common uses: one run ([`execute`], telling an observer — the run
//! lifecycle's checkpoints, files and progress, [`crate::session`] — about every
//! generation) and many independent lanes side by side ([`run_all`]: `reproduce`,
//! `compare`). Both go through the one generation loop, [`super::driver::generations`].

use std::sync::atomic::{AtomicBool, Ordering};

use super::config::RunConfig;
use super::driver::{generations, Driver, Hooks};
use super::rows::Keep;
use super::state::RunState;
use super::timings::Timings;
use super::RunError;
use crate::algo::Streams;
use crate::eval::Evaluator;
use crate::world::World;

/// Told about every generation as it completes.
pub trait Observer {
    /// Generation `state.generation` is complete.
    fn generation(&mut self, state: &RunState) -> Result<(), RunError>;
}

impl<F: FnMut(&RunState) -> Result<(), RunError>> Observer for F {
    fn generation(&mut self, state: &RunState) -> Result<(), RunError> {
        self(state)
    }
}

/// Runs `cfg` from its initial population (or from `resume`) until generation
/// `cfg.generations`, until `cfg.max_evaluations` drones have been flown, or until `stop`
/// is raised; the last two are checked after each generation, so the generation that
/// crosses the budget completes.
pub fn execute(
    cfg: &RunConfig,
    world: &World,
    evaluator: &mut dyn Evaluator,
    resume: Option<RunState>,
    stop: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<RunState, RunError> {
    let mut state = resume;
    execute_into(
        cfg,
        world,
        evaluator,
        &mut state,
        Keep::Every,
        stop,
        observer,
    )?;
    Ok(state.expect("a run that succeeds has a state"))
}

/// One run's hooks: the stop flag before each generation, the observer after.
struct Single<'a> {
    stop: &'a AtomicBool,
    observer: &'a mut dyn Observer,
}

impl Hooks for Single<'_> {
    fn proceed(&mut self, _driver: &Driver) -> Result<bool, RunError> {
        Ok(!self.stop.load(Ordering::SeqCst))
    }

    fn recorded(&mut self, _g: u64, driver: &mut Driver, _t: Timings) -> Result<(), RunError> {
        self.observer.generation(driver.state(0).expect("recorded"))
    }
}

/// [`execute`], keeping the state in `state`: when a generation fails (a backend fault),
/// `state` still holds the last complete generation, so that it can be checkpointed and
/// continued on another backend. The state keeps `keep` of its rows.
pub fn execute_into(
    cfg: &RunConfig,
    world: &World,
    evaluator: &mut dyn Evaluator,
    state: &mut Option<RunState>,
    keep: Keep,
    stop: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<(), RunError> {
    let mut driver = Driver::new(true).keeping(keep);
    driver.push(cfg.clone(), Streams::new(cfg.seed), state.take());
    let ran = generations(
        &mut driver,
        &[world],
        evaluator,
        &mut Single { stop, observer },
    );
    *state = driver.into_states().pop().flatten();
    ran.map(|_| ())
}

/// One population of a many-lane run: its config (algorithm, sizes, shape), its world
/// and its random streams.
#[derive(Clone, Debug)]
pub struct Lane<'w> {
    /// The population's config.
    pub cfg: RunConfig,
    /// The world it flies in; every lane of one landscape shares one evaluator call.
    pub world: &'w World,
    /// Its random streams.
    pub streams: Streams,
}

/// Progress after each generation.
struct Progress<'a>(&'a mut dyn FnMut(u64, u64));

impl Hooks for Progress<'_> {
    fn recorded(&mut self, g: u64, driver: &mut Driver, _t: Timings) -> Result<(), RunError> {
        (self.0)(g, driver.flown());
        Ok(())
    }
}

/// Runs every lane from its initial population to its config's last generation or until
/// it has flown its `max_evaluations` drones (checked after each generation, as
/// [`execute`] does), all in lockstep: every drone of an evaluation phase flown in one
/// evaluator call per landscape. Calls `progress(generation, drones)` after each
/// generation, with the drones flown so far by every lane together. Returns each lane's
/// final state (no timings) and the evaluator calls made.
pub fn run_all(
    lanes: Vec<Lane<'_>>,
    evaluator: &mut dyn Evaluator,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(Vec<RunState>, u64), RunError> {
    let mut driver = Driver::new(false);
    let worlds: Vec<&World> = lanes.iter().map(|l| l.world).collect();
    for lane in lanes {
        driver.push(lane.cfg, lane.streams, None);
    }
    let calls = generations(&mut driver, &worlds, evaluator, &mut Progress(progress))?;
    let states = driver
        .into_states()
        .into_iter()
        .map(|s| s.expect("every lane has flown generation 0"))
        .collect();
    Ok((states, calls))
}
