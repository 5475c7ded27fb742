//! A readable controller ([`super::controller`]) evaluated on one sensor snapshot, and
//! simplified.
//!
//! **Evaluation** ([`evaluate`]) walks a gene's tree as `docs/model.md` ("Evaluating a
//! gene") defines it: every value from the one snapshot, the root executed, an executed
//! function executing its 1st and 2nd arguments and the branch it chose, the terminals
//! executed in a 3rd or 4th argument performing their actions, in K-expression order. It
//! gives each executed function's comparison and outcome (the branch taken): what
//! `fly --gene-trace` writes beside the actions the engine performed, and what a test
//! holds against them on every row.
//!
//! **Simplification** ([`simplify`]) removes what cannot matter. A comparison whose
//! outcome is fixed — a value with itself (`G(integrity, integrity, …)`), two constants,
//! or a pair its path has already decided (`I(a, b, …)` inside the true branch of another
//! `I(a, b, …)`) — never takes its other branch, which is replaced by the constant 0 (no
//! value is read from it and no action fires in it). A gene left unable to change any
//! action is dropped, as the compiler drops it; and, for a scenario that lacks the heat
//! source or the moving object, so is a gene whose every action faces what is not there
//! (it can change nothing in that scenario). Each simplification is said in a note. The
//! simplified genes fly bit for bit as the originals (tests/export.rs, on 10 000 random
//! genes).

use super::controller::{can_act, Controller, GeneView};
use super::terminals::{action_name, sensor_name};
use crate::genome::kexpr::format_milli;
use crate::genome::program::has_action;
use crate::genome::{Allele, Symbol};
use crate::layout::FlightParams;

/// One executed function's comparison in one snapshot.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Branch {
    /// The function's number, breadth-first from the root (0).
    pub function: usize,
    /// `I` (`a <= b`) or `G` (`a >= b`).
    pub symbol: Symbol,
    /// The values compared, in the model's integer units.
    pub a: i32,
    /// The second value compared.
    pub b: i32,
    /// Whether the comparison held: the 3rd argument (true) or the 4th was taken.
    pub outcome: bool,
}

impl Branch {
    /// `I0(25100<=30000)=true`.
    pub fn text(&self) -> String {
        let op = if self.symbol == Symbol::G { ">=" } else { "<=" };
        format!(
            "{}{}({}{op}{})={}",
            self.symbol.letter(),
            self.function,
            self.a,
            self.b,
            self.outcome
        )
    }
}

/// What one gene does with one snapshot.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Evaluation {
    /// The executed functions' comparisons, breadth-first.
    pub branches: Vec<Branch>,
    /// The actions chosen, in the order performed.
    pub actions: Vec<&'static str>,
}

/// The value of a terminal in `sensors` (indexed by opcode), or its constant.
fn terminal_value(a: &Allele, sensors: &[i32]) -> i32 {
    sensors
        .get(a.symbol.opcode() as usize)
        .filter(|_| a.symbol != Symbol::X)
        .copied()
        .unwrap_or(a.constant)
}

/// Evaluates gene `g` on the snapshot `sensors` (indexed by opcode, as the gene trace
/// records it).
pub fn evaluate(g: &GeneView, sensors: &[i32]) -> Evaluation {
    let fns = g.functions();
    let mut value = vec![0i32; g.orf.len()];
    let mut outcome = vec![false; g.orf.len()];
    for p in (0..g.orf.len()).rev() {
        let a = &g.orf[p];
        if !a.symbol.is_function() {
            value[p] = terminal_value(a, sensors);
            continue;
        }
        let arg = |k| value[g.argument(p, k)];
        let holds = if a.symbol == Symbol::G {
            arg(0) >= arg(1)
        } else {
            arg(0) <= arg(1)
        };
        outcome[p] = holds;
        value[p] = if holds { arg(2) } else { arg(3) };
    }
    let mut executed = Vec::new();
    let mut sites = Vec::new();
    if g.orf.first().is_some_and(|a| a.symbol.is_function()) {
        let mut stack = vec![0];
        while let Some(p) = stack.pop() {
            executed.push(p);
            let taken = if outcome[p] { 2 } else { 3 };
            for k in [0, 1, taken] {
                let q = g.argument(p, k);
                if g.orf[q].symbol.is_function() {
                    stack.push(q);
                } else if k == taken && has_action(g.orf[q].symbol, k == 2) {
                    sites.push((q, g.orf[q].symbol, k == 2));
                }
            }
        }
    }
    executed.sort_unstable();
    sites.sort_unstable();
    Evaluation {
        branches: executed
            .iter()
            .map(|&p| Branch {
                function: fns.iter().position(|&q| q == p).expect("a function"),
                symbol: g.orf[p].symbol,
                a: value[g.argument(p, 0)],
                b: value[g.argument(p, 1)],
                outcome: outcome[p],
            })
            .collect(),
        actions: sites
            .iter()
            .filter_map(|&(_, s, truth)| action_name(s, truth))
            .collect(),
    }
}

/// The objects a scenario lacks, whose facing actions can change nothing there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Absent {
    /// No heat source can be sensed (no target, or a heat sensor of range 0).
    pub heat: bool,
    /// No moving object can be sensed.
    pub moving: bool,
}

impl Absent {
    /// What the scenario of `p` lacks.
    pub fn of(p: &FlightParams) -> Absent {
        Absent {
            heat: p.heat_present == 0 || p.heat_range <= 0,
            moving: p.move_present == 0 || p.move_range <= 0,
        }
    }

    /// Whether terminal `s`'s true action faces an object that is not there.
    fn faces_nothing(&self, s: Symbol) -> bool {
        match s {
            Symbol::Gt | Symbol::It => self.heat,
            Symbol::H | Symbol::J => self.moving,
            _ => false,
        }
    }
}

/// A terminal of a comparison: a sensor (by opcode) or a constant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Operand {
    Sensor(u8),
    Constant(i32),
}

fn operand(a: &Allele) -> Option<Operand> {
    if a.symbol.is_function() {
        None
    } else if a.symbol == Symbol::X {
        Some(Operand::Constant(a.constant))
    } else {
        Some(Operand::Sensor(a.symbol.opcode() as u8))
    }
}

/// What is known on a path: `(x, y, holds)`, whether `x <= y` held.
type Facts = Vec<(Operand, Operand, bool)>;

/// Whether `x <= y` is decided, and why.
fn decided(facts: &Facts, x: Operand, y: Operand) -> Option<(bool, &'static str)> {
    if x == y {
        return Some((true, "it compares a value with itself"));
    }
    if let (Operand::Constant(a), Operand::Constant(b)) = (x, y) {
        return Some((a <= b, "it compares two constants"));
    }
    facts.iter().find_map(|&(p, q, holds)| {
        let why = "a comparison on its path has decided it";
        if (p, q) == (x, y) {
            Some((holds, why))
        } else if (p, q) == (y, x) && !holds {
            // y <= x failed: x < y.
            Some((true, why))
        } else {
            None
        }
    })
}

/// A gene's tree, for rewriting.
#[derive(Clone, Debug)]
enum Tree {
    Leaf(Allele),
    /// A function, its arguments, and the branch it always takes if its test is fixed.
    Node(Allele, Box<[Tree; 4]>, Option<bool>),
}

fn tree(g: &GeneView, p: usize) -> Tree {
    let a = g.orf[p];
    if a.symbol.is_function() {
        Tree::Node(
            a,
            Box::new([0, 1, 2, 3].map(|k| tree(g, g.argument(p, k)))),
            None,
        )
    } else {
        Tree::Leaf(a)
    }
}

/// The tree in Karva (breadth-first) order, and the positions of its fixed tests.
fn karva(t: &Tree) -> (Vec<Allele>, Vec<(usize, bool)>) {
    let mut out = Vec::new();
    let mut fixed = Vec::new();
    let mut level = vec![t];
    while !level.is_empty() {
        let mut next = Vec::new();
        for n in level {
            match n {
                Tree::Leaf(a) => out.push(*a),
                Tree::Node(a, args, always) => {
                    if let Some(holds) = always {
                        fixed.push((out.len(), *holds));
                    }
                    out.push(*a);
                    next.extend(args.iter());
                }
            }
        }
        level = next;
    }
    (out, fixed)
}

/// A fixed test: `G(integrity, integrity, …)`, the branch it always takes, and why.
type Fixed = (String, bool, &'static str);

/// A terminal's name: its sensor, or its constant in natural units.
fn name(t: &Tree) -> String {
    match t {
        Tree::Leaf(a) => {
            sensor_name(a.symbol).map_or_else(|| format_milli(a.constant), String::from)
        }
        Tree::Node(a, ..) => format!("{}(…)", a.symbol.letter()),
    }
}

fn rewrite(t: Tree, facts: &mut Facts, fixed: &mut Vec<Fixed>) -> Tree {
    let Tree::Node(f, args, _) = t else {
        return t;
    };
    let [a, b, c, d] = *args;
    let key = match (&a, &b) {
        (Tree::Leaf(x), Tree::Leaf(y)) => {
            let (x, y) = (
                operand(x).expect("a terminal"),
                operand(y).expect("a terminal"),
            );
            // G(a, b) holds when b <= a.
            Some(if f.symbol == Symbol::G {
                (y, x)
            } else {
                (x, y)
            })
        }
        _ => None,
    };
    let a = rewrite(a, facts, fixed);
    let b = rewrite(b, facts, fixed);
    let zero = || Tree::Leaf(Allele::constant(0));
    let decision = key.and_then(|(x, y)| decided(facts, x, y));
    let (c, d) = match decision {
        Some((holds, why)) => {
            let test = format!("{}({}, {}, …)", f.symbol.letter(), name(&a), name(&b));
            fixed.push((test, holds, why));
            if holds {
                (rewrite(c, facts, fixed), zero())
            } else {
                (zero(), rewrite(d, facts, fixed))
            }
        }
        None => match key {
            Some((x, y)) => {
                facts.push((x, y, true));
                let c = rewrite(c, facts, fixed);
                facts.pop();
                facts.push((x, y, false));
                let d = rewrite(d, facts, fixed);
                facts.pop();
                (c, d)
            }
            None => (rewrite(c, facts, fixed), rewrite(d, facts, fixed)),
        },
    };
    Tree::Node(f, Box::new([a, b, c, d]), decision.map(|d| d.0))
}

/// A controller simplified, with the notes that say what was removed and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Simplified {
    /// The simplified controller (its dropped genes not live).
    pub controller: Controller,
    /// The genes in full, each as long as the original: an unchanged gene as it was, a
    /// simplified one its new open reading frame padded with the constant 0, a dropped
    /// one all constants 0.
    pub genes: Vec<Vec<Allele>>,
    /// What was simplified or dropped, one line each.
    pub notes: Vec<String>,
}

/// Simplifies the controller of `genes` (each gene in full, `c`'s genes their ORFs) for a
/// scenario lacking `absent`.
pub fn simplify(c: &Controller, genes: &[Vec<Allele>], absent: Absent) -> Simplified {
    let mut out = c.clone();
    let mut full = genes.to_vec();
    let mut notes = Vec::new();
    for (view, gene) in out.genes.iter_mut().zip(full.iter_mut()) {
        if !view.live {
            continue;
        }
        let mut fixed = Vec::new();
        let (orf, always) = karva(&rewrite(tree(view, 0), &mut Vec::new(), &mut fixed));
        view.fixed = always;
        for (test, holds, why) in &fixed {
            notes.push(format!(
                "gene {}: {test} always takes its {} branch ({why}); its {} branch is dropped",
                view.number,
                if *holds { "true" } else { "false" },
                if *holds { "false" } else { "true" },
            ));
        }
        if orf != view.orf {
            let mut g = orf.clone();
            g.resize(gene.len(), Allele::constant(0));
            *gene = g;
            view.orf = orf;
        }
        view.live = can_act(&view.orf);
        if !view.live {
            notes.push(format!(
                "gene {} dropped: with its fixed tests simplified it cannot change any action",
                view.number
            ));
        } else if only_faces_nothing(view, absent) {
            view.live = false;
            let what = match (absent.heat, absent.moving) {
                (true, true) => "the heat source and the moving object, which the scenario lacks",
                (true, false) => "the heat source, which the scenario lacks",
                _ => "the moving object, which the scenario lacks",
            };
            notes.push(format!(
                "gene {} dropped: its only actions face {what}",
                view.number
            ));
        }
        if !view.live {
            *gene = vec![Allele::constant(0); gene.len()];
            view.orf = vec![Allele::constant(0)];
            view.fixed.clear();
        }
    }
    Simplified {
        controller: out,
        genes: full,
        notes,
    }
}

/// Whether every action site of a gene faces an object the scenario lacks.
fn only_faces_nothing(g: &GeneView, absent: Absent) -> bool {
    let mut sites = g.functions().into_iter().flat_map(|p| {
        (2..4).filter_map(move |k| {
            let a = g.orf[g.argument(p, k)];
            (!a.symbol.is_function() && has_action(a.symbol, k == 2)).then_some((a.symbol, k))
        })
    });
    sites.all(|(s, k)| k == 2 && absent.faces_nothing(s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::genes_text::parse_genes;

    fn view(text: &str) -> (Controller, Vec<Vec<Allele>>) {
        let genes = parse_genes(text, None).unwrap();
        (Controller::new(&genes, None).unwrap(), genes)
    }

    #[test]
    fn a_gene_is_evaluated_as_the_model_says() {
        // I(velocity, altitude, accelerate, G(integrity, 0, rotate left, descend)).
        let (c, _) = view("IkckGe(0)fl");
        let mut s = [0i32; 12];
        s[2] = 5; // velocity
        s[5] = 3; // altitude
        s[7] = 100; // integrity
        let e = evaluate(&c.genes[0], &s);
        assert_eq!(e.actions, vec!["rotate left"]);
        assert_eq!(
            e.branches.iter().map(Branch::text).collect::<Vec<_>>(),
            vec!["I0(5<=3)=false", "G1(100>=0)=true"]
        );
        s[2] = 1;
        assert_eq!(evaluate(&c.genes[0], &s).actions, vec!["accelerate"]);
    }

    #[test]
    fn fixed_tests_lose_their_other_branch_and_say_so() {
        // G(integrity, integrity, ascend, I(…)): always true.
        let (c, genes) = view("GeelIabkf");
        let s = simplify(&c, &genes, Absent::default());
        assert_eq!(s.controller.genes[0].orf.len(), 5);
        assert!(
            s.notes[0].contains("always takes its true branch"),
            "{:?}",
            s.notes
        );
        // A test its path decided: I(a, b, I(a, b, k, f), …) — the inner one always true.
        let (c, genes) = view("IabIlabkf");
        let s = simplify(&c, &genes, Absent::default());
        assert!(s.notes[0].contains("path has decided"), "{:?}", s.notes);
        // Only faces the moving object: dropped where there is none, kept where there is.
        let (c, genes) = view("Iabhj");
        let gone = simplify(
            &c,
            &genes,
            Absent {
                heat: false,
                moving: true,
            },
        );
        assert!(!gone.controller.genes[0].live);
        assert!(gone.notes[0].contains("moving object"), "{:?}", gone.notes);
        assert!(simplify(&c, &genes, Absent::default()).controller.genes[0].live);
    }
}
