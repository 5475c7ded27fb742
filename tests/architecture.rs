//! The source tree's architecture, checked by reading `src/` as text (nothing is built or
//! run): the library never reaches up into the command line, no two files import each
//! other, no file outgrows one concern, and the layers of `src/lib.rs` only depend
//! downwards. Each test lists every offence it finds, not just the first.
//!
//! What counts as an import of file B by file A: a path in A's code (a `use` item, or a
//! qualified path such as `crate::a::b::f(…)` or `super::x::Y`) that names B's module or
//! something inside it. A path is resolved as rustc would: `crate::` from the crate root,
//! `self::` and `super::` from the module the path is written in (inline modules such as
//! `#[cfg(test)] mod tests { … }` included, so a test module's `use super::*` names its
//! own file), and a bare path from that module when its first segment is a child module
//! with a file. It names the source file of the longest module prefix that has one
//! (`src/a/b.rs` or `src/a/b/mod.rs`, else `src/a.rs`, …, else `src/lib.rs`). Comments
//! (doc comments included, so rustdoc links do not count) and string and character
//! literals are not code. Not imports: `mod x;` declarations, and a folder module's file
//! (`mod.rs`, or `a.rs` beside `a/`) naming the modules inside its folder, `pub use`
//! re-exports and all (how a folder module works: the parent holds its children; a child
//! naming its parent is an import). `src/main.rs` is the binary, outside the library's
//! modules. Code inside `#[cfg(test)]` modules counts, but for the layers (see
//! [`LAYERS_COVER_TEST_CODE`]).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// Files allowed over [`MAX_LINES`], each with the note that says why it holds one
/// concept.
const LONG_FILES: &[(&str, &str)] = &[];

/// The most lines a file under `src/` may have (`wc -l`, unit tests included).
const MAX_LINES: usize = 600;

/// The layers, top to bottom, by top-level module (`src/NAME.rs` or `src/NAME/`): a file
/// may import its own layer and those below it, never one above. Names not (or no
/// longer) in the tree are allowed, so the table can lead a move.
const LAYERS: &[&[&str]] = &[
    // The binary's command line: parses and prints.
    &["cli"],
    // Studies over many runs: the paper's tables, reproduce, compare, statistics, reports,
    // the main job; beside them, the other commands' work as library calls.
    &["study", "tools"],
    // The run lifecycle: requests, the evaluator, single runs and islands, MPI.
    &["session"],
    // Every file a run writes: run directory, lock, checkpoint, history, writer thread,
    // observers, end files (which draw the plots and the viewer).
    &["persist"],
    // Measurements, plots and the 3-D flight viewer of runs (all import `run`).
    &["measure", "plot", "viewer"],
    // Configs, run state, the driver and its one generation loop, islands, ask/tell.
    &["run"],
    &["algo"],
    &["eval"],
    &["world"],
    // The CPU twin of the shaders (`sim::fixed`, `drone`, `fly`): `world` builds its
    // tables and senses the ground as the drones do.
    &["sim"],
    &["genome"],
    &["layout", "names"],
];

/// Whether code inside `#[cfg(test)]` modules must keep to the layers too. Off: a unit
/// test may borrow a higher layer's helpers (a random population from `algo`), which the
/// library itself does not depend on. (On, today's tree adds five imports of `algo` and
/// `eval` from the tests of `eval/gpu/batch.rs` and `genome/store.rs`.)
const LAYERS_COVER_TEST_CODE: bool = false;

// ----- the scanner -----------------------------------------------------------------------

/// One file of the tree.
#[derive(Debug)]
struct SourceFile {
    /// The path from the crate root, `src/a/b.rs`.
    path: String,
    /// Its module path: `[]` for `src/lib.rs`, `["a", "b"]` for `src/a/b.rs` or
    /// `src/a/b/mod.rs`.
    module: Vec<String>,
    /// Whether it is a folder module's file (`mod.rs`, `lib.rs`, or `a.rs` beside `a/`).
    folder: bool,
    /// Its text.
    text: String,
}

/// One path in code that names another file.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Reference {
    /// The importing file, an index into the files.
    from: usize,
    /// The file named.
    to: usize,
    /// 1-based line of the path's first segment.
    line: usize,
    /// The path as resolved from the crate root, `crate::a::b::C`.
    path: String,
    /// A `pub use` (any `pub(…)` too).
    public_use: bool,
    /// Inside a `#[cfg(test)]` module.
    test: bool,
}

/// The module path of a file's path under `src/`, and whether it is a `mod.rs` or
/// `lib.rs`; `None` for `main.rs` and for what is not a `.rs` file.
fn module_of(relative: &str) -> Option<(Vec<String>, bool)> {
    let stem = relative.strip_suffix(".rs")?;
    let mut parts: Vec<String> = stem.split('/').map(str::to_string).collect();
    match parts.last().map(String::as_str) {
        Some("main") if parts.len() == 1 => None,
        Some("lib") if parts.len() == 1 => Some((Vec::new(), true)),
        Some("mod") => {
            parts.pop();
            Some((parts, true))
        }
        _ => Some((parts, false)),
    }
}

/// Every `.rs` file under `src/` but `main.rs`, sorted by path.
fn load_tree() -> Vec<SourceFile> {
    fn walk(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
        for entry in std::fs::read_dir(dir).expect("a readable folder") {
            let path = entry.expect("a readable entry").path();
            if path.is_dir() {
                walk(&path, root, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let relative = path
                    .strip_prefix(root)
                    .expect("under src")
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((relative, std::fs::read_to_string(&path).expect("UTF-8")));
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&root, &root, &mut files);
    files.sort();
    tree(files)
}

/// The files of a tree given as `(path under src/, text)`.
fn tree(files: Vec<(String, String)>) -> Vec<SourceFile> {
    let dirs: BTreeSet<String> = files
        .iter()
        .filter_map(|(p, _)| p.rsplit_once('/').map(|(d, _)| d.to_string()))
        .collect();
    files
        .into_iter()
        .filter_map(|(relative, text)| {
            let (module, mod_rs) = module_of(&relative)?;
            let folder = mod_rs || dirs.contains(&module.join("/"));
            Some(SourceFile {
                path: format!("src/{relative}"),
                module,
                folder,
                text,
            })
        })
        .collect()
}

/// The text with comments and string and character literals blanked (newlines kept, so
/// lines stay where they were).
fn strip(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, s: &[char]| {
        for &ch in s {
            out.push(if ch == '\n' { '\n' } else { ' ' });
        }
    };
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < c.len() {
        let rest = &c[i..];
        // Line comment (`//`, `///`, `//!`).
        if rest.starts_with(&['/', '/']) {
            let end = rest.iter().position(|&ch| ch == '\n').unwrap_or(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
            continue;
        }
        // Block comment, nested.
        if rest.starts_with(&['/', '*']) {
            let (mut depth, mut j) = (0usize, 0);
            while j < rest.len() {
                if rest[j..].starts_with(&['/', '*']) {
                    depth += 1;
                    j += 2;
                } else if rest[j..].starts_with(&['*', '/']) {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            blank(&mut out, &rest[..j]);
            i += j;
            continue;
        }
        let after_ident = i > 0 && ident(c[i - 1]);
        // Raw strings: r"…", r#"…"#, br#"…"#, cr"…".
        if !after_ident {
            let prefix = match rest {
                ['r', ..] => 1,
                ['b' | 'c', 'r', ..] => 2,
                _ => 0,
            };
            if prefix > 0 {
                let hashes = rest[prefix..].iter().take_while(|&&ch| ch == '#').count();
                if rest.get(prefix + hashes) == Some(&'"') {
                    let body = prefix + hashes + 1;
                    let mut j = body;
                    while j < rest.len() {
                        if rest[j] == '"'
                            && rest[j + 1..]
                                .iter()
                                .take(hashes)
                                .filter(|&&h| h == '#')
                                .count()
                                == hashes
                        {
                            j += 1 + hashes;
                            break;
                        }
                        j += 1;
                    }
                    blank(&mut out, &rest[..j]);
                    i += j;
                    continue;
                }
            }
        }
        // Strings: "…", b"…", c"…".
        let quote = match rest {
            ['"', ..] => Some(0),
            ['b' | 'c', '"', ..] if !after_ident => Some(1),
            _ => None,
        };
        if let Some(q) = quote {
            let mut j = q + 1;
            while j < rest.len() && rest[j] != '"' {
                j += if rest[j] == '\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
            continue;
        }
        // Character literals ('a', '\n', '\u{…}', b'x'); a lifetime ('a) stays.
        let tick = match rest {
            ['\'', ..] => Some(0),
            ['b', '\'', ..] if !after_ident => Some(1),
            _ => None,
        };
        if let Some(q) = tick {
            let body = &rest[q + 1..];
            let len = match body {
                ['\\', ..] => body
                    .iter()
                    .skip(1)
                    .position(|&ch| ch == '\'')
                    .map(|p| p + 2),
                [_, '\'', ..] => Some(1),
                _ => None,
            };
            if let Some(len) = len {
                let end = q + 1 + len + 1;
                blank(&mut out, &rest[..end]);
                i += end;
                continue;
            }
        }
        out.push(c[i]);
        i += 1;
    }
    out
}

/// A token of stripped code: an identifier (keywords included; `$crate` reads `crate`),
/// `::`, or one other character.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Token {
    text: String,
    line: usize,
}

fn tokens(code: &str) -> Vec<Token> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() || ch == '$' {
            i += 1;
        } else if ch.is_alphabetic() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            let mut text: String = c[start..i].iter().collect();
            // A raw identifier, r#name.
            if text == "r"
                && c.get(i) == Some(&'#')
                && c.get(i + 1).is_some_and(|n| n.is_alphabetic())
            {
                let s = i + 1;
                i = s;
                while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                    i += 1;
                }
                text = c[s..i].iter().collect();
            }
            out.push(Token { text, line });
        } else if ch.is_ascii_digit() {
            // A number (its suffix included), not a path.
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_' || c[i] == '.') {
                if c[i] == '.' && !c.get(i + 1).is_some_and(|n| n.is_ascii_digit()) {
                    break;
                }
                i += 1;
            }
        } else if ch == ':' && c.get(i + 1) == Some(&':') {
            out.push(Token {
                text: "::".into(),
                line,
            });
            i += 2;
        } else {
            out.push(Token {
                text: ch.to_string(),
                line,
            });
            i += 1;
        }
    }
    out
}

fn is_ident(t: &str) -> bool {
    t.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
}

/// The paths of a use tree starting at `toks[i]`, each with the line of its first
/// segment, prefixed by `prefix`; returns them and the index after the tree.
fn use_tree(
    toks: &[Token],
    mut i: usize,
    prefix: &[String],
    line: usize,
) -> (Vec<(Vec<String>, usize)>, usize) {
    let mut path = prefix.to_vec();
    let mut line = if prefix.is_empty() { None } else { Some(line) };
    if toks.get(i).is_some_and(|t| t.text == "::") {
        i += 1;
    }
    loop {
        let Some(t) = toks.get(i) else {
            return (vec![(path, line.unwrap_or(0))], i);
        };
        if t.text == "{" {
            let mut out = Vec::new();
            i += 1;
            while toks.get(i).is_some_and(|t| t.text != "}") {
                let at = line.unwrap_or(toks[i].line);
                let (paths, next) = use_tree(toks, i, &path, at);
                out.extend(paths);
                i = next;
                if toks.get(i).is_some_and(|t| t.text == ",") {
                    i += 1;
                }
            }
            return (out, i + 1);
        }
        if t.text == "*" {
            return (vec![(path, line.unwrap_or(t.line))], i + 1);
        }
        if !is_ident(&t.text) {
            return (vec![(path, line.unwrap_or(t.line))], i);
        }
        // `self` in a group names the group's prefix.
        if t.text != "self" || path.is_empty() {
            path.push(t.text.clone());
        }
        line.get_or_insert(t.line);
        i += 1;
        match toks.get(i).map(|t| t.text.as_str()) {
            Some("::") => i += 1,
            Some("as") => return (vec![(path, line.unwrap_or(0))], i + 2),
            _ => return (vec![(path, line.unwrap_or(0))], i),
        }
    }
}

/// A path as written, before resolution: its segments, its line, and whether it comes
/// from a `pub use`, with the inline modules it is written inside.
#[derive(Debug)]
struct Written {
    segments: Vec<String>,
    line: usize,
    public_use: bool,
    inline: Vec<String>,
    test: bool,
}

/// Every path of a file's code: `use` trees expanded, and qualified paths elsewhere.
fn written_paths(text: &str) -> Vec<Written> {
    let toks = tokens(&strip(text));
    let mut out = Vec::new();
    // Inline modules: (name, brace depth inside it, whether `#[cfg(test)]`).
    let mut inline: Vec<(String, usize, bool)> = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    while i < toks.len() {
        let t = &toks[i].text;
        match t.as_str() {
            "{" => {
                depth += 1;
                if i >= 2 && toks[i - 2].text == "mod" && is_ident(&toks[i - 1].text) {
                    // The attribute before `mod` (and its `pub`, if any).
                    let mut k = i - 2;
                    if k >= 1 && toks[k - 1].text == "pub" {
                        k -= 1;
                    }
                    let attr: String = toks[k.saturating_sub(7)..k]
                        .iter()
                        .map(|t| t.text.as_str())
                        .collect();
                    inline.push((toks[i - 1].text.clone(), depth, attr == "#[cfg(test)]"));
                }
                i += 1;
                continue;
            }
            "}" => {
                if inline.last().is_some_and(|(_, d, _)| *d == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
                i += 1;
                continue;
            }
            _ => {}
        }
        let here: Vec<String> = inline.iter().map(|(n, _, _)| n.clone()).collect();
        let test = inline.iter().any(|(_, _, t)| *t);
        if t == "use" {
            let public = i >= 1
                && (toks[i - 1].text == "pub"
                    || (toks[i - 1].text == ")" && {
                        let open = toks[..i - 1].iter().rposition(|t| t.text == "(");
                        open.is_some_and(|o| o >= 1 && toks[o - 1].text == "pub")
                    }));
            let (paths, next) = use_tree(&toks, i + 1, &[], toks[i].line);
            for (segments, line) in paths {
                out.push(Written {
                    segments,
                    line,
                    public_use: public,
                    inline: here.clone(),
                    test,
                });
            }
            i = next.max(i + 1);
            continue;
        }
        let starts_path = is_ident(t)
            && toks.get(i + 1).is_some_and(|n| n.text == "::")
            && (i == 0 || toks[i - 1].text != "::");
        if starts_path {
            let mut segments = vec![t.clone()];
            let mut j = i + 1;
            while toks.get(j).is_some_and(|n| n.text == "::")
                && toks.get(j + 1).is_some_and(|n| is_ident(&n.text))
            {
                segments.push(toks[j + 1].text.clone());
                j += 2;
            }
            out.push(Written {
                segments,
                line: toks[i].line,
                public_use: false,
                inline: here,
                test,
            });
            i = j;
            continue;
        }
        i += 1;
    }
    out
}

/// Every reference from one file of `files` to another.
fn references(files: &[SourceFile]) -> Vec<Reference> {
    let by_module: HashMap<&[String], usize> = files
        .iter()
        .enumerate()
        .map(|(k, f)| (f.module.as_slice(), k))
        .collect();
    let mut out = Vec::new();
    for (from, f) in files.iter().enumerate() {
        for w in written_paths(&f.text) {
            let mut current = f.module.clone();
            current.extend(w.inline.iter().cloned());
            let mut segs = w.segments.as_slice();
            let bare = !matches!(segs[0].as_str(), "crate" | "self" | "super");
            let mut absolute = match segs[0].as_str() {
                "crate" => {
                    segs = &segs[1..];
                    Vec::new()
                }
                "self" => {
                    segs = &segs[1..];
                    current.clone()
                }
                "super" => {
                    let mut base = current.clone();
                    while segs.first().is_some_and(|s| s == "super") {
                        base.pop();
                        segs = &segs[1..];
                    }
                    base
                }
                _ => current.clone(),
            };
            absolute.extend(segs.iter().cloned());
            let Some(to) = (0..=absolute.len())
                .rev()
                .find_map(|n| by_module.get(&absolute[..n]).copied())
            else {
                continue;
            };
            // A bare path names a file only through a child module of its own.
            if bare
                && !(files[to].module.len() > f.module.len()
                    && files[to].module.starts_with(&f.module))
            {
                continue;
            }
            if to == from {
                continue;
            }
            out.push(Reference {
                from,
                to,
                line: w.line,
                path: std::iter::once("crate".to_string())
                    .chain(absolute)
                    .collect::<Vec<_>>()
                    .join("::"),
                public_use: w.public_use,
                test: w.test,
            });
        }
    }
    out
}

/// The references that are imports: all but a folder module's file naming what lies in
/// its folder.
fn imports(files: &[SourceFile]) -> Vec<Reference> {
    references(files)
        .into_iter()
        .filter(|r| {
            let (a, b) = (&files[r.from], &files[r.to]);
            !(a.folder && b.module.len() > a.module.len() && b.module.starts_with(&a.module))
        })
        .collect()
}

/// `src/a.rs:12 crate::b::C`, marked when in test code.
fn at(files: &[SourceFile], r: &Reference) -> String {
    let test = if r.test { " (#[cfg(test)])" } else { "" };
    format!("{}:{} {}{test}", files[r.from].path, r.line, r.path)
}

// ----- the rules -------------------------------------------------------------------------

/// Every file outside `src/cli/` that names a module of `cli`.
fn cli_offences(files: &[SourceFile]) -> Vec<String> {
    let mut out = Vec::new();
    for r in references(files) {
        let from = &files[r.from];
        if from.module.first().is_some_and(|m| m == "cli") {
            continue;
        }
        if files[r.to].module.first().is_some_and(|m| m == "cli") {
            out.push(at(files, &r));
        }
    }
    out
}

/// Every pair of files that import each other, with one import each way.
fn mutual_offences(files: &[SourceFile]) -> Vec<String> {
    let mut first: BTreeMap<(usize, usize), Reference> = BTreeMap::new();
    for r in imports(files) {
        first.entry((r.from, r.to)).or_insert(r);
    }
    let mut out = Vec::new();
    for ((a, b), r) in &first {
        if a < b {
            if let Some(back) = first.get(&(*b, *a)) {
                out.push(format!(
                    "{} <-> {} ({}; {})",
                    files[*a].path,
                    files[*b].path,
                    at(files, r),
                    at(files, back)
                ));
            }
        }
    }
    out
}

/// Every file over [`MAX_LINES`] not in [`LONG_FILES`], with its line count.
fn length_offences(files: &[SourceFile]) -> Vec<String> {
    files
        .iter()
        .map(|f| (f, f.text.bytes().filter(|&b| b == b'\n').count()))
        .filter(|(f, n)| *n > MAX_LINES && !LONG_FILES.iter().any(|(p, _)| *p == f.path))
        .map(|(f, n)| format!("{}: {n} lines", f.path))
        .collect()
}

/// The layer of a top-level module, 0 at the top.
fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// Every import of a higher layer, and every top-level module the table lacks.
fn layer_offences(files: &[SourceFile]) -> Vec<String> {
    let mut out = Vec::new();
    let unplaced: BTreeSet<&str> = files
        .iter()
        .filter_map(|f| f.module.first())
        .map(String::as_str)
        .filter(|m| layer(m).is_none())
        .collect();
    for m in unplaced {
        out.push(format!(
            "src/{m}: a top-level module the LAYERS table does not place"
        ));
    }
    let mut seen = BTreeSet::new();
    for r in imports(files) {
        let (Some(a), Some(b)) = (files[r.from].module.first(), files[r.to].module.first()) else {
            continue;
        };
        let (Some(la), Some(lb)) = (layer(a), layer(b)) else {
            continue;
        };
        if lb < la && (LAYERS_COVER_TEST_CODE || !r.test) && seen.insert((r.from, r.to)) {
            out.push(format!(
                "{} ({a}) imports {} ({b}), a layer above it: {}",
                files[r.from].path,
                files[r.to].path,
                at(files, &r)
            ));
        }
    }
    out
}

fn assert_none(what: &str, offences: Vec<String>) {
    assert!(
        offences.is_empty(),
        "{what}: {} found\n  {}",
        offences.len(),
        offences.join("\n  ")
    );
}

#[test]
fn no_module_outside_cli_imports_cli() {
    assert_none(
        "files outside src/cli/ and src/main.rs that name crate::cli",
        cli_offences(&load_tree()),
    );
}

#[test]
fn no_two_files_import_each_other() {
    assert_none(
        "pairs of files under src/ that import each other",
        mutual_offences(&load_tree()),
    );
}

#[test]
fn no_file_is_over_600_lines() {
    let files = load_tree();
    for (path, why) in LONG_FILES {
        assert!(
            files.iter().any(|f| f.path == *path),
            "LONG_FILES names {path}, which is not in the tree"
        );
        assert!(
            !why.trim().is_empty(),
            "LONG_FILES gives no reason for {path}"
        );
    }
    assert_none(
        &format!("files under src/ over {MAX_LINES} lines (wc -l) and not in LONG_FILES"),
        length_offences(&files),
    );
}

#[test]
fn no_layer_imports_one_above_it() {
    assert_none(
        "imports of a higher layer (see LAYERS)",
        layer_offences(&load_tree()),
    );
}

// ----- the scanner's own tests -----------------------------------------------------------

/// A tree from `(path under src/, text)` pairs.
fn toy(files: &[(&str, &str)]) -> Vec<SourceFile> {
    tree(
        files
            .iter()
            .map(|(p, t)| (p.to_string(), t.to_string()))
            .collect(),
    )
}

/// Each reference of a toy tree as `from -> to (path)`.
fn toy_refs(files: &[SourceFile]) -> Vec<String> {
    references(files)
        .iter()
        .map(|r| {
            format!(
                "{} -> {}{}",
                files[r.from].path,
                files[r.to].path,
                if r.public_use { " (pub use)" } else { "" }
            )
        })
        .collect()
}

#[test]
fn comments_and_literals_are_not_code() {
    let code = strip(
        "a // crate::x\n/* crate::y /* nested */ crate::z */ b\n\"crate::s \\\" crate::t\"\n\
         r#\"crate::u \"# c 'x' '\\'' b'{' &'static str\n",
    );
    assert!(!code.contains("crate"), "{code}");
    assert_eq!(code.lines().count(), 4, "lines are kept");
    let words: Vec<&str> = code.split_whitespace().collect();
    assert_eq!(words, ["a", "b", "c", "&'static", "str"]);
}

#[test]
fn use_trees_expand_and_paths_resolve_as_rustc_does() {
    let files = toy(&[
        ("lib.rs", "pub mod a; pub mod b;"),
        (
            "a/mod.rs",
            "//! See [`crate::b::Thing`].\npub mod x;\npub mod y;\npub use x::X;\n\
             use crate::b::{self, deep::{D, E as F}};\nfn f() { y::g(); }",
        ),
        ("a/x.rs", "use super::y::Y;\npub struct X;"),
        (
            "a/y.rs",
            "pub fn g() { let s = \"crate::b\"; super::super::b::h(); }\n\
             #[cfg(test)]\nmod tests {\n    use super::*;\n    use self::inner::Z;\n}",
        ),
        (
            "b.rs",
            "pub mod deep;\npub fn h() { std::mem::drop(1); Vec::<u8>::new(); }",
        ),
        (
            "b/deep.rs",
            "pub struct D; pub(crate) use crate::a::x::X as Y;",
        ),
        ("main.rs", "use immunooptidrone::a::x::X;"),
    ]);
    assert_eq!(
        toy_refs(&files),
        [
            "src/a/mod.rs -> src/a/x.rs (pub use)",
            "src/a/mod.rs -> src/b.rs",
            "src/a/mod.rs -> src/b/deep.rs",
            "src/a/mod.rs -> src/b/deep.rs",
            "src/a/mod.rs -> src/a/y.rs",
            "src/a/x.rs -> src/a/y.rs",
            "src/a/y.rs -> src/b.rs",
            "src/b/deep.rs -> src/a/x.rs (pub use)",
        ]
    );
    // The folder module naming its children is no import; another file's re-export is.
    let imported: Vec<String> = imports(&files)
        .iter()
        .map(|r| format!("{} -> {}", files[r.from].path, files[r.to].path))
        .collect();
    assert_eq!(
        imported,
        [
            "src/a/mod.rs -> src/b.rs",
            "src/a/mod.rs -> src/b/deep.rs",
            "src/a/mod.rs -> src/b/deep.rs",
            "src/a/x.rs -> src/a/y.rs",
            "src/a/y.rs -> src/b.rs",
            "src/b/deep.rs -> src/a/x.rs",
        ]
    );
}

#[test]
fn the_rules_name_every_offence() {
    let files = toy(&[
        ("lib.rs", "pub mod cli; pub mod run; pub mod world;"),
        ("cli/mod.rs", "pub struct Args;"),
        ("run/mod.rs", "pub mod a; pub mod b; use crate::cli::Args;"),
        ("run/a.rs", "use super::b::B; pub struct A;"),
        ("run/b.rs", "pub struct B; fn f(_: super::a::A) {}"),
        (
            "world.rs",
            "fn f() { crate::run::a::A; }\n#[cfg(test)]\nmod tests { use crate::run::b::B; }",
        ),
    ]);
    assert_eq!(cli_offences(&files), ["src/run/mod.rs:1 crate::cli::Args"]);
    assert_eq!(
        mutual_offences(&files),
        [
            "src/run/a.rs <-> src/run/b.rs (src/run/a.rs:1 crate::run::b::B; \
          src/run/b.rs:1 crate::run::a::A)"
        ]
    );
    assert_eq!(
        layer_offences(&files),
        [
            "src/run/mod.rs (run) imports src/cli/mod.rs (cli), a layer above it: \
             src/run/mod.rs:1 crate::cli::Args",
            "src/world.rs (world) imports src/run/a.rs (run), a layer above it: \
             src/world.rs:1 crate::run::a::A",
        ]
    );
    let long = toy(&[("lib.rs", &"\n".repeat(MAX_LINES + 1))]);
    assert_eq!(
        length_offences(&long),
        [format!("src/lib.rs: {} lines", MAX_LINES + 1)]
    );
}
