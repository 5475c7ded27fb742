//! Fuzzes the PNG heightmap loader: any bytes either decode to a grid within the size
//! limits or are refused, never a panic.
#![no_main]

use immunooptidrone::world::landscape::{parse_png, MAX_GRID_SIDE, MIN_GRID_SIDE};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(f) = parse_png(data) {
        assert!(f.w >= MIN_GRID_SIDE && f.w <= MAX_GRID_SIDE);
        assert!(f.h >= MIN_GRID_SIDE && f.h <= MAX_GRID_SIDE);
        assert_eq!(f.samples.len(), f.w * f.h);
        assert!(f.samples.iter().all(|v| (0.0..=1.0).contains(v)));
    }
});
