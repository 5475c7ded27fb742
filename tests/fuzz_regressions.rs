//! Replays the inputs in `fixtures/fuzz/<target>/` (crashes found by the `cargo fuzz`
//! targets in `fuzz/`, and hand-made hostile inputs) through the same checks the fuzz
//! targets make: each is refused with a one-line error or accepted consistently, never a
//! panic.

use std::path::Path;

use immunooptidrone::genome::karva::decode_gene;
use immunooptidrone::genome::kexpr::{format_alleles, parse_alleles, parse_chromosome};
use immunooptidrone::run::RunConfig;
use immunooptidrone::world::geotiff::parse_geotiff;
use immunooptidrone::world::landscape::{parse_csv, parse_png, MAX_GRID_SIDE, MIN_GRID_SIDE};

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
