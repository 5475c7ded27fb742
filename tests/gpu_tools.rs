//! The GPU commands' work as library calls, without the binary: `tools::verify` compares a
//! software adapter with the CPU reference, `tools::bench` times the backends and shows
//! each stage through its callback, `tools::gpu` lists the adapters, and a bad request is
//! a usage error.

mod common;

use immunooptidrone::eval::backend::BackendKind;
use immunooptidrone::tools::bench::{bench, BenchRequest};
use immunooptidrone::tools::gpu::{adapters, GpuToolError};
use immunooptidrone::tools::verify::{verify, VerifyRequest};

fn request(population: usize) -> VerifyRequest {
    VerifyRequest {
        population,
        genes: 8,
        head: 5,
        landscape: "rastrigin".into(),
        constraints: true,
        seed: 3,
        backend: BackendKind::Software,
    }
}

#[test]
fn verify_is_a_library_call_and_its_report_is_the_commands() {
    if common::software().is_none() {
        return;
    }
    let report = verify(&request(60)).expect("verify runs");
    assert_eq!(report.compared, 60);
    assert_eq!(report.mismatches, 0);
    assert!(report.first_mismatch.is_none());
    assert_eq!(report.backend, "software");
    assert_eq!((report.genes, report.head), (8, 5));
    let v = report.json();
    assert_eq!(v["compared"], 60);
    assert_eq!(v["landscape"], "rastrigin");
    assert!(v["first_mismatch"].is_null());
}

#[test]
fn a_bad_request_is_a_usage_error() {
    let bad_shape = VerifyRequest {
        head: 40,
        ..request(10)
    };
    assert!(
        matches!(verify(&bad_shape), Err(GpuToolError::Usage(m)) if m.starts_with("invalid shape"))
    );
    assert!(matches!(verify(&request(0)), Err(GpuToolError::Usage(_))));
    let cpu = VerifyRequest {
        backend: BackendKind::Cpu,
        ..request(10)
    };
    assert!(matches!(verify(&cpu), Err(GpuToolError::Usage(_))));
    let req = BenchRequest {
        genes: Some(0),
        ..BenchRequest::default()
    };
    assert!(matches!(
        bench(&req, &mut |_, _| None),
        Err(GpuToolError::Usage(_))
    ));
}

#[test]
fn bench_shows_each_stage_and_answers_a_row_per_backend() {
    if common::software().is_none() {
        return;
    }
    let req = BenchRequest {
        population: Some(50),
        repeats: 1,
        backend: Some(BackendKind::Software),
        cycles_per_dispatch: vec![4, 40],
        ..BenchRequest::default()
    };
    let mut stages = Vec::new();
    let report = bench(&req, &mut |name, total| {
        stages.push((name.to_string(), total));
        None
    })
    .expect("bench runs");
    // The CPU reference, then one row per slice count.
    let backends: Vec<_> = report.rows.iter().map(|r| r.backend).collect();
    assert_eq!(backends, ["cpu", "software", "software"]);
    assert!(report.differing().is_none());
    assert!(report.host.is_empty());
    assert_eq!(report.ratio_to_cpu(&report.rows[0]), 1.0);
    // Two stages of flights, counted in drones: a warm-up and a timed run per row.
    assert_eq!(stages.len(), 2, "{stages:?}");
    assert!(stages[0].0.starts_with("cpu ("), "{stages:?}");
    assert_eq!(stages[0].1, 2 * 50);
    assert!(stages[1].0.starts_with("software ("), "{stages:?}");
    assert_eq!(stages[1].1, 2 * 2 * 50);
    let v = report.json();
    assert_eq!(v["population"], 50);
    assert_eq!(v["results"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["results"][0]["ratio_to_cpu"], 1.0);
}

#[test]
fn the_adapters_listed_say_which_backends_exist() {
    let found = adapters();
    assert_eq!(found.software, found.list.iter().any(|a| a.is_cpu()));
    assert_eq!(found.hardware, found.list.iter().any(|a| !a.is_cpu()));
}
