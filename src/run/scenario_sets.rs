//! A config's scenario sets resolved against its world ([`RunConfig::scenario_set`]):
//! random draws come from the run's seed on their own stream ([`Op::Scenarios`]), so the
//! same seed gives the same sets on every machine, backend and thread count, and no
//! other draw of a run changes when sets are added. The resolved config keeps the draw's
//! spec, not its scenarios: resolving again re-draws the same ones.

use super::config::RunConfig;
use crate::algo::rng::Op;
use crate::algo::Streams;
use crate::eval::{Evaluation, Evaluator, Part};
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::Chromosome;
use crate::layout::END_TARGET;
use crate::world::{Aggregate, Scenario, World, WorldError};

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
    /// every listed scenario checked, every draw drawn from the run's seed (or from its
    /// own `seed`, where it gives one). Without `[scenarios.train]` the training set is
    /// the world's own scenario (the set of one).
    pub fn scenario_set(&self, world: &World) -> Result<ScenarioSet, WorldError> {
        let resolve = |name: &str, set: &Option<crate::world::SetConfig>| match set {
            Some(set) => {
                let seed = set.random.as_ref().and_then(|d| d.seed);
                let streams = Streams::new(seed.unwrap_or(self.seed));
                world.resolve_set(name, set, &mut set_stream(streams, name))
            }
            None => Ok(Vec::new()),
        };
        let mut train = resolve("train", &self.scenarios.train)?;
        if self.scenarios.train.is_none() {
            train.push(world.own_scenario());
        }
        let test = resolve("test", &self.scenarios.test)?;
        Ok(ScenarioSet { train, test })
    }

    /// The worlds a lane of this config flies in ([`SetWorlds`]), on `world` (this
    /// config's [`RunConfig::world`]).
    pub fn set_worlds(&self, world: &World) -> Result<SetWorlds, WorldError> {
        if self.scenarios.is_empty() {
            return Ok(SetWorlds::single(world));
        }
        let sets = self.scenario_set(world)?;
        let lower = |set: &[Scenario]| -> Result<Vec<World>, WorldError> {
            set.iter().map(|s| world.with_scenario(s)).collect()
        };
        Ok(SetWorlds {
            train: match self.scenarios.train {
                // The set of one is the world itself, as a run without sets flies it.
                None => vec![world.clone()],
                Some(_) => lower(&sets.train)?,
            },
            test: lower(&sets.test)?,
            aggregate: self.scenarios.aggregate,
        })
    }
}

/// The worlds a lane flies in: one per training scenario (the world itself where the
/// config names no training set) and one per test scenario, every one sharing the
/// world's heightmap, and how a drone's fitness over a set is made of its fitness in
/// each ([`Aggregate`]).
#[derive(Clone, Debug)]
pub struct SetWorlds {
    /// One world per training scenario, in the set's order; at least one.
    pub train: Vec<World>,
    /// One world per test scenario; none where the config has no test set.
    pub test: Vec<World>,
    /// The aggregate over a set.
    pub aggregate: Aggregate,
}

/// A drone's score on the test set: its aggregate fitness and the share of the test
/// scenarios whose flight ended at the target ([`END_TARGET`]: within `reach` of it).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TestScore {
    /// The aggregate of equation 4 over the test scenarios.
    pub fitness: f64,
    /// Test scenarios reached, over the test scenarios (0 to 1).
    pub success: f64,
}

impl SetWorlds {
    /// The set of one: `world`'s own scenario, no test set.
    pub fn single(world: &World) -> SetWorlds {
        SetWorlds {
            train: vec![world.clone()],
            test: Vec::new(),
            aggregate: Aggregate::Mean,
        }
    }

    /// Flights each drone takes per evaluation: the training scenarios.
    pub fn flights(&self) -> u64 {
        self.train.len() as u64
    }

    /// Each drone's evaluation over a set from its evaluation in each scenario
    /// (`per_scenario[k][d]`: drone `d` in scenario `k`): its fitness the set's
    /// [`Aggregate`] of its fitness in each; its components the mean of each component;
    /// its final state its first scenario's; its node counts the sum over the scenarios.
    /// One scenario's evaluations are returned as they are.
    pub fn over_set(&self, mut per_scenario: Vec<Vec<Evaluation>>) -> Vec<Evaluation> {
        if per_scenario.len() == 1 {
            return per_scenario.pop().expect("one");
        }
        let k = per_scenario.len() as f64;
        let drones = per_scenario.first().map_or(0, Vec::len);
        let mut fitness = Vec::with_capacity(per_scenario.len());
        (0..drones)
            .map(|d| {
                fitness.clear();
                fitness.extend(per_scenario.iter().map(|s| s[d].fitness));
                let mut e = per_scenario[0][d];
                let mean = |f: fn(&Evaluation) -> f64| {
                    per_scenario.iter().map(|s| f(&s[d])).sum::<f64>() / k
                };
                e.components.distance = mean(|e| e.components.distance);
                e.components.health = mean(|e| e.components.health);
                e.components.power = mean(|e| e.components.power);
                e.components.cycles = mean(|e| e.components.cycles);
                e.nodes = per_scenario.iter().map(|s| s[d].nodes).sum();
                e.executed_nodes = per_scenario.iter().map(|s| s[d].executed_nodes).sum();
                e.fitness = self.aggregate.of(&fitness);
                e
            })
            .collect()
    }

    /// A drone's [`TestScore`] from its evaluation in each test scenario, in order; none
    /// where there is no test set.
    pub fn test_score(&self, per_scenario: &[Evaluation]) -> Option<TestScore> {
        if per_scenario.is_empty() {
            return None;
        }
        let fitness: Vec<f64> = per_scenario.iter().map(|e| e.fitness).collect();
        let reached = per_scenario
            .iter()
            .filter(|e| e.result.end == END_TARGET)
            .count();
        Some(TestScore {
            fitness: self.aggregate.of(&fitness),
            success: reached as f64 / per_scenario.len() as f64,
        })
    }
}

#[cfg(test)]
mod flown_tests;
#[cfg(test)]
mod tests;

/// What `summary.json` reports of a run with a test set: the final generation's best
/// and its top five, each with its fitness on the training set and on the test set.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Generalisation {
    /// The aggregate over a set (`mean`, `worst`, `cvar 0.25`).
    pub aggregate: String,
    /// Training scenarios.
    pub train_scenarios: usize,
    /// Test scenarios.
    pub test_scenarios: usize,
    /// The final generation's best: its training fitness (the run's `best`).
    pub best_train: f64,
    /// Its fitness on the test set.
    pub best_test: f64,
    /// The generalisation gap: `best_test − best_train` (positive: worse on the scenarios
    /// it never trained on).
    pub gap: f64,
    /// The share of the test scenarios it reached.
    pub best_success: f64,
    /// The final generation's top five (over every island), best first.
    pub top: Vec<Tested>,
}

/// One drone of [`Generalisation::top`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tested {
    /// Its training fitness.
    pub train: f64,
    /// Its fitness on the test set.
    pub test: f64,
    /// The share of the test scenarios it reached.
    pub success: f64,
}

impl SetWorlds {
    /// Each of `members`' [`TestScore`], every member on every test scenario in one
    /// evaluator call; none where there is no test set.
    pub fn test_scores(
        &self,
        evaluator: &mut dyn Evaluator,
        members: &[Chromosome],
    ) -> Result<Vec<TestScore>, super::RunError> {
        let Some(shape) = members.first().map(Chromosome::shape) else {
            return Ok(Vec::new());
        };
        if self.test.is_empty() {
            return Ok(Vec::new());
        }
        let programs = ProgramBatch::new(shape, members);
        let batches: Vec<(Part<'_>, &dyn Programs)> = self
            .test
            .iter()
            .map(|world| (Part { world, shape }, &programs as &dyn Programs))
            .collect();
        let per = super::flights::evaluate_batches(evaluator, &batches, &mut 0)?;
        Ok((0..members.len())
            .filter_map(|d| {
                let mine: Vec<Evaluation> = per.iter().map(|w| w[d]).collect();
                self.test_score(&mine)
            })
            .collect())
    }

    /// The [`Generalisation`] of the final generation's `ranked` best (fitness and
    /// chromosome, best first; five at most are flown), none without a test set.
    pub fn generalisation(
        &self,
        evaluator: &mut dyn Evaluator,
        ranked: &[(f64, Chromosome)],
    ) -> Result<Option<Generalisation>, super::RunError> {
        if self.test.is_empty() || ranked.is_empty() {
            return Ok(None);
        }
        let top = &ranked[..ranked.len().min(5)];
        let chromosomes: Vec<Chromosome> = top.iter().map(|(_, c)| c.clone()).collect();
        let scores = self.test_scores(evaluator, &chromosomes)?;
        let tested: Vec<Tested> = top
            .iter()
            .zip(&scores)
            .map(|(&(train, _), t)| Tested {
                train,
                test: t.fitness,
                success: t.success,
            })
            .collect();
        let best = tested[0];
        Ok(Some(Generalisation {
            aggregate: self.aggregate.name(),
            train_scenarios: self.train.len(),
            test_scenarios: self.test.len(),
            best_train: best.train,
            best_test: best.test,
            gap: best.test - best.train,
            best_success: best.success,
            top: tested,
        }))
    }
}
