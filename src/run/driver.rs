//! The driver: any number of lanes (populations, each with its config, algorithm and
//! random streams) advanced generation by generation, every lane's ask of an evaluation
//! phase flown together, and the one generation loop ([`generations`]) that a single run,
//! the islands, `reproduce` and `compare` all go through.
//!
//! A generation is [`Driver::begin`], then [`Driver::ask`] and [`Driver::tell`] until the
//! ask is empty, then [`Driver::record`]. The loop flies each ask in one evaluator call
//! per landscape ([`super::flights`]); an ask/tell caller ([`super::asktell`]) answers it
//! instead. A lane's state changes only when the generation is recorded (its algorithm
//! writes the new population into a slot of its own until then), so a generation
//! abandoned halfway (a backend fault) leaves every lane at its last complete
//! generation, even a lane whose own phases were all flown. Nothing here knows which backend evaluates, and nothing here writes a
//! file: the caller's [`Hooks`] see every generation.

use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::config::{AlgorithmKind, RunConfig};
use super::rows::Keep;
use super::scenario_sets::{SetWorlds, TestScore};
use super::timings::Timings;
use super::RunError;
use crate::algo::clonal::Clonal;
use crate::algo::clonalg::Clonalg;
use crate::algo::gep::Gep;
use crate::algo::{Algorithm, Ask, Population, Streams};
use crate::eval::{Evaluation, Evaluator, Part};
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::store::Genomes;
use crate::genome::Shape;
use crate::world::World;

pub use super::state::{HistoryRow, IslandsState, RunState};
pub use super::summary::{end_name, FunctionResult, Summary};

/// The algorithm a config asks for.
pub fn algorithm(cfg: &RunConfig) -> Box<dyn Algorithm> {
    match cfg.algorithm {
        AlgorithmKind::Gep => Box::new(Gep::new(cfg.gep.clone(), cfg.genome, cfg.population)),
        AlgorithmKind::Clonal => {
            Box::new(Clonal::new(cfg.clonal.clone(), cfg.genome, cfg.population))
        }
        AlgorithmKind::Clonalg => Box::new(Clonalg::new(
            cfg.clonalg.clone(),
            cfg.genome,
            cfg.population,
        )),
    }
}

/// Whether the run has flown the `max_evaluations` drones it may.
pub fn budget_spent(cfg: &RunConfig, state: &RunState) -> bool {
    cfg.max_evaluations
        .is_some_and(|max| state.evaluations >= max)
}

/// What a lane has flown since its last recorded generation.
#[derive(Clone, Debug)]
struct Tally {
    drones: u64,
    nodes: u64,
    /// The lowest fitness the lane flew since the driver began.
    best_flown: f64,
    /// The drones since the last record that flew lower than every drone before them:
    /// (their 1-based place among those drones, their fitness).
    minima: Vec<(u64, f64)>,
}

impl Tally {
    fn new() -> Tally {
        Tally {
            drones: 0,
            nodes: 0,
            best_flown: f64::INFINITY,
            minima: Vec::new(),
        }
    }

    /// Counts `evals`, each of `flights` flights (its training scenarios): a drone's
    /// place is the flights flown once its last scenario is.
    fn count(&mut self, evals: &[Evaluation], flights: u64) {
        for e in evals {
            self.drones += flights;
            if e.fitness < self.best_flown {
                self.best_flown = e.fitness;
                self.minima.push((self.drones, e.fitness));
            }
            self.nodes += e.nodes;
        }
    }
}

/// One lane of a driver.
struct Lane {
    cfg: RunConfig,
    streams: Streams,
    alg: Box<dyn Algorithm>,
    /// The last complete generation; `None` before generation 0 is.
    state: Option<RunState>,
    /// Where the generation in progress is written: the state's population takes its
    /// place when the generation is recorded, and this slot gets the one before (for the
    /// algorithm to reuse), so the state stays whole until then.
    next: Population,
    /// The (empty) population generation 0 breeds from.
    empty: Population,
    /// Whether the lane takes part in the generation in progress.
    stepping: bool,
    /// Whether its part of the generation in progress is complete.
    complete: bool,
    /// Whether its last ask awaits its tell.
    asked: bool,
    /// How many chromosomes that ask holds.
    asked_len: usize,
    tally: Tally,
    /// Flights per drone evaluated: its training scenarios (1 until the loop knows
    /// them, and for an ask/tell caller's evaluations).
    flights: u64,
    /// The test score of the generation in progress's best, for its history row.
    test: Option<TestScore>,
}

impl Lane {
    /// The generation the lane steps next, if it has one due: its config's generations
    /// not all flown, its budget not spent.
    fn due(&self) -> Option<u64> {
        match &self.state {
            None => Some(0),
            Some(s) => (s.generation < self.cfg.generations && !budget_spent(&self.cfg, s))
                .then_some(s.generation + 1),
        }
    }
}

/// One lane's batch of an evaluation phase.
pub struct Asked<'a> {
    /// The lane.
    pub lane: usize,
    /// The chromosomes to fly, with their compiled programs.
    pub genomes: &'a Genomes,
}

/// Lanes advanced in lockstep, generation by generation, through their algorithms' asks
/// and tells.
pub struct Driver {
    lanes: Vec<Lane>,
    /// The generation in progress.
    current: Option<u64>,
    /// Whether each lane's state records its generations' timings (a single run's do;
    /// islands keep theirs in the run's [`IslandsState`]).
    timed: bool,
    /// Which of their rows the lanes' states keep.
    keep: Keep,
}

impl Driver {
    /// A driver of no lanes; `timed`: whether the lanes' states record timings.
    pub fn new(timed: bool) -> Driver {
        Driver {
            lanes: Vec::new(),
            current: None,
            timed,
            keep: Keep::Every,
        }
    }

    /// The driver, its lanes' states keeping `keep` of their rows (every row by default;
    /// only the latest where a run directory's files hold the rest).
    pub fn keeping(mut self, keep: Keep) -> Driver {
        self.keep = keep;
        self
    }

    /// Adds a lane of `cfg` drawing from `streams`, from its initial population or from
    /// `state`; returns its index.
    pub fn push(&mut self, cfg: RunConfig, streams: Streams, mut state: Option<RunState>) -> usize {
        let shape = cfg.shape();
        if let Some(s) = state.as_mut() {
            s.keep(self.keep);
        }
        self.lanes.push(Lane {
            alg: algorithm(&cfg),
            cfg,
            streams,
            state,
            next: Population::new(shape),
            empty: Population::new(shape),
            stepping: false,
            complete: false,
            asked: false,
            asked_len: 0,
            tally: Tally::new(),
            flights: 1,
            test: None,
        });
        self.lanes.len() - 1
    }

    /// Lanes.
    pub fn len(&self) -> usize {
        self.lanes.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.lanes.is_empty()
    }

    /// Lane `i`'s last complete generation.
    pub fn state(&self, i: usize) -> Option<&RunState> {
        self.lanes[i].state.as_ref()
    }

    /// Every lane's last complete generation, in lane order.
    pub fn states(&self) -> impl Iterator<Item = Option<&RunState>> {
        self.lanes.iter().map(|l| l.state.as_ref())
    }

    /// Every lane's last complete generation, lent out (every lane has one): give them
    /// back with [`Driver::put_states`] before the next generation.
    pub fn take_states(&mut self) -> Vec<RunState> {
        self.lanes
            .iter_mut()
            .filter_map(|l| l.state.take())
            .collect()
    }

    /// Gives back the states [`Driver::take_states`] lent, in lane order.
    pub fn put_states(&mut self, states: Vec<RunState>) {
        for (l, s) in self.lanes.iter_mut().zip(states) {
            l.state = Some(s);
        }
    }

    /// Every lane's last complete generation, ending the driver.
    pub fn into_states(self) -> Vec<Option<RunState>> {
        self.lanes.into_iter().map(|l| l.state).collect()
    }

    /// Whether any lane has a complete generation.
    pub fn started(&self) -> bool {
        self.lanes.iter().any(|l| l.state.is_some())
    }

    /// Drones flown by every lane together, as of their last complete generations.
    pub fn flown(&self) -> u64 {
        self.states().flatten().map(|s| s.evaluations).sum()
    }

    /// Begins the next generation of every lane that has one due (the earliest such
    /// generation, should lanes differ), or goes on with the one in progress; `None` when
    /// no lane has a generation due.
    pub fn begin(&mut self) -> Option<u64> {
        if self.current.is_some() {
            return self.current;
        }
        let g = self.lanes.iter().filter_map(Lane::due).min()?;
        for l in &mut self.lanes {
            l.stepping = l.due() == Some(g);
            l.complete = false;
        }
        self.current = Some(g);
        self.current
    }

    /// The next evaluation phase of the generation in progress: the batch of every
    /// stepping lane whose generation is not yet complete, in lane order; empty once every
    /// lane's is (or none is in progress). Asking again before telling returns the same
    /// batches. The lanes breed in parallel.
    pub fn ask(&mut self) -> Vec<Asked<'_>> {
        let Some(g) = self.current else {
            return Vec::new();
        };
        self.lanes
            .par_iter_mut()
            .enumerate()
            .filter_map(|(i, l)| {
                if !l.stepping || l.complete {
                    return None;
                }
                let pop = l.state.as_ref().map_or(&l.empty, |s| &s.population);
                match l.alg.ask(g, pop, l.streams) {
                    Ask::Fly(genomes) => {
                        l.asked = true;
                        l.asked_len = genomes.len();
                        Some(Asked { lane: i, genomes })
                    }
                    Ask::Complete => {
                        l.complete = true;
                        None
                    }
                }
            })
            .collect()
    }

    /// Answers the last [`Driver::ask`]: each asked lane's evaluations, in its order.
    pub fn tell(&mut self, evaluations: Vec<Vec<Evaluation>>) -> Result<(), RunError> {
        let asked: Vec<usize> = (0..self.lanes.len())
            .filter(|&i| self.lanes[i].asked)
            .collect();
        if asked.is_empty() {
            return Err(RunError::Other(
                "tell without an ask: ask for the chromosomes to evaluate first".into(),
            ));
        }
        if evaluations.len() != asked.len() {
            return Err(RunError::Other(format!(
                "told the evaluations of {} lanes; {} were asked",
                evaluations.len(),
                asked.len()
            )));
        }
        if let Some((&i, e)) = asked
            .iter()
            .zip(&evaluations)
            .find(|(&i, e)| e.len() != self.lanes[i].asked_len)
        {
            return Err(RunError::Other(format!(
                "told {} evaluations for lane {i}'s {} chromosomes",
                e.len(),
                self.lanes[i].asked_len
            )));
        }
        let mut told: Vec<Option<Vec<Evaluation>>> = vec![None; self.lanes.len()];
        for (&i, evals) in asked.iter().zip(evaluations) {
            told[i] = Some(evals);
        }
        self.lanes.par_iter_mut().zip(told).for_each(|(l, evals)| {
            let Some(evals) = evals else {
                return;
            };
            l.tally.count(&evals, l.flights);
            l.asked = false;
            let pop = l.state.as_ref().map_or(&l.empty, |s| &s.population);
            l.alg.tell(pop, &mut l.next, evals);
        });
        Ok(())
    }

    /// Lane `i`'s population of the generation in progress, complete and not yet
    /// recorded: the island model's migration changes it here.
    pub fn completed_population(&mut self, i: usize) -> &mut Population {
        &mut self.lanes[i].next
    }

    /// Records the generation in progress, complete in every stepping lane: its history
    /// row, best, counts and diversity columns, and (in a timed driver) `timings`, the
    /// lanes in parallel. Returns the time it took.
    pub fn record(&mut self, timings: Timings) -> Duration {
        let Some(g) = self.current.take() else {
            return Duration::ZERO;
        };
        let t = Instant::now();
        let timings = self.timed.then_some(timings);
        let keep = self.keep;
        self.lanes
            .par_iter_mut()
            .filter(|l| l.stepping)
            .for_each(|l| {
                debug_assert!(l.complete, "lane's generation {g} complete");
                let best_flown = l.tally.best_flown;
                let Tally {
                    drones,
                    nodes,
                    minima,
                    ..
                } = std::mem::replace(
                    &mut l.tally,
                    Tally {
                        best_flown,
                        ..Tally::new()
                    },
                );
                match &mut l.state {
                    None => {
                        let pop = std::mem::replace(&mut l.next, Population::new(l.cfg.shape()));
                        let mut s = RunState::initial(pop, drones, nodes, timings, &minima);
                        s.keep(keep);
                        l.state = Some(s);
                    }
                    Some(s) => {
                        std::mem::swap(&mut s.population, &mut l.next);
                        s.advance(drones, nodes, timings, &minima);
                    }
                }
                let s = l.state.as_mut().expect("set above");
                if let (Some(t), Some(row)) = (l.test.take(), s.history.last_mut()) {
                    row.test_fitness = Some(t.fitness);
                    row.test_success = Some(t.success);
                }
                s.record_diversity(l.streams);
                l.stepping = false;
            });
        t.elapsed()
    }

    /// The worlds each lane flies in, from its config and `worlds[lane]`, the lanes of one
    /// world and one config sharing them ([`SetWorlds`]); each lane is told its flights
    /// per drone. Returns the sets and each lane's index into them.
    fn set_worlds(&mut self, worlds: &[&World]) -> Result<(Vec<SetWorlds>, Vec<usize>), RunError> {
        let mut sets: Vec<SetWorlds> = Vec::new();
        // The lane each set was made for.
        let mut made_for: Vec<usize> = Vec::new();
        let mut set_of = Vec::with_capacity(self.lanes.len());
        for (i, l) in self.lanes.iter().enumerate() {
            let same = made_for.iter().position(|&j| {
                let c = &self.lanes[j].cfg;
                worlds[j].id == worlds[i].id
                    && c.seed == l.cfg.seed
                    && c.scenarios == l.cfg.scenarios
            });
            set_of.push(match same {
                Some(k) => k,
                None => {
                    sets.push(l.cfg.set_worlds(worlds[i])?);
                    made_for.push(i);
                    sets.len() - 1
                }
            });
        }
        for (l, &k) in self.lanes.iter_mut().zip(&set_of) {
            l.flights = sets[k].flights();
        }
        Ok((sets, set_of))
    }

    /// The best member of each stepping lane's generation in progress, complete and not
    /// yet recorded, for the lanes `with` keeps: (lane, member).
    fn pending_bests(&self, with: impl Fn(usize) -> bool) -> Vec<(usize, crate::algo::Member)> {
        self.lanes
            .iter()
            .enumerate()
            .filter(|&(i, l)| l.stepping && with(i))
            .map(|(i, l)| (i, l.next.best()))
            .collect()
    }

    /// Adds `output` to the output time of each lane's last recorded generation (in a
    /// timed driver).
    fn add_output(&mut self, output: Duration) {
        if !self.timed {
            return;
        }
        for l in &mut self.lanes {
            if let Some(s) = l.state.as_mut() {
                s.timings.add_output(None, output.as_secs_f64());
            }
        }
    }
}

/// What the generation loop tells its caller, and asks it.
pub trait Hooks {
    /// Before each generation but generation 0: whether to go on (false: stop, as on a
    /// signal).
    fn proceed(&mut self, _driver: &Driver) -> Result<bool, RunError> {
        Ok(true)
    }

    /// Generation `generation` is bred and flown in every stepping lane, not yet
    /// recorded: the island model migrates here.
    fn settle(&mut self, _generation: u64, _driver: &mut Driver) -> Result<(), RunError> {
        Ok(())
    }

    /// Generation `generation` is recorded in every stepping lane; `timings` are its
    /// evaluation, host and diversity times. The time this takes counts as the
    /// generation's output time.
    fn recorded(
        &mut self,
        generation: u64,
        driver: &mut Driver,
        timings: Timings,
    ) -> Result<(), RunError>;
}

/// The generation loop: advances every lane of `driver` generation after generation
/// until none has one due or `hooks` says stop, each evaluation phase's asks flown in one
/// evaluator call per landscape, lane `i` in `worlds[i]`: on every training scenario of
/// its config's sets ([`SetWorlds`]; the world's own scenario alone where it names none),
/// each drone's fitness the set's aggregate. Where a lane has a test set, the best of each
/// of its generations then flies it (all lanes' in one more call) for the generation's
/// history row; it is never told to the algorithm. Returns the evaluator calls made. When
/// a generation fails, every lane is still at its last complete generation.
pub fn generations(
    driver: &mut Driver,
    worlds: &[&World],
    evaluator: &mut dyn Evaluator,
    hooks: &mut dyn Hooks,
) -> Result<u64, RunError> {
    let (sets, set_of) = driver.set_worlds(worlds)?;
    let mut calls = 0;
    loop {
        if driver.started() && !hooks.proceed(driver)? {
            return Ok(calls);
        }
        let Some(g) = driver.begin() else {
            return Ok(calls);
        };
        let t = Instant::now();
        let mut evaluation = Duration::ZERO;
        loop {
            let asked = driver.ask();
            if asked.is_empty() {
                break;
            }
            let e = Instant::now();
            let lanes: Vec<Flown<'_>> = asked
                .iter()
                .map(|a| {
                    (
                        &sets[set_of[a.lane]],
                        a.genomes.shape(),
                        a.genomes as &dyn Programs,
                    )
                })
                .collect();
            let evals = fly_sets(evaluator, &lanes, |s| &s.train, &mut calls);
            evaluation += e.elapsed();
            let told = lanes
                .iter()
                .zip(evals?)
                .map(|((set, _, _), per)| set.over_set(per))
                .collect();
            driver.tell(told)?;
        }
        hooks.settle(g, driver)?;
        let e = Instant::now();
        test_bests(driver, &sets, &set_of, evaluator, &mut calls)?;
        evaluation += e.elapsed();
        let mut timings = Timings {
            evaluation_s: evaluation.as_secs_f64(),
            host_s: (t.elapsed() - evaluation).as_secs_f64(),
            output_s: 0.0,
        };
        timings.output_s = driver.record(timings).as_secs_f64();
        let t = Instant::now();
        let r = hooks.recorded(g, driver, timings);
        driver.add_output(t.elapsed());
        r?;
    }
}

/// A lane's drones to fly: its sets, their shape and their programs.
type Flown<'a> = (&'a SetWorlds, Shape, &'a dyn Programs);

/// Flies each lane's drones on every world of `which` of its set, every lane and world in
/// one evaluator call per landscape: per lane, its evaluations per world
/// (`[world][drone]`), scored in each world.
fn fly_sets<'w>(
    evaluator: &mut dyn Evaluator,
    lanes: &[Flown<'w>],
    which: impl Fn(&'w SetWorlds) -> &'w [World],
    calls: &mut u64,
) -> Result<Vec<Vec<Vec<Evaluation>>>, RunError> {
    let mut batches: Vec<(Part<'_>, &dyn Programs)> = Vec::new();
    for &(set, shape, programs) in lanes {
        for world in which(set) {
            batches.push((Part { world, shape }, programs));
        }
    }
    let mut evals = super::flights::evaluate_batches(evaluator, &batches, calls)?.into_iter();
    Ok(lanes
        .iter()
        .map(|&(set, _, _)| evals.by_ref().take(which(set).len()).collect())
        .collect())
}

/// Flies the best of each stepping lane's generation in progress on its test set (every
/// lane's in one call per landscape), for the generation's history row.
fn test_bests(
    driver: &mut Driver,
    sets: &[SetWorlds],
    set_of: &[usize],
    evaluator: &mut dyn Evaluator,
    calls: &mut u64,
) -> Result<(), RunError> {
    let bests = driver.pending_bests(|i| !sets[set_of[i]].test.is_empty());
    if bests.is_empty() {
        return Ok(());
    }
    let programs: Vec<ProgramBatch> = bests
        .iter()
        .map(|(_, m)| ProgramBatch::new(m.chromosome.shape(), std::slice::from_ref(&m.chromosome)))
        .collect();
    let lanes: Vec<Flown<'_>> = bests
        .iter()
        .zip(&programs)
        .map(|((i, m), p)| (&sets[set_of[*i]], m.chromosome.shape(), p as &dyn Programs))
        .collect();
    let evals = fly_sets(evaluator, &lanes, |s| &s.test, calls)?;
    for ((i, _), per) in bests.iter().zip(evals) {
        let per: Vec<Evaluation> = per.into_iter().map(|mut e| e.remove(0)).collect();
        driver.lanes[*i].test = sets[set_of[*i]].test_score(&per);
    }
    Ok(())
}
