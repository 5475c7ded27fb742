//! Readable controllers against the flights they describe: for random and evolved drones
//! on three landscapes (the `sar` terrain, the Rastrigin function and a GeoTIFF fixture),
//! `fly --gene-trace` records every gene's sensor snapshot and chosen actions, `export
//! --format python` writes each drone's controller, and Python feeds every row's snapshot
//! to its gene's exported function, which must return the actions that row recorded. Also
//! `decode` and `export` refusing text that is no whole number of genes.
//!
//! Python: outside CI, a machine without `python3` skips the agreement test with a note;
//! with `CI` set it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use immunooptidrone::genome::kexpr::format_chromosome;
use immunooptidrone::genome::Shape;
use immunooptidrone::measure::random_population;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
}

/// Checks every row of a gene trace against the drones' exported modules; prints
/// `rows acting_rows drones`.
const DRIVER: &str = r#"
import csv, importlib.util, sys
trace, moddir, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
mods = {}
for d in range(1, n + 1):
    spec = importlib.util.spec_from_file_location(f"drone_{d}", f"{moddir}/drone_{d}.py")
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    mods[d] = m
rows = acting = 0
seen = set()
with open(trace, newline="") as f:
    for r in csv.DictReader(f):
        d = int(r["drone"])
        m = mods[d]
        sensors = {k: int(r[k]) for k in m.SENSORS}
        want = r["actions"].split(";") if r["actions"] else []
        fn = getattr(m, "gene_" + r["gene"], None)
        got = fn(sensors) if fn else []
        if got != want:
            print(f"drone {d} cycle {r['cycle']} gene {r['gene']}: exported {got}, recorded {want}")
            sys.exit(1)
        rows += 1
        acting += bool(want)
        seen.add(d)
if len(seen) != n:
    print(f"{n - len(seen)} drones have no rows")
    sys.exit(1)
print(rows, acting, n)
"#;

fn python() -> Option<&'static str> {
    let found = Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if found {
        return Some("python3");
    }
    if std::env::var_os("CI").is_some() {
        panic!("python3 is missing, and CI is set");
    }
    eprintln!("skipping: no python3 to run the exported controllers");
    None
}

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
        .display()
        .to_string()
}

/// Evolves briefly into `dir` and returns it.
fn evolve(dir: &Path, algorithm: &str, landscape: &[&str]) -> PathBuf {
    let mut args = vec![
        "run",
        "--algorithm",
        algorithm,
        "--generations",
        "4",
        "--population",
        "20",
        "--seed",
        "5",
        "--backend",
        "cpu",
        "--no-plots",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(landscape);
    ok(run(&args));
    dir.to_path_buf()
}

/// The head and gene count of a run's config.
fn shape(run_dir: &Path) -> Shape {
    let cfg: toml::Table = std::fs::read_to_string(run_dir.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let get = |k: &str| cfg[k].as_integer().unwrap() as usize;
    Shape::new(get("nGenes"), get("hLength")).unwrap()
}

/// Flies a run's five best and `random` random drones in the run's config, exports each
/// and checks the trace in Python. Returns the drones flown.
fn agree(py: &str, run_dir: &Path, random: usize, seed: u64) -> usize {
    let shape = shape(run_dir);
    let mut lines: Vec<String> = std::fs::read_to_string(run_dir.join("top.kexpr"))
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(lines.len(), 5);
    lines.extend(
        random_population(shape, random, seed)
            .iter()
            .map(format_chromosome),
    );
    let drones = run_dir.join("drones.kexpr");
    std::fs::write(&drones, lines.join("\n") + "\n").unwrap();
    let trace = run_dir.join("genes.csv");
    let config = run_dir.join("config.toml");
    ok(run(&[
        "fly",
        "--config",
        config.to_str().unwrap(),
        "--backend",
        "cpu",
        "--gene-trace",
        trace.to_str().unwrap(),
        drones.to_str().unwrap(),
    ]));
    let modules = run_dir.join("modules");
    std::fs::create_dir(&modules).unwrap();
    let head = shape.head().to_string();
    for d in 1..=lines.len() {
        let py_text = ok(run(&[
            "export",
            "--head",
            &head,
            "--format",
            "python",
            "--drone",
            &d.to_string(),
            drones.to_str().unwrap(),
        ]));
        std::fs::write(modules.join(format!("drone_{d}.py")), py_text).unwrap();
    }
    let out = Command::new(py)
        .args(["-c", DRIVER])
        .arg(&trace)
        .arg(&modules)
        .arg(lines.len().to_string())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}: {text}{}",
        run_dir.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let n: Vec<usize> = text
        .split_whitespace()
        .map(|w| w.parse().unwrap())
        .collect();
    let (rows, acting) = (n[0], n[1]);
    // One row per drone, cycle and gene: at least one cycle per drone, and some chose.
    assert!(rows >= lines.len() * shape.genes(), "{rows} rows");
    assert!(
        acting > 0 && acting < rows,
        "{acting} of {rows} rows chose actions"
    );
    eprintln!(
        "{}: {} drones, {rows} gene-trace rows ({acting} chose actions) agree",
        run_dir.file_name().unwrap().to_string_lossy(),
        lines.len()
    );
    lines.len()
}

#[test]
fn exported_python_returns_the_actions_of_every_gene_trace_row() {
    let Some(py) = python() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let tif = fixture("maps/geotiff/int16-strips.tif");
    let landscapes: [&[&str]; 3] = [
        &[],
        &["--landscape", "rastrigin"],
        &["--landscape", &tif, "--target", "800,600"],
    ];
    let mut flights = 0;
    for (l, landscape) in landscapes.iter().enumerate() {
        for (a, algorithm) in ["gep", "clonal"].iter().enumerate() {
            let dir = evolve(
                &tmp.path().join(format!("{l}-{algorithm}")),
                algorithm,
                landscape,
            );
            flights += agree(py, &dir, 30, (10 * l + a) as u64);
        }
    }
    assert!(flights >= 200, "{flights} flights");
}

#[test]
fn text_that_is_no_whole_number_of_genes_is_refused() {
    for cmd in ["decode", "export"] {
        refused(
            &run(&[cmd, "--head", "2", "IabcdIabcd"]),
            "wrong length for head 2",
        );
        refused(&run(&[cmd, "IabcdefghGabcdefgh"]), "2 genes of head 2");
        refused(&run(&[cmd, "Iabcd Iab"]), "gene 2: incomplete gene");
    }
    // Spaces separate genes without a head; Figure 3 stays one gene of any length.
    let t = ok(run(&["export", "Iabcd kabcd Ilfka"]));
    assert!(
        t.contains("3 genes; 2 dropped, which cannot change any action: 1 and 2"),
        "{t}"
    );
    assert!(
        t.contains("gene 3: I(ascent, facing, velocity->accelerate, x)"),
        "{t}"
    );
    let t = ok(run(&["decode", "IhIIG(25.1)jhhekccixhcifkcfab"]));
    assert!(t.contains("orf length: 17"), "{t}");
    let j: serde_json::Value =
        serde_json::from_str(&ok(run(&["export", "--format", "json", "Ilfka"]))).unwrap();
    assert_eq!(j["live"][0]["tree"]["args"][2]["action"], "accelerate");
    let d = ok(run(&["export", "--format", "dot", "Ilfka"]));
    assert!(d.starts_with("digraph controller {"), "{d}");
    refused(
        &run(&["export", "--drone", "2", "nofile.kexpr"]),
        "no such file",
    );
}

#[test]
fn export_simplifies_fixed_tests_and_genes_that_face_what_the_scenario_lacks() {
    // G(integrity, integrity, ascend, …) is always true; I(x, y, I(x, y, …), …)'s inner
    // test is decided by the outer one.
    let text = ok(run(&["export", "GeelIabkf IabIlabkf"]));
    assert!(
        text.contains("# simplified: gene 1: G(integrity, integrity, …) always takes its true branch (it compares a value with itself); its false branch is dropped"),
        "{text}"
    );
    assert!(text.contains("gene 1: always(ascent->ascend)"), "{text}");
    assert!(text.contains("path has decided it"), "{text}");
    assert!(
        text.contains(
            "# simplified K-expression (flies as the original): Geel(0)(0)(0)(0)(0) IabIlabk(0)"
        ),
        "{text}"
    );
    let raw = ok(run(&["export", "--no-simplify", "GeelIabkf"]));
    assert!(
        raw.contains("gene 1: G(integrity, integrity, ascent->ascend, I("),
        "{raw}"
    );
    assert!(!raw.contains("simplified:"), "{raw}");
    let json: serde_json::Value =
        serde_json::from_str(&ok(run(&["export", "--format", "json", "GeelIabkf"]))).unwrap();
    assert_eq!(json["simplified"].as_array().unwrap().len(), 1);
    assert_eq!(json["kexpr"], "Geel(0)(0)(0)(0)(0)");
    // A scenario without a moving object (a blind movement sensor): a gene whose only
    // action faces it is dropped, and said; without the config it is kept.
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("blind.toml");
    std::fs::write(&cfg, "[scenario]\nmovement_range = 0.0\n").unwrap();
    let gone = ok(run(&[
        "export",
        "--config",
        cfg.to_str().unwrap(),
        "Iabhj Iabkf",
    ]));
    assert!(
        gone.contains("# simplified: gene 1 dropped: its only actions face the moving object, which the scenario lacks"),
        "{gone}"
    );
    assert!(!gone.contains("gene 1: I("), "{gone}");
    assert!(
        gone.contains("gene 2: I(x, y, velocity->accelerate"),
        "{gone}"
    );
    assert!(ok(run(&["export", "Iabhj"]))
        .contains("gene 1: I(x, y, movement_angle->face the moving object"));
}

/// The trajectory's `actions` of each drone's cycle N are the actions of the gene trace's
/// rows of that cycle, joined gene by gene, in the same words (issue 34: one recorder).
fn same_actions(trajectory: &Path, gene_trace: &Path) {
    use std::collections::BTreeMap;
    let mut want: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
    let mut g = csv::Reader::from_path(gene_trace).unwrap();
    let h: Vec<String> = g.headers().unwrap().iter().map(String::from).collect();
    let col = |name: &str| h.iter().position(|x| x == name).unwrap();
    for row in g.records().map(Result::unwrap) {
        let actions = want
            .entry((row[col("drone")].into(), row[col("cycle")].into()))
            .or_default();
        actions.extend(
            row[col("actions")]
                .split(';')
                .filter(|a| !a.is_empty())
                .map(String::from),
        );
    }
    let mut t = csv::Reader::from_path(trajectory).unwrap();
    let h: Vec<String> = t.headers().unwrap().iter().map(String::from).collect();
    let tcol = |name: &str| h.iter().position(|x| x == name).unwrap();
    let mut rows = 0;
    for row in t.records().map(Result::unwrap) {
        let key = (
            row[tcol("drone")].to_string(),
            row[tcol("cycle")].to_string(),
        );
        let got: Vec<&str> = row[tcol("actions")]
            .split(';')
            .filter(|a| !a.is_empty())
            .collect();
        let want = want.get(&key).cloned().unwrap_or_default();
        assert_eq!(got, want, "drone {} cycle {}", key.0, key.1);
        rows += 1;
    }
    assert!(rows > 1, "{rows} trajectory rows");
}

#[test]
fn the_gene_trace_says_which_branch_each_test_took_and_which_actions_changed_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let trace = tmp.path().join("genes.csv");
    let path = tmp.path().join("path.csv");
    // Gene 1 always faces the moving object (velocity >= 0), which a blind movement
    // sensor never sees; gene 2 accelerates while altitude <= velocity, else turns right.
    let cfg = tmp.path().join("blind.toml");
    std::fs::write(&cfg, "[scenario]\nmovement_range = 0.0\n").unwrap();
    ok(run(&[
        "fly",
        "--config",
        cfg.to_str().unwrap(),
        "--head",
        "1",
        "--backend",
        "cpu",
        "--gene-trace",
        trace.to_str().unwrap(),
        "--trajectory",
        path.to_str().unwrap(),
        "Gk(0)hl Ickkf",
    ]));
    same_actions(&path, &trace);
    let mut r = csv::Reader::from_path(&trace).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        &header[header.len() - 3..],
        ["actions", "unchanged", "branches"]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let first = &rows[0];
    assert_eq!(&first[col("gene")], "1");
    assert_eq!(
        &first[col("branches")],
        format!("G0({}>=0)=true", &first[col("velocity")])
    );
    assert_eq!(&first[col("actions")], "face the moving object");
    // Unseen, facing it changes nothing, on every cycle.
    for row in rows.iter().filter(|r| &r[col("gene")] == "1") {
        assert_eq!(&row[col("unchanged")], "face the moving object", "{row:?}");
    }
    let second = &rows[1];
    let v: i64 = second[col("velocity")].parse().unwrap();
    let c: i64 = second[col("altitude")].parse().unwrap();
    assert_eq!(&second[col("branches")], format!("I0({c}<={v})={}", c <= v));
    assert_eq!(
        &second[col("actions")],
        if c <= v { "accelerate" } else { "rotate right" }
    );
}
