//! The command line, end to end: `decode`, `run` with configs, and every kind of bad
//! input, which must give one clear line on stderr and a non-zero exit, never a panic.

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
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
fn decode_prints_figure_3() {
    let out = run(&["decode", "IhIIG(25.1)jhhekccixhcifkcfab"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("orf length: 17"), "{text}");
    assert!(
        text.contains("I(h, I(25.1, j, h, h), I(e, k, c, c), G(i, 0, h, c))"),
        "{text}"
    );

    let out = run(&["decode", "--json", "IhIIG(25.1)jhhekccixhcifkcfab"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["orf_length"], 17);
    assert_eq!(v["orf"], "IhIIG(25.1)jhhekcci(0)hc");
    assert!(v["tree"]
        .as_str()
        .unwrap()
        .starts_with("I(h, I(25.1, j, h, h), "));

    let out = run(&["decode", "--json", "--head", "1", "Iabcd kbcde"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v[0]["tree"], "I(a, b, c, d)");
    assert_eq!(v[1]["orf_length"], 1);
}

#[test]
fn malformed_kexpressions_are_refused() {
    for (text, head, needle) in [
        ("Ihqa", None, "unknown symbol 'q'"),
        ("IabcdIabcd", Some("2"), "wrong length for head 2"),
        ("IabcdIabc", Some("2"), "in the tail"),
        ("Iab(1.5cd", None, "unbalanced parentheses"),
        ("Iab1.5)cd", None, "unknown symbol '1'"),
        ("Iabc)d", None, "unbalanced parentheses"),
        ("Iab(inf)d", None, "bad constant"),
        ("Iab(NaN)d", None, "bad constant"),
        ("Iab(1e9)d", None, "out of range"),
        ("IaGbc", None, "incomplete gene"),
        ("a", Some("0"), "head length 0"),
        ("", None, "empty"),
    ] {
        let mut args = vec!["decode", text];
        if let Some(h) = head {
            args.extend(["--head", h]);
        }
        assert_refused(&run(&args), needle);
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p.display().to_string()
}

#[test]
fn invalid_configs_are_refused() {
    let t = tempfile::tempdir().unwrap();
    for (text, needle) in [
        ("pSize = 0", "pSize = 0"),
        ("hLength = 0", "head length 0"),
        ("nGenes = 0", "number of genes 0"),
        ("[gep]\nmRate = 2.0", "mRate = 2"),
        ("[gep]\ntRate = -1.0", "tRate = -1"),
        ("bogus = 1", "unknown field `bogus`"),
        ("pSize = \"many\"", "invalid type"),
        ("[scenario]\nlifespan = 0", "lifespan 0"),
        (
            "[scenario]\nlandscape = \"moon\"",
            "unknown landscape 'moon'",
        ),
        ("pSize = 100000000", "population must be 1 to"),
        ("hLength = 99", "head length 99"),
        ("seed = ", "line 1"),
        (
            "pSize = 9000000\nnGenes = 1000\nhLength = 32",
            "exceeds the limit of 1073741824",
        ),
        (
            "[scenario]\nlifespan = 100001",
            "lifespan 100001 is out of range: it must be 1 to 100000",
        ),
        ("[scenario]\nresolution = 9000", "exceeds the limit of 8192"),
        (
            "algorithm = \"clonal\"\npSize = 100000",
            "exceeds the limit of 10000000",
        ),
        (
            "algorithm = \"clonalg\"\n[clonalg]\nn = 31",
            "[clonalg] n = 31 is out of range: it must be 1 to pSize (30)",
        ),
        (
            "algorithm = \"clonalg\"\n[clonalg]\nd = 30",
            "[clonalg] d = 30 must be below pSize (30)",
        ),
        (
            "algorithm = \"clonalg\"\n[clonalg]\nbeta = 0.0",
            "[clonalg] beta = 0 must be a positive number",
        ),
        (
            "max_evaluations = 0",
            "max_evaluations = 0 must be at least 1",
        ),
    ] {
        let cfg = write(t.path(), "bad.toml", text.as_bytes());
        let out_dir = t.path().join("out").display().to_string();
        assert_refused(
            &run(&[
                "run",
                "--config",
                &cfg,
                "--out",
                &out_dir,
                "--backend",
                "cpu",
            ]),
            needle,
        );
        assert!(!t.path().join("out").join("summary.json").exists());
    }
    assert_refused(
        &run(&["run", "--config", "/nonexistent/x.toml"]),
        "cannot read config",
    );
    // A config larger than any config (issue 35: /dev/zero was read to 4 GB before "out
    // of memory") is refused after 16 MiB, on every command that takes one.
    for cmd in [
        &["run", "--config", "/dev/zero"][..],
        &["fly", "--config", "/dev/zero", "Ilfka"],
    ] {
        assert_refused(&run(cmd), "larger than 16 MiB");
    }
}

#[test]
fn broken_heightmaps_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let cases: Vec<(String, &str)> = vec![
        (
            write(t.path(), "text.png", b"this is not a png"),
            "not a PNG",
        ),
        (write(t.path(), "empty.png", b""), "empty"),
        (
            write(t.path(), "trunc.png", b"\x89PNG\r\n\x1a\n\0\0"),
            "broken PNG",
        ),
        (write(t.path(), "empty.csv", b""), "no values"),
        (write(t.path(), "ragged.csv", b"1,2,3\n4,5\n"), "ragged"),
        (
            write(t.path(), "word.csv", b"1,2\n3,hill\n"),
            "not a number",
        ),
        (
            write(t.path(), "nan.csv", b"1,2\n3,NaN\n"),
            "not a finite number",
        ),
        (write(t.path(), "one.csv", b"5\n"), "at least 2"),
        (
            t.path().join("missing.csv").display().to_string(),
            "cannot read",
        ),
    ];
    let rgb = t.path().join("rgb.png");
    image::RgbImage::new(4, 4).save(&rgb).unwrap();
    let one = t.path().join("one.png");
    image::GrayImage::new(1, 1).save(&one).unwrap();
    let mut cases = cases;
    cases.push((rgb.display().to_string(), "grayscale"));
    // An unknown critical chunk whose type is not text (issue 35: its raw bytes reached
    // the terminal): named, escaped.
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend(kind);
        c.extend(data);
        let mut crc = flate2::Crc::new();
        crc.update(kind);
        crc.update(data);
        c.extend(crc.sum().to_be_bytes());
        c
    };
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &[0, 0, 0, 4, 0, 0, 0, 4, 8, 0, 0, 0, 0]));
    png.extend(chunk(&[1, 2, 0xff, 0xfe], b"junk"));
    png.extend(chunk(b"IEND", b""));
    cases.push((write(t.path(), "chunk.png", &png), "broken PNG"));
    cases.push((one.display().to_string(), "below the minimum of 2"));
    for (map, needle) in cases {
        let out = t.path().join("out").display().to_string();
        let refused = run(&[
            "run",
            "--landscape",
            &map,
            "--out",
            &out,
            "--backend",
            "cpu",
            "--generations",
            "1",
        ]);
        assert_refused(&refused, needle);
        if map.ends_with("chunk.png") {
            let err = String::from_utf8_lossy(&refused.stderr);
            assert!(
                err.trim_end()
                    .chars()
                    .all(|c| c == ' ' || c.is_ascii_graphic()),
                "printable ASCII only: {err:?}"
            );
        }
    }
}

#[test]
fn grayscale_maps_of_both_depths_run() {
    let t = tempfile::tempdir().unwrap();
    let g8 = t.path().join("g8.png");
    image::GrayImage::from_fn(32, 24, |x, y| image::Luma([(x * 7 + y * 3) as u8]))
        .save(&g8)
        .unwrap();
    let g16 = t.path().join("g16.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(20, 20, |x, y| {
        image::Luma([(x * 3000 + y * 100) as u16])
    })
    .save(&g16)
    .unwrap();
    let csv = write(t.path(), "m.csv", b"-1.5, 2, 3.25\n0, -4, 1\n2, 2, 2\n");
    for map in [g8.display().to_string(), g16.display().to_string(), csv] {
        let out = t.path().join(format!("run-{}", map.len()));
        let o = run(&[
            "run",
            "--landscape",
            &map,
            "--out",
            &out.display().to_string(),
            "--backend",
            "cpu",
            "--generations",
            "2",
            "--population",
            "6",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(out.join("summary.json").exists());
    }
}

#[test]
fn output_directories_are_protected() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let d = dir.display().to_string();
    let ok = run(&[
        "run",
        "--out",
        &d,
        "--backend",
        "cpu",
        "--generations",
        "2",
        "--quiet",
    ]);
    assert!(ok.status.success());
    let before = std::fs::read(dir.join("history.csv")).unwrap();
    // A second run into the same directory is refused and leaves it as it was.
    assert_refused(
        &run(&[
            "run",
            "--out",
            &d,
            "--backend",
            "cpu",
            "--generations",
            "3",
            "--quiet",
        ]),
        "--force",
    );
    assert_eq!(std::fs::read(dir.join("history.csv")).unwrap(), before);
    // With --force it is overwritten.
    let forced = run(&[
        "run",
        "--out",
        &d,
        "--backend",
        "cpu",
        "--generations",
        "3",
        "--quiet",
        "--force",
    ]);
    assert!(forced.status.success());
    assert_ne!(std::fs::read(dir.join("history.csv")).unwrap(), before);
    // A directory that cannot be created.
    let file = write(t.path(), "plain", b"x");
    assert_refused(
        &run(&[
            "run",
            "--out",
            &format!("{file}/sub"),
            "--backend",
            "cpu",
            "--generations",
            "1",
        ]),
        "cannot create output directory",
    );
}

#[test]
fn run_writes_a_complete_directory_and_json() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let out = run(&[
        "run",
        "--out",
        &dir.display().to_string(),
        "--backend",
        "cpu",
        "--generations",
        "4",
        "--seed",
        "9",
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "algorithm",
        "backend",
        "seed",
        "generations",
        "best",
        "average",
        "best_chromosome",
    ] {
        assert!(!v[key].is_null(), "{key} missing");
    }
    assert_eq!(v["algorithm"], "gep");
    assert_eq!(v["backend"], "cpu");
    assert_eq!(v["seed"], 9);
    assert_eq!(v["generations"], 4);
    let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 6);
    assert!(history.starts_with("generation,population,best,average,worst,best_distance"));
    // The best chromosome parses back with the run's head length.
    let kexpr = std::fs::read_to_string(dir.join("best.kexpr")).unwrap();
    let c = immunooptidrone::genome::kexpr::parse_chromosome(kexpr.trim(), 5).unwrap();
    assert_eq!(c.shape().genes(), 30);
    assert_eq!(kexpr.trim(), v["best_chromosome"]);
    // The resolved config re-runs to the same result.
    let cfg = dir.join("config.toml").display().to_string();
    let again = run(&[
        "run",
        "--config",
        &cfg,
        "--out",
        &t.path().join("again").display().to_string(),
        "--backend",
        "cpu",
        "--json",
    ]);
    let w: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(w["best"], v["best"]);
    assert_eq!(w["best_chromosome"], v["best_chromosome"]);
}

#[test]
fn every_table_2_config_runs() {
    let t = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/table2");
    let mut n = 0;
    for entry in std::fs::read_dir(root).unwrap() {
        let p = entry.unwrap().path();
        let out = t.path().join(p.file_stem().unwrap());
        let o = run(&[
            "run",
            "--config",
            &p.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--backend",
            "cpu",
            "--json",
            "--quiet",
        ]);
        assert!(
            o.status.success(),
            "{}: {}",
            p.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["generations"], 50);
        assert_eq!(v["paper"]["table"], 2);
        n += 1;
    }
    assert_eq!(n, 10);
}

#[test]
fn usage_errors_exit_2() {
    let out = run(&["run", "--population", "lots"]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&["run", "--max-evaluations", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-evaluations"));
    // `bench --repeats 0` used to time one repetition in silence.
    let out = run(&["bench", "--repeats", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--repeats"));
}

#[test]
fn a_closed_standard_output_stops_a_run_resumably_with_exit_141() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("run");
    let mut child = bin()
        .args([
            "run",
            "--generations",
            "30",
            "--backend",
            "cpu",
            "--no-plots",
            "--out",
        ])
        .arg(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read the first line, as `| head -1` does, and close the pipe.
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("gep on sar"), "{first}");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    assert!(
        err.contains("standard output closed") && err.contains("--resume"),
        "{err}"
    );
    // What it left resumes to the end.
    let r = bin()
        .args([
            "run",
            "--backend",
            "cpu",
            "--quiet",
            "--no-plots",
            "--resume",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert!(
        history.lines().last().unwrap().starts_with("30,"),
        "{history}"
    );
}

#[test]
fn other_commands_end_quietly_when_their_output_closes() {
    use std::process::Stdio;
    let mut child = bin()
        .args(["decode", "IhIIG(25.1)jhhekccixhcifkcfab"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // The reader went away before or after the lines were written: either way no panic.
    assert!(
        matches!(out.status.code(), Some(0) | Some(141)),
        "{:?}: {err}",
        out.status
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn fly_names_a_missing_file_or_a_directory() {
    let t = tempfile::tempdir().unwrap();
    let missing = t.path().join("runs/t6/best.kexpr");
    let o = bin()
        .args(["fly", "--head", "5"])
        .arg(&missing)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no such file") && !err.contains("K-expression"),
        "{err}"
    );
    let o = bin()
        .args(["fly", "--head", "5"])
        .arg(t.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("is a directory"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// `-` is standard input, and pipes, FIFOs and devices are read as files are (issue 35:
/// `fly /dev/stdin` and `export /dev/fd/63` said "no such file"); a device that never
/// ends is refused after 64 MiB.
#[test]
fn k_expressions_come_from_standard_input_pipes_and_fifos() {
    use std::io::Write as _;
    use std::process::Stdio;
    let piped = |args: &[&str], input: &'static [u8]| {
        let mut child = bin()
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        std::thread::spawn(move || stdin.write_all(input));
        child.wait_with_output().unwrap()
    };
    let two = b"# two controllers\nGk(0)hl Ickkf\n\nIlfka Ickkf\n";
    for spec in ["-", "/dev/stdin"] {
        let o = piped(&["fly", "--head", "1", "--backend", "cpu", spec], two);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{spec}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(out.starts_with("2 drones on "), "{spec}: {out}");
    }
    let o = piped(&["export", "--head", "1", "--drone", "2", "-"], two);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = piped(&["fly", "--head", "1", "-"], b"Gk(0)hl Qxxxx\n");
    assert_refused(&o, "standard input line 1");

    let t = tempfile::tempdir().unwrap();
    let fifo = t.path().join("controllers");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(fifo, two))
    };
    let o = bin()
        .args(["export", "--head", "1"])
        .arg(&fifo)
        .output()
        .unwrap();
    writer.join().unwrap().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("gene"),
        "the first controller exported"
    );

    assert_refused(
        &run(&["fly", "--head", "1", "/dev/zero"]),
        "larger than 64 MiB",
    );
}

/// `plot` and `fly --config RUN/config.toml` fly a run's drones again on its map: a map
/// edited since the run (its fingerprint in `summary.json`) is refused, or with
/// `--changed-map` warned of (issue 35: they re-flew in silence, best 0.0000 in the run,
/// 9.7300 re-flown).
#[test]
fn a_map_changed_since_the_run_is_refused_where_its_drones_fly_again() {
    let t = tempfile::tempdir().unwrap();
    let map = t.path().join("basin.csv");
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/maps/basin.csv");
    std::fs::copy(fixture, &map).unwrap();
    let dir = t.path().join("run");
    let (map_s, dir_s) = (map.to_str().unwrap(), dir.to_str().unwrap());
    let o = run(&[
        "run",
        "--landscape",
        map_s,
        "--generations",
        "2",
        "--population",
        "8",
        "--backend",
        "cpu",
        "--quiet",
        "--no-plots",
        "--out",
        dir_s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"landscape_fingerprint\": \"xxh3:"),
        "{summary}"
    );
    let config = dir.join("config.toml").display().to_string();
    let best = dir.join("best.kexpr").display().to_string();
    let fly = |extra: &[&str]| {
        let mut a = vec!["fly", "--config", &config, "--backend", "cpu"];
        a.extend(extra);
        a.push(&best);
        run(&a)
    };
    // The map as it was: no complaint.
    assert!(run(&["plot", dir_s]).status.success());
    assert!(fly(&[]).status.success());
    // One height edited.
    let text = std::fs::read_to_string(&map).unwrap();
    let (first, rest) = text.split_once(',').unwrap();
    let edited = format!("{},{rest}", first.trim().parse::<f64>().unwrap() + 7.0);
    std::fs::write(&map, edited).unwrap();
    assert_refused(&run(&["plot", dir_s]), "is not the one the run");
    assert_refused(&fly(&[]), "--changed-map");
    for o in [
        run(&["plot", dir_s, "--changed-map"]),
        fly(&["--changed-map"]),
    ] {
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert!(err.starts_with("warning: the map "), "{err}");
    }
}

/// A run's closing lines name the pictures it wrote, and none with --no-plots.
#[test]
fn a_run_names_the_pictures_it_wrote() {
    let t = tempfile::tempdir().unwrap();
    for (plots, dir) in [(true, "with"), (false, "without")] {
        let out = t.path().join(dir);
        let mut c = bin();
        c.args([
            "run",
            "--generations",
            "1",
            "--population",
            "6",
            "--backend",
            "cpu",
            "--out",
        ])
        .arg(&out);
        if !plots {
            c.arg("--no-plots");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        let line = text.lines().find(|l| l.starts_with("pictures: "));
        if plots {
            let line = line.unwrap_or_else(|| panic!("{text}"));
            for name in ["fitness.png", "landscape.png", "flights.html"] {
                assert!(line.contains(name), "{line}");
                assert!(out.join(name).exists(), "{name}");
            }
        } else {
            assert!(line.is_none(), "{text}");
        }
    }
}
