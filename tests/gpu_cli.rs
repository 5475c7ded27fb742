//! The GPU commands end to end: `adapters` lists what wgpu sees, `verify` compares a
//! software adapter with the CPU reference (text and JSON), `bench` reports every backend
//! side by side, and bad requests fail with one line, never a panic.

mod common;

use std::process::{Command, Output};

use immunooptidrone::eval::gpu::{adapter_available, AdapterChoice};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn adapters_lists_and_succeeds() {
    let out = run(&["adapters"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("software backend:") || text.contains("no adapters"),
        "{text}"
    );
    if adapter_available(AdapterChoice::Software) {
        assert!(text.contains("Cpu"), "{text}");
    }
    assert!(!stderr(&out).contains("panicked"));
}

#[test]
fn verify_catches_an_injected_difference_and_names_the_drone() {
    if common::software().is_none() {
        return;
    }
    let verify = |json: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
        c.env_remove("RUST_LOG")
            .env(immunooptidrone::eval::backend::INJECT_DIFFERENCE_ENV, "7")
            .args(["verify", "--population", "300"]);
        if json {
            c.arg("--json");
        }
        c.output().expect("the binary runs")
    };
    let out = verify(false);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("compared 300, mismatches 1"), "{text}");
    assert!(text.contains("first mismatch: drone 7"), "{text}");
    assert!(text.contains("fields differing: heading"), "{text}");
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: 1 of 300 drones differ"), "{err}");
    let out = verify(true);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["mismatches"], 1);
    assert_eq!(v["first_mismatch"]["index"], 7);
    assert_eq!(v["first_mismatch"]["fields"][0], "heading");
}

#[test]
fn verify_reports_no_mismatches_in_text_and_json() {
    if common::software().is_none() {
        return;
    }
    let out = run(&["verify", "--population", "300", "--landscape", "rastrigin"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("compared 300, mismatches 0"),
        "{}",
        stdout(&out)
    );

    let map = common::fixture_map("basin.csv");
    let out = run(&[
        "verify",
        "--population",
        "250",
        "--landscape",
        &map,
        "--constraints",
        "off",
        "--genes",
        "3",
        "--head",
        "32",
        "--seed",
        "9",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["compared"], 250);
    assert_eq!(v["mismatches"], 0);
    assert_eq!(v["backend"], "software");
    assert_eq!(v["landscape"], map.as_str());
    assert_eq!(v["constraints"], false);
    assert_eq!(v["head"], 32);
    assert!(v["first_mismatch"].is_null());
    assert!(v["adapter"].as_str().is_some_and(|a| !a.is_empty()));
}

#[test]
fn bench_measures_every_backend_side_by_side() {
    if common::software().is_none() {
        return;
    }
    let out = run(&[
        "bench",
        "--population",
        "200",
        "--repeats",
        "1",
        "--genes",
        "5",
        "--head",
        "5",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let results = v["results"].as_array().expect("results");
    let backends: Vec<&str> = results
        .iter()
        .map(|r| r["backend"].as_str().unwrap())
        .collect();
    assert_eq!(backends[0], "cpu");
    assert!(backends.contains(&"software"), "{backends:?}");
    for r in results {
        assert_eq!(r["population"], 200);
        assert_eq!(r["matches_cpu"], true);
        for key in [
            "drone_evals_per_s",
            "node_evals_per_s",
            "drone_cycles_per_s",
        ] {
            assert!(r[key].as_f64().is_some_and(|x| x > 0.0), "{key}: {r}");
        }
    }
    assert_eq!(results[0]["ratio_to_cpu"], 1.0);
}

#[test]
fn bench_backend_times_one_backend_with_its_kernel_time() {
    let args = |backend: &'static str| {
        [
            "bench",
            "--backend",
            backend,
            "--population",
            "300",
            "--repeats",
            "3",
            "--genes",
            "5",
            "--head",
            "5",
            "--json",
        ]
    };
    let rows = |out: &std::process::Output| -> Vec<serde_json::Value> {
        assert!(out.status.success(), "{}", stderr(out));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
        v["results"].as_array().expect("results").clone()
    };
    let cpu = rows(&run(&args("cpu")));
    assert_eq!(cpu.len(), 1);
    assert_eq!(cpu[0]["backend"], "cpu");
    assert!(cpu[0]["kernel_s"].is_null());
    assert_eq!(cpu[0]["timestamps"], false);
    if common::software().is_none() {
        return;
    }
    let both = rows(&run(&args("software")));
    let backends: Vec<&str> = both
        .iter()
        .map(|r| r["backend"].as_str().unwrap())
        .collect();
    assert_eq!(backends, ["cpu", "software"]);
    let sw = &both[1];
    assert_eq!(sw["matches_cpu"], true);
    let seconds = sw["seconds"].as_f64().unwrap();
    match sw["timestamps"].as_bool() {
        // Each repeat's kernel time is part of its wall time, so the medians keep order.
        Some(true) => {
            let k = sw["kernel_s"].as_f64().expect("kernel_s with timestamps");
            assert!(k > 0.0 && k <= seconds, "kernel {k} s of {seconds} s");
        }
        Some(false) => assert!(sw["kernel_s"].is_null(), "{sw}"),
        None => panic!("no timestamps key: {sw}"),
    }
}

#[test]
fn bad_requests_fail_with_one_line() {
    // verify compares a wgpu backend with the CPU: `cpu` is not among its values, so clap
    // refuses it as a usage error naming the ones it takes.
    let out = run(&["verify", "--backend", "cpu"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("invalid value 'cpu'") && err.contains("software, gpu, auto"),
        "{err}"
    );
    for (args, needle) in [
        (&["verify", "--head", "40"][..], "invalid shape"),
        (&["bench", "--genes", "0"][..], "invalid shape"),
        (
            &["verify", "--population", "0"][..],
            "must be 1 to 10000000",
        ),
        (
            &["verify", "--population", "99999999999"][..],
            "must be 1 to 10000000",
        ),
        (
            &["bench", "--population", "20000000"][..],
            "must be 1 to 10000000",
        ),
        (
            &[
                "verify",
                "--population",
                "5000000",
                "--genes",
                "1000",
                "--head",
                "32",
            ][..],
            "beyond the limit of 1073741824",
        ),
        (
            &["verify", "--landscape", "nowhere.png", "--population", "5"][..],
            "nowhere.png",
        ),
    ] {
        let out = run(args);
        let err = stderr(&out);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{err}");
        let last = err.lines().last().unwrap_or("");
        assert!(last.starts_with("error: "), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {needle:?} not in {err}");
    }
}

#[test]
fn verify_on_a_missing_gpu_names_the_adapters_found() {
    if adapter_available(AdapterChoice::Hardware) {
        return; // this machine has a GPU; the error cannot be shown here
    }
    for args in [
        &["verify", "--backend", "gpu", "--population", "10"][..],
        &["bench", "--backend", "gpu", "--population", "10"][..],
    ] {
        let out = run(args);
        assert!(!out.status.success(), "{args:?}");
        let err = stderr(&out);
        assert!(err.contains("no hardware GPU adapter"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

#[test]
fn bench_flies_a_checkpointed_population_in_swept_slices() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let dir_s = dir.to_str().unwrap();
    let out = run(&[
        "run",
        "--population",
        "40",
        "--generations",
        "1",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--out",
        dir_s,
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    // More members than the checkpoint holds: one line, a usage error.
    let out = run(&["bench", "--population-from", dir_s, "--population", "41"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("holds 1 to 40 members"),
        "{}",
        stderr(&out)
    );
    let mut args = vec![
        "bench",
        "--population-from",
        dir_s,
        "--population",
        "30",
        "--repeats",
        "1",
        "--no-host",
        "--json",
    ];
    let software = common::software().is_some();
    if software {
        args.extend(["--backend", "software", "--cycles-per-dispatch", "1,7"]);
    } else {
        args.extend(["--backend", "cpu"]);
    }
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["population"], 30);
    assert!(v["chromosomes"].as_str().unwrap().starts_with("evolved"));
    let rows = v["results"].as_array().unwrap();
    let cycles: Vec<Option<u64>> = rows
        .iter()
        .map(|r| r["cycles_per_dispatch"].as_u64())
        .collect();
    if software {
        assert_eq!(cycles, [None, Some(1), Some(7)]);
    } else {
        assert_eq!(cycles, [None]);
    }
    assert!(rows.iter().all(|r| r["matches_cpu"] == true));
}
