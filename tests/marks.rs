//! One numbering, one symbol set, and every collision marked (issue 31, items 2 and 3):
//! for one short run, its `landscape.png`, `landscape.svg` and `flights.html`, and `fly`'s
//! `--picture` and `--html` of the same drones, give every drone the same number, label
//! and end symbol, merge identical flights alike, explain each symbol once, and mark
//! exactly one collision for each integrity drop of `fly --trajectory` (with physical
//! constraints off, one for each dive below the ground), on the map, on the altitude
//! panel and in 3-D. What each picture drew is read from the picture itself where it can
//! be (the SVG's texts and circles, the page's JSON block) and otherwise from the record
//! the drawing code keeps ([`immunooptidrone::plot::Drawn`]), whose PNG is checked to be
//! the run's own, byte for byte.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use immunooptidrone::genome::kexpr::parse_chromosome;
use immunooptidrone::genome::Chromosome;
use immunooptidrone::plot::{marks, Drawn, Format};
use immunooptidrone::run::RunConfig;
use serde_json::Value;

fn bin(args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .env_remove("RUST_LOG")
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

macro_rules! bin {
    ($($a:expr),* $(,)?) => { bin(&[$(std::ffi::OsStr::new(&$a)),*]) };
}

/// The JSON block of a viewer page.
fn embedded(page: &Path) -> Value {
    let page = std::fs::read_to_string(page).unwrap();
    let open = r#"<script type="application/json" id="flight-data">"#;
    let at = page.find(open).expect("the data block") + open.len();
    let end = at + page[at..].find("</script>").expect("its end");
    serde_json::from_str(&page[at..end]).expect("the data block is JSON")
}

/// The texts of an SVG's `<text>` elements, unescaped.
fn svg_texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        rest = &rest[i..];
        let open = rest.find('>').unwrap() + 1;
        let close = rest.find("</text>").unwrap();
        out.push(
            rest[open..close]
                .trim()
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&#39;", "'")
                .replace("&amp;", "&"),
        );
        rest = &rest[close..];
    }
    out
}

/// The texts of an SVG that name a flight in a legend (`#2 fitness …`).
fn flight_labels(svg: &str) -> Vec<String> {
    svg_texts(svg)
        .into_iter()
        .filter(|t| t.starts_with('#') && !t.contains(": "))
        .collect()
}

/// A trajectory CSV's rows, drone by drone: every column but `drone` and `actions`, as
/// text, and the integrity and height above ground as numbers.
struct Trajectory {
    rows: Vec<Vec<Vec<String>>>,
    integrity: Vec<Vec<f64>>,
    above_ground: Vec<Vec<f64>>,
}

fn trajectory(path: &Path) -> Trajectory {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let headers = reader.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).expect(name);
    let (drone, actions) = (col("drone"), col("actions"));
    let (integrity, above) = (col("integrity"), col("above_ground"));
    let mut t = Trajectory {
        rows: Vec::new(),
        integrity: Vec::new(),
        above_ground: Vec::new(),
    };
    for row in reader.records() {
        let row = row.unwrap();
        let d: usize = row[drone].parse().unwrap();
        if t.rows.len() < d {
            t.rows.resize(d, Vec::new());
            t.integrity.resize(d, Vec::new());
            t.above_ground.resize(d, Vec::new());
        }
        let kept = (0..row.len()).filter(|&c| c != drone && c != actions);
        t.rows[d - 1].push(kept.map(|c| row[c].to_string()).collect());
        t.integrity[d - 1].push(row[integrity].parse().unwrap());
        t.above_ground[d - 1].push(row[above].parse().unwrap());
    }
    t
}

/// The rows (0 is the start) at which a column of numbers says a drone collided: its
/// integrity lower than the row before, or (`below`) its height above ground negative
/// where the row before's was not.
fn drops(column: &[f64], below: bool) -> Vec<usize> {
    (1..column.len())
        .filter(|&k| {
            if below {
                column[k] < 0.0 && column[k - 1] >= 0.0
            } else {
                column[k] < column[k - 1]
            }
        })
        .collect()
}

fn numbers(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_u64().unwrap() as usize)
        .collect()
}

fn read_kexprs(path: &Path, head: usize) -> Vec<Chromosome> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| parse_chromosome(l, head).unwrap())
        .collect()
}

/// A short GEP run with collisions and two identical flights among its best (seed 5).
fn short_run(root: &Path) -> PathBuf {
    let out = root.join("run");
    bin!(
        "run",
        "--quiet",
        "--backend",
        "cpu",
        "--generations",
        "3",
        "--population",
        "20",
        "--seed",
        "5",
        "--out",
        out
    );
    out
}

/// The page's flights and the picture's drawn flights agree: numbers, labels, merged
/// drones and end symbols.
fn assert_same_flights(page: &Value, drawn: &Drawn, what: &str) {
    let flights = page["flights"].as_array().unwrap();
    assert_eq!(flights.len(), drawn.flights.len(), "{what}");
    for (f, d) in flights.iter().zip(&drawn.flights) {
        assert_eq!(f["number"].as_u64(), Some(d.number as u64), "{what}");
        assert_eq!(f["label"], d.label.as_str(), "{what}");
        let symbol = f["end_symbol"]["symbol"].as_str().unwrap();
        assert_eq!(d.map_end.map(|s| s.plotly()), Some(symbol), "{what}");
        assert_eq!(d.panel_end.map(|s| s.plotly()), Some(symbol), "{what}");
        assert_eq!(
            d.end_label,
            format!("#{}: {}", d.number, f["end"].as_str().unwrap()),
            "{what}"
        );
        // The legend explains the end's symbol, once.
        let legend = f["end_symbol"]["legend"].as_str().unwrap();
        assert_eq!(
            drawn.map_legend.iter().filter(|l| *l == legend).count(),
            1,
            "{what}: {:?}",
            drawn.map_legend
        );
        assert_eq!(d.map_hits, f["hits"].as_array().unwrap().len(), "{what}");
        assert_eq!(d.panel_hits, d.map_hits, "{what}");
    }
    let mut legend = drawn.map_legend.clone();
    legend.sort();
    legend.dedup();
    assert_eq!(
        legend.len(),
        drawn.map_legend.len(),
        "{what}: each entry once"
    );
}

/// How many `<circle` elements an SVG flight picture draws for `hits` collisions: the
/// start and its legend sample (a white disc and a black rim each), and a ring for each
/// collision on the map and on the panel, with one legend sample when there is any.
fn expected_circles(hits: usize) -> usize {
    4 + usize::from(hits > 0) + 2 * hits
}

#[test]
fn every_picture_of_one_run_numbers_and_marks_its_drones_alike() {
    let t = tempfile::tempdir().unwrap();
    let out = short_run(t.path());
    bin!(
        "plot",
        out,
        "--format",
        "svg",
        "--html",
        t.path().join("replot.html")
    );
    let cfg = RunConfig::load(&out.join("config.toml")).unwrap();
    let world = cfg.world().unwrap();
    let algorithm = cfg.algorithm.name();
    let best = read_kexprs(&out.join("best.kexpr"), cfg.head);
    let top = read_kexprs(&out.join("top.kexpr"), cfg.head);
    let drones = marks::run_drones(best.first(), &top);

    // landscape.png is this picture, byte for byte; landscape.svg its SVG.
    let (png, drawn) =
        immunooptidrone::plot::run_flight_picture(algorithm, &world, &drones, Format::Png).unwrap();
    assert!(
        png == std::fs::read(out.join("landscape.png")).unwrap(),
        "landscape.png is not the picture of the run's drones"
    );
    let (svg, drawn_svg) =
        immunooptidrone::plot::run_flight_picture(algorithm, &world, &drones, Format::Svg).unwrap();
    let landscape_svg = std::fs::read_to_string(out.join("landscape.svg")).unwrap();
    assert_eq!(String::from_utf8(svg).unwrap(), landscape_svg);
    assert_eq!(drawn_svg, drawn, "PNG and SVG draw the same");

    // flights.html shows the same flights, numbered, labelled and marked alike.
    let page = embedded(&out.join("flights.html"));
    assert_same_flights(&page, &drawn, "run");
    assert_eq!(embedded(&t.path().join("replot.html")), page);
    let labels: Vec<String> = page["flights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["label"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(flight_labels(&landscape_svg), labels, "the SVG's legend");
    let texts = svg_texts(&landscape_svg);
    for d in &drawn.flights {
        assert!(texts.contains(&d.end_label), "{} in {texts:?}", d.end_label);
    }
    let hits: usize = drawn.flights.iter().map(|d| d.map_hits).sum();
    assert!(hits > 0, "this run's drones collide");
    // Each legend sits in the corner where it covers the fewest of the lines' points;
    // on this run's altitude panel the flights fill the foot, so not the lower left.
    for (what, at) in [
        ("map", &drawn.map_legend_at),
        ("panel", &drawn.panel_legend_at),
    ] {
        let at = at.as_ref().expect("a legend");
        assert_eq!(at.covers, *at.each.iter().min().unwrap(), "{what}: {at:?}");
    }
    let panel = drawn.panel_legend_at.as_ref().unwrap();
    assert!(panel.each[2] > panel.covers, "{panel:?}");
    assert_ne!(panel.corner, immunooptidrone::plot::Corner::LowerLeft);
    assert_eq!(
        landscape_svg.matches("<circle").count(),
        expected_circles(hits)
    );

    // `fly` of the final generation's best: the same numbers as the run's pictures when
    // the best drone is among them, and its picture and page agree with each other and
    // with its trajectory.
    let (pic, html, csv) = (
        t.path().join("fly.svg"),
        t.path().join("fly.html"),
        t.path().join("fly.csv"),
    );
    bin!(
        "fly",
        "--config",
        out.join("config.toml"),
        "--backend",
        "cpu",
        "--picture",
        pic,
        "--html",
        html,
        "--trajectory",
        csv,
        out.join("top.kexpr")
    );
    let fly_svg = std::fs::read_to_string(&pic).unwrap();
    let fly_page = embedded(&html);
    let flown = fly_page["flights"].as_array().unwrap();
    let fly_labels: Vec<String> = flown
        .iter()
        .map(|f| f["label"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        flight_labels(&fly_svg),
        fly_labels,
        "fly's picture and page"
    );
    if drones == top {
        assert_eq!(fly_labels, labels, "fly and the run's pictures");
    }
    // Drones are merged exactly where the trajectory's rows are identical.
    let tr = trajectory(&csv);
    let mut groups: BTreeMap<&Vec<Vec<String>>, Vec<usize>> = BTreeMap::new();
    for (d, rows) in tr.rows.iter().enumerate() {
        groups.entry(rows).or_default().push(d + 1);
    }
    let mut merged: Vec<Vec<usize>> = groups.into_values().collect();
    merged.sort();
    let shown: Vec<Vec<usize>> = flown.iter().map(|f| numbers(&f["drones"])).collect();
    assert_eq!(shown, merged, "merged as the trajectory says");
    assert!(
        shown.iter().any(|g| g.len() > 1),
        "this run has identical flights: {shown:?}"
    );
    for (f, g) in flown.iter().zip(&shown) {
        assert_eq!(f["number"].as_u64(), Some(g[0] as u64));
        let label = f["label"].as_str().unwrap();
        assert!(label.starts_with(&format!("#{} ", g[0])), "{label}");
        assert_eq!(label.contains("(also #"), g.len() > 1, "{label}");
    }
}

#[test]
fn every_collision_is_marked_on_the_map_the_panel_and_in_3d() {
    let t = tempfile::tempdir().unwrap();
    let out = short_run(t.path());
    let cfg = RunConfig::load(&out.join("config.toml")).unwrap();
    let top = read_kexprs(&out.join("top.kexpr"), cfg.head);
    for constraints in ["on", "off"] {
        let below = constraints == "off";
        let (pic, html, csv) = (
            t.path().join(format!("{constraints}.svg")),
            t.path().join(format!("{constraints}.html")),
            t.path().join(format!("{constraints}.csv")),
        );
        bin!(
            "fly",
            "--config",
            out.join("config.toml"),
            "--backend",
            "cpu",
            "--constraints",
            constraints,
            "--picture",
            pic,
            "--html",
            html,
            "--trajectory",
            csv,
            out.join("top.kexpr")
        );
        let tr = trajectory(&csv);
        let page = embedded(&html);
        let flights = page["flights"].as_array().unwrap();
        let mut total = 0;
        for f in flights {
            let d = f["number"].as_u64().unwrap() as usize;
            let column = if below {
                &tr.above_ground[d - 1]
            } else {
                &tr.integrity[d - 1]
            };
            let want = drops(column, below);
            assert_eq!(numbers(&f["hits"]), want, "constraints {constraints}, #{d}");
            total += want.len();
            // The line darkens as integrity falls (or below the ground).
            let tint: Vec<f64> = f["tint"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for (k, &v) in tint.iter().enumerate() {
                let expected = if below {
                    if tr.above_ground[d - 1][k] < 0.0 {
                        0.6
                    } else {
                        0.0
                    }
                } else {
                    ((1.0 - tr.integrity[d - 1][k] / 100.0) * 100.0).round() / 100.0
                };
                assert!(
                    (v - expected).abs() < 1e-9,
                    "#{d} point {k}: {v} {expected}"
                );
            }
        }
        assert!(total > 0, "constraints {constraints}: the drones collide");
        let legend = if below {
            "into the ground (no constraints)"
        } else {
            "collision (integrity drops)"
        };
        assert_eq!(page["symbols"]["hit"]["legend"], legend);
        // The picture draws one ring a hit on the map and one on the panel, and the
        // drawing code counted the same.
        let svg = std::fs::read_to_string(&pic).unwrap();
        assert_eq!(svg.matches("<circle").count(), expected_circles(total));
        assert!(svg_texts(&svg).iter().any(|s| s == legend), "{constraints}");
        let mut world_cfg = cfg.clone();
        world_cfg.scenario.physical_constraints = Some(!below);
        let world = world_cfg.world().unwrap();
        let shown = marks::fly_and_show(&world, "fitness", &top);
        let (_, drawn) =
            immunooptidrone::plot::flight_picture_drawn(&world, &shown, "t", Format::Png).unwrap();
        for (d, f) in drawn.flights.iter().zip(flights) {
            let n = f["hits"].as_array().unwrap().len();
            assert_eq!((d.map_hits, d.panel_hits), (n, n), "#{}", d.number);
        }
    }
}
