//! Replays the inputs in `fixtures/fuzz/<target>/` (crashes found by the `cargo fuzz`
//! targets in `fuzz/`, and hand-made hostile inputs) through the same checks the fuzz
//! targets make: each is refused with a one-line error or accepted consistently, never a
//! panic.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use immunooptidrone::eval::CpuEvaluator;

use immunooptidrone::genome::karva::decode_gene;
use immunooptidrone::genome::kexpr::{format_alleles, parse_alleles, parse_chromosome};
use immunooptidrone::persist::checkpoint;
use immunooptidrone::run::timings::TimingRow;
use immunooptidrone::run::{execute, RunConfig, RunError, RunState, Timings};
use immunooptidrone::world::geotiff::parse_geotiff;
use immunooptidrone::world::landscape::{parse_csv, parse_png, MAX_GRID_SIDE, MIN_GRID_SIDE};
use immunooptidrone::world::World;

fn cases(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/fuzz")
        .join(target);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.display().to_string(), std::fs::read(&p).unwrap())
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "no cases in {}", dir.display());
    out
}

#[test]
fn kexpr_cases() {
    for (name, data) in cases("kexpr") {
        let Ok(text) = std::str::from_utf8(&data) else {
            continue;
        };
        match parse_alleles(text) {
            Ok(a) => {
                assert_eq!(parse_alleles(&format_alleles(&a)).unwrap(), a, "{name}");
                let _ = decode_gene(&a);
            }
            Err(e) => assert!(!e.to_string().contains('\n'), "{name}"),
        }
        for head in [1, 5, 6] {
            if let Ok(c) = parse_chromosome(text, head) {
                assert_eq!(parse_chromosome(&c.to_string(), head).unwrap(), c, "{name}");
            }
        }
    }
}

#[test]
fn config_cases() {
    for (name, data) in cases("config") {
        let Ok(text) = std::str::from_utf8(&data) else {
            continue;
        };
        match RunConfig::from_toml(text, None) {
            Ok(cfg) => {
                let back = RunConfig::from_toml(&cfg.to_toml(), None).unwrap();
                assert_eq!(back.to_toml(), cfg.to_toml(), "{name}");
            }
            Err(e) => assert!(!e.to_string().contains('\n'), "{name}: {e}"),
        }
    }
}

#[test]
fn png_cases() {
    for (name, data) in cases("png") {
        match parse_png(&data) {
            Ok(f) => {
                assert!(f.w >= MIN_GRID_SIDE && f.w <= MAX_GRID_SIDE, "{name}");
                assert_eq!(f.samples.len(), f.w * f.h, "{name}");
            }
            Err(e) => assert!(!e.contains('\n'), "{name}: {e}"),
        }
    }
    let e = parse_png(
        &std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz/png/huge-header.png"),
        )
        .unwrap(),
    )
    .unwrap_err();
    assert!(e.contains("exceeds the limit of 8192"), "{e}");
}

#[test]
fn csv_cases() {
    for (name, data) in cases("csv") {
        match parse_csv(&data) {
            Ok(f) => {
                assert_eq!(f.samples.len(), f.w * f.h, "{name}");
                assert!(f.samples.iter().all(|v| v.is_finite()), "{name}");
            }
            Err(e) => assert!(!e.contains('\n'), "{name}: {e}"),
        }
    }
}

/// The config and world of the `checkpoint` fuzz target.
fn checkpoint_setup() -> (RunConfig, World) {
    let cfg = RunConfig::from_toml(include_str!("../fuzz/checkpoint.toml"), None).unwrap();
    let world = World::build(
        &cfg.scenario,
        cfg.default_constraints(),
        cfg.weights().unwrap(),
    )
    .unwrap();
    (cfg, world)
}

/// The fuzz target's check: refused in one line, or a state within the config's limits
/// that re-encodes to the same members. Returns whether the bytes were accepted.
fn checkpoint_check(name: &str, data: &[u8], cfg: &RunConfig, world: &World) -> bool {
    match checkpoint::decode(data, "fuzz", cfg, world) {
        Ok(s) => {
            assert!(!s.population.is_empty(), "{name}");
            assert!(s.population.len() <= 2 * cfg.population, "{name}");
            assert_eq!(s.history.len() as u64, s.generation + 1, "{name}");
            let again = checkpoint::encode(cfg, world, &s);
            let back = checkpoint::decode(&again, "fuzz", cfg, world).unwrap();
            assert_eq!(back.population, s.population, "{name}");
            assert_eq!(back.best_ever, s.best_ever, "{name}");
            true
        }
        Err(e) => {
            assert!(!e.to_string().contains('\n'), "{name}: {e}");
            false
        }
    }
}

/// Real checkpoints of the fuzz target's config, at generations 0, 2 and 6.
fn checkpoint_seeds(cfg: &RunConfig, world: &World) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut eval = CpuEvaluator::with_threads(1).unwrap();
    let mut keep = |s: &RunState| -> Result<(), RunError> {
        if [0, 2, 6].contains(&s.generation) {
            // Timings are wall-clock seconds; fixed ones keep the seeds reproducible.
            let mut s = s.clone();
            let fixed: Vec<TimingRow> = s
                .timings
                .rows()
                .held()
                .iter()
                .enumerate()
                .map(|(k, row)| TimingRow {
                    generation: row.generation,
                    timings: Timings {
                        evaluation_s: 0.5 * k as f64,
                        host_s: 0.25,
                        output_s: 0.125,
                    },
                })
                .collect();
            s.timings = fixed.into();
            out.push((
                format!("gen{}.zst", s.generation),
                checkpoint::encode(cfg, world, &s),
            ));
        }
        Ok(())
    };
    execute(
        cfg,
        world,
        &mut eval,
        None,
        &AtomicBool::new(false),
        &mut keep,
    )
    .unwrap();
    out
}

/// Hand-made hostile checkpoints: everything the reader must refuse.
fn checkpoint_hostile(seed: &[u8]) -> Vec<(String, Vec<u8>)> {
    let header = |version: u32| {
        let mut v = b"IODCKPT\0".to_vec();
        v.extend_from_slice(&version.to_le_bytes());
        v
    };
    // A sealed checkpoint of `body` (uncompressed record bytes) and `count` records.
    let sealed = |body: &[u8], count: u64| {
        let mut v = header(checkpoint::VERSION);
        v.extend_from_slice(&zstd::encode_all(body, 1).unwrap());
        v.extend_from_slice(&[0; 8]);
        v.extend_from_slice(&count.to_le_bytes());
        checkpoint::reseal(&mut v);
        v
    };
    let mut flipped = seed.to_vec();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    let mut flipped_sealed = flipped.clone();
    checkpoint::reseal(&mut flipped_sealed);
    let mut many = seed.to_vec();
    let n = many.len();
    many[n - 8..].copy_from_slice(&u64::MAX.to_le_bytes());
    vec![
        ("refused-empty".into(), Vec::new()),
        ("refused-short-header".into(), b"IODCK".to_vec()),
        ("refused-header-only".into(), header(checkpoint::VERSION)),
        ("refused-version-1-binary".into(), header(1)),
        (
            "refused-json-v1".into(),
            b"immunooptidrone-checkpoint 1 0123456789abcdef\n{\"config\": \"\"}\n".to_vec(),
        ),
        ("refused-truncated".into(), seed[..seed.len() - 3].to_vec()),
        ("refused-flipped".into(), flipped),
        ("refused-flipped-resealed".into(), flipped_sealed),
        ("refused-count-huge".into(), many),
        // A head record declaring 4 GiB, a zstd bomb of 64 MiB of zeros, garbage.
        (
            "refused-frame-4gib".into(),
            sealed(&u32::MAX.to_le_bytes(), 3),
        ),
        ("refused-zero-bomb".into(), sealed(&vec![0u8; 64 << 20], 3)),
        ("refused-not-zstd".into(), {
            let mut v = header(checkpoint::VERSION);
            v.extend_from_slice(&[0x5a; 40]);
            checkpoint::reseal(&mut v);
            v
        }),
    ]
}

#[test]
fn checkpoint_cases() {
    let (cfg, world) = checkpoint_setup();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let seeds = checkpoint_seeds(&cfg, &world);
    if std::env::var_os("IOD_WRITE_FUZZ_CASES").is_some() {
        // IOD_WRITE_FUZZ_CASES=1 cargo test --release --test fuzz_regressions checkpoint
        for (name, bytes) in &seeds {
            std::fs::write(root.join("fuzz/seeds/checkpoint").join(name), bytes).unwrap();
        }
        for (name, bytes) in checkpoint_hostile(&seeds[1].1) {
            std::fs::write(root.join("fixtures/fuzz/checkpoint").join(name), bytes).unwrap();
        }
    }
    // The stored seeds are real checkpoints of this build, identical to fresh ones.
    for (name, bytes) in &seeds {
        let stored = std::fs::read(root.join("fuzz/seeds/checkpoint").join(name))
            .unwrap_or_else(|e| panic!("seed {name}: {e}"));
        assert_eq!(&stored, bytes, "seed {name} is stale");
        assert!(checkpoint_check(name, bytes, &cfg, &world), "{name}");
    }
    let mut refused = 0;
    for (name, data) in cases("checkpoint") {
        let accepted = checkpoint_check(&name, &data, &cfg, &world);
        let mut sealed = data.clone();
        checkpoint::reseal(&mut sealed);
        checkpoint_check(&name, &sealed, &cfg, &world);
        if name.contains("/refused-") {
            assert!(!accepted, "{name} was accepted");
            refused += 1;
        }
    }
    assert!(refused >= 10, "{refused} hostile cases");
}

#[test]
fn geotiff_cases() {
    for (name, data) in cases("geotiff") {
        match parse_geotiff(&data, MAX_GRID_SIDE, "") {
            Ok(r) => {
                let f = &r.field;
                assert!(f.w >= MIN_GRID_SIDE && f.w <= MAX_GRID_SIDE, "{name}");
                assert_eq!(f.samples.len(), f.w * f.h, "{name}");
                assert!(f.samples.iter().all(|v| v.is_finite()), "{name}");
            }
            Err(e) => assert!(!e.contains('\n'), "{name}: {e}"),
        }
    }
    let read = |n: &str| {
        std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("fixtures/fuzz/geotiff")
                .join(n),
        )
        .unwrap()
    };
    let e = parse_geotiff(&read("huge-width.tif"), MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("width 100000 exceeds the limit of 8192"), "{e}");
    let e = parse_geotiff(&read("no-georef.tif"), MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("no georeferencing"), "{e}");
    assert_eq!(
        parse_geotiff(&read("valid-nodata.tif"), MAX_GRID_SIDE, "")
            .unwrap()
            .nodata,
        8
    );
}
