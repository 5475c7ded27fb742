//! Help that matches behaviour: every subcommand of the command line (read from clap's own
//! command, so commands added later are covered) accepts every value its `--help` lists
//! for a choice, and each command's help names the formats, algorithms and meanings of
//! `auto` it takes. Values a command would refuse after parsing are not listed for it.

use std::process::Command;

use clap::CommandFactory;
use immunooptidrone::cli::Cli;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_immunooptidrone"));
    c.env_remove("RUST_LOG");
    c
}

/// A small invocation of a subcommand that gets past argument checks quickly, for trying
/// one value of one of its choices; `None` where the value is checked by parsing alone.
fn small(sub: &str, dir: &std::path::Path) -> Option<Vec<String>> {
    let out = dir.join("out").display().to_string();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect();
    match sub {
        "run" => Some(s(&[
            "run",
            "--generations",
            "0",
            "--population",
            "4",
            "--quiet",
            "--no-plots",
            "--force",
            "--out",
            &out,
        ])),
        "export" => Some(s(&["export", "Ilfka"])),
        "verify" => Some(s(&[
            "verify",
            "--population",
            "8",
            "--genes",
            "2",
            "--head",
            "2",
        ])),
        "bench" => Some(s(&[
            "bench",
            "--population",
            "8",
            "--genes",
            "2",
            "--head",
            "2",
            "--repeats",
            "1",
            "--no-host",
        ])),
        "fly" => Some(s(&["fly", "--head", "1", "lk"])),
        "compare" => Some(s(&[
            "compare",
            "--max-evaluations",
            "5",
            "--seeds",
            "1",
            "--force",
            "--out",
            &out,
        ])),
        _ => None,
    }
}

#[test]
fn every_listed_value_is_accepted_by_its_command() {
    let t = tempfile::tempdir().unwrap();
    let cmd = Cli::command();
    let mut tried = 0;
    for sub in cmd.get_subcommands() {
        let name = sub.get_name().to_string();
        for arg in sub.get_arguments() {
            let values = arg.get_possible_values();
            // A flag's true/false are not choices a user types.
            if values.is_empty() || !arg.get_action().takes_values() {
                continue;
            }
            let Some(long) = arg.get_long() else {
                // A positional choice: parsing is its whole check.
                for v in &values {
                    let r = Cli::command().try_get_matches_from([
                        "immunooptidrone",
                        &name,
                        v.get_name(),
                    ]);
                    assert!(r.is_ok(), "{name} {}: {r:?}", v.get_name());
                    tried += 1;
                }
                continue;
            };
            for v in &values {
                let value = v.get_name();
                let Some(mut args) = small(&name, t.path()) else {
                    let mut argv = vec!["immunooptidrone".to_string(), name.clone()];
                    argv.extend(["--".to_string() + long, value.to_string()]);
                    if name == "plot" || name == "decode" || name == "inspect" {
                        argv.push("x".into());
                    }
                    let r = Cli::command().try_get_matches_from(&argv);
                    assert!(r.is_ok(), "{argv:?}: {r:?}");
                    tried += 1;
                    continue;
                };
                args.extend(["--".to_string() + long, value.to_string()]);
                let o = bin().args(&args).output().unwrap();
                let err = String::from_utf8_lossy(&o.stderr);
                // It may fail for want of a GPU (exit 1), never as a refused usage (2).
                assert_ne!(
                    o.status.code(),
                    Some(2),
                    "{args:?} refuses what its help lists: {err}"
                );
                assert!(!err.contains("panicked"), "{args:?}: {err}");
                tried += 1;
            }
        }
    }
    assert!(tried >= 20, "{tried} values tried");
}

fn help(sub: &str) -> String {
    let o = bin().args([sub, "--help"]).output().unwrap();
    assert!(o.status.success());
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn each_help_names_what_its_command_takes() {
    let run = help("run");
    for word in [
        "gep", "clonal", "clonalg", ".tif", ".png", ".csv", "ring", "random",
    ] {
        assert!(run.contains(word), "run --help lacks {word}");
    }
    let top = String::from_utf8(bin().arg("--help").output().unwrap().stdout).unwrap();
    assert!(top.contains("CLONALG"), "{top}");
    for sub in ["fly", "verify"] {
        let h = help(sub);
        for word in [".tif", ".png", ".csv"] {
            assert!(h.contains(word), "{sub} --help lacks {word}");
        }
    }
    assert!(help("reproduce").contains("report.json"));
    // One meaning of `auto` per command, said in that command's help.
    for sub in ["run", "fly", "reproduce"] {
        assert!(help(sub).contains("falling back to the CPU"), "{sub}");
    }
    for sub in ["verify", "bench"] {
        assert!(help(sub).contains("else software"), "{sub}");
    }
    // verify compares a wgpu backend with the CPU: it does not list `cpu`.
    let verify = help("verify");
    let backend = &verify[verify.find("--backend").unwrap()..];
    let values = &backend[..backend.find("\n      --").unwrap_or(backend.len())];
    assert!(
        !values.contains("- cpu") && !values.contains(" cpu,"),
        "{values}"
    );
}

/// What a newcomer reads first: the top-level help says what no command does, and
/// `run --help` says that `--no-plots` skips the 3-D viewer too.
#[test]
fn the_top_level_help_names_the_default_experiment() {
    let out = bin().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("With no command, runs the default experiment"),
        "{text}"
    );
    let out = bin().args(["run", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let at = text.find("--no-plots").unwrap();
    assert!(text[at..at + 200].contains("flights.html"), "{text}");
}
