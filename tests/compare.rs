//! `immunooptidrone compare` on a GeoTIFF: three algorithms × 10 seeds in lockstep to one
//! budget of drones flown; the report's numbers checked against its own `runs.csv`.

use std::path::Path;
use std::process::Command;

use immunooptidrone::eval::cpu::CpuEvaluator;
use immunooptidrone::eval::EvaluatorExt;
use immunooptidrone::run::asktell::AskTell;
use immunooptidrone::run::config::AlgorithmKind;
use immunooptidrone::run::RunConfig;
use immunooptidrone::study::compare::{compare as compare_runs, config_of, Request};
use immunooptidrone::study::stats::signed_rank_greater;
use serde_json::Value;

const BUDGET: u64 = 600;

fn compare(dir: &Path, extra: &[&str]) -> std::process::Output {
    let config = dir.join("dem.toml");
    let tif = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps/geotiff/int16-nodata.tif");
    std::fs::write(
        &config,
        format!(
            "population = 30\n[scenario]\nlandscape = \"{}\"\nstart = [200.0, 200.0]\ntarget = [800.0, 600.0]\n",
            tif.display()
        ),
    )
    .unwrap();
    Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .arg("compare")
        .arg("--config")
        .arg(&config)
        .args(["--backend", "cpu", "--out"])
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .unwrap()
}

/// runs.csv as (algorithm, seed, best at budget, average, evaluations, overshoot, end,
/// constraints, best overall).
type Row = (String, u64, f64, f64, u64, u64, String, bool, f64);

fn read_runs(path: &Path) -> Vec<Row> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "contender",
            "algorithm",
            "seed",
            "best",
            "best_at_budget",
            "average",
            "distinct_flights",
            "mean_hamming",
            "population",
            "evaluations",
            "overshoot",
            "generations",
            "end",
            "constraints",
            "test_fitness",
            "test_success"
        ]
    );
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let f = |name: &str| rec[col(name)].to_string();
            (
                f("algorithm"),
                f("seed").parse().unwrap(),
                f("best_at_budget").parse().unwrap(),
                f("average").parse().unwrap(),
                f("evaluations").parse().unwrap(),
                f("overshoot").parse().unwrap(),
                f("end"),
                f("constraints").parse().unwrap(),
                f("best").parse().unwrap(),
            )
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

#[test]
fn three_algorithms_over_ten_seeds_on_a_geotiff() {
    let tmp = tempfile::tempdir().unwrap();
    let out = compare(
        tmp.path(),
        &["--max-evaluations", &BUDGET.to_string(), "--seeds", "10"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("physical constraints on for every algorithm"),
        "{stdout}"
    );
    // Off a terminal, progress is a line per tenth on stderr, with the time left.
    let stderr = String::from_utf8_lossy(&out.stderr);
    let progress: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("compare"))
        .collect();
    assert!(progress.len() >= 2, "{stderr}");
    assert!(
        progress.iter().all(|l| l.contains("runs in lockstep")),
        "{stderr}"
    );
    assert!(progress.iter().any(|l| l.contains("ETA")), "{stderr}");
    let dir = tmp.path().join("out");
    let runs = read_runs(&dir.join("runs.csv"));
    assert_eq!(runs.len(), 30);
    for r in &runs {
        // Only the budget stops a run, and the overshoot is what lies beyond it.
        assert!(r.4 >= BUDGET, "{r:?}");
        assert_eq!(r.5, r.4 - BUDGET, "{r:?}");
        assert_eq!(r.6, "budget");
        assert!(r.7, "{r:?}");
        // The overshoot's drones may only improve the overall best.
        assert!(r.8 <= r.2, "{r:?}");
    }
    // CLONALG's generations overshoot the budget, and those drones are not counted.
    assert!(runs.iter().any(|r| r.0 == "clonalg" && r.5 > 0), "{runs:?}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["constraints"], "on");
    // Lockstep: at most two evaluator calls a generation and one for generation 0.
    let longest = report["longest_generations"].as_u64().unwrap();
    let calls = report["evaluator_calls"].as_u64().unwrap();
    assert!(
        longest > 0 && calls <= 2 * longest + 2,
        "{calls} calls, {longest} generations"
    );
    // Clonal selection draws fewer drones a generation than GEP, CLONALG more: one
    // generation count would not have been a fair budget.
    let per_gen: Vec<f64> = report["algorithms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["drones_per_generation"].as_f64().unwrap())
        .collect();
    assert!(
        per_gen[1] < per_gen[0] && per_gen[0] < per_gen[2],
        "{per_gen:?}"
    );
    let of = |alg: &str| -> Vec<&Row> { runs.iter().filter(|r| r.0 == alg).collect() };
    for a in report["algorithms"].as_array().unwrap() {
        let name = a["algorithm"].as_str().unwrap();
        let mine = of(name);
        assert_eq!(mine.len(), 10);
        assert_eq!(a["runs"], 10);
        assert_eq!(
            a["best_median"].as_f64().unwrap(),
            median(mine.iter().map(|r| r.2).collect())
        );
        assert_eq!(
            a["average_median"].as_f64().unwrap(),
            median(mine.iter().map(|r| r.3).collect())
        );
    }
    let tests = report["tests"].as_array().unwrap();
    assert_eq!(tests.len(), 6);
    let mut raw = Vec::new();
    for t in tests {
        let (a, b) = (t["a"].as_str().unwrap(), t["b"].as_str().unwrap());
        let col = if t["measure"] == "best_at_budget" {
            2
        } else {
            3
        };
        let value = |r: &Row| if col == 2 { r.2 } else { r.3 };
        let d: Vec<f64> = (1..=10)
            .map(|s| {
                let x = of(a).into_iter().find(|r| r.1 == s).unwrap();
                let y = of(b).into_iter().find(|r| r.1 == s).unwrap();
                value(x) - value(y)
            })
            .collect();
        let up = signed_rank_greater(&d);
        let down = signed_rank_greater(&d.iter().map(|x| -x).collect::<Vec<_>>());
        let p = (2.0 * up.p_value.min(down.p_value)).min(1.0);
        let c = &t["comparison"];
        assert_eq!(c["p_raw"].as_f64().unwrap(), p, "{t}");
        assert_eq!(c["effect"].as_f64().unwrap(), up.effect, "{t}");
        assert_eq!(c["n"], 10);
        assert!(t["test"].as_str().unwrap().contains("paired by seed"));
        let e = &c["estimate"];
        let (lo, hi) = (
            e["interval"][0].as_f64().unwrap(),
            e["interval"][1].as_f64().unwrap(),
        );
        let v = e["value"].as_f64().unwrap();
        assert!(lo <= v && v <= hi, "{t}");
        raw.push((p, c["p_holm"].as_f64().unwrap(), t["finding"].clone()));
    }
    // Holm over the six: each adjusted p at least its raw one and at most six times it,
    // and a finding only where the adjusted p is below α.
    for (p, q, finding) in &raw {
        assert!(*q >= *p && *q <= (6.0 * p).min(1.0) + 1e-12, "{p} {q}");
        assert_eq!(*q < 0.05, finding != "not shown", "{p} {q} {finding}");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        md.contains("physical constraints on for every algorithm"),
        "{md}"
    );
    assert!(md.contains(&format!("{calls} evaluator calls")), "{md}");
    assert!(
        md.contains("p Holm") && md.contains("Hodges–Lehmann"),
        "{md}"
    );
    let png = std::fs::read(dir.join("convergence.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // Nothing is overwritten without --force.
    let again = compare(tmp.path(), &["--max-evaluations", "50", "--seeds", "1"]);
    assert!(!again.status.success());
    assert_eq!(read_runs(&dir.join("runs.csv")).len(), 30);
}

#[test]
fn per_algorithm_constraints_and_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let out = compare(
        tmp.path(),
        &[
            "--max-evaluations",
            "100",
            "--seeds",
            "2",
            "--algorithms",
            "gep,clonal",
            "--constraints",
            "per-algorithm",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Two seeds cannot reach α after Holm over two tests: said before the run.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("2 seeds cannot show any difference")
            && stderr.contains("7 seeds at least"),
        "{stderr}"
    );
    let runs = read_runs(&tmp.path().join("out/runs.csv"));
    assert_eq!(runs.len(), 4);
    for r in &runs {
        assert_eq!(r.7, r.0 == "gep", "{r:?}");
    }
    let md = std::fs::read_to_string(tmp.path().join("out/report.md")).unwrap();
    assert!(
        md.contains("per algorithm, the paper's way (gep on, clonal off)"),
        "{md}"
    );
    // A repeated algorithm and a bad setting are usage errors, one line each.
    for bad in [
        &["--max-evaluations", "100", "--algorithms", "gep,gep"][..],
        &["--max-evaluations", "100", "--constraints", "maybe"][..],
        &["--seeds", "2"][..],
    ] {
        let o = compare(tmp.path(), bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
}

/// The fixed-budget best of each run is the lowest fitness among its first N drones in
/// the order they flew, checked against the same runs flown one drone at a time through
/// ask/tell (which gives the populations of a run bit for bit), for a budget that every
/// algorithm's last generation crosses.
#[test]
fn best_at_budget_is_the_best_of_the_first_drones_flown_one_by_one() {
    const N: u64 = 157;
    for algorithm in [
        AlgorithmKind::Gep,
        AlgorithmKind::Clonal,
        AlgorithmKind::Clonalg,
    ] {
        let req = Request {
            base: RunConfig {
                population: 12,
                ..RunConfig::default()
            },
            algorithms: vec![algorithm],
            configs: Vec::new(),
            seeds: 3,
            first_seed: 5,
            max_evaluations: N,
            constraints: None,
        };
        let mut evaluator = CpuEvaluator::new();
        let report = compare_runs(&req, &mut evaluator, &mut |_, _| {}).unwrap();
        assert_eq!(report.runs.len(), 3);
        for run in &report.runs {
            let mut cfg = config_of(&req, algorithm);
            cfg.seed = run.seed;
            let mut at = AskTell::new(cfg).unwrap();
            let world = at.world().clone();
            let mut cpu = CpuEvaluator::new();
            let mut flown = Vec::new();
            while let Some(asked) = at.ask() {
                let asked = asked.to_vec();
                let evals: Vec<_> = asked
                    .iter()
                    .map(|c| {
                        cpu.evaluate(&world, std::slice::from_ref(c))
                            .unwrap()
                            .remove(0)
                    })
                    .collect();
                flown.extend(evals.iter().map(|e| e.fitness));
                at.tell(evals).unwrap();
            }
            let lowest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
            assert_eq!(run.evaluations, flown.len() as u64, "{run:?}");
            assert_eq!(run.best_at_budget, lowest(&flown[..N as usize]), "{run:?}");
            assert_eq!(run.best, lowest(&flown), "{run:?}");
            let state = at.state().unwrap();
            let within = state
                .history
                .held()
                .iter()
                .rev()
                .find(|r| r.evaluations <= N)
                .unwrap();
            assert_eq!(run.average, within.average, "{run:?}");
            assert!((5..=7).contains(&run.seed), "{run:?}");
            // Every prefix of the flights agrees with the record of improvements.
            for k in 1..=flown.len() {
                assert_eq!(run.best_at(k as u64), Some(lowest(&flown[..k])));
            }
        }
        // The budget falls inside a generation, and the drones past it flew.
        assert!(report.runs.iter().any(|r| r.overshoot > 0), "{algorithm:?}");
        // The convergence plot's band ends at the budget, at the runs' best at budget.
        for band in report.bands(20) {
            let last = band.points.last().unwrap();
            assert_eq!(last.0, N);
            assert!(band.points.iter().all(|p| p.0 <= N));
            let mut at: Vec<f64> = report.runs.iter().map(|r| r.best_at_budget).collect();
            at.sort_by(f64::total_cmp);
            assert_eq!(last.2, at[1], "the median of three runs");
        }
    }
}

/// A config of the SAR map training on `train` random scenarios, tested on 8 shared ones.
fn trained(dir: &Path, name: &str, train: usize) -> std::path::PathBuf {
    let region =
        "start_region = [50, 50, 974, 974], target_region = [50, 50, 974, 974], min_distance = 200";
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "population = 12\n[scenario]\nlandscape = \"sar\"\nreach = 40.0\n[scenarios.train]\nrandom = {{ count = {train}, {region} }}\n[scenarios.test]\nrandom = {{ count = 8, {region}, seed = 5 }}\n"
        ),
    )
    .unwrap();
    path
}

#[test]
fn configs_are_compared_as_algorithms_are_with_their_held_out_scores() {
    let t = tempfile::tempdir().unwrap();
    let (one, four) = (trained(t.path(), "one", 1), trained(t.path(), "four", 4));
    let out = t.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .arg("compare")
        .arg("--configs")
        .arg(format!("{},{}", one.display(), four.display()))
        .args([
            "--seeds",
            "6",
            "--max-evaluations",
            "480",
            "--backend",
            "cpu",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["compared"], "configs");
    let names: Vec<&str> = report["algorithms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["contender"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["one", "four"]);
    // They train on different sets, so their training fitness is not comparable: one
    // pair tested on the held-out fitness and success alone, the family of two.
    let tests = report["tests"].as_array().unwrap();
    let measures: Vec<&str> = tests
        .iter()
        .map(|t| t["measure"].as_str().unwrap())
        .collect();
    assert_eq!(measures, ["test_fitness", "test_success"]);
    assert!(report["untested"]
        .as_str()
        .unwrap()
        .contains("shown, not tested"));
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 12);
    for r in runs {
        assert_eq!(r["algorithm"], "gep");
        // Every run to the same budget of flights: 12 drones × K scenarios a generation.
        let k = if r["contender"] == "one" { 1 } else { 4 };
        assert!(r["evaluations"].as_u64().unwrap() >= 480);
        assert_eq!(r["evaluations"].as_u64().unwrap() % (12 * k), 0);
        let success = r["test_success"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&success) && (success * 8.0).fract() == 0.0);
        assert!(r["test_fitness"].as_f64().unwrap() > 0.0);
    }
    // The held-out differences, one per seed, are the runs' own.
    let success = tests
        .iter()
        .find(|t| t["measure"] == "test_success")
        .unwrap();
    let d: Vec<f64> = success["differences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let of = |name: &str, seed: u64| {
        runs.iter()
            .find(|r| r["contender"] == name && r["seed"] == seed)
            .unwrap()["test_success"]
            .as_f64()
            .unwrap()
    };
    let want: Vec<f64> = (1..=6).map(|s| of("one", s) - of("four", s)).collect();
    assert_eq!(d, want);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("| config | constraints |") && md.contains("held-out success"),
        "{md}"
    );
    assert!(md.contains("shown, not tested"), "{md}");
    let text = std::fs::read_to_string(&one).unwrap();
    let no_test = t.path().join("no-test.toml");
    std::fs::write(&no_test, &text[..text.find("[scenarios.test]").unwrap()]).unwrap();

    // Bad input: one config, a file twice, with --algorithms.
    for (args, needle) in [
        (
            vec!["--configs".to_string(), one.display().to_string()],
            "two configs at least",
        ),
        (
            vec![
                "--configs".to_string(),
                format!("{},{}", one.display(), one.display()),
            ],
            "twice",
        ),
        (
            vec![
                "--configs".to_string(),
                format!("{},{}", one.display(), four.display()),
                "--algorithms".into(),
                "gep".into(),
            ],
            "cannot be used with",
        ),
        (
            vec![
                "--configs".to_string(),
                format!("{},{}", no_test.display(), four.display()),
            ],
            "share no test set",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
            .arg("compare")
            .args(&args)
            .args(["--max-evaluations", "100", "--out"])
            .arg(t.path().join("bad"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
    }
}
