//! The twins side by side, checked by reading them as text (nothing is built or run, no
//! adapter needed): each flight shader in `shaders/` and its CPU twin in `src/sim/` hold
//! the same functions under the same names, in the same order, by the rule in the doc of
//! `src/sim/mod.rs`:
//!
//! - counted are a WGSL file's top-level `fn`s, and a Rust file's top-level `fn`s and the
//!   methods of its top-level `impl` blocks, method `m` of `T` (or of `Trait for T`) as
//!   `t_m` with `T` in snake case (`Tables::cos` is the shader's `tables_cos`);
//! - a function with no twin carries the marker line `// twin: gpu-only` (in a shader) or
//!   `// twin: cpu-only` (in Rust) among the comment and attribute lines directly above
//!   it, and must then be absent from the other side;
//! - the rest must match one for one, in order.
//!
//! Each test lists every difference it finds, not just the first.

use std::collections::{BTreeMap, BTreeSet};

/// Each shader and its CPU twin.
const PAIRS: [(&str, &str); 3] = [
    ("shaders/fixed.wgsl", "src/sim/fixed.rs"),
    ("shaders/drone.wgsl", "src/sim/drone.rs"),
    ("shaders/fly.wgsl", "src/sim/fly.rs"),
];

/// Shaders with a twin checked elsewhere: `layout.wgsl` is `src/layout.rs`, whose
/// constants and structs `tests/layout.rs` compares through naga.
const NOT_PAIRED: [&str; 2] = ["shaders/layout.wgsl", "src/sim/mod.rs"];

/// The marker of a function with no twin, by the language it is written in.
const GPU_ONLY: &str = "gpu-only";
/// See [`GPU_ONLY`].
const CPU_ONLY: &str = "cpu-only";
/// What every marker line starts with.
const MARKER: &str = "// twin:";

/// The language of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Lang {
    Wgsl,
    Rust,
}

impl Lang {
    /// The only marker this language may carry.
    fn marker(self) -> &'static str {
        match self {
            Lang::Wgsl => GPU_ONLY,
            Lang::Rust => CPU_ONLY,
        }
    }
}

/// One counted function of a file.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Func {
    /// Its name as the rule counts it (`tables_cos` for `Tables::cos`).
    name: String,
    /// 1-based line of its `fn`.
    line: usize,
    /// Whether it carries its language's no-twin marker (a wrong marker is a problem of
    /// the file's, and marks nothing).
    marked: bool,
}

/// The counted functions of one file, and the file's malformed markers.
struct Scan {
    funcs: Vec<Func>,
    problems: Vec<String>,
}

/// The name after `fn ` in `line` (prefixes such as `pub`, `pub(crate)`, `const` already
/// allowed), or `None` when `line` declares no function.
fn fn_name(line: &str) -> Option<String> {
    let mut rest = line;
    loop {
        let before = rest;
        for prefix in [
            "pub(crate) ",
            "pub(super) ",
            "pub ",
            "const ",
            "unsafe ",
            "async ",
        ] {
            rest = rest.strip_prefix(prefix).unwrap_or(rest);
        }
        if rest == before {
            break;
        }
    }
    let rest = rest.strip_prefix("fn ")?;
    let end = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    Some(rest[..end].to_string())
}

/// `Tables` → `tables`, `DroneState` → `drone_state`.
fn snake(name: &str) -> String {
    let mut out = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.extend(c.to_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// The self type of a top-level `impl` line, in snake case: `impl Tables {` and
/// `impl Default for Tables {` both give `tables`; generics and paths are dropped.
fn impl_type(line: &str) -> Option<String> {
    let rest = line.strip_prefix("impl")?;
    if !(rest.starts_with(' ') || rest.starts_with('<')) {
        return None;
    }
    let rest = rest.trim_end().strip_suffix('{')?.trim();
    let ty = rest.rsplit(" for ").next().unwrap_or(rest);
    // `impl<T> X<T>`: drop the impl's generics, then the type's.
    let ty = if ty.starts_with('<') {
        let close = ty.find('>')?;
        ty[close + 1..].trim()
    } else {
        ty
    };
    let ty = ty.split('<').next()?.trim();
    let ty = ty.rsplit("::").next()?;
    Some(snake(ty))
}

/// Every counted function of `text`, in order, each marked or not, and every marker that
/// is malformed, of the wrong language, or above no function.
fn scan(text: &str, lang: Lang) -> Scan {
    let lines: Vec<&str> = text.lines().collect();
    let mut funcs = Vec::new();
    let mut problems = Vec::new();
    let mut used_markers = BTreeSet::new();
    let mut in_impl: Option<String> = None;
    for (i, &line) in lines.iter().enumerate() {
        let name = match (&in_impl, lang) {
            (_, Lang::Wgsl) => fn_name(line),
            (None, Lang::Rust) => {
                if let Some(ty) = impl_type(line) {
                    in_impl = Some(ty);
                    continue;
                }
                fn_name(line)
            }
            (Some(ty), Lang::Rust) => {
                if line.starts_with('}') {
                    in_impl = None;
                    continue;
                }
                line.strip_prefix("    ")
                    .filter(|l| !l.starts_with(' '))
                    .and_then(fn_name)
                    .map(|m| format!("{ty}_{m}"))
            }
        };
        let Some(name) = name else { continue };
        // The comment and attribute lines directly above the `fn`.
        let mut marked = false;
        let mut k = i;
        while k > 0 {
            let above = lines[k - 1].trim();
            if !(above.starts_with("//") || above.starts_with("#[") || above.starts_with('@')) {
                break;
            }
            if let Some(value) = above.strip_prefix(MARKER) {
                used_markers.insert(k - 1);
                marked |= value.trim() == lang.marker();
            }
            k -= 1;
        }
        funcs.push(Func {
            name,
            line: i + 1,
            marked,
        });
    }
    for (i, line) in lines.iter().enumerate() {
        let Some(value) = line.trim().strip_prefix(MARKER) else {
            continue;
        };
        let value = value.trim();
        if value != GPU_ONLY && value != CPU_ONLY {
            problems.push(format!(
                "line {}: unknown marker `{}`; the markers are `{MARKER} {GPU_ONLY}` and `{MARKER} {CPU_ONLY}`",
                i + 1,
                line.trim()
            ));
        } else if value != lang.marker() {
            problems.push(format!(
                "line {}: `{MARKER} {value}` in a {lang:?} file, which may only carry `{MARKER} {}`",
                i + 1,
                lang.marker()
            ));
        } else if !used_markers.contains(&i) {
            problems.push(format!(
                "line {}: `{MARKER} {value}` marks no function (it belongs among the lines directly above a counted `fn`)",
                i + 1
            ));
        }
    }
    Scan { funcs, problems }
}

/// The longest common subsequence of `a` and `b`, as a set of names.
fn lcs<'a>(a: &[&'a str], b: &[&'a str]) -> BTreeSet<&'a str> {
    let (n, m) = (a.len(), b.len());
    let mut t = vec![vec![0usize; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            t[i][j] = if a[i] == b[j] {
                t[i + 1][j + 1] + 1
            } else {
                t[i + 1][j].max(t[i][j + 1])
            };
        }
    }
    let (mut i, mut j) = (0, 0);
    let mut out = BTreeSet::new();
    while i < n && j < m {
        if a[i] == b[j] {
            out.insert(a[i]);
            i += 1;
            j += 1;
        } else if t[i + 1][j] >= t[i][j + 1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// Every difference between the shader `wgsl` (at path `wp`) and its twin `rust` (at
/// `rp`) under the rule.
fn differences(wp: &str, wgsl: &str, rp: &str, rust: &str) -> Vec<String> {
    let mut out = Vec::new();
    let w = scan(wgsl, Lang::Wgsl);
    let r = scan(rust, Lang::Rust);
    out.extend(w.problems.iter().map(|p| format!("{wp} {p}")));
    out.extend(r.problems.iter().map(|p| format!("{rp} {p}")));
    for (path, funcs) in [(wp, &w.funcs), (rp, &r.funcs)] {
        let mut seen = BTreeMap::new();
        for f in funcs.iter() {
            if let Some(first) = seen.insert(f.name.as_str(), f.line) {
                out.push(format!(
                    "{path}:{}: `{}` is counted twice (first at line {first})",
                    f.line, f.name
                ));
            }
        }
    }
    let by_name = |funcs: &[Func]| -> BTreeMap<String, Func> {
        funcs.iter().map(|f| (f.name.clone(), f.clone())).collect()
    };
    let (wn, rn) = (by_name(&w.funcs), by_name(&r.funcs));
    // A marked function must be absent from the other side.
    for (path, funcs, other_path, other, marker) in [
        (wp, &w.funcs, rp, &rn, GPU_ONLY),
        (rp, &r.funcs, wp, &wn, CPU_ONLY),
    ] {
        for f in funcs.iter().filter(|f| f.marked) {
            if let Some(o) = other.get(&f.name) {
                out.push(format!(
                    "{path}:{}: `{}` is marked `{MARKER} {marker}`, yet {other_path}:{} has it too",
                    f.line, f.name, o.line
                ));
            }
        }
    }
    // Every unmarked function has a twin.
    for (path, funcs, other_path, other, marker) in [
        (wp, &w.funcs, rp, &rn, GPU_ONLY),
        (rp, &r.funcs, wp, &wn, CPU_ONLY),
    ] {
        for f in funcs
            .iter()
            .filter(|f| !f.marked && !other.contains_key(&f.name))
        {
            out.push(format!(
                "{path}:{}: `{}` has no twin in {other_path} (add one, or mark it `{MARKER} {marker}`)",
                f.line, f.name
            ));
        }
    }
    // And the twins come in the same order.
    let shared = |funcs: &[Func], other: &BTreeMap<String, Func>| -> Vec<String> {
        funcs
            .iter()
            .filter(|f| !f.marked && other.get(&f.name).is_some_and(|o| !o.marked))
            .map(|f| f.name.clone())
            .collect()
    };
    let (ws, rs) = (shared(&w.funcs, &rn), shared(&r.funcs, &wn));
    let (wv, rv): (Vec<&str>, Vec<&str>) = (
        ws.iter().map(String::as_str).collect(),
        rs.iter().map(String::as_str).collect(),
    );
    let in_order = lcs(&wv, &rv);
    for (k, name) in wv.iter().enumerate() {
        if !in_order.contains(name) {
            let at = rv.iter().position(|n| n == name).expect("shared");
            out.push(format!(
                "`{name}` is out of order: {wp}:{} has it as twin {} of {}, {rp}:{} as twin {} (the shader's order: {})",
                wn[*name].line,
                k + 1,
                wv.len(),
                rn[*name].line,
                at + 1,
                wv.join(", ")
            ));
        }
    }
    out
}

fn read(path: &str) -> String {
    let full = format!("{}/{path}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("cannot read {full}: {e}"))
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
fn every_shader_and_its_twin_hold_the_same_functions_in_the_same_order() {
    let mut out = Vec::new();
    for (wp, rp) in PAIRS {
        out.extend(differences(wp, &read(wp), rp, &read(rp)));
    }
    assert_none(
        "differences between the shaders and their CPU twins (the rule: src/sim/mod.rs)",
        out,
    );
}

#[test]
fn every_shader_and_every_file_of_sim_is_paired() {
    let mut out = Vec::new();
    for (dir, ext) in [("shaders", "wgsl"), ("src/sim", "rs")] {
        let full = format!("{}/{dir}", env!("CARGO_MANIFEST_DIR"));
        let mut names: Vec<String> = std::fs::read_dir(&full)
            .unwrap_or_else(|e| panic!("cannot list {full}: {e}"))
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(&format!(".{ext}")))
            .collect();
        names.sort();
        for n in names {
            let path = format!("{dir}/{n}");
            let paired = PAIRS.iter().any(|(w, r)| *w == path || *r == path);
            if !paired && !NOT_PAIRED.contains(&path.as_str()) {
                out.push(format!("{path} is in no pair of this test's PAIRS"));
            }
        }
    }
    assert_none("files without a twin", out);
}

// ----- the checker's own tests -----------------------------------------------------------

#[test]
fn the_scan_counts_what_the_rule_counts() {
    let rust = "\
//! A file.
pub fn a() {}
impl Tables {
    // twin: cpu-only
    /// Built here.
    pub fn new() -> Tables { Tables }
    #[inline]
    pub const fn cos(&self) -> i32 { 0 }
}
impl Default for Tables {
    fn default() -> Self { Tables::new() }
}
impl<T> Wrapper<T> {
    fn inner_fn(&self) {}
}
#[cfg(test)]
mod tests {
    fn helper() {}
}
pub(crate) fn b() {}
";
    let s = scan(rust, Lang::Rust);
    let got: Vec<(&str, bool)> = s
        .funcs
        .iter()
        .map(|f| (f.name.as_str(), f.marked))
        .collect();
    assert_eq!(
        got,
        [
            ("a", false),
            ("tables_new", true),
            ("tables_cos", false),
            ("tables_default", false),
            ("wrapper_inner_fn", false),
            ("b", false),
        ]
    );
    assert!(s.problems.is_empty(), "{:?}", s.problems);
    let wgsl = "\
// twin: gpu-only
/// An entry point.
@compute @workgroup_size(64)
fn main() {}
fn tables_cos(deg: i32) -> i32 { return 0; }
";
    let s = scan(wgsl, Lang::Wgsl);
    let got: Vec<(&str, bool)> = s
        .funcs
        .iter()
        .map(|f| (f.name.as_str(), f.marked))
        .collect();
    assert_eq!(got, [("main", true), ("tables_cos", false)]);
}

#[test]
fn the_check_names_every_difference() {
    let wgsl = "\
fn a() {}
fn b() {}
fn c() {}
// twin: gpu-only
fn g() {}
fn only_gpu() {}
// twin: cpu-only
fn d() {}
// twin: gpu-only

fn e() {}
";
    let rust = "\
pub fn b() {}
pub fn a() {}
pub fn c() {}
pub fn g() {}
// twin: cpu-only
fn host() {}
fn only_cpu() {}
fn d() {}
fn e() {}
// twin: whatever
fn f() {}
";
    let got = differences("w.wgsl", wgsl, "r.rs", rust);
    assert_eq!(
        got,
        [
            "w.wgsl line 7: `// twin: cpu-only` in a Wgsl file, which may only carry \
             `// twin: gpu-only`",
            "w.wgsl line 9: `// twin: gpu-only` marks no function (it belongs among the lines \
             directly above a counted `fn`)",
            "r.rs line 10: unknown marker `// twin: whatever`; the markers are \
             `// twin: gpu-only` and `// twin: cpu-only`",
            "w.wgsl:5: `g` is marked `// twin: gpu-only`, yet r.rs:4 has it too",
            "w.wgsl:6: `only_gpu` has no twin in r.rs (add one, or mark it `// twin: gpu-only`)",
            "r.rs:7: `only_cpu` has no twin in w.wgsl (add one, or mark it `// twin: cpu-only`)",
            "r.rs:11: `f` has no twin in w.wgsl (add one, or mark it `// twin: cpu-only`)",
            "`a` is out of order: w.wgsl:1 has it as twin 1 of 5, r.rs:2 as twin 2 (the shader's \
             order: a, b, c, d, e)",
        ]
    );
}
