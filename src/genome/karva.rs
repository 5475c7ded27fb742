//! Karva decoding: a gene read breadth-first into its expression tree.
//!
//! The root is the gene's first allele; the arguments of the functions on one level are
//! the next alleles, in order, four per function. Reading stops when every function has
//! its arguments: that prefix is the open reading frame (ORF); the rest of the gene is
//! non-coding. A gene whose tail has the length of equation 1 always completes.

use std::fmt;

use super::kexpr::{format_alleles, format_milli};
use super::{Allele, Chromosome, KexprError, Symbol};

/// Length of the open reading frame of a gene, or the arguments still missing when the
/// alleles end first.
pub fn try_orf_length(alleles: &[Allele]) -> Result<usize, KexprError> {
    let mut need = 1usize;
    let mut i = 0usize;
    while need > 0 {
        let Some(a) = alleles.get(i) else {
            return Err(KexprError::Incomplete {
                length: alleles.len(),
                missing: need,
            });
        };
        need = need - 1 + a.symbol.arity();
        i += 1;
    }
    Ok(i)
}

/// Length of the open reading frame of a well-formed gene (head and tail of equation 1).
///
/// # Panics
/// If the gene is incomplete, which no [`super::Chromosome`] can hold.
pub fn orf_length(gene: &[Allele]) -> usize {
    try_orf_length(gene).expect("a gene with a full tail always completes")
}

impl Chromosome {
    /// Sum over genes of the open reading frame length: the nodes evaluated per cycle.
    pub fn expressed_nodes(&self) -> usize {
        self.genes().map(orf_length).sum()
    }
}

/// An expression tree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expr {
    /// A terminal (including a constant).
    Terminal(Allele),
    /// A function with its four arguments.
    Function(Symbol, Box<[Expr; 4]>),
}

impl Expr {
    /// Decodes the open reading frame of `alleles` into a tree.
    pub fn decode(alleles: &[Allele]) -> Result<Expr, KexprError> {
        let orf = try_orf_length(alleles)?;
        let orf = &alleles[..orf];
        // Position of the first argument of each node, breadth-first.
        let mut first_child = vec![0usize; orf.len()];
        let mut next = 1;
        for (i, a) in orf.iter().enumerate() {
            first_child[i] = next;
            next += a.symbol.arity();
        }
        fn build(orf: &[Allele], first_child: &[usize], i: usize) -> Expr {
            let a = orf[i];
            if a.symbol.is_function() {
                let c = first_child[i];
                let args = [0, 1, 2, 3].map(|k| build(orf, first_child, c + k));
                Expr::Function(a.symbol, Box::new(args))
            } else {
                Expr::Terminal(a)
            }
        }
        Ok(build(orf, &first_child, 0))
    }

    /// Nodes in the tree.
    pub fn size(&self) -> usize {
        match self {
            Expr::Terminal(_) => 1,
            Expr::Function(_, args) => 1 + args.iter().map(Expr::size).sum::<usize>(),
        }
    }
}

impl fmt::Display for Expr {
    /// Functional notation: `I(h, I(25.1, j, h, h), I(e, k, c, c), G(i, 0, h, c))`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expr::Terminal(a) if a.symbol == Symbol::X => f.write_str(&format_milli(a.constant)),
            Expr::Terminal(a) => write!(f, "{}", a.symbol.letter()),
            Expr::Function(s, args) => {
                write!(
                    f,
                    "{}({}, {}, {}, {})",
                    s.letter(),
                    args[0],
                    args[1],
                    args[2],
                    args[3]
                )
            }
        }
    }
}

/// The decoded form of one gene: its ORF as text, the ORF's length and the tree.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Decoded {
    /// The open reading frame in K-expression notation.
    pub orf: String,
    /// Symbols in the open reading frame.
    pub orf_length: usize,
    /// The expression tree in functional notation.
    pub tree: String,
}

/// Decodes one gene's alleles.
pub fn decode_gene(alleles: &[Allele]) -> Result<Decoded, KexprError> {
    let tree = Expr::decode(alleles)?;
    let n = tree.size();
    Ok(Decoded {
        orf: format_alleles(&alleles[..n]),
        orf_length: n,
        tree: tree.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::kexpr::parse_alleles;

    #[test]
    fn figure_3_decodes_by_hand() {
        // Level 0: I. Level 1: h I I G. Level 2: (25.1) j h h | e k c c | i x h c.
        let a = parse_alleles("IhIIG(25.1)jhhekccixhcifkcfab").unwrap();
        let d = decode_gene(&a).unwrap();
        assert_eq!(d.orf_length, 17);
        assert_eq!(d.orf, "IhIIG(25.1)jhhekcci(0)hc");
        assert_eq!(
            d.tree,
            "I(h, I(25.1, j, h, h), I(e, k, c, c), G(i, 0, h, c))"
        );
    }

    #[test]
    fn hand_decoded_genes() {
        let cases = [
            ("a", 1, "a"),
            ("Iabcd", 5, "I(a, b, c, d)"),
            ("GIabcdefgh", 9, "G(I(d, e, f, g), a, b, c)"),
            ("IaGbc" /* needs 4 more */, 0, ""),
            (
                "IGaIbcdefghijkl(1)(2)",
                13,
                "I(G(c, d, e, f), a, I(g, h, i, j), b)",
            ),
        ];
        for (text, len, tree) in cases {
            let a = parse_alleles(text).unwrap();
            match decode_gene(&a) {
                Ok(d) => {
                    assert_eq!(d.orf_length, len, "{text}");
                    assert_eq!(d.tree, tree, "{text}");
                }
                Err(KexprError::Incomplete { missing, .. }) => {
                    assert_eq!(len, 0, "{text}");
                    assert_eq!(missing, 4);
                }
                Err(e) => panic!("{e}"),
            }
        }
    }
}
