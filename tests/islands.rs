//! The island model: islands in lockstep with one evaluator call per evaluation phase,
//! migration that copies each island's best along the topology and never loses the
//! receiver's best, the same run from the same seed, and checkpoints that resume every
//! island.

mod common;

use std::path::Path;
use std::process::Command;
use std::sync::atomic::AtomicBool;

use immunooptidrone::algo::{Member, Population};
use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::run::config::{AlgorithmKind, IslandsConfig, Topology};
use immunooptidrone::run::islands::{
    emigrants, execute_islands, immigrate, migration_plan, InProcess, IslandsState,
};
use immunooptidrone::run::{execute, Keep, RunConfig, RunError, RunState};
use immunooptidrone::world::World;

fn config(
    algorithm: AlgorithmKind,
    islands: usize,
    interval: u64,
    topology: Topology,
) -> RunConfig {
    RunConfig {
        algorithm,
        generations: 8,
        population: 16,
        genes: 4,
        head: 4,
        seed: 9,
        islands: IslandsConfig {
            count: islands,
            migration_interval: interval,
            migrants: 2,
            topology,
        },
        ..RunConfig::default()
    }
}

fn world(cfg: &RunConfig) -> World {
    World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap()
}

/// Runs an island config in this process; returns the final state, every full state
/// the observer saw, and the evaluator calls.
fn run_islands(cfg: &RunConfig) -> (IslandsState, Vec<IslandsState>, u64) {
    let w = world(cfg);
    let mut ev = common::counting();
    let mut seen = Vec::new();
    let mut state = None;
    execute_islands(
        cfg,
        &w,
        &mut ev,
        &mut InProcess {
            count: cfg.islands.count,
        },
        &mut state,
        &mut None,
        &AtomicBool::new(false),
        1,
        Keep::Every,
        &mut |s: &IslandsState, _| -> Result<(), RunError> {
            seen.push(s.clone());
            Ok(())
        },
    )
    .unwrap();
    (state.unwrap(), seen, ev.layer.mixed + ev.layer.single)
}

fn plain(cfg: &RunConfig) -> RunState {
    let w = world(cfg);
    execute(
        cfg,
        &w,
        &mut CpuEvaluator::new(),
        None,
        &AtomicBool::new(false),
        &mut |_: &RunState| -> Result<(), RunError> { Ok(()) },
    )
    .unwrap()
}

#[test]
fn one_call_per_phase_for_every_island_and_island_0_is_the_plain_run_without_migration() {
    for (alg, per_generation) in [(AlgorithmKind::Gep, 1), (AlgorithmKind::Clonal, 2)] {
        let cfg = config(alg, 4, 0, Topology::Ring);
        let (s, _, calls) = run_islands(&cfg);
        assert_eq!(calls, 1 + per_generation * cfg.generations, "{alg:?}");
        let alone = plain(&RunConfig {
            islands: IslandsConfig::default(),
            ..cfg.clone()
        });
        assert_eq!(s.islands[0].history, alone.history, "{alg:?}");
        assert_eq!(s.islands[0].best_ever, alone.best_ever, "{alg:?}");
        // The other islands draw from streams of their own.
        assert_ne!(s.islands[1].history, alone.history, "{alg:?}");
    }
}

/// The chromosomes of a population.
fn chromosomes(p: &Population) -> Vec<String> {
    (0..p.len())
        .map(|i| immunooptidrone::genome::kexpr::format_chromosome(&p.genomes.chromosome(i)))
        .collect()
}

#[test]
fn ring_migration_copies_each_islands_best_to_the_next() {
    for alg in [AlgorithmKind::Gep, AlgorithmKind::Clonal] {
        let cfg = config(alg, 3, 4, Topology::Ring);
        let (_, seen, _) = run_islands(&cfg);
        // States 3 and 4 are generations 3 and 4; a migration follows generation 4.
        let (before, after) = (&seen[3], &seen[4]);
        assert_eq!((before.generation, after.generation), (3, 4));
        for (j, island) in after.islands.iter().enumerate() {
            let got = chromosomes(&island.population);
            let sender = (j + 2) % 3;
            // What the sender sent: the best two of its own members (it keeps them, as
            // they were copied), which are all but its two immigrants, whose fresh ids
            // are its highest.
            let p = &after.islands[sender].population;
            let mut by_id: Vec<usize> = (0..p.len()).collect();
            by_id.sort_by_key(|&i| p.ids[i]);
            let own: Vec<usize> = p
                .ranked()
                .into_iter()
                .filter(|i| !by_id[p.len() - 2..].contains(i))
                .take(2)
                .collect();
            assert_eq!(own.len(), 2);
            for i in own {
                let k = immunooptidrone::genome::kexpr::format_chromosome(&p.genomes.chromosome(i));
                assert!(
                    got.contains(&k),
                    "{alg:?}: island {j} lacks island {sender}'s best"
                );
            }
            assert_eq!(emigrants(p, 2).len(), 2);
        }
        // The next generations go on from the migrated populations.
        assert_eq!(seen.last().unwrap().generation, cfg.generations);
    }
}

fn member(p: &Population, i: usize, fitness: f64) -> Member {
    let mut m = p.member(i);
    m.eval.fitness = fitness;
    m
}

#[test]
fn immigrants_replace_the_worst_and_never_the_best() {
    let cfg = config(AlgorithmKind::Gep, 1, 0, Topology::Ring);
    let s = plain(&RunConfig {
        generations: 0,
        ..cfg.clone()
    });
    let pop = s.population;
    let ranked = pop.ranked();
    let best = pop.best();
    // Immigrants better than everything, more than the population holds: all but the
    // best are replaced, the best stays, ids are fresh.
    let incoming: Vec<Member> = (0..40).map(|i| member(&pop, i % pop.len(), -1.0)).collect();
    let mut p = pop.clone();
    immigrate(&mut p, incoming);
    assert_eq!(p.len(), pop.len());
    assert!(p.ids.contains(&best.id));
    assert_eq!(
        p.evals.iter().filter(|e| e.fitness == -1.0).count(),
        pop.len() - 1
    );
    assert!(p.ids.iter().filter(|&&id| id >= pop.next_id).count() == pop.len() - 1);
    // Two immigrants replace exactly the two worst.
    let mut p = pop.clone();
    immigrate(&mut p, vec![member(&pop, 0, 1.0), member(&pop, 1, 2.0)]);
    let worst: Vec<u64> = ranked[ranked.len() - 2..]
        .iter()
        .map(|&i| pop.ids[i])
        .collect();
    for id in worst {
        assert!(!p.ids.contains(&id), "a worst member stayed");
    }
    for &i in &ranked[..ranked.len() - 2] {
        assert!(p.ids.contains(&pop.ids[i]));
    }
}

#[test]
fn the_topologies_send_where_they_say() {
    let streams = immunooptidrone::algo::Streams::new(5);
    let ring = IslandsConfig {
        count: 4,
        ..IslandsConfig::default()
    };
    assert_eq!(
        migration_plan(&ring, streams, 10),
        vec![vec![1], vec![2], vec![3], vec![0]]
    );
    let all = IslandsConfig {
        topology: Topology::All,
        ..ring
    };
    assert_eq!(migration_plan(&all, streams, 10)[2], vec![0, 1, 3]);
    let random = IslandsConfig {
        topology: Topology::Random,
        ..ring
    };
    let mut differ = false;
    for g in [10, 20, 30, 40] {
        let p = migration_plan(&random, streams, g);
        assert_eq!(p, migration_plan(&random, streams, g), "from the seed");
        for (i, to) in p.iter().enumerate() {
            assert_eq!(to.len(), 1);
            assert_ne!(to[0], i, "never to itself");
        }
        differ |= p != migration_plan(&random, streams, 10);
    }
    assert!(differ, "the destinations are drawn anew at each migration");
}

fn bin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn cli_run(out: &Path, generations: &str, extra: &[&str]) {
    let o = out.display().to_string();
    let mut a = vec![
        "run",
        "--islands",
        "3",
        "--migration-interval",
        "3",
        "--topology",
        "all",
        "--generations",
        generations,
        "--population",
        "12",
        "--seed",
        "5",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--checkpoint-every",
        "2",
        "--out",
        &o,
    ];
    a.extend_from_slice(extra);
    let r = bin(&a);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn the_cli_writes_every_island_and_resumes_every_island() {
    let t = tempfile::tempdir().unwrap();
    let (a, b, c) = (t.path().join("a"), t.path().join("b"), t.path().join("c"));
    cli_run(&a, "8", &[]);
    cli_run(&b, "8", &[]);
    let history = read(&a.join("history.csv"));
    assert_eq!(history, read(&b.join("history.csv")), "same seed, same run");
    assert_eq!(read(&a.join("best.kexpr")), read(&b.join("best.kexpr")));
    let lines: Vec<&str> = history.lines().collect();
    assert!(lines[0].starts_with("island,generation,population,best"));
    assert_eq!(lines.len(), 1 + 3 * 9, "one row per island per generation");
    assert!(lines[1].starts_with("0,0,12,") && lines[3].starts_with("2,0,12,"));
    let summary: serde_json::Value = serde_json::from_str(&read(&a.join("summary.json"))).unwrap();
    assert_eq!(summary["islands"], 3);
    assert_eq!(summary["population"], 36);
    let best_of_islands = lines[1..]
        .iter()
        .filter(|l| l.split(',').nth(1) == Some("8"))
        .map(|l| l.split(',').nth(3).unwrap().parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(summary["best"].as_f64().unwrap(), best_of_islands);
    // Half the run, then the rest from its checkpoint: the whole run's history.
    cli_run(&c, "5", &[]);
    let r = bin(&[
        "run",
        "--resume",
        &c.display().to_string(),
        "--generations",
        "8",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(read(&c.join("history.csv")), history);
    assert_eq!(read(&c.join("best.kexpr")), read(&a.join("best.kexpr")));
    // The timings stay one row per generation for the whole run.
    assert_eq!(read(&c.join("timings.csv")).lines().count(), 1 + 9);
}
