//! Pinned values: exact results of the model on the `cpu` backend, so that a change made
//! to both twins (CPU and GPU agree, yet both moved) cannot pass unseen.
//!
//! Pinned: the default experiment (`cargo run --release`: GEP, Table 2 Test 6, and
//! ImmunoOptiDrone, Table 3 Test 2) for seeds 1 to 3, final best, average and population;
//! six flights on each built-in landscape (final state and fitness), three random drones
//! with physical constraints on and off; and two `reproduce` rows (Table 2 Test 1, and
//! Table 3 Test 2 read as a percentage) over seeds 1 and 2. Floating-point values are
//! compared by their bits (written in hex, the decimal beside them for reading), state
//! as exact integers.
//!
//! **Re-pinning after an intended model change** (physics, sensors, fitness, operators,
//! random streams, defaults): first write the change and why in `docs/model.md`; then run
//! `cargo test --release --test golden`, which on a mismatch prints the new block for
//! every constant that moved; paste each over its constant below, run the test again, and
//! re-measure the numbers the docs state (`docs/model.md`, `docs/reproduction.md`). A
//! mismatch without an intended change is a bug, never a reason to re-pin.

use immunooptidrone::eval::{CpuEvaluator, EvaluatorExt};
use immunooptidrone::measure::random_population;
use immunooptidrone::run::{AlgorithmKind, RunConfig};
use immunooptidrone::study::paper::{TABLE2, TABLE3};
use immunooptidrone::study::reproduce::{reproduce, run_one, Design, Eq6, SeedResult};
use immunooptidrone::world::{Builtin, World};

/// A value's bits and, for reading, its shortest decimal.
fn f(x: f64) -> String {
    format!("{:#018x} ({x:?})", x.to_bits())
}

/// Fails, printing the block to paste, unless `actual` is `pinned`.
fn check(name: &str, pinned: &str, actual: &str) {
    if pinned == actual {
        return;
    }
    let moved: Vec<String> = actual
        .lines()
        .zip(pinned.lines().chain(std::iter::repeat("")))
        .filter(|(a, p)| a != p)
        .map(|(a, p)| format!("  pinned: {p}\n  now:    {a}"))
        .collect();
    panic!(
        "{name} moved from its pinned values:\n{}\nIf the model change is intended, write it in docs/model.md and re-pin {name} in tests/golden.rs with:\nconst {name}: &str = \"\\\n{}\";\n",
        moved.join("\n"),
        actual.replace('\n', "\\n\\\n")
    );
}

fn seed_line(s: &SeedResult) -> String {
    format!(
        "seed {}: best {}, average {}, best_0 {}, average_0 {}, population {}\n",
        s.seed,
        f(s.best),
        f(s.average),
        f(s.best_0),
        f(s.average_0),
        s.population
    )
}

const DEFAULT_RUNS: &str = "\
gep seed 1: best 0x40a3d268191f874b (2537.2033166744854), average 0x40a7f8c9f9f929db (3068.394485269889), best_0 0x40b2c7a965cde8d6 (4807.661709660859), average_0 0x40b4bbe81e042dd2 (5307.906708012759), population 30\n\
gep seed 2: best 0x40a4537734fe7113 (2601.732826186469), average 0x40a5a088a142c723 (2768.2668553226554), best_0 0x40a6c6d9dd39efc0 (2915.4255159478344), average_0 0x40b4666a75ba75ce (5222.415858892213), population 30\n\
gep seed 3: best 0x4092f087ded91050 (1212.1326860347945), average 0x409ee73534d867f4 (1977.8019594014595), best_0 0x40ae63225f6ce30c (3889.567134287563), average_0 0x40b45c9f8dd92fd1 (5212.623258184599), population 30\n\
clonal seed 1: best 0x40a259d2ec60ecc1 (2348.911959675694), average 0x40b05abf52739bd9 (4186.747351861523), best_0 0x40afb11330f8eb1c (4056.537483004284), average_0 0x40b470c1f891c6e3 (5232.757699118668), population 30\n\
clonal seed 2: best 0x40a27cec38f33ad7 (2366.461371994908), average 0x40ad0dad9405a8b9 (3718.839019944044), best_0 0x40abba70fe155c6f (3549.2206885028204), average_0 0x40b43fd40480f4cd (5183.828193721548), population 30\n\
clonal seed 3: best 0x40a11c07ead794fc (2190.0154635781637), average 0x40ad2a5ba1dd1e6d (3733.178969297375), best_0 0x40aceecade8d0db0 (3703.396229179307), average_0 0x40b5f9cb7aa8ec2a (5625.794840390832), population 30\n\
";

#[test]
fn the_default_experiment_for_seeds_1_to_3() {
    let mut cpu = CpuEvaluator::new();
    let mut actual = String::new();
    for cfg in [TABLE2[5].config(), TABLE3[1].config()] {
        for seed in 1..=3 {
            let c = RunConfig {
                seed,
                ..cfg.clone()
            };
            let state = run_one(&c, &mut cpu).unwrap();
            actual.push_str(&format!("{} ", c.algorithm.name()));
            actual.push_str(&seed_line(&SeedResult::of(seed, &state)));
        }
    }
    check("DEFAULT_RUNS", DEFAULT_RUNS, &actual);
}

const FLIGHTS: &str = "\
sar constraints true drone 0: x 249907 y 254133 z 247373 heading 345 velocity 0 ascent 2000 power 222550 integrity 100000 cycles 98 end 5; fitness 0x40b46118ffc435cc (5217.097652686247)\n\
sar constraints true drone 1: x 242701 y 258067 z 246873 heading 300 velocity 4000 ascent 2000 power 204000 integrity 100000 cycles 98 end 5; fitness 0x40b48c22c01d8338 (5260.135743946586)\n\
sar constraints true drone 2: x 253414 y 249079 z 40700 heading 90 velocity 0 ascent 0 power 291150 integrity 0 cycles 15 end 3; fitness 0x40b30877aa8648d5 (4872.467445748121)\n\
sar constraints false drone 0: x 249907 y 254133 z 247373 heading 345 velocity 0 ascent 2000 power 222550 integrity 100000 cycles 98 end 5; fitness 0x40b46118ffc435cc (5217.097652686247)\n\
sar constraints false drone 1: x 242701 y 258067 z 246873 heading 300 velocity 4000 ascent 2000 power 204000 integrity 100000 cycles 98 end 5; fitness 0x40b48c22c01d8338 (5260.135743946586)\n\
sar constraints false drone 2: x 253414 y 248579 z -85627 heading 93 velocity 0 ascent -2000 power 256200 integrity 100000 cycles 72 end 5; fitness 0x40b3297d1f0105cd (4905.488754333416)\n\
rastrigin constraints true drone 0: x 197415 y 211771 z 300117 heading 270 velocity 3500 ascent 2000 power 188850 integrity 100000 cycles 118 end 5; fitness 0x40827570a3d70a3d (590.68)\n\
rastrigin constraints true drone 1: x 204057 y 240801 z 301617 heading 300 velocity 4000 ascent 2000 power 183600 integrity 100000 cycles 118 end 5; fitness 0x40876f1eb851eb86 (749.8900000000001)\n\
rastrigin constraints true drone 2: x 208084 y 204361 z 50698 heading 105 velocity 0 ascent 0 power 290300 integrity 0 cycles 16 end 3; fitness 0x408617d70a3d70a4 (706.98)\n\
rastrigin constraints false drone 0: x 197415 y 211771 z 300117 heading 270 velocity 3500 ascent 2000 power 188850 integrity 100000 cycles 118 end 5; fitness 0x40827570a3d70a3d (590.68)\n\
rastrigin constraints false drone 1: x 204057 y 240801 z 301617 heading 300 velocity 4000 ascent 2000 power 183600 integrity 100000 cycles 118 end 5; fitness 0x40876f1eb851eb86 (749.8900000000001)\n\
rastrigin constraints false drone 2: x 207474 y 202103 z -98883 heading 60 velocity 0 ascent -2000 power 247350 integrity 100000 cycles 85 end 5; fitness 0x407fafae147ae148 (506.98)\n\
ackley constraints true drone 0: x 208760 y 203639 z 322409 heading 90 velocity 3500 ascent 2000 power 248700 integrity 100000 cycles 61 end 5; fitness 0x40a1023333333333 (2177.1)\n\
ackley constraints true drone 1: x 183563 y 205837 z 321909 heading 15 velocity 4000 ascent 2000 power 254500 integrity 100000 cycles 47 end 5; fitness 0x40a056b851eb851f (2091.36)\n\
ackley constraints true drone 2: x 207834 y 204794 z 217710 heading 120 velocity 0 ascent 0 power 290550 integrity 0 cycles 17 end 3; fitness 0x40a2923333333333 (2377.1)\n\
ackley constraints false drone 0: x 208760 y 203639 z 322409 heading 90 velocity 3500 ascent 2000 power 248700 integrity 100000 cycles 61 end 5; fitness 0x40a1023333333333 (2177.1)\n\
ackley constraints false drone 1: x 183563 y 205837 z 321909 heading 15 velocity 4000 ascent 2000 power 254500 integrity 100000 cycles 47 end 5; fitness 0x40a056b851eb851f (2091.36)\n\
ackley constraints false drone 2: x 206531 y 205494 z -98591 heading 195 velocity 0 ascent -2000 power 194800 integrity 100000 cycles 166 end 5; fitness 0x40a1023333333333 (2177.1)\n\
himmelblau constraints true drone 0: x 209799 y 211251 z 320883 heading 150 velocity 3500 ascent 2000 power 155350 integrity 100000 cycles 152 end 5; fitness 0x40518eb851eb851e (70.22999999999999)\n\
himmelblau constraints true drone 1: x 180480 y 230120 z 322383 heading 30 velocity 4000 ascent 2000 power 149600 integrity 100000 cycles 152 end 5; fitness 0x404688f5c28f5c28 (45.06999999999999)\n\
himmelblau constraints true drone 2: x 208214 y 203879 z 6958 heading 90 velocity 0 ascent 0 power 291150 integrity 0 cycles 15 end 3; fitness 0x4070d91eb851eb85 (269.57)\n\
himmelblau constraints false drone 0: x 209799 y 211251 z 320883 heading 150 velocity 3500 ascent 2000 power 155350 integrity 100000 cycles 152 end 5; fitness 0x40518eb851eb851e (70.22999999999999)\n\
himmelblau constraints false drone 1: x 180480 y 230120 z 322383 heading 30 velocity 4000 ascent 2000 power 149600 integrity 100000 cycles 152 end 5; fitness 0x404688f5c28f5c28 (45.06999999999999)\n\
himmelblau constraints false drone 2: x 207482 y 202111 z -98117 heading 60 velocity 0 ascent -2000 power 262950 integrity 100000 cycles 61 end 5; fitness 0x4051647ae147ae14 (69.57)\n\
schwefel constraints true drone 0: x 205194 y 204695 z 308206 heading 30 velocity 3500 ascent 2000 power 173050 integrity 100000 cycles 134 end 5; fitness 0x40728ccccccccccd (296.8)\n\
schwefel constraints true drone 1: x 183489 y 235625 z 307706 heading 105 velocity 4000 ascent 2000 power 168600 integrity 100000 cycles 133 end 5; fitness 0x407f5828f5c28f5d (501.51000000000005)\n\
schwefel constraints true drone 2: x 208214 y 203879 z 30160 heading 90 velocity 0 ascent 0 power 291150 integrity 0 cycles 15 end 3; fitness 0x407f5570a3d70a3e (501.34000000000003)\n\
schwefel constraints false drone 0: x 205194 y 204695 z 308206 heading 30 velocity 3500 ascent 2000 power 173050 integrity 100000 cycles 134 end 5; fitness 0x40728ccccccccccd (296.8)\n\
schwefel constraints false drone 1: x 183489 y 235625 z 307706 heading 105 velocity 4000 ascent 2000 power 168600 integrity 100000 cycles 133 end 5; fitness 0x407f5828f5c28f5d (501.51000000000005)\n\
schwefel constraints false drone 2: x 205146 y 205146 z -98794 heading 240 velocity 0 ascent -2000 power 255150 integrity 100000 cycles 73 end 5; fitness 0x40728ccccccccccd (296.8)\n\
";

#[test]
fn flights_on_every_builtin_landscape() {
    let cfg = TABLE2[5].config();
    let drones = random_population(cfg.shape(), 3, 2026);
    let mut cpu = CpuEvaluator::new();
    let mut actual = String::new();
    for b in Builtin::ALL {
        for constraints in [true, false] {
            let mut c = RunConfig {
                algorithm: AlgorithmKind::Gep,
                ..cfg.clone()
            };
            c.scenario.landscape = b.name().into();
            let world = World::build(&c.scenario, constraints, c.weights().unwrap()).unwrap();
            for (i, e) in cpu.evaluate(&world, &drones).unwrap().iter().enumerate() {
                let r = &e.result;
                actual.push_str(&format!(
                    "{} constraints {constraints} drone {i}: x {} y {} z {} heading {} velocity {} ascent {} power {} integrity {} cycles {} end {}; fitness {}\n",
                    b.name(),
                    r.x,
                    r.y,
                    r.z,
                    r.heading,
                    r.velocity,
                    r.ascent,
                    r.power,
                    r.integrity,
                    r.cycles,
                    r.end,
                    f(e.fitness)
                ));
            }
        }
    }
    check("FLIGHTS", FLIGHTS, &actual);
}

const REPRODUCE_ROWS: &str = "\
table 2 test 1 gep eq6 None: best 0x40944d15116c48de (1299.2705742759204) ± 0x4095817e3cea3f7a (1376.3732792474025), average 0x40a0e64e74ca8162 (2163.153234794897) ± 0x40907ad95e6d7d6b (1054.7122742755698)\n\
seed 1: best 0x40a1c106e35fbc82 (2272.5134534757244), average 0x40a6b9e5165964f3 (2908.9474361358384), best_0 0x40b0ffb14fc1dc27 (4351.692623249291), average_0 0x40b4283deb67725d (5160.241873231335), population 30\n\
seed 2: best 0x40746071706462e4 (326.0276950761165), average 0x4096256fa6773ba4 (1417.3590334539558), best_0 0x40b1c865095ec3ff (4552.394674227572), average_0 0x40b4428999a44046 (5186.537500634853), population 30\n\
table 3 test 2 clonal eq6 Some(Percent): best 0x4086dbba9db89324 (731.4661211414245) ± 0x4076a227592a097f (362.13460651798954), average 0x4093069368f15140 (1217.6439550119248) ± 0x4079cb46785cb401 (412.7047046300141)\n\
seed 1: best 0x408edc458b4e8141 (987.533957112617), average 0x409795e1894a5089 (1509.470250283399), best_0 0x40afb11330f8eb1c (4056.537483004284), average_0 0x40b470c1f891c6e3 (5232.757699118668), population 30\n\
seed 2: best 0x407db65f60454a0e (475.39828517023204), average 0x408cee8a9130a3f0 (925.8176597404508), best_0 0x40abba70fe155c6f (3549.2206885028204), average_0 0x40b43fd40480f4cd (5183.828193721548), population 30\n\
";

#[test]
fn two_reproduce_rows() {
    let configs = [
        vec![TABLE2[0].config()],
        Eq6::Percent.expand(vec![TABLE3[1].config()]),
    ]
    .concat();
    let report = reproduce(
        &configs,
        2,
        1,
        Design::Paper,
        &mut CpuEvaluator::new(),
        &mut |_, _| {},
    )
    .unwrap();
    let mut actual = String::new();
    for r in &report.rows {
        actual.push_str(&format!(
            "table {} test {} {} eq6 {:?}: best {} ± {}, average {} ± {}\n",
            r.table,
            r.test,
            r.algorithm,
            r.eq6,
            f(r.best_mean),
            f(r.best_sd),
            f(r.average_mean),
            f(r.average_sd)
        ));
        for s in &r.seeds {
            actual.push_str(&seed_line(s));
        }
    }
    check("REPRODUCE_ROWS", REPRODUCE_ROWS, &actual);
}
