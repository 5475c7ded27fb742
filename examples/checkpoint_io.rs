//! Times a run directory's checkpoint: loads `checkpoint.zst` (checksum pass and decode)
//! and writes it back to a scratch file beside it, printing bytes per drone and seconds.
//!
//! `cargo run --release --example checkpoint_io -- RUN_DIR [REPEATS]`
use std::path::PathBuf;
use std::time::Instant;

use immunooptidrone::persist::checkpoint;
use immunooptidrone::persist::dir::RunDir;
use immunooptidrone::run::RunConfig;
use immunooptidrone::world::World;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: checkpoint_io RUN_DIR")?,
    );
    let repeats: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let run = RunDir::open(&dir)?;
    let cfg = RunConfig::load(&run.file("config.toml"))?;
    let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights()?)?;
    let bytes = std::fs::metadata(run.file(checkpoint::CHECKPOINT_FILE))?.len();
    let mut state = None;
    let mut read_s = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        state = Some(checkpoint::load(&run, &cfg, &world)?);
        read_s = read_s.min(t.elapsed().as_secs_f64());
    }
    let state = state.ok_or("REPEATS must be at least 1")?;
    let scratch = RunDir::open(&dir)?;
    let mut write_s = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        scratch.write_with("checkpoint-copy.zst", |w| {
            checkpoint::write_to(w, &cfg, &world, &state)
        })?;
        write_s = write_s.min(t.elapsed().as_secs_f64());
    }
    let copy = run.file("checkpoint-copy.zst");
    let same = std::fs::read(&copy)? == std::fs::read(run.file(checkpoint::CHECKPOINT_FILE))?;
    std::fs::remove_file(&copy)?;
    let n = state.population.len();
    println!(
        "{n} drones, {} genes x head {}: {bytes} bytes, {:.1} bytes/drone; read {read_s:.3} s, write {write_s:.3} s (best of {repeats}); rewrite identical: {same}",
        cfg.genes,
        cfg.head,
        bytes as f64 / n as f64
    );
    Ok(())
}
