//! What a run has so far: the rows of `history.csv`, one population's state
//! ([`RunState`]) and a run's islands at one generation ([`IslandsState`]; a single run is
//! one island). The generation loops of [`super::driver`] and [`super::islands`] fill
//! them; checkpoints, summaries and the run directory's files read them.

use serde::{Deserialize, Serialize};

use super::config::RunConfig;
use super::rows::{Keep, Rows};
use super::timings::{TimingRow, TimingRows, Timings};
use crate::algo::{Member, Population, Streams};

/// One generation's line of `history.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    /// 0 for the initial population.
    pub generation: u64,
    /// Members this generation.
    pub population: usize,
    /// Lowest fitness (affinity).
    pub best: f64,
    /// Mean fitness.
    pub average: f64,
    /// Highest fitness.
    pub worst: f64,
    /// The best member's distance component.
    pub best_distance: f64,
    /// The best member's health component.
    pub best_health: f64,
    /// The best member's power component.
    pub best_power: f64,
    /// The best member's cycles component.
    pub best_cycles: f64,
    /// Drones flown so far, this generation's included (0 in a history written before
    /// the column existed).
    #[serde(default)]
    pub evaluations: u64,
    /// Distinct final fitness values (bitwise) in the population (empty in a row written
    /// before the column existed; see [`super::diversity`]).
    #[serde(default)]
    pub distinct_flights: Option<u64>,
    /// Mean Hamming distance between the alleles of a sample of pairs of members (empty
    /// in a row written before the column existed; see [`super::diversity`]).
    #[serde(default)]
    pub mean_hamming: Option<f64>,
    /// The best member's aggregate fitness on the test set (empty without one, and in a
    /// row written before the column existed; [`super::scenario_sets::TestScore`]).
    #[serde(default)]
    pub test_fitness: Option<f64>,
    /// The share of the test scenarios the best member reached (empty without a test set).
    #[serde(default)]
    pub test_success: Option<f64>,
}

impl HistoryRow {
    /// The row of `pop` at `generation`, after `evaluations` drones flown in all; its
    /// diversity columns are left empty for [`RunState::record_diversity`] (output time).
    pub fn of(generation: u64, pop: &Population, evaluations: u64) -> HistoryRow {
        let best = pop.best();
        let c = best.eval.components;
        HistoryRow {
            generation,
            population: pop.len(),
            best: best.eval.fitness,
            average: pop.average(),
            worst: pop.worst(),
            best_distance: c.distance,
            best_health: c.health,
            best_power: c.power,
            best_cycles: c.cycles,
            evaluations,
            distinct_flights: None,
            mean_hamming: None,
            test_fitness: None,
            test_success: None,
        }
    }
}

/// Everything a run has so far: enough to continue it exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct RunState {
    /// The last generation completed.
    pub generation: u64,
    /// Its population.
    pub population: Population,
    /// One row per generation so far, from 0 (every one, or where a run directory's
    /// `history.csv` holds them, generation 0's and the latest: [`Keep`]).
    pub history: Rows<HistoryRow>,
    /// The best member seen in any generation.
    pub best_ever: Member,
    /// Drone evaluations so far.
    pub evaluations: u64,
    /// Node evaluations so far.
    pub node_evaluations: u64,
    /// Where the time went, one row per generation so far (the last generation's output
    /// time is added once its observer returns), and the sum over every generation.
    pub timings: TimingRows,
    /// Every improvement of the lowest fitness flown, in the order the drones flew
    /// (within a generation, the order of its batches): (drones flown when it flew, this
    /// one included; its fitness). The fixed-budget view of the run
    /// ([`RunState::best_at`]).
    pub improvements: Vec<(u64, f64)>,
}

impl RunState {
    /// The state of a run at generation 0, whose initial population took `evaluations`
    /// drone and `node_evaluations` node evaluations (and `timings`, where recorded), and
    /// whose drones flew these `minima` (counted by the driver, [`crate::run::driver`]).
    pub fn initial(
        population: Population,
        evaluations: u64,
        node_evaluations: u64,
        timings: Option<Timings>,
        minima: &[(u64, f64)],
    ) -> RunState {
        let mut s = RunState {
            generation: 0,
            history: vec![HistoryRow::of(0, &population, evaluations)].into(),
            best_ever: population.best(),
            population,
            evaluations,
            node_evaluations,
            timings: timings
                .map(|timings| TimingRow {
                    generation: 0,
                    timings,
                })
                .into_iter()
                .collect::<Vec<_>>()
                .into(),
            improvements: Vec::new(),
        };
        s.record_minima(0, minima);
        s
    }

    /// Records the `minima` of the drones flown after the first `before` that improve on
    /// every drone flown before them.
    fn record_minima(&mut self, before: u64, minima: &[(u64, f64)]) {
        for &(at, fitness) in minima {
            if self.improvements.last().is_none_or(|&(_, b)| fitness < b) {
                self.improvements.push((before + at, fitness));
            }
        }
    }

    /// The lowest fitness among the first `drones` drones flown: the fixed-budget best
    /// (every drone past `drones` left out, wherever its generation ends); none before
    /// the first drone.
    pub fn best_at(&self, drones: u64) -> Option<f64> {
        let k = self.improvements.partition_point(|&(at, _)| at <= drones);
        (k > 0).then(|| self.improvements[k - 1].1)
    }

    /// The history row of the last generation completed within the first `drones` drones
    /// flown (among the rows held: every row unless the run keeps only the latest,
    /// [`Keep`]); none if generation 0 did not.
    pub fn row_at(&self, drones: u64) -> Option<&HistoryRow> {
        let held = self.history.held();
        let k = held.partition_point(|r| r.evaluations <= drones);
        k.checked_sub(1).map(|k| &held[k])
    }

    /// From now on, keeps only generation 0's rows and the latest ([`Keep::Latest`]: a
    /// run directory's files hold the rest), or every row.
    pub fn keep(&mut self, keep: Keep) {
        self.history.keep(keep);
        self.timings.keep(keep);
    }

    /// The improvements a history implies where no better record exists (a checkpoint
    /// of format 5 or before): each generation's best where it improves, at the drones
    /// flown by the end of that generation. Never early: a budget cut inside a
    /// generation sees the best of the generations completed before it.
    pub fn improvements_of(history: &[HistoryRow]) -> Vec<(u64, f64)> {
        let mut out: Vec<(u64, f64)> = Vec::new();
        for r in history {
            if out.last().is_none_or(|&(_, b)| r.best < b) {
                out.push((r.evaluations, r.best));
            }
        }
        out
    }

    /// Fills the diversity columns of the last history row from the population (their
    /// sample drawn from `streams`, this population's own: an island's streams for an
    /// island), and counts the time as the last timing row's output time. The generation
    /// loops call it once a generation is recorded, before telling their observer.
    pub fn record_diversity(&mut self, streams: Streams) -> std::time::Duration {
        let t = std::time::Instant::now();
        let g = self.generation;
        let distinct = super::diversity::distinct_flights(&self.population);
        let hamming = super::diversity::mean_hamming(&self.population, streams, g);
        if let Some(row) = self.history.last_mut() {
            row.distinct_flights = Some(distinct);
            row.mean_hamming = Some(hamming);
        }
        let spent = t.elapsed();
        self.timings.add_output(Some(g), spent.as_secs_f64());
        spent
    }

    /// Records the next generation, whose population is already in `self.population`,
    /// and whose drones flew these `minima` (counted by the driver, [`crate::run::driver`]).
    pub fn advance(
        &mut self,
        evaluations: u64,
        node_evaluations: u64,
        timings: Option<Timings>,
        minima: &[(u64, f64)],
    ) {
        let g = self.generation + 1;
        self.generation = g;
        self.record_minima(self.evaluations, minima);
        self.evaluations += evaluations;
        self.history
            .push(HistoryRow::of(g, &self.population, self.evaluations));
        let best = self.population.best_index();
        if self.population.evals[best].fitness < self.best_ever.eval.fitness {
            self.best_ever = self.population.member(best);
        }
        self.node_evaluations += node_evaluations;
        if let Some(timings) = timings {
            self.timings.push(TimingRow {
                generation: g,
                timings,
            });
        }
    }
}

/// Every island of a run (or, on one MPI rank, its own islands), at one generation.
#[derive(Clone, Debug, PartialEq)]
pub struct IslandsState {
    /// The last generation completed.
    pub generation: u64,
    /// The index of `islands[0]` among all the run's islands.
    pub first: usize,
    /// Each island's state (populations, history, best, counts); their `timings` are
    /// empty: the run's are in `timings`.
    pub islands: Vec<RunState>,
    /// Where the time went, one row per generation for the whole run.
    pub timings: TimingRows,
}

/// The history row summing several islands' rows of one generation: the lowest best
/// (its components and its island's diversity columns with it), the mean over every
/// member, the highest worst.
pub fn combined_row(rows: &[&HistoryRow]) -> HistoryRow {
    if let [one] = rows {
        return **one;
    }
    let best = rows
        .iter()
        .min_by(|a, b| a.best.total_cmp(&b.best))
        .expect("one island at least");
    let members: usize = rows.iter().map(|r| r.population).sum();
    let total: f64 = rows.iter().map(|r| r.average * r.population as f64).sum();
    HistoryRow {
        population: members,
        average: total / members.max(1) as f64,
        worst: rows
            .iter()
            .map(|r| r.worst)
            .fold(f64::NEG_INFINITY, f64::max),
        evaluations: rows.iter().map(|r| r.evaluations).sum(),
        ..**best
    }
}

impl IslandsState {
    /// The run as one population for summaries and progress lines: per generation the
    /// [`combined_row`] of the islands, the best member of any island, the summed counts,
    /// the run's timings and, for several islands, the improvements of the combined
    /// history (generation by generation, [`RunState::improvements_of`]); the population
    /// itself is left empty.
    pub fn combined(&self, cfg: &RunConfig) -> RunState {
        let history = match &self.islands[..] {
            // A single run's rows as they are (a mean over one island could round).
            [one] => one.history.clone(),
            _ => self.combined_history(),
        };
        let best = self.best_ever();
        RunState {
            generation: self.generation,
            population: Population::new(cfg.shape()),
            improvements: match &self.islands[..] {
                [one] => one.improvements.clone(),
                // Islands fly side by side: generation by generation (over the rows
                // held, every row unless only the latest are kept).
                _ => RunState::improvements_of(history.held()),
            },
            history,
            best_ever: best.clone(),
            evaluations: self.islands.iter().map(|s| s.evaluations).sum(),
            node_evaluations: self.islands.iter().map(|s| s.node_evaluations).sum(),
            timings: self.timings.clone(),
        }
    }

    /// The best member any island has seen (the first island's among equals).
    pub fn best_ever(&self) -> &Member {
        self.islands
            .iter()
            .map(|s| &s.best_ever)
            .min_by(|a, b| a.eval.fitness.total_cmp(&b.eval.fitness))
            .expect("one island at least")
    }

    /// A single population's run as one island, its timing rows the run's.
    pub fn single(mut state: RunState) -> IslandsState {
        IslandsState {
            generation: state.generation,
            first: 0,
            timings: std::mem::take(&mut state.timings),
            islands: vec![state],
        }
    }

    /// The one island of a single run, with the run's timing rows.
    pub fn into_single(mut self) -> RunState {
        let mut s = self.islands.swap_remove(0);
        s.timings = std::mem::take(&mut self.timings);
        s
    }

    /// The combined row of every generation.
    /// The combined row of every generation whose rows every island holds (every
    /// generation, unless the islands keep only the latest).
    fn combined_history(&self) -> Rows<HistoryRow> {
        let first = &self.islands[0].history;
        let rows: Vec<HistoryRow> = first
            .held_indices()
            .filter_map(|g| {
                let rows: Option<Vec<&HistoryRow>> =
                    self.islands.iter().map(|s| s.history.get(g)).collect();
                rows.map(|r| combined_row(&r))
            })
            .collect();
        match first.keeping() {
            Keep::Every => rows.into(),
            Keep::Latest => Rows::latest_of(rows, first.len()).unwrap_or_default(),
        }
    }

    /// The best member of the final generation over all islands (lowest fitness, then
    /// lowest island), with its island.
    pub fn best_now(&self) -> (usize, Member) {
        let (i, s) = self
            .islands
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let (x, y) = (&a.1.population, &b.1.population);
                x.evals[x.best_index()]
                    .fitness
                    .total_cmp(&y.evals[y.best_index()].fitness)
            })
            .expect("one island at least");
        (self.first + i, s.population.best())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_islands_take_the_best_islands_diversity_columns() {
        let row = |best: f64, distinct: u64, hamming: f64| HistoryRow {
            generation: 3,
            population: 4,
            best,
            average: best + 1.0,
            worst: best + 2.0,
            best_distance: 0.0,
            best_health: 0.0,
            best_power: 0.0,
            best_cycles: 0.0,
            evaluations: 40,
            distinct_flights: Some(distinct),
            mean_hamming: Some(hamming),
            test_fitness: None,
            test_success: None,
        };
        let (a, b, c) = (row(9.0, 4, 100.5), row(2.0, 1, 50.25), row(5.0, 4, 300.0));
        let r = combined_row(&[&a, &b, &c]);
        assert_eq!((r.distinct_flights, r.mean_hamming), (Some(1), Some(50.25)));
        assert_eq!((r.population, r.evaluations), (12, 120));
        // An empty column is an empty cell.
        let old = HistoryRow {
            distinct_flights: None,
            mean_hamming: None,
            ..a
        };
        assert!(old.csv_line().ends_with(",40,,\n"));
        assert!(a.csv_line().ends_with(",40,4,100.5\n"));
    }
}
