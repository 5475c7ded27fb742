//! A readable controller ([`super::controller`]) as Python and as Graphviz.
//!
//! **Python.** One function per live gene, `gene_N(sensors: dict) -> list[str]`, over the
//! same integer sensor values (thousandths of the model's units, keys as in
//! [`super::terminals::SENSOR_NAMES`]) and constants (thousandths) as the engine: first
//! every function's comparison and value, deepest first (`tJ` and `vJ` for function `J`,
//! numbered breadth-first from the root, 0), all from the one snapshot the gene reads;
//! then the actions it chooses, in K-expression order, each under the outcomes on its
//! path (`docs/model.md`, "Evaluating a gene"). `controller(sensors, apply)` chains the
//! genes of one control cycle as the engine does, given the caller's `apply`.
//!
//! **Graphviz.** One cluster per live gene; functions are diamonds, their edges labelled
//! by argument (`a`, `b`, `true`, `false`), terminals that choose an action are filled.
//! The clusters are laid out in a grid of ⌈√n⌉ columns (an invisible edge from each
//! gene's root to the root of the gene below it, as long as the upper tree is deep), not
//! in one strip: nine genes of head 6 draw three by three.

use std::fmt::Write as _;

use super::controller::{chosen, Controller, GeneView};
use super::terminals::{sensor_name, SENSOR_NAMES};
use crate::genome::kexpr::{format_alleles, format_milli};
use crate::genome::Symbol;

/// The Python expression of the value at ORF position `p`.
fn value(g: &GeneView, fns: &[usize], p: usize) -> String {
    let a = &g.orf[p];
    if a.symbol.is_function() {
        format!("v{}", fns.iter().position(|&q| q == p).expect("a function"))
    } else {
        match sensor_name(a.symbol) {
            Some(n) => format!("sensors[\"{n}\"]"),
            None => a.constant.to_string(),
        }
    }
}

/// The gene's tree in the text form's notation, for comments.
fn tree(g: &GeneView) -> String {
    Controller {
        head: None,
        genes: vec![g.clone()],
    }
    .text()
    .lines()
    .last()
    .unwrap_or_default()
    .split_once(": ")
    .map_or(String::new(), |(_, t)| t.to_string())
}

/// The Python function of one live gene.
fn python_gene(g: &GeneView) -> String {
    let fns = g.functions();
    let mut out = String::new();
    let _ = writeln!(out, "def gene_{}(sensors: dict) -> list[str]:", g.number);
    let _ = writeln!(
        out,
        "    \"\"\"Gene {}: {}\n\n    K-expression (open reading frame): {}\n    \"\"\"",
        g.number,
        tree(g),
        format_alleles(&g.orf)
    );
    for (j, &p) in fns.iter().enumerate().rev() {
        let arg = |k: usize| value(g, &fns, g.argument(p, k));
        let cmp = if g.orf[p].symbol == Symbol::G {
            ">="
        } else {
            "<="
        };
        let _ = writeln!(out, "    t{j} = {} {cmp} {}", arg(0), arg(1));
        let _ = writeln!(out, "    v{j} = {} if t{j} else {}", arg(2), arg(3));
    }
    let _ = writeln!(out, "    actions = []");
    // Path to each function: the outcomes that must hold for it to be executed.
    let mut path: Vec<Vec<String>> = vec![Vec::new(); fns.len()];
    for (j, &p) in fns.iter().enumerate() {
        for k in 0..4 {
            let q = g.argument(p, k);
            let mut here = path[j].clone();
            match k {
                2 => here.push(format!("t{j}")),
                3 => here.push(format!("not t{j}")),
                _ => {}
            }
            let a = &g.orf[q];
            if a.symbol.is_function() {
                let child = fns.iter().position(|&f| f == q).expect("a function");
                path[child] = here;
            } else if let Some(act) = chosen(a, Some(k)) {
                let _ = writeln!(out, "    if {}:", here.join(" and "));
                let _ = writeln!(out, "        actions.append(\"{act}\")");
            }
        }
    }
    let _ = writeln!(out, "    return actions");
    out
}

/// The Python module of a controller.
pub fn python(c: &Controller) -> String {
    let mut out = format!(
        "\"\"\"A controller exported by immunooptidrone: {}.\n\n\
         Each gene_N(sensors) returns the actions gene N chooses, in order, for one sensor\n\
         snapshot: a dict of the integer readings named in SENSORS, in thousandths of the\n\
         model's units (mm, mm/cycle, millidegrees, thousandths of a power unit or of a\n\
         percentage point; docs/model.md, \"Units\"), as `fly --gene-trace` writes them.\n\
         Constants are in thousandths too. tJ is function J's comparison and vJ its value\n\
         (J counted breadth-first from the root, 0); every one reads the same snapshot.\n\
         A chosen \"face ...\" action changes nothing while its sensor detects nothing.\n\"\"\"\n\n",
        c.summary()
    );
    let names: Vec<String> = SENSOR_NAMES.iter().map(|n| format!("\"{n}\"")).collect();
    let _ = writeln!(out, "SENSORS = ({})\n", names.join(", "));
    for g in c.live() {
        out.push_str(&python_gene(g));
        out.push_str("\n\n");
    }
    let genes: Vec<String> = c.live().map(|g| format!("gene_{}", g.number)).collect();
    let _ = writeln!(
        out,
        "GENES = ({}{})\n\n",
        genes.join(", "),
        if genes.len() == 1 { "," } else { "" }
    );
    out.push_str(
        "def controller(sensors: dict, apply) -> list[str]:\n    \
         \"\"\"One control cycle's genes, chained as the engine chains them.\n\n    \
         The genes run in order. Each reads one snapshot of the sensors, chooses its actions\n    \
         from it alone, and the actions are applied one by one, each clamped as it is\n    \
         applied; the next gene reads the sensors of the state they leave (docs/model.md,\n    \
         \"A control cycle\"). `apply(sensors, action)` returns the sensors after one\n    \
         action: the simulator's part (steps, limits, bearings), not the controller's.\n    \
         After the last gene the drone moves (the step), and the next cycle senses anew.\n    \
         \"\"\"\n    \
         actions = []\n    \
         for gene in GENES:\n        \
         chosen = gene(sensors)\n        \
         for action in chosen:\n            \
         sensors = apply(sensors, action)\n        \
         actions += chosen\n    \
         return actions\n",
    );
    out
}

/// Escapes a Graphviz label.
fn label(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// The levels of the tree below ORF position `p` (1 for a terminal).
fn depth(g: &GeneView, p: usize) -> usize {
    if g.orf[p].symbol.is_function() {
        1 + (0..4)
            .map(|k| depth(g, g.argument(p, k)))
            .max()
            .unwrap_or(0)
    } else {
        1
    }
}

/// The Graphviz (DOT) drawing of a controller's live genes.
pub fn dot(c: &Controller) -> String {
    let mut out = String::from("digraph controller {\n");
    let _ = writeln!(out, "  label=\"{}\";", label(&c.summary()));
    out.push_str("  node [fontname=\"Helvetica\", shape=box];\n  edge [fontname=\"Helvetica\"];\n");
    let live: Vec<&GeneView> = c.live().collect();
    let columns = (live.len() as f64).sqrt().ceil().max(1.0) as usize;
    for (upper, lower) in live.iter().zip(live.iter().skip(columns)) {
        let _ = writeln!(
            out,
            "  g{}_0 -> g{}_0 [style=invis, minlen={}];",
            upper.number,
            lower.number,
            depth(upper, 0) + 1
        );
    }
    for g in live {
        let n = g.number;
        let _ = writeln!(out, "  subgraph cluster_gene_{n} {{");
        let _ = writeln!(out, "    label=\"gene {n}\";");
        let mut stack = vec![(0usize, None::<usize>)];
        while let Some((p, slot)) = stack.pop() {
            let a = &g.orf[p];
            let id = format!("g{n}_{p}");
            if a.symbol.is_function() {
                let cmp = if a.symbol == Symbol::G {
                    "a >= b"
                } else {
                    "a <= b"
                };
                let _ = writeln!(
                    out,
                    "    {id} [shape=diamond, label=\"{} ({cmp})\"];",
                    a.symbol.letter()
                );
                for (k, name) in ["a", "b", "true", "false"].iter().enumerate() {
                    let q = g.argument(p, k);
                    let _ = writeln!(out, "    {id} -> g{n}_{q} [label=\"{name}\"];");
                    stack.push((q, Some(k)));
                }
            } else {
                let text =
                    sensor_name(a.symbol).map_or_else(|| format_milli(a.constant), str::to_string);
                match chosen(a, slot) {
                    Some(act) => {
                        let _ = writeln!(
                            out,
                            "    {id} [style=filled, fillcolor=\"#cde8ff\", label=\"{}\\n{}\"];",
                            label(&text),
                            label(act)
                        );
                    }
                    None => {
                        let _ = writeln!(out, "    {id} [label=\"{}\"];", label(&text));
                    }
                }
            }
        }
        out.push_str("  }\n");
    }
    out.push_str("}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::genes_text::parse_genes;

    fn controller(text: &str) -> Controller {
        Controller::new(&parse_genes(text, None).unwrap(), None).unwrap()
    }

    #[test]
    fn dot_lays_genes_out_in_a_grid() {
        // Nine live genes: three columns, each gene's root above the one three later, by
        // the depth of its tree plus one.
        let genes = ["Iabkf", "IIabkfabkf", "Iabkf"].repeat(3).join(" ");
        let d = dot(&controller(&genes));
        let invisible: Vec<&str> = d.lines().filter(|l| l.contains("style=invis")).collect();
        assert_eq!(invisible.len(), 6, "{d}");
        assert!(
            invisible.contains(&"  g1_0 -> g4_0 [style=invis, minlen=3];"),
            "{d}"
        );
        assert!(
            invisible.contains(&"  g2_0 -> g5_0 [style=invis, minlen=4];"),
            "{d}"
        );
        assert!(!d.contains("g7_0 -> g10_0"));
        // One gene: no grid edges.
        assert!(!dot(&controller("Iabkf")).contains("invis"));
    }

    #[test]
    fn figure_3_in_python_by_hand() {
        let py = python(&controller("IhIIG(25.1)jhhekccixhcifkcfab"));
        // Function 3 is G(i, 0, h, c), executed when the root took its false branch;
        // function 1, I(25.1, j, h, h), is the root's 2nd argument, always executed.
        assert!(
            py.contains("    t3 = sensors[\"heat_distance\"] >= 0\n"),
            "{py}"
        );
        assert!(
            py.contains("    t1 = 25100 <= sensors[\"movement_distance\"]\n"),
            "{py}"
        );
        assert!(
            py.contains("    if t1:\n        actions.append(\"face the moving object\")\n"),
            "{py}"
        );
        assert!(py.contains("    if not t0 and t3:\n"), "{py}");
        assert!(py.contains("GENES = (gene_1,)"), "{py}");
    }

    #[test]
    fn dot_draws_every_node_of_live_genes() {
        let d = dot(&controller("Iabcd Ilfka"));
        assert!(!d.contains("cluster_gene_1"), "{d}");
        assert!(d.contains("cluster_gene_2"), "{d}");
        // Five nodes and four edges.
        assert_eq!(d.matches("g2_").count(), 5 + 2 * 4, "{d}");
        assert!(d.contains("velocity\\naccelerate"), "{d}");
        assert!(d.contains("label=\"x\"]"), "{d}");
    }
}
