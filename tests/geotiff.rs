//! The GeoTIFF loader against GDAL: every fixture of `fixtures/maps/geotiff/` (written by
//! GDAL with `make.sh` there) is read and compared, sample by sample and corner by
//! corner, with GDAL's own ASCII-grid export of it; the unusable ones are refused with one
//! line; and byte flips and truncations of the good ones are refused or read, never a
//! panic.

use std::path::{Path, PathBuf};

use immunooptidrone::world::geotiff::{metres_per_degree, parse_geotiff, read_geotiff, GeoRaster};
use immunooptidrone::world::landscape::MAX_GRID_SIDE;
use immunooptidrone::world::{Goal, ScenarioConfig, Weights, World};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps/geotiff")
}

/// Reads a fixture with its GDAL side files, if it has any.
fn read(name: &str) -> Result<GeoRaster, String> {
    read_geotiff(&dir().join(name), MAX_GRID_SIDE, "")
}

/// Reads a fixture's bytes alone, without its side files.
fn read_bytes(name: &str) -> Result<GeoRaster, String> {
    parse_geotiff(&std::fs::read(dir().join(name)).unwrap(), MAX_GRID_SIDE, "")
}

/// An ESRI ASCII grid as GDAL wrote it: size, lower-left corner, cell size, nodata and
/// rows north first.
struct Asc {
    w: usize,
    h: usize,
    xll: f64,
    yll: f64,
    cell: f64,
    nodata: Option<f64>,
    rows: Vec<Vec<f64>>,
}

fn asc(name: &str) -> Asc {
    let text = std::fs::read_to_string(dir().join(name)).unwrap();
    let mut a = Asc {
        w: 0,
        h: 0,
        xll: 0.0,
        yll: 0.0,
        cell: 0.0,
        nodata: None,
        rows: Vec::new(),
    };
    for line in text.lines() {
        let mut words = line.split_whitespace();
        let Some(first) = words.next() else { continue };
        match first.to_ascii_lowercase().as_str() {
            "ncols" => a.w = words.next().unwrap().parse().unwrap(),
            "nrows" => a.h = words.next().unwrap().parse().unwrap(),
            "xllcorner" => a.xll = words.next().unwrap().parse().unwrap(),
            "yllcorner" => a.yll = words.next().unwrap().parse().unwrap(),
            "cellsize" => a.cell = words.next().unwrap().parse().unwrap(),
            "nodata_value" => a.nodata = Some(words.next().unwrap().parse().unwrap()),
            _ => a.rows.push(
                std::iter::once(first)
                    .chain(words)
                    .map(|v| v.parse().unwrap())
                    .collect(),
            ),
        }
    }
    assert_eq!(a.rows.len(), a.h, "{name}");
    a
}

const READABLE: [&str; 15] = [
    "float32-deflate-pred2",
    "float32-nodata-fraction",
    "float32-nodata-lowest",
    "int16-nodata-fraction",
    "int16-strips",
    "uint16-deflate-pred2",
    "int32-lzw-tiled",
    "int32-lzw-pred2-strips",
    "float32-deflate-pred3-tiled",
    "float64-lzw-pred3-strips",
    "float32-point",
    "int16-nodata",
    "geographic",
    "float64-nodata-fraction",
    "float32-pam-nodata-fraction",
];

/// The fixtures of issue 20, each with the metres per unit of GDAL's (unscaled) heights
/// in its `.asc`: scale and offset, feet, centimetres and kilometres by the band unit
/// (and items named like the roles but without one), feet by the vertical CRS, an
/// internal mask, LZW in 16 × 16 tiles over flat ground, sparse tiles.
const HEIGHTS_AS_GDAL: [(&str, f64); 12] = [
    ("int16-scale-offset", 1.0),
    ("float32-feet-unit", 0.3048),
    ("float32-cm-unit", 0.01),
    ("float32-km-unit", 1000.0),
    ("float32-intl-foot-unit", 0.3048),
    // SCALE, OFFSET and UNITTYPE items without a role: plain metadata, as in GDAL.
    ("int16-plain-metadata", 1.0),
    // The US survey foot as the EPSG registry (proj.db) gives it, a ulp above 1200 / 3937.
    ("float32-feet-vertical-crs", 0.30480060960121924),
    ("int16-internal-mask", 1.0),
    ("int16-lzw-pred1-tiles16-lake", 1.0),
    ("int16-lzw-pred2-tiles16-lake", 1.0),
    ("int16-sparse-nodata", 1.0),
    ("int16-sparse-zero", 1.0),
];

/// Reads a fixture and compares it with GDAL's export, sample by sample (GDAL's heights
/// times `metres_per_unit`), with its nodata count and its origin.
fn compare_with_gdal(name: &str, metres_per_unit: f64) -> (GeoRaster, Asc) {
    let r = read(&format!("{name}.tif")).unwrap_or_else(|e| panic!("{name}: {e}"));
    let g = asc(&format!("{name}.asc"));
    assert_eq!((r.field.w, r.field.h), (g.w, g.h), "{name}");
    let mut missing = 0;
    for (row, values) in g.rows.iter().enumerate() {
        // GDAL's first row is the north; the field's row 0 is the south.
        let iy = g.h - 1 - row;
        for (ix, &v) in values.iter().enumerate() {
            if Some(v) == g.nodata {
                missing += 1;
                continue;
            }
            let v = v * metres_per_unit;
            let got = r.field.at(ix, iy);
            assert!(
                (got - v).abs() <= 1e-6 * v.abs().max(1.0),
                "{name} column {ix}, row {row}: {got} against GDAL's {v}"
            );
        }
    }
    assert_eq!(r.nodata, missing, "{name}");
    // The origin is the south-west pixel's centre.
    let (ox, oy) = (g.xll + g.cell / 2.0, g.yll + g.cell / 2.0);
    assert!(
        (r.georef.origin[0] - ox).abs() < 1e-6 && (r.georef.origin[1] - oy).abs() < 1e-6,
        "{name}: origin {:?} against GDAL's ({ox}, {oy})",
        r.georef.origin
    );
    (r, g)
}

#[test]
fn every_fixture_reads_as_gdal_reads_it() {
    for name in READABLE {
        let (r, g) = compare_with_gdal(name, 1.0);
        if name == "geographic" {
            assert!(r.georef.geographic);
            assert_eq!(r.georef.crs.as_deref(), Some("EPSG:4326"));
            let lat = g.yll + g.cell * g.h as f64 / 2.0;
            let (per_lat, per_lon) = metres_per_degree(lat);
            assert!((r.georef.cell[0] - g.cell * per_lon).abs() < 1e-6, "{name}");
            assert!((r.georef.cell[1] - g.cell * per_lat).abs() < 1e-6, "{name}");
            // One arc-second at 36° N: about 25 m east–west and 30.8 m north–south.
            assert!((r.georef.cell[0] - 25.0).abs() < 0.2, "{:?}", r.georef.cell);
            assert!(
                (r.georef.cell[1] - 30.84).abs() < 0.05,
                "{:?}",
                r.georef.cell
            );
        } else {
            assert!(!r.georef.geographic);
            assert_eq!(r.georef.crs.as_deref(), Some("EPSG:32611"), "{name}");
            assert_eq!(r.georef.cell, [30.0, 30.0], "{name}");
        }
    }
}

#[test]
fn heights_are_gdals_with_scale_offset_units_masks_lzw_tiles_and_sparse_tiles() {
    for (name, metres_per_unit) in HEIGHTS_AS_GDAL {
        let (r, _) = compare_with_gdal(name, metres_per_unit);
        assert_eq!(r.heights.metres_per_unit, metres_per_unit, "{name}");
        assert_eq!(r.georef.cell, [30.0, 30.0], "{name}");
        let crs = if name.contains("vertical-crs") {
            "EPSG:26916"
        } else {
            "EPSG:32611"
        };
        assert_eq!(r.georef.crs.as_deref(), Some(crs), "{name}");
    }
    let h = |name: &str| read(&format!("{name}.tif")).unwrap();
    let so = h("int16-scale-offset");
    assert_eq!((so.heights.scale, so.heights.offset), (0.5, 100.0));
    // The stored samples are int16-strips's: GDAL's heights are raw × 0.5 + 100.
    let raw = h("int16-strips");
    for (a, b) in so.field.samples.iter().zip(&raw.field.samples) {
        assert_eq!(*a, b * 0.5 + 100.0);
    }
    let ft = h("float32-feet-unit").heights;
    assert_eq!(
        (ft.unit.as_deref(), ft.unit_from.as_deref()),
        (Some("ft"), Some("band unit"))
    );
    let us = h("float32-feet-vertical-crs").heights;
    assert_eq!(
        us.unit_from.as_deref(),
        Some("vertical CRS EPSG:6360 (NAVD88 height (ftUS))")
    );
    // The mask's 8 cells, and the sparse tile's 256, are nodata; with no nodata value a
    // sparse tile is 0 m, as GDAL reads it.
    assert_eq!(h("int16-internal-mask").nodata, 8);
    assert_eq!(h("int16-sparse-nodata").nodata, 256);
    let zero = h("int16-sparse-zero");
    assert_eq!((zero.nodata, zero.field.at(0, 29)), (0, 0.0));
}

/// A copy of `int16-strips.tif` with its ModelPixelScale set to `cell` metres.
fn with_pixel_scale(cell: f64) -> Vec<u8> {
    let mut b = std::fs::read(dir().join("int16-strips.tif")).unwrap();
    let u16_at = |b: &[u8], i: usize| u16::from_le_bytes([b[i], b[i + 1]]) as usize;
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap()) as usize;
    let ifd = u32_at(&b, 4);
    for e in 0..u16_at(&b, ifd) {
        let at = ifd + 2 + 12 * e;
        if u16_at(&b, at) == 33550 {
            let v = u32_at(&b, at + 8);
            b[v..v + 8].copy_from_slice(&cell.to_le_bytes());
            b[v + 8..v + 16].copy_from_slice(&cell.to_le_bytes());
        }
    }
    b
}

#[test]
fn causes_are_named_in_the_maps_terms() {
    let e = read("corrupt-tag-count.tif").unwrap_err();
    assert!(
        e.contains("StripByteCounts tag (279) declares 2147483648 values"),
        "{e}"
    );
    let e = parse_geotiff(&with_pixel_scale(50_000.0), MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("the GeoTIFF spans 1950000 × 1450000 m"), "{e}");
    let e = parse_geotiff(&with_pixel_scale(2e5), MAX_GRID_SIDE, "").unwrap_err();
    assert!(
        e.contains("the GeoTIFF's pixels are 200000 × 200000 m, out of range"),
        "{e}"
    );
    let e = parse_geotiff(&with_pixel_scale(1e-4), MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("out of range"), "{e}");
    // The same file at 20 km pixels reads (780 km across).
    assert!(parse_geotiff(&with_pixel_scale(20_000.0), MAX_GRID_SIDE, "").is_ok());
}

#[test]
fn nodata_cells_are_filled_from_their_neighbours() {
    let r = read("int16-nodata.tif").unwrap();
    assert_eq!(r.nodata, 8);
    let full = read("int16-strips.tif").unwrap();
    // The filled cells lie between the valid heights around them; the rest is untouched.
    let g = asc("int16-nodata.asc");
    for (row, values) in g.rows.iter().enumerate() {
        let iy = g.h - 1 - row;
        for (ix, &v) in values.iter().enumerate() {
            let got = r.field.at(ix, iy);
            if Some(v) == g.nodata {
                assert!((200.0..1200.0).contains(&got), "{ix},{iy}: {got}");
                assert!(
                    (got - full.field.at(ix, iy)).abs() < 120.0,
                    "{ix},{iy}: {got}"
                );
            } else {
                assert_eq!(got, v);
            }
        }
    }
    // Deterministic: the same bytes, the same fill.
    assert_eq!(read("int16-nodata.tif").unwrap(), r);
}

#[test]
fn unusable_rasters_are_refused_with_one_line() {
    for (name, needle) in [
        ("rotated.tif", "rotated or sheared"),
        ("two-bands.tif", "2 bands"),
        ("complex.tif", "unsupported sample type"),
        ("plain.tif", "no georeferencing"),
        ("gcp-only.tif", "ground control points; warp it"),
    ] {
        let e = read(name).unwrap_err();
        assert!(e.contains(needle), "{name}: {e}");
        assert!(!e.contains('\n'), "{name}: {e}");
    }
    // A TIFF cut inside its header is truncated, not without a byte-order mark.
    let e = parse_geotiff(b"II*\0\x08\0", MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("truncated TIFF: 6 bytes"), "{e}");
    assert!(parse_geotiff(b"GIF89a..", MAX_GRID_SIDE, "")
        .unwrap_err()
        .contains("no TIFF byte-order mark"));
    let bytes = std::fs::read(dir().join("int16-strips.tif")).unwrap();
    let e = parse_geotiff(&bytes, 32, " (hint)").unwrap_err();
    assert!(e.contains("width 40 exceeds the limit of 32 (hint)"), "{e}");
}

/// GDAL's side files: an external mask (`.tif.msk`), and nodata, scale and offset in a PAM
/// sidecar (`.tif.aux.xml`), each with GDAL's reading of it.
const SIDECARS: [&str; 3] = [
    "int16-external-mask",
    "int16-pam-nodata",
    "int16-pam-scale-offset",
];

#[test]
fn side_files_are_read_as_gdal_reads_them() {
    for name in SIDECARS {
        compare_with_gdal(name, 1.0);
    }
    let tif = |n: &str| format!("{n}.tif");
    // Without its side files each reads otherwise: nothing masked, -9999 m heights, raw
    // samples.
    let (with, without) = (
        read(&tif("int16-external-mask")).unwrap(),
        read_bytes(&tif("int16-external-mask")).unwrap(),
    );
    assert_eq!((with.nodata, without.nodata), (8, 0));
    let (with, without) = (
        read(&tif("int16-pam-nodata")).unwrap(),
        read_bytes(&tif("int16-pam-nodata")).unwrap(),
    );
    assert_eq!((with.nodata, without.nodata), (8, 0));
    assert!(without.field.samples.contains(&-9999.0));
    let (with, without) = (
        read(&tif("int16-pam-scale-offset")).unwrap(),
        read_bytes(&tif("int16-pam-scale-offset")).unwrap(),
    );
    assert_eq!((with.heights.scale, with.heights.offset), (0.5, 100.0));
    for (a, b) in with.field.samples.iter().zip(&without.field.samples) {
        assert_eq!(*a, b * 0.5 + 100.0);
    }
    // The TIFF's own scale wins over the PAM's, as in GDAL.
    let t = tempfile::tempdir().unwrap();
    let own = t.path().join("own.tif");
    std::fs::copy(dir().join("int16-scale-offset.tif"), &own).unwrap();
    std::fs::write(
        t.path().join("own.tif.aux.xml"),
        r#"<PAMDataset><PAMRasterBand band="1"><Scale>3</Scale><Offset>7</Offset></PAMRasterBand></PAMDataset>"#,
    )
    .unwrap();
    let r = read_geotiff(&own, MAX_GRID_SIDE, "").unwrap();
    assert_eq!((r.heights.scale, r.heights.offset), (0.5, 100.0));
    // A mask file beside another raster of its size masks it; one that is not a TIFF is
    // refused with one line naming it.
    let m = t.path().join("m.tif");
    std::fs::copy(dir().join("int16-strips.tif"), &m).unwrap();
    let msk = t.path().join("m.tif.msk");
    std::fs::copy(dir().join("int16-external-mask.tif.msk"), &msk).unwrap();
    assert_eq!(read_geotiff(&m, MAX_GRID_SIDE, "").unwrap().nodata, 8);
    std::fs::write(&msk, b"not a tiff").unwrap();
    let e = read_geotiff(&m, MAX_GRID_SIDE, "").unwrap_err();
    assert!(e.contains("m.tif.msk") && !e.contains('\n'), "{e}");
}

/// Flips every byte of each readable fixture in turn (at a stride) and truncates it at
/// many lengths: each variant is refused with one line or read into a consistent grid.
#[test]
fn flipped_and_truncated_files_never_panic() {
    let names = READABLE
        .into_iter()
        .chain(HEIGHTS_AS_GDAL.into_iter().map(|(n, _)| n))
        .chain(["corrupt-tag-count"]);
    for name in names {
        let bytes = std::fs::read(dir().join(format!("{name}.tif"))).unwrap();
        let check = |data: &[u8], what: &str| match parse_geotiff(data, MAX_GRID_SIDE, "") {
            Ok(r) => {
                assert_eq!(
                    r.field.samples.len(),
                    r.field.w * r.field.h,
                    "{name} {what}"
                );
                assert!(
                    r.field.samples.iter().all(|v| v.is_finite()),
                    "{name} {what}"
                );
            }
            Err(e) => assert!(!e.contains('\n'), "{name} {what}: {e}"),
        };
        for cut in (0..bytes.len()).step_by(37) {
            check(&bytes[..cut], &format!("cut at {cut}"));
        }
        let stride = if bytes.len() > 3000 { 7 } else { 3 };
        for i in (0..bytes.len()).step_by(stride) {
            let mut b = bytes.clone();
            b[i] ^= 0xff;
            check(&b, &format!("byte {i} flipped"));
        }
    }
}

fn scenario(name: &str) -> ScenarioConfig {
    ScenarioConfig {
        landscape: dir().join(name).display().to_string(),
        ..ScenarioConfig::default()
    }
}

#[test]
fn a_geotiff_world_is_in_metres() {
    let w = World::build(
        &scenario("float32-deflate-pred3-tiled.tif"),
        true,
        Weights::default(),
    )
    .unwrap();
    assert_eq!((w.params.grid_w, w.params.grid_h), (40, 30));
    assert_eq!((w.params.cell_x, w.params.cell_y), (30_000, 30_000));
    assert_eq!((w.params.domain_x, w.params.domain_y), (1_170_000, 870_000));
    let g = asc("float32-deflate-pred3-tiled.asc");
    let lo = g
        .rows
        .iter()
        .flatten()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let hi = g
        .rows
        .iter()
        .flatten()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(w.min_height, (lo * 1000.0).round() as i32);
    assert_eq!(w.max_height, (hi * 1000.0).round() as i32);
    assert_eq!(w.config.goal, Some(Goal::Lowest));
    let m = w.map.as_ref().unwrap();
    assert_eq!(m.crs.as_deref(), Some("EPSG:32611"));
    assert_eq!(m.origin, Some([500_015.0, 3_999_115.0]));
    // The resolved scenario builds the same world again.
    let again = World::build(&w.config, true, Weights::default()).unwrap();
    assert_eq!(again.params, w.params);
    assert_eq!(again.heights, w.heights);
}

#[test]
fn keys_contradicting_a_geotiff_are_refused() {
    for (cfg, needle) in [
        (
            ScenarioConfig {
                extent: Some([100.0, 100.0]),
                ..scenario("int16-strips.tif")
            },
            "extent contradicts the GeoTIFF int16-strips.tif",
        ),
        (
            ScenarioConfig {
                cell_size: Some(10.0),
                height_scale: Some(2.0),
                ..scenario("int16-strips.tif")
            },
            "cell_size and height_scale contradict",
        ),
        (
            ScenarioConfig {
                vertical_scale: Some(2.0),
                ..scenario("int16-strips.tif")
            },
            "vertical_scale contradicts",
        ),
    ] {
        let e = World::build(&cfg, true, Weights::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{e}");
    }
}

#[test]
fn max_side_resamples_keeping_the_extent() {
    let cfg = ScenarioConfig {
        max_side: Some(20),
        ..scenario("int16-strips.tif")
    };
    let w = World::build(&cfg, true, Weights::default()).unwrap();
    assert_eq!((w.params.grid_w, w.params.grid_h), (20, 15));
    // 1170 m over 19 spaces: 61.579 m cells (to the mm).
    assert_eq!(w.params.cell_x, 61_579);
    assert_eq!(w.params.domain_x, 61_579 * 19);
    assert_eq!(w.map.as_ref().unwrap().file_size, [40, 30]);
    let small = ScenarioConfig {
        max_side: Some(1),
        ..scenario("int16-strips.tif")
    };
    let e = World::build(&small, true, Weights::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("max_side = 1"), "{e}");
}

/// Nodata in the samples' own type, as GDAL compares it: a Float32 nodata of −9999.9 (not
/// a float) marks the cells its writer stored as the float nearest −9999.9, as does
/// Float32's lowest value; a fractional nodata on Int16 samples matches none of them, and
/// says so.
#[test]
fn nodata_is_compared_in_the_samples_type() {
    let r = read("float32-nodata-fraction.tif").unwrap();
    assert_eq!(r.nodata, 8);
    assert!(
        r.field.samples.iter().all(|v| *v > 200.0),
        "no nodata read as a height"
    );
    assert_eq!(r.nodata_unmatched, None);
    // The same on Float64 samples, and from a PAM sidecar's nodata on Float32 ones.
    for name in [
        "float64-nodata-fraction.tif",
        "float32-pam-nodata-fraction.tif",
    ] {
        let r = read(name).unwrap();
        assert_eq!(r.nodata, 8, "{name}");
        assert!(r.field.samples.iter().all(|v| *v > 200.0), "{name}");
    }
    let r = read("float32-nodata-lowest.tif").unwrap();
    assert_eq!(r.nodata, 8);
    let r = read("int16-nodata-fraction.tif").unwrap();
    assert_eq!(r.nodata, 0);
    assert_eq!(r.nodata_unmatched, Some("a fraction"));
    use immunooptidrone::world::geotiff_meta::nodata_in_type;
    let t = nodata_in_type(-9999.9, 32, 3);
    assert_eq!(t.matches, Some(f64::from(-9999.9f32)));
    assert_eq!(nodata_in_type(-9999.9, 64, 3).matches, Some(-9999.9));
    assert_eq!(
        nodata_in_type(40000.0, 16, 2).unmatched,
        Some("beyond the range of its type")
    );
    assert_eq!(nodata_in_type(40000.0, 16, 2).fill, 32767.0);
    assert_eq!(nodata_in_type(-1.0, 16, 1).matches, None);
    assert_eq!(nodata_in_type(65535.0, 16, 1).matches, Some(65535.0));
    assert_eq!(nodata_in_type(0.5, 8, 1).fill, 1.0);
    // GDAL's tolerance on floating-point samples (GDALNoDataMaskBand's ARE_REAL_EQUAL):
    // within about 4.8e-7 relative, measured on GDAL 3.6.2 at 4e-7 (masked) and 5e-7 (not).
    let f64_nodata = nodata_in_type(-9999.9, 64, 3);
    assert!(f64_nodata.is_nodata(-9999.9 * (1.0 + 4e-7)));
    assert!(!f64_nodata.is_nodata(-9999.9 * (1.0 + 5e-7)));
    assert!(f64_nodata.is_nodata(f64::from(-9999.9f32)));
    let f32_nodata = nodata_in_type(-9999.9, 32, 3);
    assert!(f32_nodata.is_nodata(f64::from((-9999.9f64 * (1.0 + 4e-7)) as f32)));
    assert!(!f32_nodata.is_nodata(f64::from((-9999.9f64 * (1.0 + 5e-7)) as f32)));
    assert!(!nodata_in_type(-9999.0, 16, 2).is_nodata(-9998.0));
    assert!(nodata_in_type(-9999.0, 16, 2).is_nodata(-9999.0));
}

/// GDAL ranks a PAM sidecar's nodata above the TIFF's own: with the sidecar's 1234 (no
/// cell holds it), the cells that hold the TIFF's −9999 are heights, sample for sample as
/// GDAL reads them; without the sidecar they are nodata again.
#[test]
fn a_pam_nodata_wins_over_the_tiff_s_own() {
    let (r, _) = compare_with_gdal("int16-pam-over-tiff-nodata", 1.0);
    assert_eq!(r.nodata, 0);
    assert_eq!(r.field.at(0, 29), -9999.0);
    assert_eq!(
        read_bytes("int16-pam-over-tiff-nodata.tif").unwrap().nodata,
        8
    );
}

/// Tiles of any size the file allows: GDAL's 4096 × 4096 tiles on a 40 × 30 image, read
/// sample for sample as GDAL reads them (kept out of the flip-and-cut test, where each
/// variant would decode a 32 MiB tile).
#[test]
fn tiles_larger_than_the_image_are_read() {
    let (r, _) = compare_with_gdal("int16-tiles4096", 1.0);
    assert_eq!((r.field.w, r.field.h), (40, 30));
}

/// Georeferencing from side files, in GDAL's order: a PAM GeoTransform wins over the TIFF's
/// own (the map moved 100 km and its cells 25 m), and a world file is read where neither
/// georeferences the image; each read sample for sample, origin included, as GDAL reads
/// it. Where the TIFF has its own georeferencing the world file is not read.
#[test]
fn side_file_georeferencing_is_ranked_as_gdal_ranks_it() {
    let (r, _) = compare_with_gdal("int16-pam-geotransform", 1.0);
    assert_eq!(r.georef.cell, [25.0, 25.0]);
    assert_eq!(
        read_bytes("int16-pam-geotransform.tif")
            .unwrap()
            .georef
            .cell,
        [30.0, 30.0]
    );
    let (r, _) = compare_with_gdal("int16-world-file", 1.0);
    assert_eq!(r.georef.cell, [30.0, 30.0]);
    let e = read_bytes("int16-world-file.tif").unwrap_err();
    assert!(e.contains("no georeferencing"), "{e}");
    // A world file beside a georeferenced TIFF loses to the TIFF's tags.
    let t = tempfile::tempdir().unwrap();
    let own = t.path().join("own.tif");
    std::fs::copy(dir().join("int16-strips.tif"), &own).unwrap();
    std::fs::write(t.path().join("own.tfw"), "5\n0\n0\n-5\n100\n200\n").unwrap();
    let r = read_geotiff(&own, MAX_GRID_SIDE, "").unwrap();
    assert_eq!(r.georef.cell, [30.0, 30.0]);
    // A world file that is not six numbers is refused with one line naming it.
    let bare = t.path().join("bare.tif");
    std::fs::copy(dir().join("int16-world-file.tif"), &bare).unwrap();
    std::fs::write(t.path().join("bare.tfw"), "30\n0\n0\n").unwrap();
    let e = read_geotiff(&bare, MAX_GRID_SIDE, "").unwrap_err();
    assert!(
        e.contains("bare.tfw") && e.contains("six numbers") && !e.contains('\n'),
        "{e}"
    );
}

/// Random valid GeoTIFFs written by the `tiff` crate's encoder, read by the loader and by
/// the crate's own `read_image`, sample for sample. The variants the encoder can write:
/// Byte, Int8, UInt16, Int16, UInt32, Int32, Float32 and Float64 samples; uncompressed,
/// LZW, deflate or PackBits; predictor 1, or 2 on integers (it writes no predictor 3);
/// any rows per strip (it writes no tiles); classic TIFF or BigTIFF; little-endian.
/// GDAL's fixtures above cover what it cannot write (tiles, predictor 3, big-endian,
/// masks, sparse chunks).
mod encoder {
    use std::io::Cursor;

    use immunooptidrone::world::geotiff::parse_geotiff;
    use immunooptidrone::world::landscape::MAX_GRID_SIDE;
    use proptest::prelude::*;
    use tiff::decoder::{Decoder, DecodingResult};
    use tiff::encoder::colortype::{self, ColorType};
    use tiff::encoder::compression::DeflateLevel;
    use tiff::encoder::{Compression, TiffEncoder, TiffKind, TiffValue};
    use tiff::tags::{Predictor, Tag};

    #[derive(Clone, Copy, Debug)]
    enum Kind {
        U8,
        I8,
        U16,
        I16,
        U32,
        I32,
        F32,
        F64,
    }

    /// The file: `w` × `h` samples (`data`, rows north first), georeferenced as 30 m cells
    /// in UTM 11N.
    fn write<K: TiffKind, C: ColorType>(
        mut e: TiffEncoder<&mut Cursor<Vec<u8>>, K>,
        (w, h, rows): (u32, u32, u32),
        data: &[C::Inner],
    ) where
        [C::Inner]: TiffValue,
    {
        let mut image = e.new_image::<C>(w, h).unwrap();
        image.rows_per_strip(rows).unwrap();
        let d = image.encoder();
        d.write_tag(Tag::ModelPixelScaleTag, &[30.0f64, 30.0, 0.0][..])
            .unwrap();
        d.write_tag(
            Tag::ModelTiepointTag,
            &[0.0f64, 0.0, 0.0, 500_000.0, 4_000_000.0, 0.0][..],
        )
        .unwrap();
        let keys: [u16; 16] = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32611];
        d.write_tag(Tag::GeoKeyDirectoryTag, &keys[..]).unwrap();
        image.write_data(data).unwrap();
    }

    fn file<C: ColorType>(
        data: &[C::Inner],
        size: (u32, u32, u32),
        compression: Compression,
        predictor: Predictor,
        big: bool,
    ) -> Vec<u8>
    where
        [C::Inner]: TiffValue,
    {
        let mut out = Cursor::new(Vec::new());
        if big {
            let e = TiffEncoder::new_big(&mut out).unwrap();
            write::<_, C>(
                e.with_compression(compression).with_predictor(predictor),
                size,
                data,
            );
        } else {
            let e = TiffEncoder::new(&mut out).unwrap();
            write::<_, C>(
                e.with_compression(compression).with_predictor(predictor),
                size,
                data,
            );
        }
        out.into_inner()
    }

    fn crate_samples(bytes: &[u8]) -> Vec<f64> {
        let mut d = Decoder::new(Cursor::new(bytes)).unwrap();
        match d.read_image().unwrap() {
            DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
            DecodingResult::F64(v) => v,
            other => panic!("unexpected {:?}", std::mem::discriminant(&other)),
        }
    }

    fn kinds() -> impl Strategy<Value = Kind> {
        prop_oneof![
            Just(Kind::U8),
            Just(Kind::I8),
            Just(Kind::U16),
            Just(Kind::I16),
            Just(Kind::U32),
            Just(Kind::I32),
            Just(Kind::F32),
            Just(Kind::F64),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn encoder_files_read_as_the_crate_reads_them(
            kind in kinds(),
            (w, h) in (2u32..24, 2u32..24),
            rows_frac in 0.0f64..1.0,
            compression in 0u8..4,
            horizontal in any::<bool>(),
            big in any::<bool>(),
            unit in proptest::collection::vec(0.0f64..1.0, 24 * 24),
        ) {
            let n = (w * h) as usize;
            let rows = 1 + (rows_frac * f64::from(h - 1)) as u32;
            let compression = match compression {
                0 => Compression::Uncompressed,
                1 => Compression::Lzw,
                2 => Compression::Deflate(DeflateLevel::Fast),
                _ => Compression::Packbits,
            };
            let float = matches!(kind, Kind::F32 | Kind::F64);
            let predictor = if horizontal && !float { Predictor::Horizontal } else { Predictor::None };
            // Values across each type's range (within ±100 km for the wide ones).
            let at = |lo: f64, hi: f64| unit[..n].iter().map(move |u| lo + u * (hi - lo));
            let size = (w, h, rows);
            let bytes = match kind {
                Kind::U8 => file::<colortype::Gray8>(&at(0.0, 255.99).map(|v| v as u8).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::I8 => file::<colortype::GrayI8>(&at(-128.0, 127.99).map(|v| v.floor() as i8).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::U16 => file::<colortype::Gray16>(&at(0.0, 65535.99).map(|v| v as u16).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::I16 => file::<colortype::GrayI16>(&at(-32768.0, 32767.99).map(|v| v.floor() as i16).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::U32 => file::<colortype::Gray32>(&at(0.0, 99_999.0).map(|v| v as u32).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::I32 => file::<colortype::GrayI32>(&at(-99_999.0, 99_999.0).map(|v| v as i32).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::F32 => file::<colortype::Gray32Float>(&at(-9_000.0, 9_000.0).map(|v| v as f32).collect::<Vec<_>>(), size, compression, predictor, big),
                Kind::F64 => file::<colortype::Gray64Float>(&at(-9_000.0, 9_000.0).collect::<Vec<_>>(), size, compression, predictor, big),
            };
            let want = crate_samples(&bytes);
            let r = parse_geotiff(&bytes, MAX_GRID_SIDE, "").map_err(TestCaseError::fail)?;
            prop_assert_eq!((r.field.w, r.field.h), (w as usize, h as usize));
            prop_assert_eq!(r.nodata, 0);
            prop_assert_eq!(r.georef.cell, [30.0, 30.0]);
            for row in 0..h as usize {
                for col in 0..w as usize {
                    // The loader's row 0 is the south; the file's the north.
                    let got = r.field.at(col, h as usize - 1 - row);
                    prop_assert_eq!(got, want[row * w as usize + col], "{:?} at column {}, row {}", kind, col, row);
                }
            }
        }
    }
}
