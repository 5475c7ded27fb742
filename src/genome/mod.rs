//! Genomes: symbols, genes, chromosomes, K-expression text, Karva decoding and the
//! compiled programs that the evaluators read.
//!
//! A chromosome holds `nGenes` genes of equal shape: a head of `h` alleles that may be
//! functions (I, G) or terminals, and a tail of `t = h(n − 1) + 1` alleles (n = 4) that
//! are terminals only (equation 1). This layer knows nothing about drones: a terminal is a
//! symbol, and what it senses or does is the world's business.

pub mod genes_text;
pub mod karva;
pub mod kexpr;
pub mod lineage;
pub mod packed;
pub mod packing;
pub mod program;
pub mod segment;
pub mod store;
pub mod symbol;

mod chromosome;

pub use chromosome::{Allele, Chromosome, Shape, ShapeError};
pub use karva::{orf_length, Expr};
pub use kexpr::KexprError;
pub use symbol::Symbol;
