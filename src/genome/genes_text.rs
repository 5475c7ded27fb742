//! Genes read from K-expression text with or without a head length, as `decode`, `export`
//! and `fly` read them (`docs/model.md`, "Genomes").
//!
//! With a head `h`, the text is whole genes of `4h + 1` symbols with functions only in
//! the heads, whitespace ignored ([`parse_chromosome`]). Without one, genes are the
//! whitespace-separated words of the text, each of any length whose tree completes; a
//! single word is one gene, unless it is not one gene for any head (its length is not
//! `4h + 1`, or a function stands past that head) but is two or more whole genes for some
//! head, as a chromosome pasted without spaces is: that is refused, asking for `--head`.

use super::karva::try_orf_length;
use super::kexpr::{parse_alleles, parse_chromosome};
use super::{Allele, KexprError, Shape};
use crate::layout::MAX_HEAD;

/// Splits `text` at whitespace outside parentheses (a constant may hold spaces).
fn words(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut start) = (0usize, None::<usize>);
    for (i, c) in text.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if c.is_whitespace() && depth == 0 {
            if let Some(s) = start.take() {
                out.push(&text[s..i]);
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push(&text[s..]);
    }
    out
}

/// Whether `alleles` are whole genes of head `head` with functions only in the heads.
fn fits(alleles: &[Allele], head: usize) -> bool {
    let Ok(shape) = Shape::new(1, head) else {
        return false;
    };
    alleles.len().is_multiple_of(shape.gene_len())
        && alleles
            .iter()
            .enumerate()
            .all(|(i, a)| !a.symbol.is_function() || i % shape.gene_len() < head)
}

/// Reads the genes of `text`: whole genes of `head` when it is given, else as the module
/// describes. Each gene is returned whole (its open reading frame and the rest).
pub fn parse_genes(text: &str, head: Option<usize>) -> Result<Vec<Vec<Allele>>, KexprError> {
    if let Some(h) = head {
        let c = parse_chromosome(text, h)?;
        return Ok(c.genes().map(<[Allele]>::to_vec).collect());
    }
    let ws = words(text);
    if ws.len() > 1 {
        return ws
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let a = parse_alleles(w).and_then(|a| try_orf_length(&a).map(|_| a));
                a.map_err(|e| KexprError::InGene {
                    gene: i + 1,
                    source: Box::new(e),
                })
            })
            .collect();
    }
    let alleles = parse_alleles(text)?;
    let len = alleles.len();
    let one_gene = len % 4 == 1 && fits(&alleles, len / 4);
    if !one_gene {
        let shapes: Vec<String> = (1..=MAX_HEAD as usize)
            .filter(|&h| len / (4 * h + 1) >= 2 && fits(&alleles, h))
            .map(|h| format!("{} genes of head {h}", len / (4 * h + 1)))
            .collect();
        if !shapes.is_empty() {
            return Err(KexprError::NeedsHead {
                length: len,
                fits: shapes.join(", or "),
            });
        }
    }
    try_orf_length(&alleles)?;
    Ok(vec![alleles])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::kexpr::format_alleles;

    const FIG3: &str = "IhIIG(25.1)jhhekccixhcifkcfab";

    #[test]
    fn figure_3_is_one_gene_of_any_length() {
        let g = parse_genes(FIG3, None).unwrap();
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].len(), 24);
    }

    #[test]
    fn spaces_separate_genes_without_a_head() {
        let g = parse_genes("Iabcd kbc ( 2.5 )", None).unwrap();
        assert_eq!(g.len(), 3);
        assert_eq!(format_alleles(&g[1]), "kbc");
        assert_eq!(format_alleles(&g[2]), "(2.5)");
        assert!(matches!(
            parse_genes("Iabcd Iab", None),
            Err(KexprError::InGene { gene: 2, .. })
        ));
    }

    #[test]
    fn an_unbroken_chromosome_asks_for_its_head() {
        // Two genes of head 2 (9 symbols each): 18 is no 4h + 1.
        let e = parse_genes("IIabcdefgGkabcdefg", None);
        assert!(
            matches!(e, Err(KexprError::NeedsHead { length: 18, .. })),
            "{e:?}"
        );
        let text = e.unwrap_err().to_string();
        assert!(
            text.contains("2 genes of head 2") && text.contains("--head"),
            "{text}"
        );
        // 25 symbols with a function past position 6: not one gene of head 6, but five
        // of head 1.
        let five = "Iabcd Iabcd Iabcd Iabcd Iabcd".replace(' ', "");
        assert!(matches!(
            parse_genes(&five, None),
            Err(KexprError::NeedsHead { length: 25, .. })
        ));
        // One gene of head 6 (25 symbols, functions only in the head) stays one gene.
        let one = "IIIIIIabcdefghijkabcdefgha";
        assert_eq!(parse_genes(&one[..25], None).unwrap().len(), 1);
        // With the head, the chromosome reads; a wrong length is refused.
        assert_eq!(parse_genes(&five, Some(1)).unwrap().len(), 5);
        assert!(matches!(
            parse_genes(&five, Some(2)),
            Err(KexprError::WrongLength { length: 25, .. })
        ));
    }
}
