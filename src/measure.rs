//! Measuring and comparing evaluators: the random populations `verify`, `bench`, the GPU
//! test suites and the criterion benchmarks fly; the field-by-field comparison of two
//! evaluators' final states; and the bench loop (one warm-up, then timed repeats) with its
//! drone, node and drone-cycle rates and, where the backend records it, the GPU's kernel
//! time.
//!
//! It sits above `algo` (it draws chromosomes with the algorithms' alphabet and random
//! streams) and `eval` (it flies them), beside `cli`, which only parses and prints.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::algo::operators::Alphabet;
use crate::algo::rng::{Op, Streams};
use crate::eval::gpu::GpuEvaluator;
use crate::eval::{CpuEvaluator, EvalError, Evaluator, EvaluatorExt, FlightHook};
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::{Chromosome, Shape};
use crate::layout::DroneResult;
use crate::run::{RunConfig, RunError, RunState};
use crate::world::World;

/// `n` random chromosomes of `shape`, drone `i` drawn from the `Init` stream of individual
/// `i` of `seed`'s generation 0: the population `verify` and `bench` fly.
pub fn random_population(shape: Shape, n: usize, seed: u64) -> Vec<Chromosome> {
    random_population_with(&Alphabet::default(), shape, n, seed)
}

/// [`random_population`], drawn with `alphabet`.
pub fn random_population_with(
    alphabet: &Alphabet,
    shape: Shape,
    n: usize,
    seed: u64,
) -> Vec<Chromosome> {
    let streams = Streams::new(seed);
    (0..n)
        .map(|i| alphabet.chromosome(shape, &mut streams.rng(0, i as u64, Op::Init)))
        .collect()
}

/// The fields of a [`DroneResult`], in its order.
pub const RESULT_FIELDS: [&str; 10] = [
    "x",
    "y",
    "z",
    "heading",
    "velocity",
    "ascent",
    "power",
    "integrity",
    "cycles",
    "end",
];

fn field_values(r: &DroneResult) -> [i64; 10] {
    [
        r.x.into(),
        r.y.into(),
        r.z.into(),
        r.heading.into(),
        r.velocity.into(),
        r.ascent.into(),
        r.power.into(),
        r.integrity.into(),
        r.cycles.into(),
        r.end.into(),
    ]
}

/// Every field of `r` by name ([`RESULT_FIELDS`]), as integers.
pub fn result_fields(r: &DroneResult) -> Vec<(&'static str, i64)> {
    RESULT_FIELDS.into_iter().zip(field_values(r)).collect()
}

/// The names of the fields in which `a` and `b` differ, in [`RESULT_FIELDS`] order.
pub fn differing_fields(a: &DroneResult, b: &DroneResult) -> Vec<&'static str> {
    RESULT_FIELDS
        .into_iter()
        .zip(field_values(a).into_iter().zip(field_values(b)))
        .filter(|(_, (x, y))| x != y)
        .map(|(n, _)| n)
        .collect()
}

/// One drone whose final states differ.
#[derive(Clone, Debug, PartialEq)]
pub struct Mismatch {
    /// The drone's index in the population.
    pub index: usize,
    /// The fields that differ ([`RESULT_FIELDS`] order).
    pub fields: Vec<&'static str>,
    /// The reference's final state.
    pub want: DroneResult,
    /// The other evaluator's final state.
    pub got: DroneResult,
}

/// Two evaluators returned different numbers of results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{got} results for {want} drones")]
pub struct LengthMismatch {
    /// Results of the reference (one per drone).
    pub want: usize,
    /// Results of the other evaluator.
    pub got: usize,
}

/// Compares every field of every final state of `got` with the reference `want`: the
/// drones that differ, in index order.
pub fn compare(want: &[DroneResult], got: &[DroneResult]) -> Result<Vec<Mismatch>, LengthMismatch> {
    if want.len() != got.len() {
        return Err(LengthMismatch {
            want: want.len(),
            got: got.len(),
        });
    }
    Ok(want
        .iter()
        .zip(got)
        .enumerate()
        .filter(|(_, (w, g))| w != g)
        .map(|(index, (w, g))| Mismatch {
            index,
            fields: differing_fields(w, g),
            want: *w,
            got: *g,
        })
        .collect())
}

/// Why a crosscheck could not compare.
#[derive(Debug, thiserror::Error)]
pub enum CrosscheckError {
    /// One of the evaluators failed.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// The other evaluator returned the wrong number of results.
    #[error("{backend} returned {0}", backend = .1)]
    Length(LengthMismatch, &'static str),
}

/// A population flown on the CPU reference and on another evaluator.
#[derive(Clone, Debug)]
pub struct Crosscheck {
    /// Drones compared.
    pub compared: usize,
    /// The drones whose final states differ.
    pub mismatches: Vec<Mismatch>,
    /// What ran the CPU reference.
    pub cpu_adapter: String,
    /// The CPU reference's seconds.
    pub cpu_seconds: f64,
    /// The other evaluator's seconds.
    pub other_seconds: f64,
}

/// Flies `population` (all of `shape`) on the CPU reference and on `other` and compares
/// every field of every final state.
pub fn crosscheck(
    other: &mut dyn Evaluator,
    world: &World,
    shape: Shape,
    population: &[Chromosome],
) -> Result<Crosscheck, CrosscheckError> {
    let mut cpu = CpuEvaluator::new();
    let t = Instant::now();
    let want = cpu.fly(world, shape, population)?;
    let cpu_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let got = other.fly(world, shape, population)?;
    let other_seconds = t.elapsed().as_secs_f64();
    let mismatches =
        compare(&want, &got).map_err(|e| CrosscheckError::Length(e, other.backend()))?;
    Ok(Crosscheck {
        compared: want.len(),
        mismatches,
        cpu_adapter: cpu.adapter(),
        cpu_seconds,
        other_seconds,
    })
}

/// One backend's measured rates: a row of `bench`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BenchRow {
    /// `cpu`, `software` or `gpu`.
    pub backend: &'static str,
    /// What ran the flights.
    pub adapter: String,
    /// Drones per evaluation.
    pub population: usize,
    /// Median seconds of one evaluation (host compile, upload, flight and readback).
    pub seconds: f64,
    /// Drone evaluations per second.
    pub drone_evals_per_s: f64,
    /// Node evaluations (GPop, ORF-counted) per second.
    pub node_evals_per_s: f64,
    /// Node evaluations per second of the genes actually executed: the ORF-counted nodes
    /// less those of genes compiled away.
    pub executed_node_evals_per_s: f64,
    /// Drone-cycles per second.
    pub drone_cycles_per_s: f64,
    /// Median seconds the device spent in the flight dispatches of one evaluation, by GPU
    /// timestamp queries (no upload, no readback); `None` where the backend records none.
    pub kernel_s: Option<f64>,
    /// Whether `kernel_s` was measured (the adapter has timestamp queries).
    pub timestamps: bool,
    /// Whether the results equal the reference's (true for the reference itself).
    pub matches_cpu: bool,
    /// Bytes of programs uploaded per drone per evaluation (offset table included), where
    /// the backend uploads; `None` on the CPU.
    pub upload_bytes_per_drone: Option<f64>,
    /// Control cycles per dispatch (one slice of the flights) on a wgpu backend, `u32::MAX`
    /// for a whole flight in one dispatch; `None` on the CPU.
    pub cycles_per_dispatch: Option<u32>,
}

fn median(mut times: Vec<Duration>) -> Duration {
    times.sort();
    times[times.len() / 2]
}

fn median_f64(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Times `e` on `population`: compiled once (as a run keeps its programs), one untimed
/// warm-up (uploads, buffers, pipelines), then `repeats` (at least one) timed evaluations,
/// of which the row reports the median. The warm-up's results are compared with
/// `reference` where given, and returned. Every flight's progress is told to `hook`.
pub fn bench(
    e: &mut dyn Evaluator,
    world: &World,
    shape: Shape,
    population: &[Chromosome],
    repeats: usize,
    reference: Option<&[DroneResult]>,
    hook: Option<&FlightHook>,
) -> Result<(BenchRow, Vec<DroneResult>), EvalError> {
    crate::eval::same_shape(shape, population)?;
    let batch = ProgramBatch::new(shape, population);
    let results = e.flights(world, shape, &batch, hook)?.results;
    let mut times = Vec::with_capacity(repeats.max(1));
    let mut kernels = Vec::with_capacity(repeats.max(1));
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let again = e.flights(world, shape, &batch, hook)?;
        times.push(t.elapsed());
        kernels.extend(again.kernel_seconds);
        std::hint::black_box(again);
    }
    let timestamps = kernels.len() == times.len();
    let seconds = median(times).as_secs_f64().max(1e-9);
    let cycles: u64 = results.iter().map(|r| u64::from(r.cycles)).sum();
    let (mut nodes, mut executed) = (0u64, 0u64);
    for (d, r) in results.iter().enumerate() {
        let n = batch.nodes(d);
        nodes += u64::from(r.cycles) * u64::from(n.orf);
        executed += u64::from(r.cycles) * u64::from(n.live);
    }
    let row = BenchRow {
        backend: e.backend(),
        adapter: e.adapter(),
        population: population.len(),
        seconds,
        drone_evals_per_s: population.len() as f64 / seconds,
        node_evals_per_s: nodes as f64 / seconds,
        executed_node_evals_per_s: executed as f64 / seconds,
        drone_cycles_per_s: cycles as f64 / seconds,
        kernel_s: timestamps.then(|| median_f64(kernels)),
        timestamps,
        matches_cpu: reference.is_none_or(|r| r == results.as_slice()),
        upload_bytes_per_drone: None,
        cycles_per_dispatch: None,
    };
    Ok((row, results))
}

/// Times a wgpu evaluator as [`bench()`] does, after setting its interleave (`None`: the
/// adapter's), once per count of control cycles per dispatch in `cycles` (empty: the
/// evaluator's own), each row with its upload bytes per drone and the cycles flown per
/// slice. Returns the rows and notes for the report: the layout, a missing timestamp
/// query, a count above what the adapter allows (flown at that bound).
#[allow(clippy::too_many_arguments, reason = "the sweep's parts, each needed")]
pub fn bench_wgpu(
    e: &mut GpuEvaluator,
    world: &World,
    shape: Shape,
    population: &[Chromosome],
    repeats: usize,
    reference: &[DroneResult],
    interleave: Option<usize>,
    cycles: &[u32],
    hook: Option<&FlightHook>,
) -> Result<(Vec<BenchRow>, Vec<String>), EvalError> {
    let name = e.backend();
    let mut notes = Vec::new();
    if !e.has_timestamps() {
        notes.push(format!(
            "{name}: the adapter has no timestamp queries; kernel_s is null"
        ));
    }
    if let Some(g) = interleave {
        e.set_interleave(g);
    }
    notes.push(format!(
        "{name}: interleave {}; slices {}",
        e.interleave(),
        if e.compacts_slices() {
            "packed on the device (indirect dispatches)"
        } else {
            "over every drone (no indirect dispatch)"
        }
    ));
    let counts: Vec<Option<u32>> = if cycles.is_empty() {
        vec![None]
    } else {
        cycles.iter().map(|&c| Some(c)).collect()
    };
    let mut rows = Vec::with_capacity(counts.len());
    for c in counts {
        e.set_cycles_per_dispatch(c);
        let flown = e.cycles_for_chunk(shape, population.len())?;
        if let Some(c) = c.filter(|&c| c > flown) {
            notes.push(format!(
                "{name}: --cycles-per-dispatch {c} is more than the adapter allows at {} \
                 genes with heads of {}: flown at {flown}",
                shape.genes(),
                shape.head()
            ));
        }
        let before = e.uploaded_bytes();
        let (mut row, _) = bench(e, world, shape, population, repeats, Some(reference), hook)?;
        // The warm-up and every timed repeat upload the same programs.
        let bytes = e.uploaded_bytes() - before;
        row.upload_bytes_per_drone =
            Some(bytes as f64 / ((repeats.max(1) + 1) * population.len()) as f64);
        row.cycles_per_dispatch = Some(flown);
        rows.push(row);
    }
    Ok((rows, notes))
}

/// Host microseconds per evaluated drone per generation: `cfg` run for its generations on
/// the CPU reference, its host time (everything but the evaluator calls and output, see
/// [`crate::run::timings`]) over generations 1 and later, divided by the drones those
/// generations flew.
pub fn host_us_per_drone(cfg: &RunConfig) -> Result<f64, RunError> {
    Ok(host_figures(cfg)?.us_per_drone)
}

/// A run's host time per generation over two denominators ([`host_figures`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HostFigures {
    /// Host microseconds per *evaluated* drone (the drones generations 1 and later flew).
    pub us_per_drone: f64,
    /// Host microseconds per *population* drone (the members at the start of each of
    /// generations 1 and later): the denominator of the copy floor.
    pub us_per_population_drone: f64,
}

/// [`host_us_per_drone`], and the same host time over the population's members.
pub fn host_figures(cfg: &RunConfig) -> Result<HostFigures, RunError> {
    let world = cfg.world()?;
    let mut e = CpuEvaluator::new();
    let mut first = None;
    let mut members = Vec::new();
    let mut sizes = |s: &RunState| -> Result<(), RunError> {
        first.get_or_insert(s.evaluations);
        members.push(s.population.len() as u64);
        Ok(())
    };
    let state = crate::run::execute(
        cfg,
        &world,
        &mut e,
        None,
        &AtomicBool::new(false),
        &mut sizes,
    )?;
    // An in-memory run holds every row.
    let rows = state.timings.rows().held();
    let host: f64 = rows.iter().skip(1).map(|r| r.timings.host_s).sum();
    let drones = state.evaluations - first.unwrap_or(0);
    // Generation g (g ≥ 1) breeds from the members generation g − 1 left.
    let bred: u64 = members.iter().take(rows.len().saturating_sub(1)).sum();
    Ok(HostFigures {
        us_per_drone: host * 1e6 / drones.max(1) as f64,
        us_per_population_drone: host * 1e6 / bred.max(1) as f64,
    })
}

/// The floor under a generation's host work: microseconds per *population* drone of a
/// pass that copies a store of `population` random drones of `shape` (from `seed`) into a
/// second store, drone by drone with its compiled program, as the algorithms write their
/// children, but with no selection, no operator and no compilation. The median of
/// `repeats` (at least one) timed passes after one untimed pass that sizes the second
/// store (a run reuses its stores, so it pays no page faults either). Returns the time
/// and the bytes each drone occupies in the store.
pub fn copy_floor(shape: Shape, population: usize, seed: u64, repeats: usize) -> (f64, f64) {
    use crate::genome::store::{Genomes, SEGMENT};
    let n = population.max(1);
    let mut parents = Genomes::new(shape);
    crate::algo::random_genomes(
        Streams::new(seed),
        &Alphabet::default(),
        0,
        0,
        n,
        &mut parents,
    );
    let mut children = Genomes::new(shape);
    let mut times = Vec::with_capacity(repeats.max(1));
    for pass in 0..=repeats.max(1) {
        let t = Instant::now();
        let src = &parents;
        children.rebuild(&Genomes::segment_lens(n), |_, first, w| {
            for d in first..first + (n - first).min(SEGMENT) {
                w.copy(src, d);
            }
        });
        if pass > 0 {
            times.push(t.elapsed());
        }
    }
    std::hint::black_box(&children);
    let us = median(times).as_secs_f64() * 1e6 / n as f64;
    (us, parents.heap_bytes() as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{ScenarioConfig, Weights};

    #[test]
    fn the_floor_copies_and_host_figures_name_both_denominators() {
        let s = Shape::new(6, 3).unwrap();
        let (us, bytes) = copy_floor(s, 3000, 1, 2);
        assert!(us > 0.0 && us.is_finite());
        // Packed codes alone are ⌈L / 2⌉ bytes; constants and programs come on top.
        assert!(bytes > (s.len() / 2) as f64, "{bytes} bytes per drone");
        let cfg = RunConfig {
            algorithm: crate::run::AlgorithmKind::Clonal,
            population: 400,
            genes: 6,
            head: 3,
            generations: 2,
            ..Default::default()
        };
        let mut cfg = cfg;
        cfg.clonal.clones = crate::algo::clonal::CloneCount::Total;
        let h = host_figures(&cfg).unwrap();
        // Clonal selection flies fewer drones a generation than it holds, so its host
        // time is spread over fewer evaluated drones than population drones.
        assert!(h.us_per_drone > h.us_per_population_drone, "{h:?}");
        assert!(h.us_per_population_drone > 0.0);
    }

    #[test]
    fn compare_names_the_drone_and_every_differing_field() {
        let a = <DroneResult as bytemuck::Zeroable>::zeroed();
        let mut b = a;
        b.heading += 1;
        b.end += 2;
        let want = [a, a, a];
        assert!(compare(&want, &want).unwrap().is_empty());
        let m = compare(&want, &[a, b, a]).unwrap();
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].index, 1);
        assert_eq!(m[0].fields, ["heading", "end"]);
        assert_eq!((m[0].want, m[0].got), (a, b));
        assert_eq!(
            compare(&want, &[a]).unwrap_err(),
            LengthMismatch { want: 3, got: 1 }
        );
        assert_eq!(result_fields(&b).len(), RESULT_FIELDS.len());
    }

    #[test]
    fn the_population_depends_on_seed_and_index_only() {
        let s = Shape::new(5, 3).unwrap();
        let a = random_population(s, 20, 9);
        assert_eq!(&random_population(s, 7, 9)[..], &a[..7]);
        assert_ne!(random_population(s, 20, 10), a);
    }

    #[test]
    fn bench_counts_cycles_and_nodes_on_the_cpu() {
        let world = World::build(&ScenarioConfig::default(), true, Weights::default()).unwrap();
        let s = Shape::new(4, 3).unwrap();
        let pop = random_population(s, 50, 3);
        let (row, results) =
            bench(&mut CpuEvaluator::new(), &world, s, &pop, 2, None, None).unwrap();
        let cycles: u64 = results.iter().map(|r| u64::from(r.cycles)).sum();
        assert!(cycles > 0);
        let ratio = row.drone_cycles_per_s / row.drone_evals_per_s;
        assert!((ratio - cycles as f64 / 50.0).abs() < 1e-6 * ratio);
        assert!(row.node_evals_per_s >= row.drone_cycles_per_s);
        assert_eq!((row.kernel_s, row.timestamps), (None, false));
        assert!(row.matches_cpu);
        let mut wrong = results.clone();
        wrong[0].cycles += 1;
        let (row, _) = bench(
            &mut CpuEvaluator::new(),
            &world,
            s,
            &pop,
            1,
            Some(&wrong),
            None,
        )
        .unwrap();
        assert!(!row.matches_cpu);
    }
}
