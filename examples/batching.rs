//! `reproduce` before and after lockstep batching: the same rows and seeds flown one run
//! at a time (each generation its own evaluator calls, as before the lockstep driver) and
//! all in lockstep (`reproduce` itself), on one backend, with their evaluator calls and
//! wall time.
//!
//! `cargo run --release --example batching -- [table2|table3|all] [SEEDS] [cpu|software]`

use std::time::Instant;

use immunooptidrone::eval::backend::{Backend, BackendKind, Placement};
use immunooptidrone::eval::doubles::Counting;
use immunooptidrone::eval::Evaluator;
use immunooptidrone::run::RunConfig;
use immunooptidrone::study::reproduce::{reproduce, rows, run_one, Design, Tables};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tables: Tables = args.first().map_or("table3", String::as_str).parse()?;
    let seeds: u64 = args.get(1).map_or(Ok(3), |s| s.parse())?;
    let backend: BackendKind = args.get(2).map_or("cpu", String::as_str).parse()?;
    let configs = rows(tables);
    let mut ev = Counting::counting(Backend::open(backend, Placement::default())?.evaluator);
    let t = Instant::now();
    for cfg in &configs {
        for seed in 1..=seeds {
            run_one(
                &RunConfig {
                    seed,
                    ..cfg.clone()
                },
                &mut ev,
            )?;
        }
    }
    let (one_calls, one_s) = (ev.calls(), t.elapsed().as_secs_f64());
    (ev.layer.single, ev.layer.mixed) = (0, 0);
    let t = Instant::now();
    let report = reproduce(&configs, seeds, 1, Design::Paper, &mut ev, &mut |_, _| {})?;
    let (lock_s, lock_calls) = (t.elapsed().as_secs_f64(), ev.calls());
    assert_eq!(lock_calls, report.evaluator_calls);
    println!(
        "{} runs on {} ({}): one at a time {one_calls} calls, {one_s:.2} s; lockstep {lock_calls} calls, {lock_s:.2} s",
        configs.len() as u64 * seeds,
        ev.backend(),
        ev.adapter()
    );
    Ok(())
}
