//! Genes and chromosomes: fixed-length strings of alleles with a head and a tail. What
//! they mean lives above: their K-expression text and `Display` in [`super::kexpr`], their
//! open reading frames in [`super::karva`].

use super::symbol::Symbol;
use crate::layout;

/// Most genes a chromosome may have.
pub const MAX_GENES: usize = 1024;

/// One position of a gene: a symbol and, for `x`, its constant in thousandths.
///
/// The constant of every other symbol is 0, so two alleles compare equal exactly when
/// they mean the same thing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Allele {
    /// The symbol.
    pub symbol: Symbol,
    /// The constant of an `x`, in thousandths; 0 for every other symbol.
    pub constant: i32,
}

impl Allele {
    /// An allele that is not a constant.
    pub fn symbol(symbol: Symbol) -> Self {
        debug_assert!(symbol != Symbol::X);
        Allele {
            symbol,
            constant: 0,
        }
    }

    /// `symbol` with a constant of 0, whatever the symbol (an `x` gets its value later).
    #[inline]
    pub(crate) fn symbol_or_zero(symbol: Symbol) -> Self {
        Allele {
            symbol,
            constant: 0,
        }
    }

    /// A constant `x` worth `milli` thousandths.
    pub fn constant(milli: i32) -> Self {
        Allele {
            symbol: Symbol::X,
            constant: milli,
        }
    }
}

/// Why a shape is not valid.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ShapeError {
    /// Head length outside `1 ..= MAX_HEAD`.
    #[error("head length {given} is out of range: it must be 1 to {limit}")]
    Head {
        /// The head length given.
        given: usize,
        /// The largest head length.
        limit: usize,
    },
    /// Gene count outside `1 ..= MAX_GENES`.
    #[error("number of genes {given} is out of range: it must be 1 to {limit}")]
    Genes {
        /// The gene count given.
        given: usize,
        /// The largest gene count.
        limit: usize,
    },
}

/// The shape shared by every chromosome of a population: genes and head length.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shape {
    genes: usize,
    head: usize,
}

impl Shape {
    /// A shape of `genes` genes with heads of `head` alleles.
    pub fn new(genes: usize, head: usize) -> Result<Shape, ShapeError> {
        if head == 0 || head > layout::MAX_HEAD as usize {
            return Err(ShapeError::Head {
                given: head,
                limit: layout::MAX_HEAD as usize,
            });
        }
        if genes == 0 || genes > MAX_GENES {
            return Err(ShapeError::Genes {
                given: genes,
                limit: MAX_GENES,
            });
        }
        Ok(Shape { genes, head })
    }

    /// Number of genes, `nGenes`.
    pub fn genes(&self) -> usize {
        self.genes
    }

    /// Head length, `h` (`hLength`).
    pub fn head(&self) -> usize {
        self.head
    }

    /// Tail length, `t = h(n − 1) + 1` (equation 1).
    pub fn tail(&self) -> usize {
        tail_length(self.head)
    }

    /// Gene length, `h + t`.
    pub fn gene_len(&self) -> usize {
        self.head + self.tail()
    }

    /// Alleles in a chromosome, `nGenes · (h + t)`.
    pub fn len(&self) -> usize {
        self.genes * self.gene_len()
    }

    /// Always false: a shape has at least one gene of at least one allele.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether allele `index` of the chromosome lies in a head.
    pub fn is_head(&self, index: usize) -> bool {
        index % self.gene_len() < self.head
    }
}

/// Tail length for a head of `head` alleles: `t = h(n − 1) + 1` with n = 4 (equation 1).
pub fn tail_length(head: usize) -> usize {
    head * (layout::ARITY as usize - 1) + 1
}

/// A chromosome: `nGenes` genes, stored end to end.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Chromosome {
    shape: Shape,
    alleles: Vec<Allele>,
}

impl Chromosome {
    /// A chromosome of `shape` from its alleles. Returns `None` when the length does not
    /// match the shape, a function stands in a tail, or a constant is out of range.
    pub fn from_alleles(shape: Shape, alleles: Vec<Allele>) -> Option<Chromosome> {
        let c = Chromosome { shape, alleles };
        c.is_valid().then_some(c)
    }

    /// The chromosome's shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// All alleles, gene after gene.
    pub fn alleles(&self) -> &[Allele] {
        &self.alleles
    }

    /// All alleles, for the genetic operators, which keep the invariants of
    /// [`Chromosome::is_valid`].
    pub fn alleles_mut(&mut self) -> &mut [Allele] {
        &mut self.alleles
    }

    /// Gene `g`.
    pub fn gene(&self, g: usize) -> &[Allele] {
        let n = self.shape.gene_len();
        &self.alleles[g * n..(g + 1) * n]
    }

    /// Gene `g`, mutably.
    pub fn gene_mut(&mut self, g: usize) -> &mut [Allele] {
        let n = self.shape.gene_len();
        &mut self.alleles[g * n..(g + 1) * n]
    }

    /// Iterates over the genes.
    pub fn genes(&self) -> impl Iterator<Item = &[Allele]> {
        self.alleles.chunks(self.shape.gene_len())
    }

    /// Whether the invariants hold: the length matches the shape, tails hold terminals
    /// only, non-constants carry 0 and constants lie within ±[`layout::MAX_CONST_MILLI`].
    pub fn is_valid(&self) -> bool {
        self.alleles.len() == self.shape.len()
            && self.alleles.iter().enumerate().all(|(i, a)| {
                (self.shape.is_head(i) || !a.symbol.is_function())
                    && if a.symbol == Symbol::X {
                        a.constant.abs() <= layout::MAX_CONST_MILLI
                    } else {
                        a.constant == 0
                    }
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tail_follows_equation_1() {
        for h in 1..=32 {
            assert_eq!(tail_length(h), h * 3 + 1);
            let s = Shape::new(3, h).unwrap();
            assert_eq!(s.gene_len(), 4 * h + 1);
            assert_eq!(s.len(), 3 * (4 * h + 1));
        }
        assert_eq!(tail_length(5), 16);
        assert_eq!(tail_length(6), 19);
    }

    #[test]
    fn shape_limits() {
        assert!(matches!(Shape::new(1, 0), Err(ShapeError::Head { .. })));
        assert!(matches!(Shape::new(1, 33), Err(ShapeError::Head { .. })));
        assert!(matches!(Shape::new(0, 5), Err(ShapeError::Genes { .. })));
        assert!(Shape::new(MAX_GENES, 32).is_ok());
    }

    #[test]
    fn head_positions() {
        let s = Shape::new(2, 2).unwrap();
        let heads: Vec<bool> = (0..s.len()).map(|i| s.is_head(i)).collect();
        let mut expect = vec![true, true];
        expect.extend([false; 7]);
        expect.extend([true, true]);
        expect.extend([false; 7]);
        assert_eq!(heads, expect);
    }
}
