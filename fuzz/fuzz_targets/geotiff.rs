//! Fuzzes the GeoTIFF loader: any bytes either decode to a grid within the size limits,
//! every height finite, or are refused with one line, never a panic.
#![no_main]

use immunooptidrone::world::geotiff::parse_geotiff;
use immunooptidrone::world::landscape::{MAX_GRID_SIDE, MIN_GRID_SIDE};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match parse_geotiff(data, MAX_GRID_SIDE, "") {
        Ok(r) => {
            let f = &r.field;
            assert!(f.w >= MIN_GRID_SIDE && f.w <= MAX_GRID_SIDE);
            assert!(f.h >= MIN_GRID_SIDE && f.h <= MAX_GRID_SIDE);
            assert_eq!(f.samples.len(), f.w * f.h);
            assert!(f.samples.iter().all(|v| v.is_finite()));
            assert!(r.nodata < f.samples.len());
            assert!(r.georef.cell.iter().all(|c| c.is_finite() && *c > 0.0));
        }
        Err(e) => assert!(!e.contains('\n')),
    }
});
