//! Runs over scenario sets (`fixtures/scenarios/sar32.toml`: 32 training and 32 test
//! scenarios on the built-in SAR map): each algorithm gives the same `history.csv`, test
//! columns included, on `cpu` and `software`; killed and resumed, the same files as
//! uninterrupted; and the summary reports the generalisation gap.

mod common;

use std::path::Path;
use std::process::{Command, Output};

const SAR32: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/scenarios/sar32.toml");

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// Runs sar32 with `algorithm` on `backend` for `generations`, 12 drones, into `out`.
fn run(algorithm: &str, backend: &str, generations: &str, out: &Path) -> Output {
    ok(bin()
        .args(["run", "--config", SAR32, "--algorithm", algorithm])
        .args(["--backend", backend, "--generations", generations])
        .args(["--population", "12", "--quiet", "--no-plots", "--out"])
        .arg(out)
        .output()
        .unwrap())
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap()
}

#[test]
fn every_algorithm_flies_the_sets_alike_on_cpu_and_software() {
    let t = tempfile::tempdir().unwrap();
    let software = common::software().is_some();
    for algorithm in ["gep", "clonal", "clonalg"] {
        let cpu = t.path().join(format!("{algorithm}-cpu"));
        run(algorithm, "cpu", "3", &cpu);
        let history = read(&cpu, "history.csv");
        assert!(
            history
                .lines()
                .next()
                .unwrap()
                .ends_with(",mean_hamming,test_fitness,test_success"),
            "{history}"
        );
        for line in history.lines().skip(1) {
            let cells: Vec<&str> = line.split(',').collect();
            let test: f64 = cells[cells.len() - 2].parse().unwrap();
            let success: f64 = cells[cells.len() - 1].parse().unwrap();
            assert!(test > 0.0 && (0.0..=1.0).contains(&success), "{line}");
        }
        // Evaluations count drone × training-scenario flights: 12 × 32 in generation 0.
        let first: Vec<&str> = history.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(first[9], "384", "{algorithm}");
        if software {
            let sw = t.path().join(format!("{algorithm}-software"));
            run(algorithm, "software", "3", &sw);
            for file in ["history.csv", "best.kexpr", "top.kexpr"] {
                assert_eq!(read(&cpu, file), read(&sw, file), "{algorithm}: {file}");
            }
        }
    }
}

#[test]
fn a_run_over_sets_resumes_to_the_uninterrupted_files() {
    let t = tempfile::tempdir().unwrap();
    for algorithm in ["gep", "clonal", "clonalg"] {
        let whole = t.path().join(format!("{algorithm}-whole"));
        run(algorithm, "cpu", "4", &whole);
        let part = t.path().join(format!("{algorithm}-part"));
        run(algorithm, "cpu", "2", &part);
        ok(bin()
            .args(["run", "--resume"])
            .arg(&part)
            .args([
                "--generations",
                "4",
                "--quiet",
                "--no-plots",
                "--backend",
                "cpu",
            ])
            .output()
            .unwrap());
        for file in ["history.csv", "best.kexpr", "top.kexpr"] {
            assert_eq!(read(&whole, file), read(&part, file), "{algorithm}: {file}");
        }
        let a: serde_json::Value = serde_json::from_str(&read(&whole, "summary.json")).unwrap();
        let b: serde_json::Value = serde_json::from_str(&read(&part, "summary.json")).unwrap();
        assert_eq!(a["generalisation"], b["generalisation"], "{algorithm}");
    }
}

#[test]
fn the_summary_reports_the_generalisation_gap() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    let o = ok(bin()
        .args([
            "run",
            "--config",
            SAR32,
            "--backend",
            "cpu",
            "--generations",
            "2",
        ])
        .args(["--population", "12", "--no-plots", "--out"])
        .arg(&out)
        .output()
        .unwrap());
    let s: serde_json::Value = serde_json::from_str(&read(&out, "summary.json")).unwrap();
    assert_eq!(s["train_scenarios"], 32);
    assert_eq!(s["aggregate"], "mean");
    let g = &s["generalisation"];
    assert_eq!(
        (g["train_scenarios"].as_u64(), g["test_scenarios"].as_u64()),
        (Some(32), Some(32))
    );
    let (train, test, gap) = (
        g["best_train"].as_f64().unwrap(),
        g["best_test"].as_f64().unwrap(),
        g["gap"].as_f64().unwrap(),
    );
    assert_eq!(train, s["best"].as_f64().unwrap());
    assert_eq!(gap, test - train);
    assert_eq!(g["top"].as_array().unwrap().len(), 5);
    // The last history row's test columns are the final best's.
    let history = read(&out, "history.csv");
    let last: Vec<&str> = history.lines().last().unwrap().split(',').collect();
    assert_eq!(last[last.len() - 2].parse::<f64>().unwrap(), test);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("on 32 held-out scenarios"), "{text}");
    assert!(
        text.contains("flights (drone × training scenario)"),
        "{text}"
    );
    // A run without sets has neither the columns nor the fields.
    let plain = t.path().join("plain");
    ok(bin()
        .args([
            "run",
            "--backend",
            "cpu",
            "--generations",
            "1",
            "--population",
            "8",
        ])
        .args(["--quiet", "--no-plots", "--out"])
        .arg(&plain)
        .output()
        .unwrap());
    assert!(read(&plain, "history.csv")
        .lines()
        .next()
        .unwrap()
        .ends_with(",mean_hamming"));
    let p = read(&plain, "summary.json");
    assert!(
        !p.contains("generalisation") && !p.contains("train_scenarios"),
        "{p}"
    );
}

#[test]
fn fly_scenarios_gives_a_runs_best_its_training_and_test_fitness() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    run("gep", "cpu", "3", &out);
    let s: serde_json::Value = serde_json::from_str(&read(&out, "summary.json")).unwrap();
    let g = &s["generalisation"];
    let csv = t.path().join("flights.csv");
    let o = ok(bin()
        .args(["fly", "--config"])
        .arg(out.join("config.toml"))
        .args(["--backend", "cpu", "--json", "--scenarios"])
        .arg(&csv)
        .arg(out.join("top.kexpr"))
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let sets = v["sets"].as_array().unwrap();
    // Controller 0 of top.kexpr is the final best: its set fitness is the run's, bit for
    // bit, on the training set and on the test set.
    let of = |set: &str| {
        sets.iter()
            .find(|x| x["controller"] == 0 && x["set"] == set)
            .unwrap()["fitness"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(of("train"), g["best_train"].as_f64().unwrap());
    assert_eq!(of("test"), g["best_test"].as_f64().unwrap());
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 1 + 5 * 64);
    // Plain fly on a config with sets says it flies [scenario]'s own start and target.
    let o = ok(bin()
        .args(["fly", "--config"])
        .arg(out.join("config.toml"))
        .args(["--backend", "cpu"])
        .arg(out.join("best.kexpr"))
        .output()
        .unwrap());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("scenario sets are not flown here"), "{err}");
}

#[test]
fn a_listed_scenario_beyond_reach_is_warned_of_by_name_when_the_run_starts() {
    let t = tempfile::tempdir().unwrap();
    let cfg = t.path().join("far.toml");
    std::fs::write(
        &cfg,
        "population = 6\n[scenario]\nlandscape = \"sar\"\n[scenarios.train]\nlist = [{ start = [100, 100], target = [300, 300] }, { start = [10, 10], target = [1000, 1000] }]\n",
    )
    .unwrap();
    let o = ok(bin()
        .args(["run", "--config"])
        .arg(&cfg)
        .args([
            "--backend",
            "cpu",
            "--generations",
            "1",
            "--quiet",
            "--no-plots",
            "--out",
        ])
        .arg(t.path().join("run"))
        .output()
        .unwrap());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("1 scenario (train 1) has a target farther"),
        "{err}"
    );
}
