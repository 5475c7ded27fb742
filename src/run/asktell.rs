//! Ask/tell: a run whose fitness comes from outside the engine, for a caller that keeps
//! the loop (a Python optimiser's `ask()` and `tell()`).
//!
//! It is the driver's phases ([`super::driver::Driver`]) over one lane, with the caller
//! in the evaluator's place: [`AskTell::ask`] hands the caller an evaluation phase's
//! chromosomes, [`AskTell::tell`] answers with their evaluations and moves the driver on
//! to its next phase (recording a generation when one completes). Exactly one tell
//! answers each ask: a tell without one, or a second tell of the same ask, is refused,
//! and so is a fitness or a component that is NaN or infinite. GEP asks once a
//! generation; clonal selection and CLONALG twice (the clones and the fresh lymphocytes,
//! in their order); generation 0 once. The same streams from the config's seed and the
//! same budget check as a run, so that evaluations equal to a flight's give the
//! populations of a run, bit for bit.

use super::config::RunConfig;
use super::driver::{Driver, RunState};
use super::timings::Timings;
use super::RunError;
use crate::algo::Streams;
use crate::eval::Evaluation;
use crate::genome::Chromosome;
use crate::world::World;

/// A run driven by its caller's evaluations: [`AskTell::ask`], then [`AskTell::tell`],
/// until `ask` returns `None`.
pub struct AskTell {
    cfg: RunConfig,
    world: World,
    driver: Driver,
    /// The chromosomes of the phase in progress, not yet told.
    asked: Option<Vec<Chromosome>>,
    /// Whether the caller has asked for them (a tell answers an ask, not the phase
    /// prepared after the last tell).
    handed: bool,
    /// The generation and the evaluation phase (from 0) of the last ask.
    phase: Option<(u64, usize)>,
    /// Whether the run is over.
    over: bool,
}

impl AskTell {
    /// An ask/tell run of `cfg` (validated here; its world is built for the caller's
    /// flights and the scoring of generation records).
    pub fn new(cfg: RunConfig) -> Result<AskTell, RunError> {
        cfg.validate()
            .map_err(|m| RunError::Other(format!("invalid config: {m}")))?;
        if !cfg.scenarios.is_empty() {
            return Err(RunError::Other(
                "ask/tell takes one evaluation a chromosome from its caller, so the config's [scenarios] sets would not be flown; remove them, or evaluate each chromosome over your own scenarios".into(),
            ));
        }
        let world = cfg.world()?;
        let mut driver = Driver::new(false);
        driver.push(cfg.clone(), Streams::new(cfg.seed), None);
        Ok(AskTell {
            cfg,
            world,
            driver,
            asked: None,
            handed: false,
            phase: None,
            over: false,
        })
    }

    /// The config.
    pub fn config(&self) -> &RunConfig {
        &self.cfg
    }

    /// The config's world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The chromosomes the next evaluation phase needs evaluated, or `None` once the run
    /// is over (its generations flown or its budget spent). Asking again before telling
    /// returns the same chromosomes.
    pub fn ask(&mut self) -> Option<&[Chromosome]> {
        self.prepare();
        self.handed = self.asked.is_some();
        self.asked.as_deref()
    }

    /// Moves the driver on to the next phase that needs evaluations, or the run's end.
    fn prepare(&mut self) {
        while self.asked.is_none() && !self.over {
            let Some(generation) = self.driver.begin() else {
                self.over = true;
                self.phase = None;
                break;
            };
            let asked = self.driver.ask();
            match asked.first() {
                Some(a) => {
                    let g = a.genomes;
                    self.asked = Some((0..g.len()).map(|d| g.chromosome(d)).collect());
                    self.phase = Some(match self.phase {
                        Some((at, k)) if at == generation => (generation, k + 1),
                        _ => (generation, 0),
                    });
                }
                None => {
                    drop(asked);
                    self.driver.record(Timings::default());
                }
            }
        }
    }

    /// Answers the chromosomes of the last [`AskTell::ask`] with their evaluations, one
    /// each, in order; then moves on to the next phase or the run's end, so that
    /// [`AskTell::state`] is current. Refused (nothing changes): a tell without an ask, a
    /// second tell of one ask, a wrong count, and a fitness or component that is NaN or
    /// infinite (a negative one is taken: lower is better, below zero too).
    pub fn tell(&mut self, evaluations: Vec<Evaluation>) -> Result<(), RunError> {
        let asked = match &self.asked {
            Some(a) if self.handed => a,
            _ => {
                return Err(RunError::Other(
                    "tell without an ask: each tell answers one ask(); call ask() for the chromosomes to evaluate first".into(),
                ))
            }
        };
        if evaluations.len() != asked.len() {
            return Err(RunError::Other(format!(
                "told {} evaluations for the {} chromosomes asked",
                evaluations.len(),
                asked.len()
            )));
        }
        for (i, e) in evaluations.iter().enumerate() {
            let c = e.components;
            let values = [
                ("fitness", e.fitness),
                ("distance", c.distance),
                ("health", c.health),
                ("power", c.power),
                ("cycles", c.cycles),
            ];
            if let Some((what, v)) = values.into_iter().find(|(_, v)| !v.is_finite()) {
                return Err(RunError::Other(format!(
                    "the {what} of chromosome {i} is {v}: fitness and components must be finite numbers"
                )));
            }
        }
        self.asked = None;
        self.handed = false;
        self.driver.tell(vec![evaluations])?;
        self.prepare();
        Ok(())
    }

    /// The driver's phase the chromosomes of the last [`AskTell::ask`] belong to: their
    /// generation and its evaluation phase, from 0 (GEP has one a generation, clonal
    /// selection and CLONALG two, generation 0 one); `None` before the first ask and once
    /// the run is over.
    pub fn phase(&self) -> Option<(u64, usize)> {
        self.phase
    }

    /// The last complete generation's state (none before generation 0 is told).
    pub fn state(&self) -> Option<&RunState> {
        self.driver.state(0)
    }

    /// Whether the run is over.
    pub fn is_over(&self) -> bool {
        self.over
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{CpuEvaluator, EvaluatorExt};
    use crate::run::config::AlgorithmKind;
    use std::sync::atomic::AtomicBool;

    fn small(algorithm: AlgorithmKind) -> RunConfig {
        RunConfig {
            algorithm,
            generations: 4,
            population: 16,
            genes: 3,
            head: 3,
            ..RunConfig::default()
        }
    }

    #[test]
    fn flights_told_give_the_populations_of_a_run() {
        for (algorithm, phases) in [
            (AlgorithmKind::Gep, 1),
            (AlgorithmKind::Clonal, 2),
            (AlgorithmKind::Clonalg, 2),
        ] {
            let cfg = small(algorithm);
            let world = cfg.world().unwrap();
            let mut cpu = CpuEvaluator::new();
            let mut want = Vec::new();
            let stop = AtomicBool::new(false);
            crate::run::execute(&cfg, &world, &mut cpu, None, &stop, &mut |s: &RunState| {
                want.push(s.population.clone());
                Ok(())
            })
            .unwrap();
            let mut at = AskTell::new(cfg.clone()).unwrap();
            let (mut got, mut asks, mut seen) = (Vec::new(), 0, Vec::new());
            while let Some(c) = at.ask() {
                let c = c.to_vec();
                asks += 1;
                seen.push(at.phase().unwrap());
                let before = at.state().map(|s| s.generation);
                at.tell(cpu.evaluate(&world, &c).unwrap()).unwrap();
                if at.state().map(|s| s.generation) != before {
                    got.push(at.state().unwrap().population.clone());
                }
            }
            assert_eq!(asks, 1 + phases * 4, "{algorithm:?}");
            let want_seen: Vec<(u64, usize)> = std::iter::once((0, 0))
                .chain((1..=4).flat_map(|g| (0..phases).map(move |k| (g, k))))
                .collect();
            assert_eq!(seen, want_seen, "{algorithm:?}");
            assert_eq!(at.phase(), None);
            assert_eq!(got, want, "{algorithm:?}");
        }
    }

    #[test]
    fn a_wrong_count_a_nan_or_an_infinity_is_refused() {
        let mut at = AskTell::new(small(AlgorithmKind::Gep)).unwrap();
        assert!(at.tell(Vec::new()).is_err());
        let n = at.ask().unwrap().len();
        let c = at.ask().unwrap().to_vec();
        let mut cpu = CpuEvaluator::new();
        let mut e = cpu.evaluate(at.world(), &c).unwrap();
        assert!(at.tell(e[1..].to_vec()).is_err());
        e[0].fitness = f64::NAN;
        assert!(at.tell(e.clone()).is_err());
        e[0].fitness = 1.0;
        for bad in [f64::INFINITY, f64::NEG_INFINITY] {
            e[2].fitness = bad;
            let m = at.tell(e.clone()).unwrap_err().to_string();
            assert!(m.contains("chromosome 2"), "{m}");
            e[2].fitness = 1.0;
            e[3].components.health = bad;
            let m = at.tell(e.clone()).unwrap_err().to_string();
            assert!(m.contains("health of chromosome 3"), "{m}");
            e[3].components.health = 0.0;
        }
        assert_eq!(e.len(), n);
        at.tell(e).unwrap();
        assert_eq!(at.state().unwrap().generation, 0);
    }

    #[test]
    fn scenario_sets_are_refused_not_ignored() {
        let cfg = RunConfig::from_toml(
            "[scenarios.train]\nlist = [{ start = [100, 100], target = [600, 600] }]",
            None,
        )
        .unwrap();
        let m = AskTell::new(cfg).err().unwrap().to_string();
        assert!(m.contains("[scenarios] sets would not be flown"), "{m}");
    }

    #[test]
    fn one_tell_answers_one_ask() {
        let mut at = AskTell::new(small(AlgorithmKind::Gep)).unwrap();
        let c = at.ask().unwrap().to_vec();
        let mut cpu = CpuEvaluator::new();
        let e = cpu.evaluate(at.world(), &c).unwrap();
        at.tell(e.clone()).unwrap();
        assert_eq!(at.state().unwrap().generation, 0);
        let before = at.state().unwrap().clone();
        // A second tell of the same ask would score chromosomes never asked for.
        let m = at.tell(e).unwrap_err().to_string();
        assert!(m.contains("tell without an ask"), "{m}");
        assert_eq!(at.state().unwrap(), &before);
        let c = at.ask().unwrap().to_vec();
        at.tell(cpu.evaluate(at.world(), &c).unwrap()).unwrap();
        assert_eq!(at.state().unwrap().generation, 1);
    }
}
