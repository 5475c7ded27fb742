//! The flights corpus, `fixtures/flights/*.toml`, flown on every engine this machine has:
//! the CPU reference, the shader on a software adapter, and mixed batches (every flight
//! over one landscape in one [`Evaluator::fly_mixed`] call) on both. After the shared test
//! suite of regex-automata (`testdata/*.toml`, run by every regex engine): the flights are
//! data, written once, and every engine must give each one's expected final state,
//! fitness components and fitness bit for bit.
//!
//! A corpus file is an array of `[[flight]]` tables:
//!
//! - `name`: unique in its file;
//! - `kexpr`: the chromosome, genes separated by spaces (as `decode` prints it), and
//!   `head`, the head length;
//! - `constraints` (default `true`): the algorithm's default for physical constraints
//!   (on for GEP, off for clonal selection's lymphocytes), which the world's
//!   `physical_constraints` overrides;
//! - `[flight.world]`: a `[scenario]` table as a config takes it; a `landscape` that names
//!   a file is relative to the corpus file's folder;
//! - `[flight.weights]` (default: the paper's): `dWeight`, `hWeight`, `pWeight`, `cWeight`;
//! - `[flight.expect]`: the final state (`x`, `y`, `z` in mm, `heading` in degrees,
//!   `velocity`, `ascent` in mm/cycle, `power`, `integrity` in thousandths, `cycles`,
//!   `end` one of `lifespan`, `power`, `destroyed`, `target`, `domain`), the node
//!   evaluations (`nodes`, `executed_nodes`), `fitness` and `[flight.expect.components]`
//!   (`distance`, `health`, `power`, `cycles`). Floats are compared bit for bit, so they
//!   are written in shortest round-trip form (Rust's `{:?}`).
//!
//! A flight without `[flight.expect]` fails with the table it would need, recorded from the
//! CPU reference; `IMMUNOOPTIDRONE_RECORD_FLIGHTS=1 cargo test --release --test
//! flights_corpus cpu` writes those tables into the files instead (pinning new flights:
//! record once, check the numbers against the flight's intent, commit).
//!
//! The driver's flight path (`run::flights::fly_batches`: each lane's batch
//! joined, one call per landscape, each lane answered with its slice) flies the corpus
//! as one lane per flight.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use immunooptidrone::eval::cpu::fly_observed;
use immunooptidrone::eval::{
    same_landscape, CpuEvaluator, Evaluation, Evaluator, MixedBatch, Part,
};
use immunooptidrone::genome::kexpr::parse_chromosome;
use immunooptidrone::genome::program::{ProgramBatch, Programs};
use immunooptidrone::genome::Chromosome;
use immunooptidrone::layout::*;
use immunooptidrone::world::{ScenarioConfig, Source, Weights, World};

/// One corpus file.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CorpusFile {
    flight: Vec<FlightSpec>,
}

/// One flight as written.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FlightSpec {
    name: String,
    kexpr: String,
    head: usize,
    #[serde(default = "yes")]
    constraints: bool,
    world: ScenarioConfig,
    weights: Option<Weights>,
    expect: Option<Expect>,
}

fn yes() -> bool {
    true
}

/// Why a flight ended, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum End {
    Lifespan,
    Power,
    Destroyed,
    Target,
    Domain,
}

impl End {
    const ALL: [End; 5] = [
        End::Lifespan,
        End::Power,
        End::Destroyed,
        End::Target,
        End::Domain,
    ];

    fn code(self) -> u32 {
        match self {
            End::Lifespan => END_LIFESPAN,
            End::Power => END_POWER,
            End::Destroyed => END_DESTROYED,
            End::Target => END_TARGET,
            End::Domain => END_DOMAIN,
        }
    }

    fn name(code: u32) -> String {
        End::ALL
            .iter()
            .find(|e| e.code() == code)
            .map(|e| format!("{e:?}").to_lowercase())
            .unwrap_or_else(|| format!("end code {code}"))
    }
}

/// The expected evaluation of a flight.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Expect {
    x: i32,
    y: i32,
    z: i32,
    heading: i32,
    velocity: i32,
    ascent: i32,
    power: i32,
    integrity: i32,
    cycles: u32,
    end: End,
    nodes: u64,
    executed_nodes: u64,
    fitness: f64,
    components: ExpectComponents,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ExpectComponents {
    distance: f64,
    health: f64,
    power: f64,
    cycles: f64,
}

/// A flight ready to fly.
struct Flight {
    /// The corpus file, relative to the crate.
    file: String,
    /// Its index among the file's flights.
    index: usize,
    name: String,
    world: World,
    chromosome: Chromosome,
    expect: Option<Expect>,
}

impl Flight {
    fn programs(&self) -> ProgramBatch {
        ProgramBatch::new(
            self.chromosome.shape(),
            std::slice::from_ref(&self.chromosome),
        )
    }

    fn label(&self) -> String {
        format!("{}, flight {:?}", self.file, self.name)
    }
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/flights")
}

/// Every flight of every corpus file, in file order.
fn load() -> Vec<Flight> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("fixtures/flights exists")
        .map(|e| e.expect("a readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "fixtures/flights holds no .toml file");
    let mut flights = Vec::new();
    for path in paths {
        let file = format!(
            "fixtures/flights/{}",
            path.file_name().expect("a file").to_string_lossy()
        );
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        let corpus: CorpusFile =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{file} does not parse: {e}"));
        let mut names = std::collections::HashSet::new();
        for (index, spec) in corpus.flight.into_iter().enumerate() {
            let label = format!("{file}, flight {:?}", spec.name);
            assert!(
                names.insert(spec.name.clone()),
                "{label}: a second flight of that name"
            );
            let mut cfg = spec.world;
            if !matches!(Source::parse(&cfg.landscape), Ok(Source::Builtin(_))) {
                let path = corpus_dir().join(&cfg.landscape);
                let path = std::fs::canonicalize(&path).unwrap_or(path);
                cfg.landscape = path.display().to_string();
            }
            let world = World::build(&cfg, spec.constraints, spec.weights.unwrap_or_default())
                .unwrap_or_else(|e| panic!("{label}: the world does not build: {e}"));
            let chromosome = parse_chromosome(&spec.kexpr, spec.head)
                .unwrap_or_else(|e| panic!("{label}: the K-expression does not parse: {e}"));
            flights.push(Flight {
                file: file.clone(),
                index,
                name: spec.name,
                world,
                chromosome,
                expect: spec.expect,
            });
        }
    }
    flights
}

/// Flies each flight alone: one single-part mixed batch per flight.
fn fly_each(eval: &mut dyn Evaluator, flights: &[Flight]) -> Vec<Evaluation> {
    flights
        .iter()
        .map(|f| {
            let programs = f.programs();
            let parts = [Part {
                world: &f.world,
                shape: f.chromosome.shape(),
            }];
            let r = eval
                .fly_mixed(&MixedBatch {
                    parts: &parts,
                    part_of: &[0],
                    programs: &programs,
                    hook: None,
                })
                .unwrap_or_else(|e| panic!("{} on {}: {e}", f.label(), eval.backend()))
                .results;
            assert_eq!(r.len(), 1, "{}: one result", f.label());
            Evaluation::with_nodes(&f.world, r[0], programs.nodes(0))
        })
        .collect()
}

/// The flights grouped by landscape (the same heightmap, grid and tables), in order of
/// first appearance; each group a list of indices into `flights`.
fn by_landscape(flights: &[Flight]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, f) in flights.iter().enumerate() {
        match groups
            .iter_mut()
            .find(|g| same_landscape(&flights[g[0]].world, &f.world))
        {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// Flies every flight over one landscape in ONE mixed-batch call: one part per flight (its
/// world and shape), the programs end to end.
fn fly_mixed(eval: &mut dyn Evaluator, flights: &[Flight]) -> (Vec<Evaluation>, usize) {
    let mut out: Vec<Option<Evaluation>> = (0..flights.len()).map(|_| None).collect();
    let groups = by_landscape(flights);
    for group in &groups {
        let parts: Vec<Part<'_>> = group
            .iter()
            .map(|&i| Part {
                world: &flights[i].world,
                shape: flights[i].chromosome.shape(),
            })
            .collect();
        let part_of: Vec<u32> = (0..group.len() as u32).collect();
        let mut programs = ProgramBatch {
            starts: vec![0],
            ..ProgramBatch::default()
        };
        for &i in group {
            let one = flights[i].programs();
            programs.words.extend_from_slice(one.program(0));
            programs.starts.push(programs.words.len());
            programs.nodes.push(one.nodes(0));
        }
        let first = &flights[group[0]];
        let results = eval
            .fly_mixed(&MixedBatch {
                parts: &parts,
                part_of: &part_of,
                programs: &programs,
                hook: None,
            })
            .unwrap_or_else(|e| {
                panic!(
                    "the mixed batch of {} flights over {} on {}: {e}",
                    group.len(),
                    first.world.config.landscape,
                    eval.backend()
                )
            })
            .results;
        assert_eq!(results.len(), group.len(), "one result per drone");
        for (k, &i) in group.iter().enumerate() {
            out[i] = Some(Evaluation::with_nodes(
                &flights[i].world,
                results[k],
                programs.nodes(k),
            ));
        }
    }
    (
        out.into_iter()
            .map(|e| e.expect("every flight is in a group"))
            .collect(),
        groups.len(),
    )
}

/// Every field of `got` that differs from `want`, as `field: expected …, got …`.
fn differences(want: &Expect, got: &Evaluation) -> Vec<String> {
    let r = &got.result;
    let mut d = Vec::new();
    let mut int = |field: &str, w: i64, g: i64| {
        if w != g {
            d.push(format!("{field}: expected {w}, got {g}"));
        }
    };
    int("x", want.x.into(), r.x.into());
    int("y", want.y.into(), r.y.into());
    int("z", want.z.into(), r.z.into());
    int("heading", want.heading.into(), r.heading.into());
    int("velocity", want.velocity.into(), r.velocity.into());
    int("ascent", want.ascent.into(), r.ascent.into());
    int("power", want.power.into(), r.power.into());
    int("integrity", want.integrity.into(), r.integrity.into());
    int("cycles", want.cycles.into(), r.cycles.into());
    int("nodes", want.nodes as i64, got.nodes as i64);
    int(
        "executed_nodes",
        want.executed_nodes as i64,
        got.executed_nodes as i64,
    );
    if want.end.code() != r.end {
        d.push(format!(
            "end: expected {}, got {}",
            End::name(want.end.code()),
            End::name(r.end)
        ));
    }
    let c = &got.components;
    for (field, w, g) in [
        ("fitness", want.fitness, got.fitness),
        ("components.distance", want.components.distance, c.distance),
        ("components.health", want.components.health, c.health),
        ("components.power", want.components.power, c.power),
        ("components.cycles", want.components.cycles, c.cycles),
    ] {
        if w.to_bits() != g.to_bits() {
            d.push(format!("{field}: expected {w:?}, got {g:?}"));
        }
    }
    d
}

/// The `[flight.expect]` table of an evaluation.
fn expect_table(e: &Evaluation) -> String {
    let r = &e.result;
    let c = &e.components;
    format!(
        "[flight.expect]\nx = {}\ny = {}\nz = {}\nheading = {}\nvelocity = {}\nascent = {}\n\
         power = {}\nintegrity = {}\ncycles = {}\nend = \"{}\"\nnodes = {}\n\
         executed_nodes = {}\nfitness = {:?}\n\n[flight.expect.components]\n\
         distance = {:?}\nhealth = {:?}\npower = {:?}\ncycles = {:?}\n",
        r.x,
        r.y,
        r.z,
        r.heading,
        r.velocity,
        r.ascent,
        r.power,
        r.integrity,
        r.cycles,
        End::name(r.end),
        e.nodes,
        e.executed_nodes,
        e.fitness,
        c.distance,
        c.health,
        c.power,
        c.cycles
    )
}

/// Writes the expect tables of the flights that lack one into their files, after each
/// flight's last line.
fn record(flights: &[Flight], got: &[Evaluation]) {
    let mut by_file: BTreeMap<&str, Vec<(usize, String)>> = BTreeMap::new();
    for (f, e) in flights.iter().zip(got) {
        if f.expect.is_none() {
            by_file
                .entry(&f.file)
                .or_default()
                .push((f.index, expect_table(e)));
        }
    }
    for (file, tables) in by_file {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let heads: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].trim() == "[[flight]]")
            .collect();
        let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        // Insert from the last flight back, so the earlier line numbers hold.
        for (index, table) in tables.into_iter().rev() {
            let mut end = heads.get(index + 1).copied().unwrap_or(lines.len());
            // Before the blank lines and comments that lead into the next flight.
            while end > heads[index] + 1 && {
                let l = lines[end - 1].trim();
                l.is_empty() || l.starts_with('#')
            } {
                end -= 1;
            }
            out.insert(end, format!("\n{}", table.trim_end()));
        }
        std::fs::write(&path, out.join("\n") + "\n").unwrap();
        eprintln!("recorded the missing expect tables of {file}");
    }
}

/// Checks every flight's evaluation on `engine`; the message lists every field of every
/// flight that differs.
fn check(engine: &str, flights: &[Flight], got: &[Evaluation]) {
    let mut failures = Vec::new();
    for (f, e) in flights.iter().zip(got) {
        match &f.expect {
            Some(want) => {
                for d in differences(want, e) {
                    failures.push(format!("{} on {engine}: {d}", f.label()));
                }
            }
            None => failures.push(format!(
                "{} has no [flight.expect]; on {engine} it gives\n{}",
                f.label(),
                expect_table(e)
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} fields differ over {} flights:\n{}",
        failures.len(),
        flights.len(),
        failures.join("\n")
    );
}

#[test]
fn cpu() {
    let flights = load();
    let got = fly_each(&mut CpuEvaluator::new(), &flights);
    if std::env::var_os("IMMUNOOPTIDRONE_RECORD_FLIGHTS").is_some() {
        record(&flights, &got);
        return;
    }
    check("cpu", &flights, &got);
}

#[test]
fn cpu_mixed() {
    let flights = load();
    let (got, calls) = fly_mixed(&mut CpuEvaluator::new(), &flights);
    assert!(calls < flights.len(), "flights share landscapes");
    check("cpu, mixed batches", &flights, &got);
}

/// Flies every flight as a lane of a lockstep phase (one batch per flight).
fn fly_lockstep(eval: &mut dyn Evaluator, flights: &[Flight]) -> Vec<Evaluation> {
    let programs: Vec<ProgramBatch> = flights.iter().map(Flight::programs).collect();
    let batches: Vec<(Part<'_>, &dyn Programs)> = flights
        .iter()
        .zip(&programs)
        .map(|(f, p)| {
            (
                Part {
                    world: &f.world,
                    shape: f.chromosome.shape(),
                },
                p as &dyn Programs,
            )
        })
        .collect();
    let results = immunooptidrone::run::flights::fly_batches(eval, &batches)
        .unwrap_or_else(|e| panic!("the lockstep phase on {}: {e}", eval.backend()));
    flights
        .iter()
        .zip(results)
        .zip(&programs)
        .map(|((f, r), p)| {
            assert_eq!(r.len(), 1, "{}: one result", f.label());
            Evaluation::with_nodes(&f.world, r[0], p.nodes(0))
        })
        .collect()
}

#[test]
fn cpu_lockstep() {
    let flights = load();
    let mut counting = common::counting();
    let got = fly_lockstep(&mut counting, &flights);
    assert_eq!(
        counting.calls() as usize,
        by_landscape(&flights).len(),
        "one evaluator call per landscape"
    );
    check("cpu, lockstep", &flights, &got);
}

#[test]
fn software_lockstep() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    let flights = load();
    let got = fly_lockstep(&mut gpu, &flights);
    check("software, lockstep", &flights, &got);
}

#[test]
fn software() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    let flights = load();
    let got = fly_each(&mut gpu, &flights);
    check("software", &flights, &got);
}

#[test]
fn software_mixed() {
    let Some(mut gpu) = common::software() else {
        return;
    };
    let flights = load();
    let (got, _) = fly_mixed(&mut gpu, &flights);
    check("software, mixed batches", &flights, &got);
}

/// The corpus keeps its coverage: at least 20 flights, every built-in landscape and two
/// map files, every end reason, and every action performed (on the CPU, watching each
/// action site that fires): `l`, `f` and `k` in a true and in a false position, `g` and `i`
/// with the heat source in range, `h` and `j` with the moving object in range.
#[test]
fn the_corpus_covers_every_landscape_end_and_action() {
    let flights = load();
    assert!(
        flights.len() >= 20,
        "{} flights; at least 20",
        flights.len()
    );
    let mut table: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    let mut actions = std::collections::BTreeSet::new();
    for f in &flights {
        let landscape = match &f.world.source {
            Source::Builtin(_) => f.world.config.landscape.clone(),
            _ => Path::new(&f.world.config.landscape)
                .file_name()
                .expect("a file")
                .to_string_lossy()
                .into_owned(),
        };
        let p = &f.world.params;
        let r = fly_observed(
            p,
            &f.world.tables,
            &f.world.heights,
            f.programs().program(0),
            &mut |op, truth, sn| {
                let found = match op {
                    OP_GT | OP_IT => sn.heat_found,
                    OP_H | OP_J => sn.move_found,
                    _ => true,
                };
                if found {
                    actions.insert((op, truth));
                }
            },
            &mut |_| {},
        );
        *table
            .entry(landscape)
            .or_default()
            .entry(End::name(r.end))
            .or_default() += 1;
    }
    let mut lines = Vec::new();
    for (landscape, ends) in &table {
        let ends: Vec<String> = ends.iter().map(|(e, n)| format!("{e} {n}")).collect();
        lines.push(format!("  {landscape}: {}", ends.join(", ")));
    }
    eprintln!(
        "{} flights, by landscape and end:\n{}",
        flights.len(),
        lines.join("\n")
    );
    for b in ["sar", "rastrigin", "ackley", "himmelblau", "schwefel"] {
        assert!(table.contains_key(b), "no flight over {b}");
    }
    let maps = flights
        .iter()
        .filter(|f| {
            let maps = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps");
            let maps = std::fs::canonicalize(&maps).unwrap_or(maps);
            Path::new(&f.world.config.landscape).starts_with(maps)
        })
        .map(|f| f.world.config.landscape.clone())
        .collect::<std::collections::BTreeSet<_>>();
    assert!(
        maps.len() >= 2,
        "flights over {maps:?}; at least two files of fixtures/maps"
    );
    for e in End::ALL {
        let name = End::name(e.code());
        assert!(
            table.values().any(|ends| ends.contains_key(&name)),
            "no flight ends by {name}"
        );
    }
    let want = [
        (OP_L, true, "l ascends"),
        (OP_L, false, "l descends"),
        (OP_F, true, "f turns left"),
        (OP_F, false, "f turns right"),
        (OP_K, true, "k accelerates"),
        (OP_K, false, "k decelerates"),
        (OP_GT, true, "g faces the heat"),
        (OP_IT, true, "i faces the heat"),
        (OP_H, true, "h faces the movement"),
        (OP_J, true, "j faces the movement"),
    ];
    let missing: Vec<&str> = want
        .iter()
        .filter(|(op, truth, _)| !actions.contains(&(*op, *truth)))
        .map(|(_, _, what)| *what)
        .collect();
    assert!(
        missing.is_empty(),
        "no flight performs: {}",
        missing.join(", ")
    );
}
