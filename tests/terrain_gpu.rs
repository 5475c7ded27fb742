//! The WGSL twin on real terrain: GeoTIFF worlds (a projected one with filled nodata, a
//! geographic one with unequal cells, a resampled one) flown on a software adapter agree
//! with the CPU reference bit for bit. Adapter policy: see `tests/common/mod.rs`.

mod common;

use common::{crosscheck, fixture_map, population, scenario, shape, software, world};
use immunooptidrone::world::ScenarioConfig;

#[test]
fn geotiff_worlds_fly_the_same_on_the_gpu() {
    let Some(mut gpu) = software() else { return };
    let cases = [
        ScenarioConfig {
            target: Some([900.0, 650.0]),
            start: Some([100.0, 120.0]),
            ..scenario(&fixture_map("geotiff/int16-nodata.tif"))
        },
        scenario(&fixture_map("geotiff/geographic.tif")),
        ScenarioConfig {
            max_side: Some(17),
            target: Some([500.0, 400.0]),
            ..scenario(&fixture_map("geotiff/float64-lzw-pred3-strips.tif"))
        },
    ];
    for (i, cfg) in cases.iter().enumerate() {
        for constraints in [true, false] {
            let w = world(cfg, constraints);
            if i == 1 {
                assert_ne!(w.params.cell_x, w.params.cell_y, "unequal cells");
            }
            crosscheck(&mut gpu, &w, &population(shape(12, 5), 150, 40 + i as u64));
        }
    }
}
