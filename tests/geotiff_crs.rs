//! CRS units as GDAL means them (issue 32): the horizontal unit of a GeoTIFF from its
//! units key or, failing that, from its CRS code looked up in the EPSG registry (GeoTIFF
//! 1.1 keys name no units key); vertical CRSs by code, depths refused or negated; the
//! PAM sidecar's SRS over the TIFF's keys; the three georeferencing sources ranked as
//! GDAL ranks them; a `.prj` read where nothing else names a CRS. Every fixture is made by
//! GDAL (`fixtures/maps/geotiff/make.sh`) and compared with GDAL's `.asc` export sample
//! for sample, in the file's own units converted with the registry's factors.

use std::path::{Path, PathBuf};
use std::process::Command;

use immunooptidrone::world::epsg;
use immunooptidrone::world::geotiff::{metres_per_degree, parse_geotiff_with, GeoRaster};
use immunooptidrone::world::geotiff_sidecar::Sidecars;
use immunooptidrone::world::landscape::MAX_GRID_SIDE;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps/geotiff")
}

fn read_with(name: &str, negate_depths: bool) -> Result<GeoRaster, String> {
    let p = dir().join(name);
    let bytes = std::fs::read(&p).unwrap();
    parse_geotiff_with(
        &bytes,
        &Sidecars::beside(&p)?,
        MAX_GRID_SIDE,
        "",
        negate_depths,
    )
}

fn read(name: &str) -> GeoRaster {
    read_with(name, false).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// GDAL's reading as an ESRI ASCII grid: `(xll, yll, cell, rows north first)`.
fn asc(name: &str) -> (f64, f64, f64, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir().join(name)).unwrap();
    let mut head = std::collections::HashMap::new();
    let mut rows = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        let first = words.next().unwrap_or("");
        if first
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic())
        {
            head.insert(
                first.to_ascii_lowercase(),
                words.next().unwrap().parse::<f64>().unwrap(),
            );
        } else if !first.is_empty() {
            rows.push(
                line.split_whitespace()
                    .map(|v| v.parse().unwrap())
                    .collect(),
            );
        }
    }
    (head["xllcorner"], head["yllcorner"], head["cellsize"], rows)
}

fn unit(code: u16) -> f64 {
    epsg::unit(code).unwrap().factor
}

/// Compares `r` with GDAL's `.asc`: heights `gdal × vertical`, metres between centres
/// `cell` (x, y), and the origin (the south-west pixel's centre) in CRS units.
fn same_as_gdal(name: &str, r: &GeoRaster, vertical: f64, cell: [f64; 2]) {
    let (xll, yll, c, rows) = asc(&format!("{name}.asc"));
    assert_eq!(
        (r.field.w, r.field.h),
        (rows[0].len(), rows.len()),
        "{name}"
    );
    for (row, values) in rows.iter().enumerate() {
        for (ix, v) in values.iter().enumerate() {
            let want = v * vertical;
            let got = r.field.at(ix, rows.len() - 1 - row);
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{name} column {ix}, row {row}: {got} against GDAL's {want}"
            );
        }
    }
    for k in 0..2 {
        assert!(
            (r.georef.cell[k] - cell[k]).abs() < 1e-9 * cell[k],
            "{name}: cell {:?} against {cell:?}",
            r.georef.cell
        );
    }
    let origin = [xll + c / 2.0, yll + c / 2.0];
    assert!(
        (r.georef.origin[0] - origin[0]).abs() < 1e-9 * origin[0].abs().max(1.0)
            && (r.georef.origin[1] - origin[1]).abs() < 1e-9 * origin[1].abs().max(1.0),
        "{name}: origin {:?} against GDAL's {origin:?}",
        r.georef.origin
    );
}

#[test]
fn horizontal_units_come_from_the_crs_code_where_no_key_names_them() {
    // A state-plane CRS in US survey feet compound with NAVD88 in US survey feet.
    let ft_us = unit(9003);
    let r = read("float32-ftus-compound.tif");
    same_as_gdal("float32-ftus-compound", &r, ft_us, [30.0 * ft_us; 2]);
    assert_eq!(r.georef.crs.as_deref(), Some("EPSG:2227"));
    assert!(
        r.georef.unit.from.starts_with("ProjectedCSType EPSG:2227"),
        "{:?}",
        r.georef.unit
    );
    assert_eq!(r.georef.unit.name, "US survey foot");
    // The same CRS alone, with GeoTIFF 1.0 keys: its ProjLinearUnits key names the unit.
    let r = read("int16-ftus-state-plane.tif");
    same_as_gdal("int16-ftus-state-plane", &r, 1.0, [30.0 * ft_us; 2]);
    assert_eq!(r.georef.unit.from, "ProjLinearUnits key (EPSG unit 9003)");
    // International feet, by the code alone.
    let r = read("int16-ft-by-code.tif");
    same_as_gdal("int16-ft-by-code", &r, 1.0, [30.0 * 0.3048; 2]);
    assert_eq!(
        (r.georef.unit.name.as_str(), r.georef.unit.factor),
        ("foot", 0.3048)
    );
    // Grads (0.9° each), by the code alone: the cell's metres at the centre latitude.
    let r = read("float32-grads-by-code.tif");
    assert!(r.georef.geographic);
    let (_, yll, c, rows) = asc("float32-grads-by-code.asc");
    let lat = (yll + c * rows.len() as f64 / 2.0) * 0.9;
    let (per_lat, per_lon) = metres_per_degree(lat);
    same_as_gdal(
        "float32-grads-by-code",
        &r,
        1.0,
        [c * 0.9 * per_lon, c * 0.9 * per_lat],
    );
    assert_eq!(r.georef.unit.name, "grad");
}

#[test]
fn vertical_crss_give_their_unit_and_depths_are_refused_or_negated() {
    let r = read("float32-msl-feet.tif");
    same_as_gdal("float32-msl-feet", &r, 0.3048, [30.0; 2]);
    assert_eq!(
        r.heights.unit_from.as_deref(),
        Some("vertical CRS EPSG:8050 (MSL height (ft))")
    );
    let r = read("float32-nzvd2016.tif");
    same_as_gdal("float32-nzvd2016", &r, 1.0, [30.0; 2]);
    assert_eq!(r.heights.unit.as_deref(), Some("metre"));
    // MSL depth: its axis points down.
    let e = read_with("float32-msl-depth.tif", false).unwrap_err();
    assert!(
        e.contains("EPSG:5715") && e.contains("depths") && e.contains("negate_depths"),
        "{e}"
    );
    assert!(
        !e.contains("-units"),
        "the fix must not relabel the unit: {e}"
    );
    let r = read_with("float32-msl-depth.tif", true).unwrap();
    same_as_gdal("float32-msl-depth", &r, -1.0, [30.0; 2]);
    assert!(r.heights.depths_negated);
}

#[test]
fn a_pam_srs_and_the_georeferencing_sources_are_ranked_as_gdal_ranks_them() {
    // The TIFF says UTM in metres, the PAM sidecar the state-plane CRS in US survey feet.
    let ft_us = unit(9003);
    let r = read("int16-pam-srs.tif");
    same_as_gdal("int16-pam-srs", &r, 1.0, [30.0 * ft_us; 2]);
    assert_eq!(r.georef.crs.as_deref(), Some("EPSG:2227"));
    assert!(r.georef.unit.from.starts_with("the PAM sidecar's SRS"));
    // The TIFF's own georeferencing over a world file that disagrees; the PAM's over both.
    let r = read("int16-internal-over-world.tif");
    same_as_gdal("int16-internal-over-world", &r, 1.0, [30.0; 2]);
    let r = read("int16-pam-over-internal-and-world.tif");
    same_as_gdal("int16-pam-over-internal-and-world", &r, 1.0, [25.0; 2]);
    // A world file and a .prj in US survey feet beside a TIFF with no CRS of its own: GDAL
    // ignores the .prj (its export has 30 unitless cells); the loader reads its unit.
    let r = read("int16-world-file-prj.tif");
    same_as_gdal("int16-world-file-prj", &r, 1.0, [30.0 * ft_us; 2]);
    assert!(r.georef.unit.from.ends_with("int16-world-file-prj.prj"));
}

#[test]
fn a_crs_code_the_registry_lacks_is_refused_naming_it() {
    // int16-ft-by-code.tif with its ProjectedCSType (key 3072, EPSG:2222) set to 1.
    assert!(epsg::crs(1).is_none());
    let mut b = std::fs::read(dir().join("int16-ft-by-code.tif")).unwrap();
    let key: Vec<u8> = [3072u16, 0, 1, 2222]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let at = b.windows(8).position(|w| w == key).expect("the key");
    b[at + 6..at + 8].copy_from_slice(&1u16.to_le_bytes());
    let e = immunooptidrone::world::geotiff::parse_geotiff(&b, MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("EPSG:1 ") && e.contains("registry"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn inspect_reports_the_horizontal_unit_and_where_it_came_from() {
    let bin = env!("CARGO_BIN_EXE_immunooptidrone");
    let map = dir().join("float32-ftus-compound.tif");
    let out = Command::new(bin).arg("inspect").arg(&map).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("horizontal unit: US survey foot (0.30480060960121924 m each), from ProjectedCSType EPSG:2227 (NAD83 / California zone 3 (ftUS))"),
        "{text}"
    );
    let out = Command::new(bin)
        .args(["inspect", "--json"])
        .arg(dir().join("int16-ft-by-code.tif"))
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["horizontal_unit"]["name"], "foot");
    assert_eq!(j["horizontal_unit"]["factor"], 0.3048);
    assert_eq!(j["depths_negated"], false);
    // Depths: refused in one line, or read negated when asked.
    let depth = dir().join("float32-msl-depth.tif");
    let out = Command::new(bin)
        .arg("inspect")
        .arg(&depth)
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success() && err.lines().count() == 1, "{err}");
    assert!(
        err.contains("negate_depths") && !err.contains("panicked"),
        "{err}"
    );
    let out = Command::new(bin)
        .args(["inspect", "--json", "--negate-depths"])
        .arg(&depth)
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["depths_negated"], true);
    assert!(j["max_height"].as_f64().unwrap() < 0.0, "{j}");
}

#[test]
fn negate_depths_is_a_scenario_key_for_geotiffs_only() {
    use immunooptidrone::world::{ScenarioConfig, Weights, World};
    let maps = dir().parent().unwrap().to_path_buf();
    let cfg = |map: PathBuf, negate_depths| ScenarioConfig {
        landscape: map.display().to_string(),
        negate_depths,
        ..ScenarioConfig::default()
    };
    let depth = dir().join("float32-msl-depth.tif");
    let e = World::build(&cfg(depth.clone(), false), true, Weights::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("negate_depths = true in [scenario]"), "{e}");
    let w = World::build(&cfg(depth, true), true, Weights::default()).unwrap();
    // The heights are GDAL's depths negated (in whole millimetres).
    let (_, _, _, rows) = asc("float32-msl-depth.asc");
    let depths = rows.iter().flatten();
    let deepest = depths.clone().fold(f64::MIN, |a, &b| a.max(b));
    let shallowest = depths.fold(f64::MAX, |a, &b| a.min(b));
    assert!(
        (f64::from(w.min_height) + deepest * 1000.0).abs() <= 1.0,
        "{}",
        w.min_height
    );
    assert!(
        (f64::from(w.max_height) + shallowest * 1000.0).abs() <= 1.0,
        "{}",
        w.max_height
    );
    for other in [maps.join("hills8.png"), maps.join("basin.csv")] {
        let e = World::build(&cfg(other, true), true, Weights::default())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("negate_depths applies to GeoTIFF maps"), "{e}");
    }
    let e = ScenarioConfig {
        negate_depths: true,
        ..ScenarioConfig::default()
    };
    let e = World::build(&e, true, Weights::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("negate_depths"), "{e}");
    // A config that leaves it out writes no key for it.
    let text = toml::to_string(&ScenarioConfig::default()).unwrap();
    assert!(!text.contains("negate_depths"), "{text}");
}
