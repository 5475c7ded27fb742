//! Real terrain and real controllers from the command line: `inspect` on GeoTIFF, PNG and
//! CSV maps, search and rescue on a GeoTIFF with `run --start --target`, `fly` giving a
//! run's best fitness exactly, its trajectory and picture, the honest printout, and the
//! refusals (one line, non-zero exit, never a panic).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/maps")
        .join(name)
        .display()
        .to_string()
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(out)).unwrap()
}

/// Asserts a clean failure: non-zero exit, no panic, one `error:` line on stderr.
fn assert_refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
}

#[test]
fn inspect_reports_metres_crs_and_origin() {
    let v = json(&run(&[
        "inspect",
        "--json",
        &fixture("geotiff/int16-nodata.tif"),
    ]));
    assert_eq!(v["width"], 40);
    assert_eq!(v["height"], 30);
    assert_eq!(v["extent"], serde_json::json!([1170.0, 870.0]));
    assert_eq!(v["nodata"], 8);
    assert_eq!(v["crs"], "EPSG:32611");
    assert_eq!(v["origin"], serde_json::json!([500015.0, 3999115.0]));
    assert_eq!(v["fits_gpu"], true);
    let lo = v["min_height"].as_f64().unwrap();
    let hi = v["max_height"].as_f64().unwrap();
    assert!(
        lo > 200.0 && lo < 300.0 && hi > 1000.0 && hi < 1200.0,
        "{lo} {hi}"
    );

    // A 16-bit PNG of grey levels read as metres: height_offset + height_scale × grey.
    let v = json(&run(&[
        "inspect",
        "--json",
        "--height-scale",
        "0.01",
        "--height-offset",
        "100",
        "--cell-size",
        "30",
        &fixture("dunes16.png"),
    ]));
    assert_eq!(v["crs"], serde_json::Value::Null);
    assert_eq!(v["origin"], serde_json::Value::Null);
    assert_eq!(v["extent"], serde_json::json!([47.0 * 30.0, 63.0 * 30.0]));
    // Its grey levels run from 9830 to 54410.
    assert_eq!(v["min_height"].as_f64().unwrap(), 198.3);
    assert_eq!(v["max_height"].as_f64().unwrap(), 644.1);

    let text = ok(&run(&["inspect", &fixture("geotiff/geographic.tif")]));
    assert!(text.contains("crs: EPSG:4326 (geographic"), "{text}");
    assert!(
        text.contains("geographic.tif (GeoTIFF elevation model)"),
        "{text}"
    );
}

#[test]
fn inspect_reports_the_scale_offset_and_unit_it_applied() {
    let v = json(&run(&[
        "inspect",
        "--json",
        &fixture("geotiff/int16-scale-offset.tif"),
    ]));
    assert_eq!(
        (v["scale"].as_f64(), v["offset"].as_f64()),
        (Some(0.5), Some(100.0))
    );
    assert_eq!(v["vertical_unit"], serde_json::Value::Null);
    assert_eq!(v["metres_per_unit"].as_f64(), Some(1.0));
    // int16-strips's 264 … 1105, as GDAL gives them: × 0.5 + 100.
    assert_eq!(v["min_height"].as_f64(), Some(232.0));
    assert_eq!(v["max_height"].as_f64(), Some(652.5));
    let v = json(&run(&[
        "inspect",
        "--json",
        &fixture("geotiff/float32-feet-vertical-crs.tif"),
    ]));
    assert_eq!(v["vertical_unit"], "US survey foot");
    // The US survey foot as the EPSG registry (proj.db) gives it, a ulp above 1200 / 3937.
    assert_eq!(v["metres_per_unit"].as_f64(), Some(0.30480060960121924));
    let text = ok(&run(&[
        "inspect",
        &fixture("geotiff/float32-feet-unit.tif"),
    ]));
    assert!(
        text.contains("vertical: samples × 1 + 0 (the band's scale and offset), unit ft (band unit), 0.3048 m each"),
        "{text}"
    );
    let v = json(&run(&["inspect", "--json", &fixture("dunes16.png")]));
    assert_eq!(v["scale"], serde_json::Value::Null);
    // An oversize map names the flag at hand and the config key.
    let huge = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz/geotiff/huge-width.tif");
    let out = run(&["inspect", huge.to_str().unwrap()]);
    assert_refused(&out, "inspect --max-side");
    assert_refused(&out, "[scenario] max_side");
}

#[test]
fn unusable_maps_are_refused_with_one_line() {
    assert_refused(
        &run(&["inspect", &fixture("geotiff/rotated.tif")]),
        "rotated or sheared",
    );
    assert_refused(
        &run(&["inspect", &fixture("geotiff/two-bands.tif")]),
        "2 bands",
    );
    assert_refused(
        &run(&["inspect", &fixture("geotiff/complex.tif")]),
        "unsupported sample type",
    );
    let huge = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz/geotiff/huge-width.tif");
    assert_refused(
        &run(&["inspect", huge.to_str().unwrap()]),
        "width 100000 exceeds the limit of 8192; set [scenario] max_side",
    );
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.tif");
    let bytes = std::fs::read(fixture("geotiff/float32-deflate-pred3-tiled.tif")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = run(&["inspect", cut.to_str().unwrap()]);
    assert_refused(&out, "cut.tif");
    assert_refused(
        &run(&[
            "inspect",
            "--cell-size",
            "30",
            &fixture("geotiff/int16-strips.tif"),
        ]),
        "cell_size contradicts the GeoTIFF",
    );
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        format!(
            "[scenario]\nlandscape = \"{}\"\nextent = [100.0, 100.0]\n",
            fixture("geotiff/int16-strips.tif")
        ),
    )
    .unwrap();
    assert_refused(
        &run(&[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--generations",
            "1",
        ]),
        "extent contradicts the GeoTIFF int16-strips.tif",
    );
    assert_refused(
        &run(&[
            "run",
            "--landscape",
            &fixture("geotiff/int16-strips.tif"),
            "--target",
            "2000,10",
            "--generations",
            "1",
        ]),
        "target [2000, 10] lies off the map",
    );
    assert_refused(
        &run(&[
            "run",
            "--landscape",
            &fixture("geotiff/int16-strips.tif"),
            "--start",
            "10,-5",
            "--generations",
            "1",
        ]),
        "start [10, -5] lies off the map",
    );
    let e = run(&["run", "--start", "10;5", "--generations", "1"]);
    assert!(!e.status.success());
    assert!(String::from_utf8_lossy(&e.stderr).contains("is not X,Y"));
    assert_refused(&run(&["fly", "Iabcd"]), "give the head length with --head");
}

fn small_run(dir: &Path, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let out_dir = dir.join("run");
    let mut args = vec![
        "run",
        "--generations",
        "3",
        "--population",
        "12",
        "--backend",
        "cpu",
        "--no-plots",
        "--quiet",
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let summary = json(&run(&args));
    (out_dir, summary)
}

#[test]
fn flying_a_runs_best_gives_its_fitness_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let map = fixture("geotiff/float32-deflate-pred3-tiled.tif");
    let (run_dir, summary) = small_run(
        dir.path(),
        &[
            "--landscape",
            &map,
            "--start",
            "150,120",
            "--target",
            "900,650",
        ],
    );
    assert!(summary["landscape"].as_str().unwrap().ends_with(".tif"));
    let config = run_dir.join("config.toml");
    let best = run_dir.join("best.kexpr");
    let v = json(&run(&[
        "fly",
        "--config",
        config.to_str().unwrap(),
        "--json",
        best.to_str().unwrap(),
    ]));
    let drones = v["drones"].as_array().unwrap();
    assert_eq!(drones.len(), 1);
    assert_eq!(drones[0]["fitness"], summary["best_ever"]);
    assert_eq!(drones[0]["components"], summary["best_components"]);
    assert_eq!(drones[0]["end"], summary["best_end"]);
    assert_eq!(drones[0]["position"], summary["best_position"]);

    // The same on the default search-and-rescue terrain, with clonal selection.
    let dir2 = tempfile::tempdir().unwrap();
    let (run2, summary2) = small_run(dir2.path(), &["--algorithm", "clonal"]);
    let v = json(&run(&[
        "fly",
        "--config",
        run2.join("config.toml").to_str().unwrap(),
        "--json",
        run2.join("best.kexpr").to_str().unwrap(),
    ]));
    assert_eq!(v["drones"][0]["fitness"], summary2["best_ever"]);
}

#[test]
fn fly_writes_the_trajectory_and_the_picture() {
    let dir = tempfile::tempdir().unwrap();
    let map = fixture("geotiff/int16-strips.tif");
    let (run_dir, _) = small_run(dir.path(), &["--landscape", &map, "--target", "800,600"]);
    let traj = dir.path().join("t.csv");
    let pic = dir.path().join("p.png");
    let top = run_dir.join("top.kexpr");
    let v = json(&run(&[
        "fly",
        "--config",
        run_dir.join("config.toml").to_str().unwrap(),
        "--json",
        "--trajectory",
        traj.to_str().unwrap(),
        "--picture",
        pic.to_str().unwrap(),
        top.to_str().unwrap(),
    ]));
    let drones = v["drones"].as_array().unwrap();
    let kexprs = std::fs::read_to_string(&top).unwrap();
    assert_eq!(drones.len(), kexprs.lines().count());
    let text = std::fs::read_to_string(&traj).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "drone,cycle,x,y,z,heading,speed,power,integrity,actions,ground,above_ground"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let total: u64 = drones
        .iter()
        .map(|d| d["components"]["cycles"].as_f64().unwrap() as u64 + 1)
        .sum();
    assert_eq!(rows.len() as u64, total);
    // Cycle 0 is the start, with no actions; the last row of each drone is where it ended.
    let start: Vec<&Vec<&str>> = rows.iter().filter(|r| r[1] == "0").collect();
    assert_eq!(start.len(), drones.len());
    for r in &start {
        // The default start: a fifth of the way across the 1170 × 870 m map.
        assert_eq!(r[2..4], ["234", "174"][..], "{r:?}");
        assert_eq!(r[9], "", "{r:?}");
    }
    for (d, drone) in drones.iter().enumerate() {
        let last = rows.iter().rfind(|r| r[0] == (d + 1).to_string()).unwrap();
        let pos = drone["position"].as_array().unwrap();
        for k in 0..3 {
            assert_eq!(
                last[2 + k].parse::<f64>().unwrap(),
                pos[k].as_f64().unwrap()
            );
        }
    }
    assert!(rows.iter().any(|r| !r[9].is_empty()), "no actions recorded");
    // The ground below each position, and the height above it.
    for r in &rows {
        assert_eq!(r.len(), 12, "{r:?}");
        let f = |k: usize| r[k].parse::<f64>().unwrap();
        assert!((f(10) + f(11) - f(4)).abs() < 1e-6, "{r:?}");
    }
    let grounds: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[10]).collect();
    assert!(
        grounds.len() > 1,
        "the ground below never changed: {grounds:?}"
    );
    let names = [
        "ascend",
        "descend",
        "rotate left",
        "rotate right",
        "accelerate",
        "decelerate",
        "face the heat source",
        "face the moving object",
    ];
    for r in &rows {
        for a in r[9].split(';').filter(|a| !a.is_empty()) {
            assert!(names.contains(&a), "{a}");
        }
    }
    let png = std::fs::read(&pic).unwrap();
    assert!(png.starts_with(b"\x89PNG"));

    // Text output: one line per drone, the formula with the run's weights.
    let text = ok(&run(&[
        "fly",
        "--config",
        run_dir.join("config.toml").to_str().unwrap(),
        run_dir.join("best.kexpr").to_str().unwrap(),
    ]));
    assert!(text.contains("drone 1: fitness "), "{text}");
    assert!(text.contains("m from the target + 2 × "), "{text}");
}

#[test]
fn the_printed_formula_uses_the_runs_weights() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&[
        "run",
        "--landscape",
        "rastrigin",
        "--algorithm",
        "clonal",
        "--generations",
        "1",
        "--population",
        "8",
        "--backend",
        "cpu",
        "--no-plots",
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    let text = ok(&out);
    let line = text.lines().find(|l| l.starts_with("best drone:")).unwrap();
    assert!(line.contains("10 × "), "{line}");
    assert!(line.contains("m above the lowest point"), "{line}");
    assert!(!line.contains("power"), "{line}");
    assert!(!line.contains("cycles"), "{line}");
}
