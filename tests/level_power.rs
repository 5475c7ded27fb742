//! The tests of `compare` and `reproduce` on the tool's own runs, not on made-up numbers:
//! their level (how often they find a difference where there is none), their power (how
//! often they find a real one, against the power that `estimate`'s simulation predicts)
//! and what pairing by seed buys.
//!
//! Every run is GEP at a small budget (population 30, 6 genes of head 3, 150 drones:
//! generation 0 and 4 more) on the default terrain, flown in lockstep batches on the
//! CPU; a run's value is its fixed-budget best. Seeds are the unit, as in the tools: a
//! set is 10 seeds.
//!
//! - **Level.** 2000 seeds make 100 disjoint pairs of 10-seed sets of the same
//!   algorithm: seed i of the first set against seed i of the second, so every difference
//!   is of two independent runs with no true difference. The two-sided signed-rank test
//!   at α = 0.05 must reject in as many pairs as its attainable level says (the exact
//!   conditional level of each pair's own ties and zeros: 50/1024 without them, less with
//!   them), within a 99 % band.
//! - **Power.** GEP at mRate 0.005 against GEP at mRate 0.3 on the same seeds (so the
//!   two runs of a seed start from the same generation-0 chromosomes). The effect is taken
//!   from 1000 reference seeds (10001–11000); the power of a 10-seed test at α = 0.05 is
//!   predicted from them by `estimate::ShiftModel`, the model of the "detectable shift"
//!   (the reference differences re-centred at their estimate, resampled, shifted by it);
//!   100 disjoint 10-seed sets (seeds 1–1000) must detect the difference at that rate
//!   within a 99 % band (the binomial noise of 100 sets, widened by the prediction's own:
//!   a proportion over the reference seeds and the simulation's samples).
//! - **Pairing.** The same resampled reference sets tested unpaired (two-sided
//!   Mann–Whitney on the two samples of 10) detect the difference less often: among the
//!   samples where exactly one of the two tests rejects, the paired one must win beyond
//!   a 99 % sign test. The 100 observed sets' unpaired rate must match that prediction
//!   too. Pairing by seed removes the share of the variance that the two runs of one seed
//!   have in common (their generation 0, and whatever of it both keep). It does not
//!   always pay: against mRate 0.9, whose children are near-random drones, the two runs
//!   share little beyond generation 0 and, on these skewed, tied values, the unpaired
//!   test was as powerful (measured while choosing this design: 14.7 % unpaired against
//!   13.7 % paired at budget 150, mRate 0.02 against 0.9).

use immunooptidrone::algo::Streams;
use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::run::execute::{run_all, Lane};
use immunooptidrone::run::RunConfig;
use immunooptidrone::study::estimate::{hodges_lehmann, ShiftModel, REPS, SHIFT_SEED};
use immunooptidrone::study::stats::{rank_sum_greater, signed_rank_two_sided, ALPHA};
use immunooptidrone::world::World;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Drones a run flies.
const BUDGET: u64 = 150;

/// The small GEP config at mutation rate `m_rate`.
fn small(m_rate: f64) -> RunConfig {
    let mut c = RunConfig {
        population: 30,
        genes: 6,
        head: 3,
        max_evaluations: Some(BUDGET),
        generations: BUDGET,
        ..RunConfig::default()
    };
    c.gep.mutation_rate = m_rate;
    c
}

/// Each seed's fixed-budget best under `cfg`, in the order of `seeds`, flown in lockstep
/// batches of 400 runs.
fn bests(cfg: &RunConfig, world: &World, seeds: &[u64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(seeds.len());
    let mut evaluator = CpuEvaluator::new();
    for chunk in seeds.chunks(400) {
        let lanes = chunk
            .iter()
            .map(|&seed| Lane {
                cfg: RunConfig {
                    seed,
                    ..cfg.clone()
                },
                world,
                streams: Streams::new(seed),
            })
            .collect();
        let (states, _) = run_all(lanes, &mut evaluator, &mut |_, _| {}).unwrap();
        out.extend(states.iter().map(|s| s.best_at(BUDGET).unwrap()));
    }
    out
}

/// The exact conditional level of the two-sided signed-rank test at α for differences
/// with the tie pattern of `d`: the share of its sign patterns whose p is below α.
fn attainable_level(d: &[f64]) -> f64 {
    let abs: Vec<f64> = d.iter().filter(|x| **x != 0.0).map(|x| x.abs()).collect();
    let n = abs.len();
    let hits = (0..1u32 << n)
        .filter(|m| {
            let signed: Vec<f64> = abs
                .iter()
                .enumerate()
                .map(|(i, &a)| if m >> i & 1 == 1 { a } else { -a })
                .collect();
            signed_rank_two_sided(&signed).p_value < ALPHA
        })
        .count();
    hits as f64 / f64::from(1u32 << n)
}

/// The two-sided Mann–Whitney p of two samples.
fn unpaired_p(a: &[f64], b: &[f64]) -> f64 {
    let up = rank_sum_greater(a, b).p_value;
    let down = rank_sum_greater(b, a).p_value;
    (2.0 * up.min(down)).min(1.0)
}

#[test]
fn the_seed_paired_test_keeps_its_level_on_the_tool_s_own_runs() {
    let cfg = small(0.005);
    let world = cfg.world().unwrap();
    let seeds: Vec<u64> = (1..=2000).collect();
    let best = bests(&cfg, &world, &seeds);
    let (mut rejected, mut expected, mut variance) = (0usize, 0.0, 0.0);
    for set in best.chunks_exact(20) {
        let d: Vec<f64> = (0..10).map(|i| set[i] - set[10 + i]).collect();
        rejected += usize::from(signed_rank_two_sided(&d).p_value < ALPHA);
        let level = attainable_level(&d);
        expected += level;
        variance += level * (1.0 - level);
    }
    let half = 2.576 * f64::sqrt(variance);
    eprintln!(
        "level: {rejected} of 100 pairs of 10-seed sets rejected at α = {ALPHA}; attainable {expected:.2} ± {half:.2} (99 %)"
    );
    assert!(expected > 2.0, "the design can reject: {expected}");
    assert!(
        (rejected as f64 - expected).abs() <= half + 0.5,
        "{rejected} rejections against {expected:.2} ± {half:.2}"
    );
}

/// A 99 % band half-width for a proportion `p` seen over `n` trials.
fn band(p: f64, n: f64) -> f64 {
    2.576 * f64::sqrt(p * (1.0 - p) / n)
}

#[test]
fn power_matches_the_prediction_and_pairing_adds_to_it() {
    let (low, high) = (small(0.005), small(0.3));
    let world = low.world().unwrap();
    // The effect, from reference seeds that no set below uses.
    let reference: Vec<u64> = (10_001..=11_000).collect();
    let (ra, rb) = (
        bests(&low, &world, &reference),
        bests(&high, &world, &reference),
    );
    let d_ref: Vec<f64> = ra.iter().zip(&rb).map(|(x, y)| x - y).collect();
    let estimate = hodges_lehmann(&d_ref).unwrap().value;
    let sign = if estimate < 0.0 { -1.0 } else { 1.0 };
    let predicted = ShiftModel::of(&d_ref, 10).power(estimate.abs(), ALPHA, sign);
    // Pairing, on the same resampled reference sets: paired and unpaired tests of each.
    let mut rng = ChaCha8Rng::seed_from_u64(SHIFT_SEED);
    let (mut paired_only, mut unpaired_only, mut unpaired_hits) = (0usize, 0usize, 0usize);
    for _ in 0..REPS {
        let idx: Vec<usize> = (0..10).map(|_| rng.random_range(0..d_ref.len())).collect();
        let x: Vec<f64> = idx.iter().map(|&i| ra[i]).collect();
        let y: Vec<f64> = idx.iter().map(|&i| rb[i]).collect();
        let (p, u) = (
            significant_paired(&x, &y, sign),
            significant_unpaired(&x, &y, sign),
        );
        paired_only += usize::from(p && !u);
        unpaired_only += usize::from(u && !p);
        unpaired_hits += usize::from(u);
    }
    let predicted_unpaired = unpaired_hits as f64 / REPS as f64;
    // The sets.
    let seeds: Vec<u64> = (1..=1000).collect();
    let (a, b) = (bests(&low, &world, &seeds), bests(&high, &world, &seeds));
    let (mut paired, mut unpaired) = (0usize, 0usize);
    for (x, y) in a.chunks_exact(10).zip(b.chunks_exact(10)) {
        paired += usize::from(significant_paired(x, y, sign));
        unpaired += usize::from(significant_unpaired(x, y, sign));
    }
    let sets = 100.0;
    // The prediction's own noise: a proportion over the reference seeds (a tenth of a
    // set each) and over the simulation's samples.
    let half = |p: f64| {
        f64::sqrt(
            band(p, sets).powi(2) + band(p, 1000.0 / 10.0).powi(2) + band(p, REPS as f64).powi(2),
        )
    };
    eprintln!(
        "power: estimate {estimate:.1} from 1000 reference seeds; predicted {predicted:.3} ± {:.3} paired, {predicted_unpaired:.3} unpaired; detected in {paired} of 100 sets paired, {unpaired} unpaired; resampled sets where one test alone rejects: paired {paired_only}, unpaired {unpaired_only}",
        half(predicted)
    );
    assert!(predicted > 0.1, "an effect the test can show: {predicted}");
    for (seen, want) in [(paired, predicted), (unpaired, predicted_unpaired)] {
        let rate = seen as f64 / sets;
        assert!(
            (rate - want).abs() <= half(want),
            "detected {rate} against a predicted {want} ± {}",
            half(want)
        );
    }
    // A sign test on the discordant samples: pairing wins.
    let discordant = (paired_only + unpaired_only) as f64;
    assert!(
        paired_only as f64 - discordant / 2.0 > 2.576 * discordant.sqrt() / 2.0,
        "paired alone {paired_only}, unpaired alone {unpaired_only}"
    );
}

/// Whether the two-sided signed-rank test of `x − y` is significant at α, leaning `sign`.
fn significant_paired(x: &[f64], y: &[f64], sign: f64) -> bool {
    let d: Vec<f64> = x.iter().zip(y).map(|(p, q)| p - q).collect();
    let o = signed_rank_two_sided(&d);
    o.p_value < ALPHA && o.effect * sign > 0.0
}

/// Whether the two-sided Mann–Whitney test of `x` against `y` is significant at α,
/// leaning `sign`.
fn significant_unpaired(x: &[f64], y: &[f64], sign: f64) -> bool {
    let up = rank_sum_greater(x, y);
    let leans = (up.effect - 0.5) * sign > 0.0;
    unpaired_p(x, y) < ALPHA && leans
}
