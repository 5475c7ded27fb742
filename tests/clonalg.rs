//! CLONALG over the drones: the population stays pSize with fresh ids, and on Table 3
//! Test 2's scenario it converges (docs/model.md, "CLONALG").

use std::collections::HashSet;

use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::run::{AlgorithmKind, RunConfig};
use immunooptidrone::study::paper::TABLE3;
use immunooptidrone::study::reproduce::run_one;

/// Table 3 Test 2 (pSize 30, 20 genes, head 6, 50 generations, the default terrain) for
/// `algorithm` and `seed`.
fn test2(algorithm: AlgorithmKind, seed: u64) -> RunConfig {
    RunConfig {
        algorithm,
        seed,
        ..TABLE3[1].config()
    }
}

#[test]
fn converges_on_table_3_test_2_and_beats_immunooptidrones_best() {
    // Stated (docs/model.md): over seeds 1–3, the final (average − best) / best averages
    // at most 0.15, and the mean final best is no worse than ImmunoOptiDrone's.
    let (mut gap, mut best, mut clonal_best) = (0.0, 0.0, 0.0);
    for seed in 1..=3 {
        let s = run_one(
            &test2(AlgorithmKind::Clonalg, seed),
            &mut CpuEvaluator::new(),
        )
        .unwrap();
        let last = s.history.last().unwrap();
        assert_eq!(s.generation, 50);
        gap += (last.average - last.best) / last.best / 3.0;
        best += last.best / 3.0;
        let c = run_one(
            &test2(AlgorithmKind::Clonal, seed),
            &mut CpuEvaluator::new(),
        )
        .unwrap();
        clonal_best += c.history.last().unwrap().best / 3.0;
    }
    assert!(gap <= 0.15, "mean (average − best) / best = {gap}");
    assert!(
        best <= clonal_best,
        "mean best {best} vs ImmunoOptiDrone's {clonal_best}"
    );
}

#[test]
fn the_population_stays_psize_with_fresh_ids_and_the_best_never_worsens() {
    let mut cfg = test2(AlgorithmKind::Clonalg, 9);
    cfg.generations = 12;
    let s = run_one(&cfg, &mut CpuEvaluator::new()).unwrap();
    for w in s.history.held().windows(2) {
        assert_eq!(w[1].population, 30);
        // The best survives re-selection (d < pSize keeps at least one).
        assert!(w[1].best <= w[0].best, "{:?}", s.history);
    }
    let ids: HashSet<u64> = s.population.ids.iter().copied().collect();
    assert_eq!(ids.len(), 30);
    assert!(s.population.ids.iter().all(|&i| i < s.population.next_id));
    // Generation g makes Σᵢ round(β · 30 / i) clones and d random antibodies.
    let per: u64 = cfg
        .clonalg
        .clone_counts(30, cfg.clonalg.n)
        .iter()
        .sum::<usize>() as u64
        + cfg.clonalg.d as u64;
    assert_eq!(s.evaluations, 30 + 12 * per);
}
