//! The comparison's statistics: quantiles, best so far, paired tests and their family.

use super::*;

fn run(algorithm: &str, seed: u64, best: f64, curve: Vec<(u64, f64)>) -> Run {
    Run {
        contender: algorithm.into(),
        algorithm: algorithm.into(),
        seed,
        best,
        best_at_budget: best,
        average: best + 1.0,
        distinct_flights: Some(3),
        mean_hamming: Some(0.5),
        population: 30,
        evaluations: curve.last().map_or(0, |c| c.0),
        overshoot: 0,
        generations: curve.len() as u64 - 1,
        end: "budget".into(),
        constraints: true,
        test_fitness: None,
        test_success: None,
        first_generation: curve.first().map_or(0, |c| c.0),
        curve,
    }
}

#[test]
fn a_success_rate_is_better_higher() {
    // b reaches more test scenarios than a in each of 10 seeds; a's fitness is lower.
    let runs: Vec<Run> = (1..=10)
        .flat_map(|s| {
            let mut a = run("a", s, s as f64, vec![(1, 0.0)]);
            let mut b = run("b", s, s as f64 + 1.0, vec![(1, 0.0)]);
            (a.test_fitness, a.test_success) = (Some(1.0), Some(0.25));
            (b.test_fitness, b.test_success) = (Some(2.0 + s as f64), Some(0.5));
            [a, b]
        })
        .collect();
    let success = PairTest::of("a", "b", "test_success", &runs);
    assert_eq!(success.differences, vec![-0.25; 10]);
    assert_eq!(success.finding, "b higher");
    let fitness = PairTest::of("a", "b", "test_fitness", &runs);
    assert_eq!(fitness.finding, "a lower");
    assert_eq!(
        PairTest::of("b", "a", "test_success", &runs).finding,
        "b higher"
    );
    // Without test scores no pair is formed.
    let plain: Vec<Run> = (1..=3).map(|s| run("a", s, 1.0, vec![(1, 0.0)])).collect();
    assert!(PairTest::of("a", "a", "test_success", &plain)
        .differences
        .is_empty());
    assert_eq!(family_size(3, 4), 12);
}

#[test]
fn configs_are_tested_only_on_what_they_share() {
    let cfg = |train: usize, test: Option<u64>| {
        let region = "start_region = [50, 50, 974, 974], target_region = [50, 50, 974, 974]";
        let mut text = format!("[scenario]\nlandscape = \"sar\"\n[scenarios.train]\nrandom = {{ count = {train}, {region} }}\n");
        if let Some(seed) = test {
            text.push_str(&format!(
                "[scenarios.test]\nrandom = {{ count = 4, {region}, seed = {seed} }}\n"
            ));
        }
        RunConfig::from_toml(&text, None).unwrap()
    };
    let named = |cs: Vec<RunConfig>| -> Vec<(String, RunConfig)> {
        cs.into_iter()
            .enumerate()
            .map(|(i, c)| (i.to_string(), c))
            .collect()
    };
    // The same training problem and test set: everything.
    let (m, note) = tested_measures(&named(vec![cfg(4, Some(1)), cfg(4, Some(1))])).unwrap();
    assert_eq!(m, [MEASURES, TEST_MEASURES].concat());
    assert!(note.is_none());
    // Other training sets: their training fitness is not comparable, only the test set.
    let (m, note) = tested_measures(&named(vec![cfg(1, Some(1)), cfg(8, Some(1))])).unwrap();
    assert_eq!(m, TEST_MEASURES);
    assert!(note.unwrap().contains("shown, not tested"));
    // Other test sets, or none: nothing in common.
    for pair in [
        vec![cfg(1, Some(1)), cfg(8, Some(2))],
        vec![cfg(1, None), cfg(8, None)],
    ] {
        let e = tested_measures(&named(pair)).unwrap_err().to_string();
        assert!(e.contains("share no test set"), "{e}");
    }
    // The same training problem without a test set: the training measures alone.
    let (m, _) = tested_measures(&named(vec![cfg(2, None), cfg(2, None)])).unwrap();
    assert_eq!(m, MEASURES);
}

#[test]
fn quantiles_interpolate_linearly() {
    let v = [1.0, 2.0, 4.0, 8.0];
    assert_eq!(quantile(&v, 0.0), 1.0);
    assert_eq!(quantile(&v, 1.0), 8.0);
    assert_eq!(quantile(&v, 0.5), 3.0);
    assert_eq!(quantile(&v, 0.25), 1.75);
    assert!(quantile(&[], 0.5).is_nan());
}

#[test]
fn best_so_far_steps_at_each_improvement() {
    let r = run("gep", 1, 3.0, vec![(10, 9.0), (20, 5.0), (30, 3.0)]);
    assert_eq!(r.best_at(9), None);
    assert_eq!(r.best_at(10), Some(9.0));
    assert_eq!(r.best_at(29), Some(5.0));
    assert_eq!(r.best_at(1000), Some(3.0));
}

#[test]
fn pair_tests_pair_by_seed_and_are_two_sided() {
    // a is lower than b in every one of 10 seeds, whatever the order of the runs.
    let mut runs: Vec<Run> = (1..=10)
        .map(|s| run("a", s, s as f64, vec![(1, 0.0)]))
        .collect();
    runs.extend(
        (1..=10)
            .rev()
            .map(|s| run("b", s, s as f64 + 0.5, vec![(1, 0.0)])),
    );
    let t = PairTest::of("a", "b", "best_at_budget", &runs);
    let c = &t.comparison;
    assert_eq!((c.n, c.nonzero), (10, 10));
    assert_eq!(c.effect, -1.0);
    assert!((c.p_raw - 2.0 / 1024.0).abs() < 1e-15, "{}", c.p_raw);
    assert_eq!(c.value(), -0.5);
    assert_eq!(t.finding, "a lower");
    let back = PairTest::of("b", "a", "best_at_budget", &runs);
    assert_eq!(
        (back.comparison.effect, back.comparison.p_raw),
        (1.0, c.p_raw)
    );
    assert_eq!(back.finding, "a lower");
    // Unpaired, the values would interleave; paired, the difference is clear. And
    // with no difference, p = 1.
    let same = PairTest::of("a", "a", "best_at_budget", &runs);
    assert_eq!((same.comparison.p_raw, same.comparison.nonzero), (1.0, 0));
    assert_eq!(same.finding, "not shown");
    // Six tests of this one: Holm multiplies the smallest by six, still below α;
    // the one with no difference stays not shown and gets its detectable shift.
    let mut family = vec![t.clone(), t.clone(), t.clone(), t.clone(), t, same];
    PairTest::adjust(&mut family);
    assert!((family[0].comparison.p_holm.unwrap() - 6.0 * 2.0 / 1024.0).abs() < 1e-12);
    assert_eq!(family[0].finding, "a lower");
    assert_eq!(family[5].comparison.p_holm, Some(1.0));
    assert_eq!(family[5].finding, "not shown");
    // All ten differences are 0: any shift would be detected.
    assert_eq!(family[5].comparison.detectable_shift, Some(0.0));
}
