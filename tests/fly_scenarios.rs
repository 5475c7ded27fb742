//! `fly --scenarios FILE.csv` end to end: every controller on every scenario of a config's
//! training and test sets, one CSV row each, its fitness the very one of flying that
//! controller alone with the scenario as the config's `[scenario]`, the same bytes on the
//! CPU reference and on a software adapter, and every bad input refused in one line.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use immunooptidrone::eval::{CpuEvaluator, EvaluatorExt};
use immunooptidrone::genome::kexpr::parse_chromosome;
use immunooptidrone::run::RunConfig;

const SAR32: &str = "fixtures/scenarios/sar32.toml";
const HEADER: &str = "controller,set,scenario,start_x,start_y,target_x,target_y,end,success,distance,health,power,cycles,fitness";

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stderr: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts a clean failure: non-zero exit, no panic, one `error:` line on stderr.
fn assert_refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
}

/// Two controllers of the checkpoint fixture's run (head 5, 30 genes: sar32's shape) in a
/// file, and its path.
fn controllers(dir: &Path) -> PathBuf {
    let top = std::fs::read_to_string("fixtures/checkpoint-v4/top.kexpr").unwrap();
    let two: Vec<&str> = top.lines().take(2).collect();
    let path = dir.join("two.kexpr");
    std::fs::write(&path, two.join("\n") + "\n").unwrap();
    path
}

/// One CSV row, by column.
#[derive(Debug)]
struct Row {
    controller: usize,
    set: String,
    scenario: usize,
    start: [f64; 2],
    target: [f64; 2],
    end: String,
    success: u8,
    fitness: f64,
}

fn rows(csv: &str) -> Vec<Row> {
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(HEADER));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 14, "{l}");
            let n = |i: usize| f[i].parse::<f64>().unwrap();
            Row {
                controller: f[0].parse().unwrap(),
                set: f[1].to_string(),
                scenario: f[2].parse().unwrap(),
                start: [n(3), n(4)],
                target: [n(5), n(6)],
                end: f[7].to_string(),
                success: f[8].parse().unwrap(),
                fitness: n(13),
            }
        })
        .collect()
}

fn fly_scenarios(config: &str, kexprs: &Path, backend: &str, csv: &Path) -> Output {
    run(&[
        "fly",
        "--config",
        config,
        "--backend",
        backend,
        "--scenarios",
        csv.to_str().unwrap(),
        kexprs.to_str().unwrap(),
    ])
}

/// A config on the SAR map with listed sets, one scenario of each set with its target
/// within reach of its start (the drone reaches it at once): 3 training and 2 test.
fn listed_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(SAR32).unwrap();
    let head = text.split("[scenarios.train]").next().unwrap();
    let text = format!(
        "{}target_altitude = 15.0\n\n[scenarios.train]\nlist = [{{ start = [300, 300], target = [302, 301] }}, {{ start = [250, 250], target = [600, 560] }}, {{ start = [100, 900], target = [700, 300] }}]\n\n[scenarios.test]\nlist = [{{ start = [800, 200], target = [500, 500] }}, {{ start = [500, 500], target = [501, 502] }}]\n",
        head
    );
    let path = dir.join("listed.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn every_controller_flies_every_scenario_of_both_sets() {
    let t = tempfile::tempdir().unwrap();
    let kexprs = controllers(t.path());
    let csv = t.path().join("s.csv");
    let text = ok(&fly_scenarios(SAR32, &kexprs, "cpu", &csv));
    let got = rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(got.len(), 2 * (32 + 32));
    let mut i = 0;
    for c in 0..2 {
        for (set, n) in [("train", 32), ("test", 32)] {
            for s in 0..n {
                let r = &got[i];
                assert_eq!((r.controller, r.set.as_str(), r.scenario), (c, set, s));
                assert_eq!(r.success, u8::from(r.end == "target reached"), "{r:?}");
                i += 1;
            }
        }
    }
    // Both controllers fly the same scenarios.
    for k in 0..64 {
        assert_eq!(got[k].start, got[64 + k].start);
        assert_eq!(got[k].target, got[64 + k].target);
    }
    // One line per controller and set, after the header line.
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5, "{text}");
    assert!(
        lines[0].contains("2 controllers") && lines[0].contains("32 training and 32 test"),
        "{text}"
    );
    assert!(
        lines[1].starts_with("controller 0 train: fitness (mean) "),
        "{text}"
    );
    assert!(lines[4].starts_with("controller 1 test: "), "{text}");
    assert!(lines[4].ends_with(" of 32"), "{text}");

    // The fitness of every row is flying the controller alone on the scenario's world.
    let cfg = RunConfig::load(Path::new(SAR32)).unwrap();
    let world = cfg.world().unwrap();
    let sets = cfg.scenario_set(&world).unwrap();
    let top = std::fs::read_to_string(&kexprs).unwrap();
    let chromosomes: Vec<_> = top
        .lines()
        .map(|l| parse_chromosome(l, 5).unwrap())
        .collect();
    let mut cpu = CpuEvaluator::new();
    for r in &got {
        let set = if r.set == "train" {
            &sets.train
        } else {
            &sets.test
        };
        let s = &set[r.scenario];
        assert_eq!(Some(r.target), s.target);
        assert_eq!(r.start, s.start);
        let alone = cpu
            .evaluate(
                &world.with_scenario(s).unwrap(),
                &chromosomes[r.controller..=r.controller],
            )
            .unwrap();
        assert_eq!(r.fitness.to_bits(), alone[0].fitness.to_bits(), "{r:?}");
    }

    // The same bytes on a software adapter.
    if common::software().is_some() {
        let soft = t.path().join("soft.csv");
        ok(&fly_scenarios(SAR32, &kexprs, "software", &soft));
        assert_eq!(
            std::fs::read(&csv).unwrap(),
            std::fs::read(&soft).unwrap(),
            "cpu and software CSVs differ"
        );
    }
}

/// A scenario's row is the flight of plain `fly` with the scenario as `--start` and
/// `--target`, bit for bit; a reached target is a success.
#[test]
fn each_row_is_plain_fly_with_the_scenario_substituted() {
    let t = tempfile::tempdir().unwrap();
    let kexprs = controllers(t.path());
    let config = listed_config(t.path());
    let config = config.to_str().unwrap();
    let csv = t.path().join("s.csv");
    let text = ok(&fly_scenarios(config, &kexprs, "cpu", &csv));
    assert!(text.contains("3 training and 2 test scenarios"), "{text}");
    let got = rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(got.len(), 2 * (3 + 2));
    let reached: Vec<(usize, &str, usize)> = got
        .iter()
        .filter(|r| r.success == 1)
        .map(|r| (r.controller, r.set.as_str(), r.scenario))
        .collect();
    assert_eq!(
        reached,
        [
            (0, "train", 0),
            (0, "test", 1),
            (1, "train", 0),
            (1, "test", 1)
        ],
        "the near targets are reached"
    );
    assert!(
        text.contains("controller 0 train: ") && text.contains("target reached 1 of 3"),
        "{text}"
    );
    for r in &got {
        let point = |p: [f64; 2]| format!("{},{}", p[0], p[1]);
        let out = run(&[
            "fly",
            "--config",
            config,
            "--backend",
            "cpu",
            "--json",
            "--start",
            &point(r.start),
            "--target",
            &point(r.target),
            kexprs.to_str().unwrap(),
        ]);
        let v: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
        let drone = &v["drones"][r.controller];
        let fitness = drone["fitness"].as_f64().unwrap();
        assert_eq!(r.fitness.to_bits(), fitness.to_bits(), "{r:?}");
        assert_eq!(drone["end"].as_str().unwrap(), r.end, "{r:?}");
    }

    // --json: the summaries.
    let out = run(&[
        "fly",
        "--config",
        config,
        "--backend",
        "cpu",
        "--json",
        "--scenarios",
        csv.to_str().unwrap(),
        kexprs.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    assert_eq!(
        (v["train"].as_u64(), v["test"].as_u64()),
        (Some(3), Some(2))
    );
    let sets = v["sets"].as_array().unwrap();
    assert_eq!(sets.len(), 4);
    for (s, (c, set, n)) in sets.iter().zip([
        (0, "train", 3),
        (0, "test", 2),
        (1, "train", 3),
        (1, "test", 2),
    ]) {
        assert_eq!(s["controller"], c);
        assert_eq!(s["set"], set);
        assert_eq!(s["scenarios"], n);
        assert_eq!(s["successes"], 1);
        let mine: Vec<f64> = got
            .iter()
            .filter(|r| r.controller == c && r.set == set)
            .map(|r| r.fitness)
            .collect();
        let worst = mine.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(s["worst_fitness"].as_f64(), Some(worst));
        let mean = mine.iter().sum::<f64>() / mine.len() as f64;
        assert_eq!(s["mean_fitness"].as_f64(), Some(mean));
    }
}

/// A config without `[scenarios]` flies its own scenario as the one training scenario,
/// as plain `fly` does.
#[test]
fn a_config_without_sets_flies_its_own_scenario() {
    let t = tempfile::tempdir().unwrap();
    let kexprs = controllers(t.path());
    let config = "fixtures/checkpoint-v4/config.toml";
    let csv = t.path().join("s.csv");
    let text = ok(&fly_scenarios(config, &kexprs, "cpu", &csv));
    assert!(text.contains("1 training and 0 test scenarios"), "{text}");
    let got = rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(got.len(), 2);
    let plain = run(&[
        "fly",
        "--config",
        config,
        "--backend",
        "cpu",
        "--json",
        kexprs.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&ok(&plain)).unwrap();
    for r in &got {
        assert_eq!((r.set.as_str(), r.scenario), ("train", 0));
        let fitness = v["drones"][r.controller]["fitness"].as_f64().unwrap();
        assert_eq!(r.fitness.to_bits(), fitness.to_bits(), "{r:?}");
    }
}

#[test]
fn bad_inputs_are_refused_in_one_line() {
    let t = tempfile::tempdir().unwrap();
    let kexprs = controllers(t.path());
    let csv = t.path().join("s.csv");

    // Sets the map cannot hold, or a draw that cannot be drawn.
    let text = std::fs::read_to_string(SAR32).unwrap();
    let head = text.split("[scenarios.train]").next().unwrap();
    for (sets, needle) in [
        (
            "[scenarios.train]\nlist = [{ start = [100, 100], target = [2000, 6] }]\n",
            "scenarios.train.list[0]: target [2000, 6] lies off the map",
        ),
        (
            "[scenarios.test]\nrandom = { count = 4, start_region = [50, 50, 974, 974], target_region = [50, 50, 974, 974], min_distance = 1250 }\n",
            "beyond the drone's reach",
        ),
    ] {
        let config = t.path().join("bad.toml");
        std::fs::write(&config, format!("{head}{sets}")).unwrap();
        let out = fly_scenarios(config.to_str().unwrap(), &kexprs, "cpu", &csv);
        assert_refused(&out, needle);
        assert!(!csv.exists(), "nothing written");
    }

    // An unwritable path: a missing directory, a directory.
    let missing = t.path().join("no/such/dir/s.csv");
    assert_refused(
        &fly_scenarios(SAR32, &kexprs, "cpu", &missing),
        &format!("cannot write {}", missing.display()),
    );
    assert_refused(
        &fly_scenarios(SAR32, &kexprs, "cpu", t.path()),
        &format!("cannot write {}", t.path().display()),
    );

    // An existing file is replaced, as --trajectory replaces its own.
    std::fs::write(&csv, "old\n").unwrap();
    ok(&fly_scenarios(SAR32, &kexprs, "cpu", &csv));
    let written = std::fs::read_to_string(&csv).unwrap();
    assert!(written.starts_with(HEADER), "{written}");
    assert_eq!(written.lines().count(), 1 + 2 * 64);

    // The outputs of one scenario's flights do not combine with --scenarios.
    let other = t.path().join("other");
    let other = other.to_str().unwrap();
    for flag in ["--trajectory", "--picture", "--html", "--gene-trace"] {
        let out = run(&[
            "fly",
            "--config",
            SAR32,
            "--backend",
            "cpu",
            "--scenarios",
            csv.to_str().unwrap(),
            flag,
            other,
            kexprs.to_str().unwrap(),
        ]);
        assert_refused(&out, &format!("--scenarios cannot be combined with {flag}"));
        assert!(!Path::new(other).exists(), "{flag}: nothing written");
    }
}

/// As a library call: controllers of two shapes on all 64 scenarios of sar32 in one
/// evaluator call, each flight the one of its controller flown alone.
#[test]
fn the_library_call_flies_mixed_shapes_in_one_evaluator_call() {
    use immunooptidrone::tools::fly_scenarios::SetFlights;
    let cfg = RunConfig::load(Path::new(SAR32)).unwrap();
    let top = std::fs::read_to_string("fixtures/checkpoint-v4/top.kexpr").unwrap();
    let mut chromosomes: Vec<_> = top
        .lines()
        .take(2)
        .map(|l| parse_chromosome(l, 5).unwrap())
        .collect();
    // One gene (head 5): another shape, between the two.
    chromosomes.insert(1, parse_chromosome("IhIIGjhhekccixhcifkca", 5).unwrap());
    assert_ne!(chromosomes[0].shape(), chromosomes[1].shape());
    let mut cpu = CpuEvaluator::new();
    let (flown, warning) = SetFlights::fly(&cfg, &chromosomes, &mut cpu, None).unwrap();
    assert!(warning.is_none());
    assert_eq!(flown.evaluator_calls, 1);
    assert_eq!(flown.counts, [32, 32]);
    assert_eq!(flown.flights.len(), 3 * 64);
    let world = cfg.world().unwrap();
    for f in &flown.flights {
        let alone = cpu
            .evaluate(
                &world.with_scenario(&f.at).unwrap(),
                &chromosomes[f.controller..=f.controller],
            )
            .unwrap();
        assert_eq!(f.evaluation.result, alone[0].result, "{f:?}");
        assert_eq!(f.evaluation.fitness.to_bits(), alone[0].fitness.to_bits());
    }
    let summaries = flown.summaries();
    assert_eq!(summaries.len(), 6);
    assert_eq!(
        summaries
            .iter()
            .map(|s| (s.controller, s.set))
            .collect::<Vec<_>>(),
        [
            (0, "train"),
            (0, "test"),
            (1, "train"),
            (1, "test"),
            (2, "train"),
            (2, "test")
        ]
    );
}

/// A listed scenario whose target is beyond the drone's reach is flown, and said so in
/// one warning line naming it.
#[test]
fn a_target_beyond_reach_is_warned_of_by_name() {
    let t = tempfile::tempdir().unwrap();
    let kexprs = controllers(t.path());
    let text = std::fs::read_to_string(SAR32).unwrap();
    let head = text.split("[scenarios.train]").next().unwrap();
    let config = t.path().join("far.toml");
    std::fs::write(
        &config,
        format!("{head}[scenarios.test]\nlist = [{{ start = [300, 300], target = [600, 500] }}, {{ start = [10, 10], target = [1000, 1000] }}]\n"),
    )
    .unwrap();
    let csv = t.path().join("s.csv");
    let out = fly_scenarios(config.to_str().unwrap(), &kexprs, "cpu", &csv);
    let text = ok(&out);
    assert!(text.contains("1 training and 2 test scenarios"), "{text}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("warning: 1 scenario (test 1) has a target farther than a drone can fly"),
        "{err}"
    );
    assert_eq!(rows(&std::fs::read_to_string(&csv).unwrap()).len(), 2 * 3);
}
