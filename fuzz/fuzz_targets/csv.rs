//! Fuzzes the CSV heightmap loader: any bytes either parse to a rectangular grid of
//! finite numbers within the size limits or are refused, never a panic.
#![no_main]

use immunooptidrone::world::landscape::{parse_csv, MAX_GRID_SIDE, MIN_GRID_SIDE};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(f) = parse_csv(data) {
        assert!(f.w >= MIN_GRID_SIDE && f.w <= MAX_GRID_SIDE);
        assert!(f.h >= MIN_GRID_SIDE && f.h <= MAX_GRID_SIDE);
        assert_eq!(f.samples.len(), f.w * f.h);
        assert!(f.samples.iter().all(|v| v.is_finite()));
    }
});
