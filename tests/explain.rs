//! Explaining a decision (issue 31, item 5): the readable controller's evaluation gives
//! the engine's own actions on every row of a gene trace, and the simplified controller
//! (fixed tests, unreachable branches, genes that only face what the scenario lacks)
//! flies bit for bit as the original on 10 000 random genes drawn to hold many fixed
//! tests, and agrees with the gene trace.

use immunooptidrone::eval::cpu;
use immunooptidrone::eval::gene_trace::gene_trace;
use immunooptidrone::genome::program::{ProgramBatch, Programs};
use immunooptidrone::genome::{Allele, Chromosome, Shape, Symbol};
use immunooptidrone::layout::DroneResult;
use immunooptidrone::measure::random_population;
use immunooptidrone::run::RunConfig;
use immunooptidrone::world::controller::Controller;
use immunooptidrone::world::controller_eval::{evaluate, simplify, Absent};
use immunooptidrone::world::World;
use rand::{RngExt, SeedableRng};

fn fly(world: &World, c: &Chromosome) -> DroneResult {
    let batch = ProgramBatch::new(c.shape(), std::slice::from_ref(c));
    cpu::fly(
        &world.params,
        &world.tables,
        &world.heights,
        batch.program(0),
        &mut |_| {},
    )
}

fn genes(c: &Chromosome) -> Vec<Vec<Allele>> {
    c.genes().map(<[_]>::to_vec).collect()
}

/// A chromosome whose heads draw from few sensors and constants, so that a test compares
/// a value with itself, two constants, or a pair its path decided, often.
fn fixed_prone(shape: Shape, rng: &mut rand_chacha::ChaCha8Rng) -> Chromosome {
    let head = [
        Symbol::I,
        Symbol::G,
        Symbol::I,
        Symbol::G,
        Symbol::E,
        Symbol::C,
    ];
    let tail = [
        Symbol::E,
        Symbol::C,
        Symbol::X,
        Symbol::L,
        Symbol::F,
        Symbol::K,
        Symbol::H,
        Symbol::J,
        Symbol::Gt,
    ];
    let mut alleles = Vec::new();
    for _ in 0..shape.genes() {
        for i in 0..shape.gene_len() {
            let s = if i < shape.head() {
                head[rng.random_range(0..head.len())]
            } else {
                tail[rng.random_range(0..tail.len())]
            };
            alleles.push(if s == Symbol::X {
                Allele::constant(rng.random_range(0..2) * 1000)
            } else {
                Allele::symbol(s)
            });
        }
    }
    Chromosome::from_alleles(shape, alleles).expect("a valid chromosome")
}

#[test]
fn simplified_controllers_fly_bit_for_bit_as_the_originals() {
    // The default scenario with a blind movement sensor: no moving object is sensed.
    let mut cfg = RunConfig::default();
    cfg.scenario.movement_range = 0.0;
    let world = cfg.world().unwrap();
    let absent = Absent::of(&world.params);
    assert!(absent.moving && !absent.heat, "{absent:?}");
    let shape = Shape::new(2, 4).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
    let (mut changed, mut fixed, mut dropped_for_scenario) = (0, 0, 0);
    for _ in 0..5_000 {
        let c = fixed_prone(shape, &mut rng);
        let g = genes(&c);
        let view = Controller::new(&g, Some(shape.head())).unwrap();
        let s = simplify(&view, &g, absent);
        let simple =
            Chromosome::from_alleles(shape, s.genes.concat()).expect("simplified genes are valid");
        if simple != c {
            changed += 1;
        }
        fixed += s
            .notes
            .iter()
            .filter(|n| n.contains("always takes"))
            .count();
        dropped_for_scenario += s.notes.iter().filter(|n| n.contains("lacks")).count();
        assert_eq!(fly(&world, &simple), fly(&world, &c), "{:?}", s.notes);
    }
    eprintln!(
        "10 000 genes: {changed} chromosomes simplified, {fixed} fixed tests, {dropped_for_scenario} genes dropped for facing the absent moving object"
    );
    // Measured: 1 659 chromosomes simplified, 1 712 fixed tests, 435 genes dropped.
    assert!(changed > 1_000 && fixed > 1_000 && dropped_for_scenario > 100);
}

#[test]
fn the_evaluation_gives_the_engine_s_actions_on_every_gene_trace_row() {
    let mut cfg = RunConfig::default();
    cfg.scenario.movement_range = 0.0;
    let world = cfg.world().unwrap();
    let absent = Absent::of(&world.params);
    let shape = Shape::new(4, 5).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(32);
    let mut drones = random_population(shape, 60, 9);
    drones.extend((0..60).map(|_| fixed_prone(shape, &mut rng)));
    let (mut rows_seen, mut acting, mut branches) = (0, 0, 0);
    for c in &drones {
        let g = genes(c);
        let view = Controller::new(&g, Some(shape.head())).unwrap();
        let simple = simplify(&view, &g, absent).controller;
        let (_, rows) = gene_trace(&world, c);
        for r in rows {
            let original = evaluate(&view.genes[r.gene - 1], &r.sensors);
            assert_eq!(
                original.actions, r.actions,
                "gene {} cycle {}",
                r.gene, r.cycle
            );
            let s = &simple.genes[r.gene - 1];
            if s.live {
                assert_eq!(evaluate(s, &r.sensors).actions, r.actions);
            } else {
                // Dropped: whatever it chose changed nothing.
                assert_eq!(r.unchanged, r.actions, "gene {} cycle {}", r.gene, r.cycle);
            }
            // Every executed test is listed, and the first is the root's.
            if view.genes[r.gene - 1].orf[0].symbol.is_function() {
                assert_eq!(original.branches[0].function, 0);
            }
            branches += original.branches.len();
            acting += usize::from(!r.actions.is_empty());
            rows_seen += 1;
        }
    }
    assert!(
        rows_seen > 10_000 && acting > 1_000 && branches > rows_seen,
        "{rows_seen} {acting} {branches}"
    );
}
