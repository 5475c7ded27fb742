//! K-expression text in the paper's notation, parsed and printed.
//!
//! A gene is written symbol by symbol: `I` and `G` for the functions, the letters of
//! Table 1 for the terminals, and a constant as its value in parentheses, so Figure 3's
//! gene reads `IhIIG(25.1)jhhekccixhcifkcfab`. A bare `x` is a constant of 0. Constants
//! are held in thousandths: more decimals are rounded to the nearest thousandth, half away
//! from zero. Whitespace is ignored, so genes may be separated by spaces; printing puts a
//! space between genes and always writes constants in parentheses, so printed text parses
//! back to the same chromosome.

use std::fmt;

use super::chromosome::tail_length;
use super::{Allele, Chromosome, Shape, ShapeError, Symbol};
use crate::layout;

/// Why a K-expression could not be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KexprError {
    /// Nothing but whitespace.
    #[error("the K-expression is empty")]
    Empty,
    /// A character that is no symbol of Table 1.
    #[error("unknown symbol '{symbol}' at character {position}: symbols are I G l f k a b c d e g h i j x and constants in parentheses")]
    UnknownSymbol {
        /// The character.
        symbol: char,
        /// Its 1-based position.
        position: usize,
    },
    /// `(` without its `)`.
    #[error("unbalanced parentheses: '(' at character {position} is never closed")]
    Unclosed {
        /// 1-based position of the `(`.
        position: usize,
    },
    /// `)` without a `(` before it.
    #[error("unbalanced parentheses: ')' at character {position} has no '(' before it")]
    Unopened {
        /// 1-based position of the `)`.
        position: usize,
    },
    /// The text in parentheses is not a finite decimal number.
    #[error("bad constant '({text})' at character {position}: expected a finite decimal number such as (25.1)")]
    BadConstant {
        /// The text between the parentheses.
        text: String,
        /// 1-based position of the `(`.
        position: usize,
    },
    /// A constant beyond ±100 000.
    #[error(
        "constant {text} at character {position} is out of range: |c| must be at most {limit}"
    )]
    ConstantOutOfRange {
        /// The text between the parentheses.
        text: String,
        /// 1-based position of the `(`.
        position: usize,
        /// The largest magnitude.
        limit: String,
    },
    /// The symbol count is not a whole number of genes for the head.
    #[error("wrong length for head {head}: {length} symbols is not a whole number of genes of {gene_len} (head {head} + tail {tail})")]
    WrongLength {
        /// Symbols read.
        length: usize,
        /// The head length.
        head: usize,
        /// The tail length for that head.
        tail: usize,
        /// Head plus tail.
        gene_len: usize,
    },
    /// A function stands in a tail.
    #[error("function '{symbol}' in the tail of gene {gene} at position {position}: positions {first_tail} to {gene_len} are the tail, which holds terminals only")]
    FunctionInTail {
        /// The function's letter.
        symbol: char,
        /// 1-based gene number.
        gene: usize,
        /// 1-based position within the gene.
        position: usize,
        /// 1-based first tail position.
        first_tail: usize,
        /// Gene length.
        gene_len: usize,
    },
    /// The gene ends before its expression tree is complete.
    #[error("incomplete gene: its expression tree needs {missing} more argument(s) after the last of its {length} symbols")]
    Incomplete {
        /// Symbols read.
        length: usize,
        /// Arguments still missing.
        missing: usize,
    },
    /// One unbroken string, given without a head, that reads as several whole genes.
    #[error("{length} symbols with no spaces between genes read as several genes ({fits}), not one: give --head, or separate the genes with spaces")]
    NeedsHead {
        /// Symbols read.
        length: usize,
        /// The shapes that fit, e.g. `5 genes of head 1`.
        fits: String,
    },
    /// A gene of whitespace-separated text that does not read.
    #[error("gene {gene}: {source}")]
    InGene {
        /// 1-based gene number.
        gene: usize,
        /// Why.
        source: Box<KexprError>,
    },
    /// The head length itself is invalid.
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// Reads a sequence of alleles, with no notion of genes or heads.
pub fn parse_alleles(text: &str) -> Result<Vec<Allele>, KexprError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let position = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c == '(' {
            let close = chars[i + 1..].iter().position(|&d| d == ')' || d == '(');
            let end = match close {
                Some(off) if chars[i + 1 + off] == ')' => i + 1 + off,
                _ => return Err(KexprError::Unclosed { position }),
            };
            let inner: String = chars[i + 1..end].iter().collect();
            out.push(Allele::constant(parse_constant(&inner, position)?));
            i = end + 1;
        } else if c == ')' {
            return Err(KexprError::Unopened { position });
        } else {
            match Symbol::from_letter(c) {
                Some(s) => out.push(Allele {
                    symbol: s,
                    constant: 0,
                }),
                None => {
                    return Err(KexprError::UnknownSymbol {
                        symbol: c,
                        position,
                    })
                }
            }
            i += 1;
        }
    }
    if out.is_empty() {
        return Err(KexprError::Empty);
    }
    Ok(out)
}

/// Parses a constant's text into thousandths.
pub fn parse_constant(text: &str, position: usize) -> Result<i32, KexprError> {
    let t = text.trim();
    let bad = || KexprError::BadConstant {
        text: text.to_string(),
        position,
    };
    let allowed = |c: char| c.is_ascii_digit() || matches!(c, '.' | '+' | '-' | 'e' | 'E');
    if t.is_empty() || !t.chars().all(allowed) || !t.chars().any(|c| c.is_ascii_digit()) {
        return Err(bad());
    }
    let v: f64 = t.parse().map_err(|_| bad())?;
    if !v.is_finite() {
        return Err(bad());
    }
    let milli = (v * f64::from(layout::MILLI)).round();
    if milli.abs() > f64::from(layout::MAX_CONST_MILLI) {
        return Err(KexprError::ConstantOutOfRange {
            text: t.to_string(),
            position,
            limit: format_milli(layout::MAX_CONST_MILLI),
        });
    }
    Ok(milli as i32)
}

/// Reads a chromosome whose genes have heads of `head` alleles.
pub fn parse_chromosome(text: &str, head: usize) -> Result<Chromosome, KexprError> {
    let alleles = parse_alleles(text)?;
    let gene_len = head + tail_length(head);
    Shape::new(1, head)?;
    if alleles.len() % gene_len != 0 {
        return Err(KexprError::WrongLength {
            length: alleles.len(),
            head,
            tail: tail_length(head),
            gene_len,
        });
    }
    let shape = Shape::new(alleles.len() / gene_len, head)?;
    for (i, a) in alleles.iter().enumerate() {
        if a.symbol.is_function() && !shape.is_head(i) {
            return Err(KexprError::FunctionInTail {
                symbol: a.symbol.letter(),
                gene: i / gene_len + 1,
                position: i % gene_len + 1,
                first_tail: head + 1,
                gene_len,
            });
        }
    }
    Ok(Chromosome::from_alleles(shape, alleles).expect("checked above"))
}

/// Writes thousandths as a decimal with no trailing zeros: 25100 → `25.1`, -500 → `-0.5`.
pub fn format_milli(milli: i32) -> String {
    let sign = if milli < 0 { "-" } else { "" };
    let m = milli.unsigned_abs();
    let (int, frac) = (m / 1000, m % 1000);
    if frac == 0 {
        format!("{sign}{int}")
    } else {
        let f = format!("{frac:03}");
        format!("{sign}{int}.{}", f.trim_end_matches('0'))
    }
}

/// Writes one allele.
pub fn format_allele(a: &Allele) -> String {
    if a.symbol == Symbol::X {
        format!("({})", format_milli(a.constant))
    } else {
        a.symbol.letter().to_string()
    }
}

/// Writes a sequence of alleles with no separators.
pub fn format_alleles(alleles: &[Allele]) -> String {
    alleles.iter().map(format_allele).collect()
}

/// Writes a chromosome, its genes separated by single spaces.
pub fn format_chromosome(c: &Chromosome) -> String {
    c.genes().map(format_alleles).collect::<Vec<_>>().join(" ")
}

impl fmt::Display for Chromosome {
    /// The K-expression, genes separated by a space.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&format_chromosome(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIG3: &str = "IhIIG(25.1)jhhekccixhcifkcfab";

    #[test]
    fn figure_3_reads_and_prints() {
        let a = parse_alleles(FIG3).unwrap();
        assert_eq!(a.len(), 24);
        assert_eq!(a[5], Allele::constant(25_100));
        assert_eq!(a[14], Allele::constant(0));
        assert_eq!(format_alleles(&a), "IhIIG(25.1)jhhekcci(0)hcifkcfab");
        assert_eq!(parse_alleles(&format_alleles(&a)).unwrap(), a);
    }

    #[test]
    fn constants_round_to_thousandths() {
        assert_eq!(parse_constant("25.646346", 1).unwrap(), 25_646);
        assert_eq!(parse_constant("-0.0005", 1).unwrap(), -1);
        assert_eq!(parse_constant("1e2", 1).unwrap(), 100_000);
        assert_eq!(format_milli(25_646), "25.646");
        assert_eq!(format_milli(-500), "-0.5");
        assert_eq!(format_milli(0), "0");
        assert_eq!(format_milli(-100_000_000), "-100000");
    }

    #[test]
    fn bad_text_is_refused() {
        assert!(matches!(
            parse_alleles("Ihq"),
            Err(KexprError::UnknownSymbol {
                symbol: 'q',
                position: 3
            })
        ));
        assert!(matches!(
            parse_alleles("I(2.5"),
            Err(KexprError::Unclosed { position: 2 })
        ));
        assert!(matches!(
            parse_alleles("I(2.5(1))"),
            Err(KexprError::Unclosed { .. })
        ));
        assert!(matches!(
            parse_alleles("Ia)"),
            Err(KexprError::Unopened { position: 3 })
        ));
        for bad in ["(inf)", "(NaN)", "()", "(1.2.3)", "(--1)", "(abc)", "(e)"] {
            assert!(
                matches!(parse_alleles(bad), Err(KexprError::BadConstant { .. })),
                "{bad}"
            );
        }
        assert!(matches!(
            parse_alleles("(1e300)"),
            Err(KexprError::ConstantOutOfRange { .. })
        ));
        assert!(matches!(parse_alleles("  "), Err(KexprError::Empty)));
    }

    #[test]
    fn chromosomes_check_length_and_tails() {
        assert!(matches!(
            parse_chromosome(FIG3, 5),
            Err(KexprError::WrongLength { length: 24, .. })
        ));
        let c = parse_chromosome("Iabcdefgh Gabcdefgh", 2).unwrap();
        assert_eq!(c.shape().genes(), 2);
        assert_eq!(c.to_string(), "Iabcdefgh Gabcdefgh");
        assert!(matches!(
            parse_chromosome("IabcdIfgh", 2),
            Err(KexprError::FunctionInTail {
                gene: 1,
                position: 6,
                ..
            })
        ));
        assert!(matches!(
            parse_chromosome("a", 0),
            Err(KexprError::Shape(ShapeError::Head { .. }))
        ));
    }
}
