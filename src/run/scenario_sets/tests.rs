use super::*;
use rand::RngExt;

const SAR32: &str = include_str!("../../../fixtures/scenarios/sar32.toml");

fn cfg(text: &str) -> RunConfig {
    RunConfig::from_toml(text, None).unwrap()
}

fn sets(c: &RunConfig) -> ScenarioSet {
    c.scenario_set(&c.world().unwrap()).unwrap()
}

#[test]
fn the_same_seed_draws_the_same_sets_and_another_seed_others() {
    let a = cfg(SAR32);
    let s = sets(&a);
    assert_eq!((s.train.len(), s.test.len()), (32, 32));
    assert_eq!(sets(&a), s);
    assert_ne!(s.train, s.test, "the two sets draw from their own streams");
    let other = RunConfig {
        seed: 2,
        ..a.clone()
    };
    let o = sets(&other);
    assert_ne!(o.train, s.train);
    assert_ne!(o.test, s.test);
}

#[test]
fn a_draw_with_its_own_seed_is_the_same_for_every_run_seed() {
    let shared = SAR32.replace(
        "min_distance = 200 }\n",
        "min_distance = 200, seed = 77 }\n",
    );
    let a = cfg(&shared);
    let test = a.scenarios.test.as_ref().unwrap().random.as_ref().unwrap();
    assert_eq!(
        (
            test.seed,
            a.scenarios
                .train
                .as_ref()
                .unwrap()
                .random
                .as_ref()
                .unwrap()
                .seed
        ),
        (Some(77), Some(77))
    );
    let b = RunConfig {
        seed: 9,
        ..a.clone()
    };
    assert_eq!(sets(&a), sets(&b), "the sets' own seed, not the run's");
    // The same draws as a run of seed 77 without a seed of their own.
    let c = RunConfig {
        seed: 77,
        ..cfg(SAR32)
    };
    assert_eq!(sets(&a), sets(&c));
    assert_eq!(cfg(&a.to_toml()), a);
}

#[test]
fn every_drawn_scenario_keeps_the_rule() {
    let c = cfg(SAR32);
    let w = c.world().unwrap();
    let s = sets(&c);
    let d = c.scenarios.train.as_ref().unwrap().random.clone().unwrap();
    for sc in s.train.iter().chain(&s.test) {
        let t = sc.target.unwrap();
        let inside =
            |p: [f64; 2], r: [f64; 4]| p[0] >= r[0] && p[0] <= r[2] && p[1] >= r[1] && p[1] <= r[3];
        assert!(inside(sc.start, d.start_region) && inside(t, d.target_region));
        let mm = |v: f64| (v * 1000.0).round() as i64;
        let d2 = (mm(t[0]) - mm(sc.start[0])).pow(2) + (mm(t[1]) - mm(sc.start[1])).pow(2);
        assert!(
            d2 >= mm(d.min_distance).pow(2) && d2 <= mm(w.reach()).pow(2),
            "{d2}"
        );
        // Whole millimetres.
        for v in [sc.start[0], sc.start[1], t[0], t[1]] {
            assert_eq!((v * 1000.0).round() / 1000.0, v);
        }
        let p = w.scenario_params(sc).unwrap();
        assert_eq!(p.start_x, (sc.start[0] * 1000.0).round() as i32);
        assert_eq!(p.heat_x, (t[0] * 1000.0).round() as i32);
        assert_eq!(p.start_z, w.ground(p.start_x, p.start_y) + 15_000);
        let lowered = w.with_scenario(sc).unwrap();
        assert_eq!(lowered.params, p);
        assert_ne!(lowered.id, w.id);
    }
}

#[test]
fn the_sets_stream_is_its_own() {
    // No operator stream equals the sets' (the first draws of the same keys differ).
    let streams = Streams::new(1);
    let ours: u64 = set_stream(streams, "train").random();
    for op in [
        Op::Init,
        Op::Select,
        Op::Recombine,
        Op::Mutate,
        Op::Transpose,
        Op::Hypermutate,
        Op::Replace,
        Op::Misc,
        Op::Migrate,
        Op::Diversity,
    ] {
        let theirs: u64 = streams.rng(0, 0, op).random();
        assert_ne!(ours, theirs, "{op:?}");
    }
    // Adding sets changes no draw of a run: its world and generation 0's chromosomes are
    // the same (their fitness is over the set).
    let plain = cfg("generations = 0\npSize = 8\nnGenes = 4\nhLength = 3");
    let with = RunConfig {
        scenarios: cfg(SAR32).scenarios,
        ..plain.clone()
    };
    let (wa, wb) = (plain.world().unwrap(), with.world().unwrap());
    assert_eq!(wa.params, wb.params);
    let run = |c: &RunConfig, w: &World| {
        let mut eval = crate::eval::cpu::CpuEvaluator::with_threads(1).unwrap();
        let mut nothing = |_: &crate::run::RunState| -> Result<(), crate::run::RunError> { Ok(()) };
        let stop = std::sync::atomic::AtomicBool::new(false);
        let s = crate::run::execute(c, w, &mut eval, None, &stop, &mut nothing).unwrap();
        s.population.genomes.clone()
    };
    assert_eq!(run(&plain, &wa), run(&with, &wb));
}

#[test]
fn a_config_without_sets_is_the_config_of_before() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures");
    for f in [
        "table2/test06.toml",
        "table3/test02.toml",
        "clonalg/test02.toml",
    ] {
        let c = RunConfig::load(std::path::Path::new(&format!("{dir}/{f}"))).unwrap();
        assert!(c.scenarios.is_empty());
        let toml = c.to_toml();
        assert!(!toml.contains("scenarios"), "{toml}");
        // The set of one: the world's own scenario, lowered to the world's own params.
        let w = c.world().unwrap();
        let s = sets(&c);
        assert_eq!(s.train, vec![w.own_scenario()]);
        assert!(s.test.is_empty());
        assert_eq!(w.scenario_params(&s.train[0]).unwrap(), w.params);
    }
}

#[test]
fn a_resolved_config_of_an_earlier_build_reads_and_writes_byte_for_byte() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/checkpoint-v4/config.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let c = RunConfig::from_toml(&text, None).unwrap();
    assert!(c.scenarios.is_empty());
    assert_eq!(c.to_toml(), text);
}

#[test]
fn sets_round_trip_through_toml() {
    let text = "seed = 5\n[scenarios.train]\nlist = [{ start = [100, 120.5], target = [600, 560] }, { start = [900, 900], target = [300.25, 200], mover = { center = [500, 500], radius = 20, speed = -4 } }]\n[scenarios.test]\nrandom = { count = 3, start_region = [0, 0, 1024, 1024], target_region = [100, 100, 900, 900], min_distance = 50 }\n";
    let c = cfg(text);
    let list = c.scenarios.train.as_ref().unwrap().list.as_ref().unwrap();
    assert_eq!(list[1].mover.as_ref().unwrap().speed, -4);
    let back = cfg(&c.to_toml());
    assert_eq!(back, c);
    assert_eq!(back.to_toml(), c.to_toml());
    let s = sets(&back);
    assert_eq!(s, sets(&c));
    assert_eq!(s.train, *list);
    let w = c.world().unwrap();
    let moved = w.scenario_params(&s.train[1]).unwrap();
    assert_eq!((moved.move_cx, moved.move_speed), (500_000, -4));
    assert_eq!(
        w.scenario_params(&s.train[0]).unwrap().move_cx,
        w.params.move_cx
    );
    let fixture = cfg(SAR32);
    assert_eq!(cfg(&fixture.to_toml()), fixture);
}

#[test]
fn bad_sets_get_one_line() {
    let r = "start_region = [0, 0, 100, 100], target_region = [0, 0, 100, 100]";
    for (text, needle) in [
        (format!("[scenarios.train]\nrandom = {{ count = 0, {r} }}"), "count = 0 is out of range"),
        (format!("[scenarios.test]\nrandom = {{ count = 2, {r}, min_distance = 500 }}"), "min_distance = 500 m is impossible"),
        (format!("[scenarios.test]\nrandom = {{ count = 2, {r}, min_distance = -1 }}"), "min_distance = -1"),
        ("[scenarios.train]\nrandom = { count = 2, start_region = [0, 0, 1], target_region = [0, 0, 1, 1] }".into(), "4 numbers; got 3 values"),
        ("[scenarios.train]\nrandom = { count = 2, start_region = [9, 0, 1, 1], target_region = [0, 0, 1, 1] }".into(), "x0 <= x1"),
        ("[scenarios.train]\nlist = [{ start = [1, 2, 3], target = [4, 5] }]".into(), "scenarios start must be [x, y], 2 numbers; got 3 values"),
        ("[scenarios.train]\nlist = [{ start = [1, 2] }]".into(), "missing field `target`"),
        ("[scenarios.train]\nlist = [{ start = [1, 2], target = [3, 4], colour = 1 }]".into(), "unknown field `colour`"),
        ("[scenarios.train]\nlist = []".into(), "holds 0 scenarios"),
        ("[scenarios.train]\n".into(), "neither list nor random"),
        (format!("[scenarios.train]\nlist = [{{ start = [1, 2], target = [3, 4] }}]\nrandom = {{ count = 1, {r} }}"), "both list and random"),
        ("[scenarios.validation]\n".into(), "unknown field `validation`"),
    ] {
        let e = RunConfig::from_toml(&text, None).unwrap_err().to_string();
        assert!(e.contains(needle), "{text:?}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
    // Refusals that need the map.
    for (text, needle) in [
        ("[scenarios.train]\nlist = [{ start = [5, 5], target = [5, 5] }]".to_string(), "scenarios.train.list[0]: start and target are the same point"),
        ("[scenarios.train]\nlist = [{ start = [5, 5], target = [6, 6] }, { start = [5, 5], target = [2000, 6] }]".into(), "scenarios.train.list[1]: target [2000, 6] lies off the map"),
        ("[scenarios.test]\nrandom = { count = 2, start_region = [0, 0, 1100, 10], target_region = [0, 0, 10, 10] }".into(), "scenarios.test.random start_region = [0, 0, 1100, 10] lies off the map"),
        ("[scenarios.test]\nrandom = { count = 2, start_region = [0, 0, 10, 10], target_region = [0, 0, 10, 10], min_distance = 14.1 }".into(), "drew only 0 of 2 scenarios in 2000 tries"),
        ("[scenario]\nlifespan = 10\n[scenarios.test]\nrandom = { count = 2, start_region = [0, 0, 100, 100], target_region = [0, 0, 100, 100], min_distance = 41 }".into(), "beyond the drone's reach of 40 m"),
        ("[scenario]\nlandscape = \"rastrigin\"\n[scenarios.test]\nlist = [{ start = [5, 5], target = [6, 6] }]".into(), "need goal = \"target\""),
    ] {
        let c = cfg(&text);
        let e = c.world().unwrap_err().to_string();
        assert!(e.contains(needle), "{text:?}: {e}");
        let plain = RunConfig { scenarios: Default::default(), ..c.clone() }.world().unwrap();
        assert_eq!(c.scenario_set(&plain).unwrap_err().to_string(), e);
        assert!(!e.contains('\n'), "{e}");
    }
}
