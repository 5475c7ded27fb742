//! Fuzzes the checkpoint reader: any bytes are either refused with a one-line error or
//! decode to a state within the config's limits that re-encodes to a checkpoint reading
//! back the same; never a panic, never an allocation beyond the config's limits. Each input
//! is tried as it is and with its trailer's checksum repaired, so that the fuzzer reaches
//! the zstd and postcard decoding behind the checksum.
#![no_main]

use std::sync::OnceLock;

use immunooptidrone::run::{checkpoint, RunConfig};
use immunooptidrone::world::World;
use libfuzzer_sys::fuzz_target;

fn setup() -> &'static (RunConfig, World) {
    static SETUP: OnceLock<(RunConfig, World)> = OnceLock::new();
    SETUP.get_or_init(|| {
        let cfg = RunConfig::from_toml(include_str!("../checkpoint.toml"), None).unwrap();
        let world = World::build(&cfg.scenario, cfg.default_constraints(), cfg.weights().unwrap())
            .unwrap();
        (cfg, world)
    })
}

fn check(data: &[u8], cfg: &RunConfig, world: &World) {
    match checkpoint::decode(data, "fuzz", cfg, world) {
        Ok(s) => {
            assert!(!s.population.is_empty());
            assert!(s.population.len() <= 2 * cfg.population);
            assert_eq!(s.history.len() as u64, s.generation + 1);
            assert!(s.generation <= cfg.generations);
            let again = checkpoint::encode(cfg, world, &s);
            let back = checkpoint::decode(&again, "fuzz", cfg, world).expect("re-encoded reads");
            assert_eq!(back.population, s.population);
            assert_eq!(back.best_ever, s.best_ever);
        }
        Err(e) => assert!(!e.to_string().contains('\n')),
    }
}

fuzz_target!(|data: &[u8]| {
    let (cfg, world) = setup();
    check(data, cfg, world);
    let mut sealed = data.to_vec();
    checkpoint::reseal(&mut sealed);
    check(&sealed, cfg, world);
});
