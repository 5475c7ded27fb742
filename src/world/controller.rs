//! Readable controllers: each gene's expressed tree with the sensor and action names of
//! `docs/model.md`, the genes that cannot change any action dropped and counted, written
//! as text or JSON here and as Python or Graphviz in [`super::controller_code`]
//! (`immunooptidrone export`).
//!
//! A gene *cannot change any action* when its root is a terminal, or when no terminal
//! with an action in that position (Table 1: `l f k` in a function's 3rd or 4th
//! argument, `g h i j` in its 3rd) stands in a function's 3rd or 4th argument of its open
//! reading frame: whatever the sensors read, executing it performs nothing. These are
//! exactly the genes the compiler drops ([`crate::genome::program::compile_gene`]); every
//! other gene performs an action for some readings, or at least chooses one.

use serde::Serialize;

use super::terminals::{action_name, sensor_name};
use crate::genome::karva::try_orf_length;
use crate::genome::kexpr::{format_alleles, format_milli};
use crate::genome::program::has_action;
use crate::genome::{Allele, KexprError};

/// One gene of a controller: its open reading frame and whether it can change an action.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneView {
    /// 1-based gene number in the chromosome.
    pub number: usize,
    /// The open reading frame (Karva order).
    pub orf: Vec<Allele>,
    /// Whether the gene can change any action.
    pub live: bool,
    /// The ORF positions of the functions whose test is fixed, with the branch they
    /// always take (true: the 3rd argument), as [`super::controller_eval::simplify`]
    /// found them; the text form writes such a function `always(…)`.
    pub fixed: Vec<(usize, bool)>,
}

impl GeneView {
    /// Position in the ORF of each function, breadth-first (function `j`'s arguments are
    /// at `4j + 1 … 4j + 4`).
    pub fn functions(&self) -> Vec<usize> {
        (0..self.orf.len())
            .filter(|&p| self.orf[p].symbol.is_function())
            .collect()
    }

    /// The position of argument `k` (0–3) of the function at ORF position `p`.
    pub fn argument(&self, p: usize, k: usize) -> usize {
        let j = self.orf[..p]
            .iter()
            .filter(|a| a.symbol.is_function())
            .count();
        4 * j + 1 + k
    }
}

/// Whether a gene whose open reading frame is `orf` can change any action (the module's
/// definition).
pub fn can_act(orf: &[Allele]) -> bool {
    let n_fn = orf.iter().filter(|a| a.symbol.is_function()).count();
    (0..n_fn).any(|j| {
        (2..4).any(|slot| {
            orf.get(4 * j + 1 + slot)
                .is_some_and(|a| !a.symbol.is_function() && has_action(a.symbol, slot == 2))
        })
    })
}

/// A chromosome made readable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Controller {
    /// The head length the genes were read with, if one was given.
    pub head: Option<usize>,
    /// Every gene, in order.
    pub genes: Vec<GeneView>,
}

impl Controller {
    /// The controller of these genes (each whole, or at least its complete ORF).
    pub fn new(genes: &[Vec<Allele>], head: Option<usize>) -> Result<Controller, KexprError> {
        let genes = genes
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let orf = g[..try_orf_length(g)?].to_vec();
                Ok(GeneView {
                    number: i + 1,
                    live: can_act(&orf),
                    orf,
                    fixed: Vec::new(),
                })
            })
            .collect::<Result<_, KexprError>>()?;
        Ok(Controller { head, genes })
    }

    /// The genes that can change an action.
    pub fn live(&self) -> impl Iterator<Item = &GeneView> {
        self.genes.iter().filter(|g| g.live)
    }

    /// The numbers of the genes dropped because they cannot change any action.
    pub fn dropped(&self) -> Vec<usize> {
        self.genes
            .iter()
            .filter(|g| !g.live)
            .map(|g| g.number)
            .collect()
    }

    /// One line saying how many genes there are and which were dropped.
    pub fn summary(&self) -> String {
        let head = self.head.map_or(String::new(), |h| format!(", head {h}"));
        let dropped = self.dropped();
        let n = self.genes.len();
        let genes = if n == 1 { "gene" } else { "genes" };
        match dropped.len() {
            0 => format!("{n} {genes}{head}; every gene can change an action"),
            d => format!(
                "{n} {genes}{head}; {d} dropped, which cannot change any action: {}",
                list(&dropped)
            ),
        }
    }

    /// The text form: a header, then one line per live gene, its tree in functional
    /// notation with sensor names, constants in the model's natural units (metres, m/cycle,
    /// degrees, units, percent: the K-expression's own numbers) and each terminal that
    /// chooses an action written `sensor->action`.
    pub fn text(&self) -> String {
        let mut out = format!(
            "# controller: {}\n\
             # I(a, b, c, d) is c if a <= b, else d; G(a, b, c, d) is c if a >= b, else d.\n\
             # sensor->action: the action chosen when that branch is taken; always(c): a test\n\
             # that always takes the same branch, c, simplified (below); genes run in order,\n\
             # each reading the sensors of the state the genes before it left.\n",
            self.summary()
        );
        for g in self.live() {
            out.push_str(&format!("gene {}: {}\n", g.number, named_tree(g, 0, None)));
        }
        out
    }

    /// The JSON form: `{"head", "genes", "dropped", "live": [{"gene", "orf", "orf_length",
    /// "tree"}]}`, trees as nested `{"function", "args"}`, `{"sensor", "symbol", "action"?}`
    /// and `{"constant"}` (thousandths) nodes.
    pub fn json(&self) -> serde_json::Value {
        let live: Vec<_> = self
            .live()
            .map(|g| {
                serde_json::json!({
                    "gene": g.number,
                    "orf": format_alleles(&g.orf),
                    "orf_length": g.orf.len(),
                    "tree": json_tree(g, 0, None),
                })
            })
            .collect();
        serde_json::json!({
            "head": self.head,
            "genes": self.genes.len(),
            "dropped": self.dropped(),
            "live": live,
        })
    }
}

/// `1, 2 and 5`.
pub fn list(n: &[usize]) -> String {
    let s: Vec<String> = n.iter().map(ToString::to_string).collect();
    match s.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => s.join(""),
    }
}

/// The action a terminal at argument `slot` of a function chooses, if any.
pub fn chosen(a: &Allele, slot: Option<usize>) -> Option<&'static str> {
    match slot {
        Some(k @ (2 | 3)) if !a.symbol.is_function() => action_name(a.symbol, k == 2),
        _ => None,
    }
}

/// A terminal's name: its sensor, or its constant in natural units.
fn terminal_text(a: &Allele) -> String {
    sensor_name(a.symbol).map_or_else(|| format_milli(a.constant), str::to_string)
}

fn named_tree(g: &GeneView, p: usize, slot: Option<usize>) -> String {
    let a = &g.orf[p];
    if let Some(&(_, holds)) = g.fixed.iter().find(|f| f.0 == p) {
        let k = if holds { 2 } else { 3 };
        return format!("always({})", named_tree(g, g.argument(p, k), Some(k)));
    }
    if a.symbol.is_function() {
        let args: Vec<String> = (0..4)
            .map(|k| named_tree(g, g.argument(p, k), Some(k)))
            .collect();
        format!("{}({})", a.symbol.letter(), args.join(", "))
    } else {
        match chosen(a, slot) {
            Some(act) => format!("{}->{act}", terminal_text(a)),
            None => terminal_text(a),
        }
    }
}

#[derive(Serialize)]
#[serde(untagged)]
enum Node {
    Function {
        function: String,
        args: Vec<Node>,
    },
    Sensor {
        sensor: &'static str,
        symbol: String,
        #[serde(skip_serializing_if = "Option::is_none")]
        action: Option<&'static str>,
    },
    Constant {
        constant: i32,
    },
}

fn node(g: &GeneView, p: usize, slot: Option<usize>) -> Node {
    let a = &g.orf[p];
    if a.symbol.is_function() {
        Node::Function {
            function: a.symbol.letter().to_string(),
            args: (0..4).map(|k| node(g, g.argument(p, k), Some(k))).collect(),
        }
    } else if let Some(sensor) = sensor_name(a.symbol) {
        Node::Sensor {
            sensor,
            symbol: a.symbol.letter().to_string(),
            action: chosen(a, slot),
        }
    } else {
        Node::Constant {
            constant: a.constant,
        }
    }
}

fn json_tree(g: &GeneView, p: usize, slot: Option<usize>) -> serde_json::Value {
    serde_json::to_value(node(g, p, slot)).expect("a tree serialises")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::genes_text::parse_genes;
    use crate::genome::program::compile_gene;
    use crate::genome::Symbol;
    use rand::{RngExt, SeedableRng};

    fn controller(text: &str, head: Option<usize>) -> Controller {
        Controller::new(&parse_genes(text, head).unwrap(), head).unwrap()
    }

    #[test]
    fn figure_3_reads_with_names() {
        let c = controller("IhIIG(25.1)jhhekccixhcifkcfab", None);
        assert_eq!(
            c.text().lines().last().unwrap(),
            "gene 1: I(movement_angle, I(25.1, movement_distance, \
             movement_angle->face the moving object, movement_angle), \
             I(integrity, velocity, altitude, altitude), \
             G(heat_distance, 0, movement_angle->face the moving object, altitude))"
        );
        let j = c.json();
        assert_eq!(
            j["live"][0]["tree"]["args"][1]["args"][0]["constant"],
            25_100
        );
        assert_eq!(j["dropped"].as_array().unwrap().len(), 0);
    }

    #[test]
    fn genes_that_cannot_act_are_dropped_and_counted() {
        // A terminal root; actions only in value positions; a branch of constants and
        // sensors without actions (x, a, e, d); and one live gene.
        let c = controller("k Ilfxa Iabxe Iabkc", None);
        assert_eq!(c.dropped(), vec![1, 2, 3]);
        assert_eq!(c.live().count(), 1);
        assert!(c
            .summary()
            .contains("3 dropped, which cannot change any action: 1, 2 and 3"));
        assert_eq!(
            c.text().lines().filter(|l| l.starts_with("gene")).count(),
            1
        );
        // g h i j choose an action only in the true branch.
        assert!(!controller("Iabcg", None).genes[0].live);
        assert!(controller("Iabgc", None).genes[0].live);
    }

    #[test]
    fn dropped_genes_are_exactly_those_the_compiler_drops() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
        let all: Vec<Symbol> = Symbol::TERMINALS
            .iter()
            .chain(&Symbol::FUNCTIONS)
            .copied()
            .collect();
        for head in [1, 2, 3, 6, 10] {
            for _ in 0..2000 {
                let len = 4 * head + 1;
                let gene: Vec<Allele> = (0..len)
                    .map(|i| {
                        let s = if i < head {
                            all[rng.random_range(0..all.len())]
                        } else {
                            Symbol::TERMINALS[rng.random_range(0..13)]
                        };
                        Allele {
                            symbol: s,
                            constant: 0,
                        }
                    })
                    .collect();
                let view = &Controller::new(std::slice::from_ref(&gene), Some(head))
                    .unwrap()
                    .genes[0];
                assert_eq!(
                    view.live,
                    compile_gene(&gene, &mut Vec::new()).1,
                    "{}",
                    format_alleles(&gene)
                );
            }
        }
    }
}
