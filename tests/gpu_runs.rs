//! Whole runs on two backends: the same seed gives an identical `history.csv`, best
//! chromosome and summary numbers on `cpu` and `software`, for GEP (Table 2, Test 6), for
//! clonal selection (Table 3, Test 2) and for CLONALG (on Test 2's scenario).

mod common;

use std::path::Path;
use std::process::Command;

fn run(config: &str, backend: &str, out: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .args(["run", "--config"])
        .arg(root.join(config))
        .args([
            "--backend",
            backend,
            "--seed",
            "3",
            "--quiet",
            "--no-plots",
            "--out",
        ])
        .arg(out)
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{backend}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn same_run_on_cpu_and_software(config: &str) {
    if common::software().is_none() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let (cpu, sw) = (t.path().join("cpu"), t.path().join("software"));
    run(config, "cpu", &cpu);
    run(config, "software", &sw);
    for file in ["history.csv", "best.kexpr", "top.kexpr"] {
        let a = std::fs::read_to_string(cpu.join(file)).unwrap();
        let b = std::fs::read_to_string(sw.join(file)).unwrap();
        assert_eq!(a, b, "{config}: {file} differs");
    }
    // The comparison covers the diversity columns: every row has both.
    let history = std::fs::read_to_string(cpu.join("history.csv")).unwrap();
    assert!(history
        .lines()
        .next()
        .unwrap()
        .ends_with(",distinct_flights,mean_hamming"));
    for line in history.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let distinct: u64 = cells[cells.len() - 2].parse().unwrap();
        let hamming: f64 = cells[cells.len() - 1].parse().unwrap();
        assert!(distinct >= 1 && hamming >= 0.0, "{line}");
    }
    let summary = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (summary(&cpu), summary(&sw));
    assert_eq!(a["backend"], "cpu");
    assert_eq!(b["backend"], "software");
    for key in [
        "best",
        "average",
        "best_ever",
        "best_chromosome",
        "evaluations",
        "node_evaluations",
    ] {
        assert_eq!(a[key], b[key], "{config}: {key}");
    }
}

#[test]
fn gep_table_2_test_6_is_the_same_on_cpu_and_software() {
    same_run_on_cpu_and_software("fixtures/table2/test06.toml");
}

#[test]
fn clonal_table_3_test_2_is_the_same_on_cpu_and_software() {
    same_run_on_cpu_and_software("fixtures/table3/test02.toml");
}

#[test]
fn clonalg_on_table_3_test_2_is_the_same_on_cpu_and_software() {
    same_run_on_cpu_and_software("fixtures/clonalg/test02.toml");
}
