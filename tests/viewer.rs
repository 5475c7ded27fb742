//! The 3-D flight viewer (`flights.html`) in a real browser: the default run writes one,
//! headless Chromium opens it from `file://` with WebGL (SwiftShader) and draws the
//! terrain and the flights with no script error; `fly --html` holds the same points as
//! `fly --trajectory`; `plot` rewrites the page `run` wrote.
//!
//! Browser policy, as for the GPU suites' lavapipe: where no Chromium is found
//! (`chromium` or `chromium-browser` on `PATH`, or the path in `CHROMIUM`), a browser test
//! fails when the environment variable `CI` is set, and otherwise prints one line,
//! `skipping: no chromium`, and passes. (`apt-get install -y chromium` on Debian.)

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Chromium's path, or `None` after the policy's line.
fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("CHROMIUM").map(PathBuf::from).or_else(|| {
        let path = std::env::var_os("PATH")?;
        std::env::split_paths(&path)
            .flat_map(|d| [d.join("chromium"), d.join("chromium-browser")])
            .find(|p| p.is_file())
    });
    if found.is_none() {
        if std::env::var_os("CI").is_some() {
            panic!("no chromium (apt-get install -y chromium), and CI is set");
        }
        let _ = writeln!(std::io::stderr(), "skipping: no chromium");
    }
    found
}

/// What the browser made of a page: the DOM after its scripts ran, and a screenshot.
struct Rendered {
    dom: String,
    shot: image::RgbImage,
}

impl Rendered {
    /// The text of the element with `id` (the page's status spans hold no markup).
    fn text(&self, id: &str) -> &str {
        let open = format!("id=\"{id}\">");
        let at = self
            .dom
            .find(&open)
            .unwrap_or_else(|| panic!("no #{id} in the DOM"))
            + open.len();
        let end = at + self.dom[at..].find('<').expect("the element's end");
        &self.dom[at..end]
    }

    /// Asserts that the page found WebGL, drew, and met no script error.
    fn assert_drawn(&self) {
        assert_eq!(
            self.text("v-webgl"),
            "yes",
            "the page found no WebGL context"
        );
        assert_eq!(self.text("v-errors"), "", "script errors");
        assert_eq!(
            self.text("v-plotted"),
            "yes",
            "plotly did not finish drawing"
        );
    }

    /// The flights plotly drew: their number of points, in order.
    fn drawn_points(&self) -> Vec<usize> {
        let t = self.text("v-flights");
        let (n, rest) = t.split_once(" (points ").expect("count and points");
        let points: Vec<usize> = rest
            .trim_end_matches(')')
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().expect("a count"))
            .collect();
        assert_eq!(n.parse::<usize>().unwrap(), points.len());
        points
    }
}

/// Opens `page` in headless Chromium (a fresh profile in `scratch`) and returns the DOM
/// and a 1200 × 900 screenshot.
fn render(chromium: &Path, page: &Path, scratch: &Path) -> Rendered {
    let shot = scratch.join("shot.png");
    let profile = tempfile::tempdir_in(scratch).unwrap();
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--virtual-time-budget=10000",
            "--window-size=1200,900",
            "--hide-scrollbars",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    // Read stdout on a thread (the DOM is a few MB), with a deadline on the browser.
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut s).map(|_| s)
    });
    let deadline = Instant::now() + Duration::from_secs(240);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("chromium did not finish within 240 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let dom = reader.join().unwrap().expect("the DOM");
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    assert!(status.success(), "chromium failed: {stderr}");
    let shot = image::open(&shot)
        .unwrap_or_else(|e| panic!("no screenshot ({e}); chromium said: {stderr}"))
        .to_rgb8();
    Rendered { dom, shot }
}

/// What a screenshot shows: the share of pixels that differ from the page's background
/// (its commonest colour), the number of distinct colours, and the share of clearly
/// coloured pixels (channels more than 40 apart: terrain and flights, not text or grey).
fn scene_coverage(shot: &image::RgbImage) -> (f64, usize, f64) {
    let mut counts = std::collections::HashMap::new();
    let mut coloured = 0usize;
    for p in shot.pixels() {
        *counts.entry(p.0).or_insert(0usize) += 1;
        let (hi, lo) = (p.0.iter().max().unwrap(), p.0.iter().min().unwrap());
        coloured += usize::from(hi - lo > 40);
    }
    let background = counts.values().copied().max().unwrap_or(0);
    let total = (shot.width() * shot.height()) as f64;
    (
        1.0 - background as f64 / total,
        counts.len(),
        coloured as f64 / total,
    )
}

/// The page's embedded data.
fn embedded(page: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(page).unwrap();
    let open = r#"<script type="application/json" id="flight-data">"#;
    let at = text.find(open).expect("the data block") + open.len();
    let end = at + text[at..].find("</script>").expect("its end");
    serde_json::from_str(&text[at..end]).expect("the data block is JSON")
}

/// The run directories the default experiment wrote under `root/runs`.
fn default_run(root: &Path) -> (PathBuf, PathBuf) {
    ok(bin().current_dir(root).output().unwrap());
    let runs: Vec<PathBuf> = std::fs::read_dir(root.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 1, "one default run: {runs:?}");
    (runs[0].join("gep"), runs[0].join("clonal"))
}

#[test]
fn the_default_run_writes_a_viewer_that_chromium_draws() {
    let t = tempfile::tempdir().unwrap();
    let (gep, clonal) = default_run(t.path());
    for dir in [&gep, &clonal] {
        let page = dir.join("flights.html");
        let size = std::fs::metadata(&page).expect("flights.html").len();
        // plotly.js is 1.75 MB; the terrain and flights add a few hundred kB.
        assert!((1_750_000..3_000_000).contains(&size), "{size} bytes");
        let data = embedded(&page);
        assert!(!data["flights"].as_array().unwrap().is_empty());
        assert!(data["terrain"]["z"].as_array().unwrap().len() <= 256);
    }
    let Some(chromium) = chromium() else { return };
    let page = gep.join("flights.html");
    let shown = render(&chromium, &page, t.path());
    shown.assert_drawn();
    let data = embedded(&page);
    let flights = data["flights"].as_array().unwrap();
    let expected: Vec<usize> = flights
        .iter()
        .map(|f| f["x"].as_array().unwrap().len())
        .collect();
    assert_eq!(shown.drawn_points(), expected, "one trace per flight");
    // The scene: a shaded terrain covers much of the page in many colours. (Measured in
    // Chromium 156 with WebGL hidden from plotly: 0.094 of the pixels off the grey it
    // leaves, 500 colours, 0.005 coloured, for its line of text; with WebGL, the default
    // run's page gives 0.12 to 0.2, over 5000 colours and 0.06 to 0.12 coloured.)
    let (share, colours, coloured) = scene_coverage(&shown.shot);
    let _ = writeln!(
        std::io::stderr(),
        "viewer screenshot: {share:.3} of pixels off the background, {colours} colours, \
         {coloured:.3} coloured"
    );
    assert!(share > 0.1, "only {share:.3} of the pixels show the scene");
    assert!(colours > 2000, "only {colours} colours");
    assert!(
        coloured > 0.03,
        "only {coloured:.3} of the pixels are coloured"
    );
    let keep = Path::new(env!("CARGO_TARGET_TMPDIR")).join("viewer-default.png");
    shown.shot.save(&keep).unwrap();
}

/// A trajectory CSV's columns, drone by drone.
fn trajectory(csv_path: &Path) -> Vec<Vec<[f64; 6]>> {
    let mut reader = csv::Reader::from_path(csv_path).unwrap();
    let headers = reader.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).expect(name);
    let cols = ["cycle", "x", "y", "z", "power", "integrity"].map(col);
    let drone = col("drone");
    let mut out: Vec<Vec<[f64; 6]>> = Vec::new();
    for row in reader.records() {
        let row = row.unwrap();
        let d: usize = row[drone].parse().unwrap();
        if out.len() < d {
            out.resize(d, Vec::new());
        }
        out[d - 1].push(cols.map(|c| row[c].parse().unwrap()));
    }
    out
}

#[test]
fn fly_html_holds_the_trajectory_csvs_points_and_chromium_draws_them() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    ok(bin()
        .args(["run", "--quiet", "--generations", "3", "--population", "20"])
        .args(["--seed", "5", "--no-plots", "--out"])
        .arg(&out)
        .output()
        .unwrap());
    assert!(
        !out.join("flights.html").exists(),
        "--no-plots writes no viewer"
    );
    let (csv_path, page) = (t.path().join("paths.csv"), t.path().join("fly.html"));
    ok(bin()
        .arg("fly")
        .arg("--config")
        .arg(out.join("config.toml"))
        .arg(out.join("top.kexpr"))
        .arg("--trajectory")
        .arg(&csv_path)
        .arg("--html")
        .arg(&page)
        .output()
        .unwrap());
    let csv = trajectory(&csv_path);
    let data = embedded(&page);
    let flights = data["flights"].as_array().unwrap();
    // One trace per flight, identical flights once (as `fly --picture` draws them): every
    // drone of the CSV is in exactly one trace, whose points are that drone's rows.
    let mut listed: Vec<usize> = flights
        .iter()
        .flat_map(|f| f["drones"].as_array().unwrap().iter())
        .map(|d| d.as_u64().unwrap() as usize)
        .collect();
    listed.sort_unstable();
    assert_eq!(
        listed,
        (1..=csv.len()).collect::<Vec<_>>(),
        "every drone once"
    );
    for f in flights {
        let drones: Vec<usize> = f["drones"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(f["number"].as_u64(), Some(drones[0] as u64));
        for d in &drones {
            assert_eq!(
                csv[d - 1],
                csv[drones[0] - 1],
                "drone {d} flies as #{}",
                drones[0]
            );
        }
        let rows = &csv[drones[0] - 1];
        for (k, name) in ["cycle", "x", "y", "z", "power", "integrity"]
            .iter()
            .enumerate()
        {
            let page_col: Vec<f64> = f[name]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let csv_col: Vec<f64> = rows.iter().map(|r| r[k]).collect();
            assert_eq!(page_col, csv_col, "column {name}");
        }
    }
    let Some(chromium) = chromium() else { return };
    let shown = render(&chromium, &page, t.path());
    shown.assert_drawn();
    let points: Vec<usize> = flights
        .iter()
        .map(|f| csv[f["number"].as_u64().unwrap() as usize - 1].len())
        .collect();
    assert_eq!(shown.drawn_points(), points);
    // Every collision has its marker in the scene.
    let hits: usize = flights
        .iter()
        .map(|f| f["hits"].as_array().unwrap().len())
        .sum();
    assert!(hits > 0, "this run's drones collide");
    assert_eq!(shown.text("v-hits"), hits.to_string(), "collision markers");
}

#[test]
fn plot_rewrites_the_viewer_run_wrote() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    ok(bin()
        .args(["run", "--quiet", "--generations", "2", "--population", "12"])
        .args(["--algorithm", "clonal", "--seed", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap());
    let written = std::fs::read(out.join("flights.html")).expect("run writes flights.html");
    let elsewhere = t.path().join("elsewhere.html");
    let printed = ok(bin()
        .arg("plot")
        .arg(&out)
        .arg("--html")
        .arg(&elsewhere)
        .output()
        .unwrap());
    assert!(String::from_utf8_lossy(&printed.stdout).contains("elsewhere.html"));
    assert_eq!(std::fs::read(&elsewhere).unwrap(), written);
    std::fs::remove_file(out.join("flights.html")).unwrap();
    ok(bin().arg("plot").arg(&out).output().unwrap());
    assert_eq!(std::fs::read(out.join("flights.html")).unwrap(), written);
}

/// Pixels of `shot` within 60 (summed over the channels) of colour `c`.
fn pixels_near(shot: &image::RgbImage, c: (u8, u8, u8)) -> usize {
    shot.pixels()
        .filter(|p| {
            let d = |a: u8, b: u8| (i32::from(a) - i32::from(b)).abs();
            d(p.0[0], c.0) + d(p.0[1], c.1) + d(p.0[2], c.2) < 60
        })
        .count()
}

/// The failing case of issue 31: a 1 km search over a 12 km DEM of spiky relief
/// (`fixtures/maps/geotiff/int16-spiky-12km.tif`, made by `make.sh` with GDAL). The page
/// opens on the flights' box: plotly's live camera puts the start, the target and every
/// point of every flight in the viewport, the flights' colours show in the screenshot, and
/// each collision has its marker; its own data stays under 0.5 MB.
#[test]
fn on_a_spiky_12_km_dem_the_opening_view_shows_the_flights_start_and_target() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("dem");
    let dem =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps/geotiff/int16-spiky-12km.tif");
    ok(bin()
        .args([
            "run",
            "--quiet",
            "--generations",
            "3",
            "--population",
            "20",
            "--seed",
            "1",
        ])
        .arg("--landscape")
        .arg(&dem)
        .args(["--start", "5000,5000", "--target", "6000,5000", "--out"])
        .arg(&out)
        .output()
        .unwrap());
    let page = out.join("flights.html");
    let text = std::fs::read_to_string(&page).unwrap();
    let open = r#"<script type="application/json" id="flight-data">"#;
    let at = text.find(open).unwrap() + open.len();
    let data_len = text[at..].find("</script>").unwrap();
    assert!(
        data_len < 500_000,
        "the page's own data is {data_len} bytes"
    );
    let data = embedded(&page);
    let frame = &data["frame"];
    let width = frame["x"][1].as_f64().unwrap() - frame["x"][0].as_f64().unwrap();
    assert!(
        width < 2_000.0,
        "the opening box is {width} m wide on a 12 km map"
    );
    let points: usize = data["flights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["x"].as_array().unwrap().len())
        .sum();
    let hits: usize = data["flights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["hits"].as_array().unwrap().len())
        .sum();
    let Some(chromium) = chromium() else { return };
    let began = Instant::now();
    let shown = render(&chromium, &page, t.path());
    let took = began.elapsed().as_secs_f64();
    shown.assert_drawn();
    assert_eq!(
        shown.text("v-inview"),
        format!("start yes, target yes, points {points} of {points}")
    );
    assert_eq!(shown.text("v-hits"), hits.to_string(), "collision markers");
    // The first flight's colour (red), in the opening screenshot.
    let red = pixels_near(&shown.shot, immunooptidrone::plot::marks::colour(0));
    let _ = writeln!(
        std::io::stderr(),
        "spiky DEM page: {} bytes, data {data_len} bytes, drawn by headless Chromium in {took:.1} s; {red} red pixels",
        text.len()
    );
    assert!(red > 150, "only {red} pixels of the first flight's colour");
    let keep = Path::new(env!("CARGO_TARGET_TMPDIR")).join("viewer-spiky-dem.png");
    shown.shot.save(&keep).unwrap();
}
