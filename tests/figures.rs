//! The pictures a researcher publishes: the default experiment's runs (Table 2's Test 6
//! with GEP, Table 3's Test 2 with ImmunoOptiDrone, seed 1) drawn as SVG by `plot
//! --format svg` and `fly --picture … --format svg`, and every tick label's box checked
//! against every axis label's (and every other text's) from the positions the SVG gives
//! its `<text>` elements and the embedded font's own metrics (ab_glyph): no tick label
//! overprints an axis label, nothing text overlaps another tick label, no whole tick
//! ends in `.0`, and the axis says affinity where the clonal algorithm plots it.

use std::path::Path;
use std::process::Command;

use ab_glyph::{Font, FontRef};

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn bin(args: &[&str]) -> String {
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

/// One `<text>` of an SVG and the box it covers on the page.
#[derive(Debug, Clone)]
struct Text {
    text: String,
    /// left, top, right, bottom, pixels.
    rect: [f64; 4],
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(&tag[i..i + tag[i..].find('"')?])
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Every text of `svg` with its box: the advance widths of its glyphs at its font size
/// (an SVG font size is the em), from the font's ascent to its descent around the
/// baseline that `y` and `dy` give, placed by `text-anchor` and turned by `rotate(…)`.
fn texts(svg: &str) -> Vec<Text> {
    let font = FontRef::try_from_slice(FONT).unwrap();
    let upem = f64::from(font.units_per_em().unwrap());
    let ascent = f64::from(font.ascent_unscaled()) / upem;
    let descent = -f64::from(font.descent_unscaled()) / upem;
    let x_height = font
        .outline(font.glyph_id('x'))
        .map_or(0.55, |o| f64::from(o.bounds.max.y) / upem);
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        rest = &rest[i..];
        let close = rest.find('>').unwrap();
        let tag = &rest[..close];
        let end = rest.find("</text>").unwrap();
        let text = unescape(rest[close + 1..end].trim());
        rest = &rest[end..];
        let num = |n: &str| attr(tag, n).unwrap().parse::<f64>().unwrap();
        let (x, y, em) = (num("x"), num("y"), num("font-size"));
        let mut width = 0.0;
        let mut prev = None;
        for c in text.chars() {
            let g = font.glyph_id(c);
            width += f64::from(font.h_advance_unscaled(g));
            if let Some(p) = prev {
                width += f64::from(font.kern_unscaled(p, g));
            }
            prev = Some(g);
        }
        let width = width / upem * em;
        let dy = match attr(tag, "dy").unwrap_or("0") {
            "0.76em" => 0.76 * em,
            "0.5ex" => 0.5 * x_height * em,
            "-0.5ex" => -0.5 * x_height * em,
            other => panic!("unexpected dy {other}"),
        };
        let baseline = y + dy;
        let left = match attr(tag, "text-anchor").unwrap_or("start") {
            "start" => x,
            "middle" => x - width / 2.0,
            "end" => x - width,
            other => panic!("unexpected anchor {other}"),
        };
        let mut corners = [
            (left, baseline - ascent * em),
            (left + width, baseline - ascent * em),
            (left, baseline + descent * em),
            (left + width, baseline + descent * em),
        ];
        if let Some(t) = attr(tag, "transform") {
            let args: Vec<f64> = t
                .trim_start_matches("rotate(")
                .trim_end_matches(')')
                .split(',')
                .map(|a| a.trim().parse().unwrap())
                .collect();
            let (a, cx, cy) = (args[0].to_radians(), args[1], args[2]);
            for c in &mut corners {
                let (dx, dy) = (c.0 - cx, c.1 - cy);
                *c = (
                    cx + dx * a.cos() - dy * a.sin(),
                    cy + dx * a.sin() + dy * a.cos(),
                );
            }
        }
        let xs = corners.map(|c| c.0);
        let ys = corners.map(|c| c.1);
        let min = |v: [f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = |v: [f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        out.push(Text {
            text,
            rect: [min(xs), min(ys), max(xs), max(ys)],
        });
    }
    out
}

fn overlap(a: &Text, b: &Text) -> bool {
    // Half a pixel of rounding either way is not an overlap.
    let e = 0.5;
    a.rect[0] + e < b.rect[2]
        && b.rect[0] + e < a.rect[2]
        && a.rect[1] + e < b.rect[3]
        && b.rect[1] + e < a.rect[3]
}

fn is_tick(t: &Text) -> bool {
    t.text.parse::<f64>().is_ok()
}

/// Checks `svg` (the picture `name`) and returns its texts.
fn check(name: &str, svg: &str, axis_labels: &[&str]) -> Vec<Text> {
    let all = texts(svg);
    let ticks: Vec<&Text> = all.iter().filter(|t| is_tick(t)).collect();
    assert!(ticks.len() >= 8, "{name}: too few tick labels: {all:?}");
    for a in axis_labels {
        assert!(
            all.iter().any(|t| t.text == *a),
            "{name}: no axis label {a:?} among {:?}",
            all.iter().map(|t| &t.text).collect::<Vec<_>>()
        );
    }
    for t in &ticks {
        assert!(
            !t.text.ends_with(".0"),
            "{name}: tick {:?} ends in .0",
            t.text
        );
        for u in &all {
            if std::ptr::eq(*t, u) {
                continue;
            }
            assert!(!overlap(t, u), "{name}: tick label {t:?} overlaps {u:?}");
        }
    }
    let axes: Vec<&Text> = all
        .iter()
        .filter(|t| axis_labels.contains(&t.text.as_str()))
        .collect();
    for a in &axes {
        for u in &all {
            if !std::ptr::eq(*a, u) {
                assert!(!overlap(a, u), "{name}: axis label {a:?} overlaps {u:?}");
            }
        }
    }
    all
}

#[test]
fn the_overlap_check_sees_an_overlap() {
    // A y label rotated over its tick labels is caught.
    let svg = r#"<svg>
<text x="60" y="100" dy="0.5ex" text-anchor="end" font-family="sans-serif" font-size="12">
12000000
</text>
<text x="16" y="100" dy="0.76em" text-anchor="middle" font-family="sans-serif" font-size="13" transform="rotate(270, 16, 100)">
fitness
</text>
<text x="300" y="100" dy="0.76em" text-anchor="middle" font-family="sans-serif" font-size="13" transform="rotate(270, 300, 100)">
fitness
</text>
</svg>"#;
    let t = texts(svg);
    assert_eq!(t.len(), 3);
    assert!(overlap(&t[0], &t[1]), "{t:?}");
    assert!(!overlap(&t[0], &t[2]), "{t:?}");
    // Rotated, the label runs up and down the page.
    assert!(t[1].rect[3] - t[1].rect[1] > t[1].rect[2] - t[1].rect[0]);
}

#[test]
fn the_default_runs_pictures_as_svg_keep_tick_labels_off_the_axis_labels() {
    let dir = tempfile::tempdir().unwrap();
    let runs = [
        (
            "gep",
            "fixtures/table2/test06.toml",
            "fitness (lower is better)",
        ),
        (
            "clonal",
            "fixtures/table3/test02.toml",
            "affinity (lower is better)",
        ),
    ];
    for (name, config, objective) in runs {
        let out = dir.path().join(name);
        let out_s = out.to_str().unwrap();
        bin(&[
            "run",
            "--config",
            config,
            "--seed",
            "1",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            out_s,
        ]);
        let listed = bin(&["plot", out_s, "--format", "svg"]);
        assert!(listed.contains("fitness.svg") && listed.contains("landscape.svg"));
        let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
        let fitness = read("fitness.svg");
        let mut labels = vec!["generation", objective];
        if name == "clonal" {
            labels.push("population");
        }
        check(&format!("{name} fitness.svg"), &fitness, &labels);
        assert!(
            !fitness.contains(if name == "gep" {
                "affinity"
            } else {
                "fitness ("
            }),
            "{name}: the axis names the wrong objective"
        );
        let landscape = read("landscape.svg");
        let all = check(
            &format!("{name} landscape.svg"),
            &landscape,
            &[
                "x (m)",
                "y (m)",
                "control cycle",
                "height (m)",
                "ground height (m)",
            ],
        );
        // The altitude panel marks the ceiling and each flight's end with its reason.
        assert!(
            all.iter().any(|t| t.text.starts_with("ceiling (")),
            "{all:?}"
        );
        assert!(all.iter().any(|t| t.text.starts_with("#1: ")), "{all:?}");
        assert!(landscape.contains("<image "), "the relief is embedded");
        // `fly` draws the same flights the same way, identical ones merged.
        let pic = dir.path().join(format!("{name}-flights.svg"));
        bin(&[
            "fly",
            "--config",
            out.join("config.toml").to_str().unwrap(),
            "--backend",
            "cpu",
            "--picture",
            pic.to_str().unwrap(),
            out.join("top.kexpr").to_str().unwrap(),
        ]);
        let flown = std::fs::read_to_string(&pic).unwrap();
        assert!(flown.starts_with("<svg"), "the .svg extension chose SVG");
        let legend = |svg: &str| -> Vec<String> {
            texts(svg)
                .into_iter()
                .filter(|t| t.text.starts_with('#'))
                .map(|t| t.text)
                .collect()
        };
        assert_eq!(
            legend(&flown),
            legend(&landscape),
            "{name}: fly and plot differ"
        );
        check(
            &format!("{name} fly"),
            &flown,
            &["x (m)", "y (m)", "height (m)"],
        );
    }
}

#[test]
fn a_test_function_is_drawn_in_its_own_coordinates_with_its_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let out_s = out.to_str().unwrap();
    bin(&[
        "run",
        "--landscape",
        "himmelblau",
        "--generations",
        "3",
        "--population",
        "10",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--out",
        out_s,
    ]);
    // Standard output closed before `plot` prints: every file is still drawn and written
    // (issue 35: `plot DIR | head -1` used to stop after the first), then it says so.
    let mut child = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"))
        .env_remove("RUST_LOG")
        .args(["plot", out_s, "--format", "svg"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(141), "{status:?}");
    for f in ["fitness.svg", "landscape.svg", "flights.html"] {
        assert!(
            out.join(f).is_file(),
            "{f} written before the closed stdout"
        );
    }
    let svg = std::fs::read_to_string(out.join("landscape.svg")).unwrap();
    let all = check("himmelblau", &svg, &["u", "v", "f(u, v)"]);
    assert!(all.iter().any(|t| t.text == "global optima"), "{all:?}");
    // Himmelblau's domain is [-5, 5]: its ticks, not metres.
    assert!(all.iter().any(|t| t.text == "-4"), "{all:?}");
    assert!(!all.iter().any(|t| t.text == "1000"), "{all:?}");
    assert!(!Path::new(&out.join("landscape.png")).exists());
}

/// A picture of a run without physical constraints says so (its drones pass through the
/// ground); one with them does not.
#[test]
fn a_picture_says_when_constraints_were_off() {
    let dir = tempfile::tempdir().unwrap();
    for (algorithm, off) in [("clonal", true), ("gep", false)] {
        let out = dir.path().join(algorithm);
        let out_s = out.to_str().unwrap();
        bin(&[
            "run",
            "--algorithm",
            algorithm,
            "--generations",
            "1",
            "--population",
            "6",
            "--backend",
            "cpu",
            "--quiet",
            "--no-plots",
            "--out",
            out_s,
        ]);
        bin(&["plot", out_s, "--format", "svg"]);
        let svg = std::fs::read_to_string(out.join("landscape.svg")).unwrap();
        assert_eq!(
            svg.contains("constraints off: drones pass through the ground"),
            off,
            "{algorithm}"
        );
    }
}

/// `fitness.svg` draws the worst beside the average and best, the drones flown along the
/// top (each generation tick's count from `history.csv`), the best drone's fitness
/// components and the diversity columns, with every label clear of every tick.
#[test]
fn the_history_picture_has_the_worst_the_components_diversity_and_drones_flown() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let out_s = out.to_str().unwrap();
    bin(&[
        "run",
        "--generations",
        "30",
        "--population",
        "40",
        "--seed",
        "2",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--out",
        out_s,
    ]);
    bin(&["plot", out_s, "--format", "svg"]);
    let svg = std::fs::read_to_string(out.join("fitness.svg")).unwrap();
    let all = check(
        "fitness.svg",
        &svg,
        &[
            "generation",
            "fitness (lower is better)",
            "drones flown",
            "component (own units)",
            "distinct flights",
            "mean Hamming distance",
        ],
    );
    let has = |s: &str| all.iter().any(|t| t.text == s);
    for legend in [
        "average",
        "best",
        "distance (m)",
        "damage (%)",
        "power used",
        "cycles",
    ] {
        assert!(has(legend), "no {legend:?}");
    }
    assert!(has("worst") || has("worst (clipped at the top)"));
    // The top axis: the drones flown by each generation that has a tick below.
    let mut reader = csv::Reader::from_path(out.join("history.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    let col = |n: &str| headers.iter().position(|h| h == n).unwrap();
    let (g, e) = (col("generation"), col("evaluations"));
    let mut checked = 0;
    for row in reader.records() {
        let row = row.unwrap();
        let generation: u64 = row[g].parse().unwrap();
        if generation.is_multiple_of(5) {
            assert!(
                has(&row[e]),
                "no drones-flown tick {} at {generation}",
                &row[e]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 7);
}
