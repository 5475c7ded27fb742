use super::*;

/// A row of `table` whose seeds have these (best, average) at generation 0 and at the
/// last generation.
fn row(table: u8, eq6: Option<MutationUnits>, seeds: &[[f64; 4]]) -> RowResult {
    let seeds: Vec<SeedResult> = seeds
        .iter()
        .enumerate()
        .map(|(i, &[best_0, average_0, best, average])| SeedResult {
            seed: i as u64 + 1,
            best,
            average,
            best_0,
            average_0,
            population: 30,
            distinct_flights: Some(30),
            mean_hamming: Some(400.0),
        })
        .collect();
    let mean = |f: fn(&SeedResult) -> f64| seeds.iter().map(f).sum::<f64>() / seeds.len() as f64;
    RowResult {
        table,
        test: 1,
        algorithm: if table == 2 { "gep" } else { "clonal" }.into(),
        eq6,
        constraints: table == 2,
        paper_best: 0.0,
        paper_average: 0.0,
        best_mean: mean(|s| s.best),
        best_sd: 0.0,
        average_mean: mean(|s| s.average),
        average_sd: 0.0,
        distinct_flights_median: 30.0,
        mean_hamming_median: 400.0,
        collapsed: false,
        seeds,
    }
}

/// Ten seeds of `f(i)`.
fn seeds(f: impl Fn(f64) -> [f64; 4]) -> Vec<[f64; 4]> {
    (0..10).map(|i| f(f64::from(i))).collect()
}

const P: Option<MutationUnits> = Some(MutationUnits::Probability);

#[test]
fn gep_convergence_is_supported_only_when_the_gap_falls_significantly() {
    // The gap falls from 2000 to 500 in every seed: supported, two-sided p = 2/1024.
    let falls = row(
        2,
        None,
        &seeds(|i| [3000.0 + i, 5000.0, 2000.0, 2500.0 + i]),
    );
    let c = gep_converges(&[&falls]);
    assert_eq!(c.verdict, Verdict::Supported, "{c:?}");
    assert!((c.comparison.p_raw - 2.0 / 1024.0).abs() < 1e-15);
    assert_eq!(c.comparison.effect, 1.0);
    assert!(c.structural && c.comparison.p_holm.is_none());
    assert!(c.comparison.value() > 0.0);
    // The gap widens: contradicted, not merely "does not hold".
    let widens = row(
        2,
        None,
        &seeds(|i| [3000.0, 3500.0 + i, 2000.0, 3000.0 + i]),
    );
    assert_eq!(gep_converges(&[&widens]).verdict, Verdict::Contradicted);
    // It falls in half the seeds and widens as much in the others: not shown.
    let mixed = row(
        2,
        None,
        &seeds(|i| {
            let s = if (i as u32).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            };
            [2000.0, 3000.0, 2000.0, 3000.0 + s * (100.0 + i)]
        }),
    );
    assert_eq!(gep_converges(&[&mixed]).verdict, Verdict::NotShown);
    // One seed cannot make it significant, however large the fall.
    let one = row(2, None, &[[3000.0, 5000.0, 2000.0, 2001.0]]);
    let c = gep_converges(&[&one]);
    assert_eq!(c.verdict, Verdict::NotShown);
    assert_eq!((c.comparison.p_raw, c.comparison.smallest_p), (1.0, 1.0));
    // The alternatives are the three other statistics.
    assert_eq!(c.alternatives.len(), 3);
}

#[test]
fn clonal_non_convergence_needs_a_gap_above_gep_s() {
    let gep = row(2, None, &seeds(|i| [3000.0, 5000.0, 2000.0, 2100.0 + i]));
    // Clonal averages 70 % above the best against GEP's 5 %: supported.
    let wide = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 3400.0 + i]));
    let c = clonal_does_not_converge(&[&wide], &[&gep], P);
    assert_eq!(c.verdict, Verdict::Supported, "{c:?}");
    assert_eq!(c.comparison.effect, 1.0);
    assert!(c.test.contains("paired by seed"), "{}", c.test);
    assert!(!c.sensitive(), "{c:?}");
    // Clonal gaps as small as GEP's: not supported.
    let narrow = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 2099.5 + i]));
    let c = clonal_does_not_converge(&[&narrow], &[&gep], P);
    assert_ne!(c.verdict, Verdict::Supported, "{c:?}");
    // Without GEP rows: tested against a ratio of 1.25, and the absolute gap, which has
    // no threshold, is left out.
    let c = clonal_does_not_converge(&[&wide], &[], P);
    assert_eq!(c.verdict, Verdict::Supported, "{c:?}");
    assert_eq!(c.alternatives.len(), 2);
    let tenth = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 2200.0 + i]));
    let c = clonal_does_not_converge(&[&tenth], &[], P);
    assert_eq!(c.verdict, Verdict::Contradicted, "{c:?}");
}

#[test]
fn the_convergence_verdict_says_when_the_statistic_decides_it() {
    // GEP's best is small: its absolute gap is small but its ratio large. The clonal
    // gap is larger in absolute terms and smaller as a ratio.
    let gep = row(2, None, &seeds(|i| [300.0, 500.0, 10.0, 30.0 + i]));
    let clonal = row(3, P, &seeds(|i| [3000.0, 5000.0, 2000.0, 2500.0 + i]));
    let c = clonal_does_not_converge(&[&clonal], &[&gep], P);
    assert_eq!(c.verdict, Verdict::Contradicted, "{c:?}");
    let absolute = c
        .alternatives
        .iter()
        .find(|a| a.statistic == GapStatistic::Absolute)
        .unwrap();
    assert_eq!(absolute.verdict, Verdict::Supported);
    assert!(c.sensitive());
    assert!(
        c.line(1).contains("sensitive to the statistic"),
        "{}",
        c.line(1)
    );
}

#[test]
fn clonal_average_and_best_need_significantly_higher_values() {
    let gep = row(
        2,
        None,
        &seeds(|i| [3000.0, 5000.0, 2000.0 + 10.0 * i, 2500.0 + i]),
    );
    // Higher averages and worse bests in every run: both supported.
    let worse = row(
        3,
        P,
        &seeds(|i| [3000.0, 5000.0, 2200.0 + 10.0 * i, 3500.0 + i]),
    );
    let a = clonal_average_higher(&[&worse], &[&gep], P);
    let b = clonal_best_worse(&[&worse], &[&gep], P);
    assert_eq!(
        (a.verdict, b.verdict),
        (Verdict::Supported, Verdict::Supported)
    );
    assert!(a.structural && !b.structural);
    // The estimate is the shift of every seed, inside its interval.
    assert_eq!(b.comparison.value(), 200.0);
    let e = b.comparison.estimate.unwrap();
    assert!(e.interval[0] <= 200.0 && 200.0 <= e.interval[1]);
    // Averages lower and bests better: contradicted.
    let better = row(
        3,
        P,
        &seeds(|i| [3000.0, 5000.0, 1800.0 + 10.0 * i, 2400.0 + i]),
    );
    assert_eq!(
        clonal_average_higher(&[&better], &[&gep], P).verdict,
        Verdict::Contradicted
    );
    assert_eq!(
        clonal_best_worse(&[&better], &[&gep], P).verdict,
        Verdict::Contradicted
    );
    // Bests a little higher than GEP's in half the seeds and a little lower in the
    // others: not shown, and the line says what the design could detect.
    let close = row(
        3,
        P,
        &seeds(|i| {
            let d = if (i as u32).is_multiple_of(2) {
                8.0
            } else {
                -5.0
            };
            [3000.0, 5000.0, 2000.0 + 10.0 * i + d, 3500.0]
        }),
    );
    let c = conclusions(&[gep.clone(), close]);
    let b = c
        .iter()
        .find(|c| c.claim.contains("best affinity"))
        .unwrap();
    assert_eq!(b.verdict, Verdict::NotShown);
    assert!(b.comparison.detectable_shift.is_some());
    let line = b.line(1);
    assert!(
        line.contains("not refuted") && line.contains("80 % power"),
        "{line}"
    );
    assert!(!line.contains("does not hold"), "{line}");
}

#[test]
fn holm_runs_over_the_findings_only() {
    let gep = row(
        2,
        None,
        &seeds(|i| [3000.0, 5000.0, 2000.0 + i, 2100.0 + i]),
    );
    let pct = Some(MutationUnits::Percent);
    let probability = row(3, P, &seeds(|i| [3000.0, 5000.0, 2300.0 + i, 3500.0 + i]));
    let percent = row(3, pct, &seeds(|i| [3000.0, 5000.0, 1500.0 + i, 1550.0 + i]));
    let c = conclusions(&[gep, probability, percent]);
    assert_eq!(c.len(), 7);
    assert_eq!(c[0].eq6, None);
    assert!(c[1..4].iter().all(|x| x.eq6 == P));
    assert!(c[4..].iter().all(|x| x.eq6 == pct), "{c:?}");
    // Only under the probability reading is the clonal average structural: the family
    // is the two bests and the percent reading's average.
    assert!(c[2].structural && !c[5].structural);
    let family: Vec<&Conclusion> = c.iter().filter(|x| !x.structural).collect();
    assert_eq!(family.len(), 3);
    for x in &family {
        let (p, q) = (x.comparison.p_raw, x.comparison.p_holm.unwrap());
        assert!(q >= p && q <= (3.0 * p).min(1.0), "{x:?}");
    }
    assert!(c
        .iter()
        .filter(|x| x.structural)
        .all(|x| x.comparison.p_holm.is_none()));
    // Under the percent reading the clonal model converges and beats GEP.
    assert_eq!(c[6].verdict, Verdict::Contradicted, "{:?}", c[6]);
    // The text puts the findings first and the structural ones apart.
    let text = lines(&c);
    let split = text
        .iter()
        .position(|l| l.starts_with("Structural"))
        .unwrap();
    assert!(text[0].starts_with("Findings (3, Holm"));
    assert!(text[1..split].iter().all(|l| !l.contains("[structural")));
    assert!(text[split + 1..].iter().all(|l| l.contains("[structural")));
}
