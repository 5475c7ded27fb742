//! A config's scenario sets resolved against its world ([`RunConfig::scenario_set`]):
//! random draws come from the run's seed on their own stream ([`Op::Scenarios`]), so the
//! same seed gives the same sets on every machine, backend and thread count, and no
//! other draw of a run changes when sets are added. The resolved config keeps the draw's
//! spec, not its scenarios: resolving again re-draws the same ones.

use super::config::RunConfig;
use crate::algo::rng::Op;
use crate::algo::Streams;
use crate::world::{Scenario, World, WorldError};

/// The training and test scenarios of a run, each checked against the world.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioSet {
    /// The training set: `[scenarios.train]`'s, or the world's own scenario alone.
    pub train: Vec<Scenario>,
    /// The test set: `[scenarios.test]`'s, or none.
    pub test: Vec<Scenario>,
}

/// The individual of [`Op::Scenarios`] each set draws from: 0 for the training set, 1 for
/// the test set (generation 0 of the run's own seed, whatever the islands).
pub fn set_stream(streams: Streams, set: &str) -> crate::algo::rng::Rng {
    let individual = u64::from(set == "test");
    streams.rng(0, individual, Op::Scenarios)
}

impl RunConfig {
    /// The config's scenario sets resolved on `world` (this config's [`RunConfig::world`]):
    /// every listed scenario checked, every draw drawn from the run's seed. Without
    /// `[scenarios.train]` the training set is the world's own scenario (the set of one).
    pub fn scenario_set(&self, world: &World) -> Result<ScenarioSet, WorldError> {
        let streams = Streams::new(self.seed);
        let resolve = |name: &str, set: &Option<crate::world::SetConfig>| match set {
            Some(set) => world.resolve_set(name, set, &mut set_stream(streams, name)),
            None => Ok(Vec::new()),
        };
        let mut train = resolve("train", &self.scenarios.train)?;
        if self.scenarios.train.is_none() {
            train.push(world.own_scenario());
        }
        let test = resolve("test", &self.scenarios.test)?;
        Ok(ScenarioSet { train, test })
    }

    /// Refuses, in one line, to fly a config with scenario sets: this build reads and
    /// checks them, but fitness over a set is not built yet (issue 36's next step), and a
    /// run that flew `[scenario]` alone would say nothing of the sets it was given.
    pub fn refuse_unflown_sets(&self) -> Result<(), super::RunError> {
        if self.scenarios.is_empty() {
            return Ok(());
        }
        Err(super::RunError::Other(
            "this build reads and checks [scenarios.train] and [scenarios.test] but does not fly them yet (fitness over a scenario set is still to come); remove the [scenarios] tables to run [scenario]'s own start and target".into(),
        ))
    }
}

#[cfg(test)]
mod tests;
