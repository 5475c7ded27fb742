//! A chromosome being bred, held as the population store holds it: its packed symbol
//! codes ([`super::packing`]) and its constants in position order. A child copied from a
//! parent is a copy of the parent's bytes, the operators change the alleles they hit in
//! place, and the store takes the child's bytes as they are: a gene no operator touched
//! is never decoded, packed or compiled again.

use super::packing;
use super::{Allele, Shape, Symbol};

/// One chromosome in packed form, with buffers reused from child to child.
#[derive(Clone, Debug)]
pub struct Packed {
    shape: Shape,
    codes: Vec<u8>,
    consts: Vec<i32>,
    /// `prefix[w]`: the constants among alleles `0 .. 16 w`, known for `w < counted`,
    /// counted on when asked for and forgotten from where an edit changes them.
    prefix: Vec<u32>,
    counted: usize,
    /// Scratch for exchanging constants and for editing as alleles.
    spare: Vec<i32>,
    alleles: Vec<Allele>,
}

impl Packed {
    /// An empty chromosome of `shape` (every code 0 until loaded).
    pub fn new(shape: Shape) -> Packed {
        Packed {
            shape,
            codes: vec![0; packing::packed_len(shape.len())],
            consts: Vec::new(),
            prefix: vec![0; shape.len() / 16 + 2],
            counted: 1,
            spare: Vec::new(),
            alleles: Vec::new(),
        }
    }

    /// Makes this the chromosome whose packed codes are `codes` and constants `consts`.
    pub fn load(&mut self, codes: &[u8], consts: &[i32]) {
        debug_assert_eq!(codes.len(), self.codes.len());
        self.codes.copy_from_slice(codes);
        self.consts.clear();
        self.consts.extend_from_slice(consts);
        self.counted = 1;
    }

    /// Makes this the chromosome `alleles` (of its shape).
    pub fn set_alleles(&mut self, alleles: &[Allele]) {
        debug_assert_eq!(alleles.len(), self.shape.len());
        packing::pack_into(alleles, &mut self.codes);
        self.consts.clear();
        packing::constants_into(alleles, &self.codes, &mut self.consts);
        self.counted = 1;
    }

    /// The constants before allele `i` (`i` at most the length): from the counts of whole
    /// runs of 16 alleles, counted on as far as needed, and the run that holds `i`.
    pub fn x_before(&mut self, i: usize) -> usize {
        let w = i / 16;
        if self.counted <= w {
            self.count_to(w);
        }
        self.x_before_counted(i)
    }

    /// Counts `prefix[counted ..= w]` (with `counted <= w`): the runs wholly within the
    /// codes word by word, the last, short one as if padded.
    fn count_to(&mut self, w: usize) {
        let mut v = self.counted;
        let mut acc = self.prefix[v - 1];
        let full = self.codes.len() / 8;
        if v <= full {
            let stop = (w + 1).min(full + 1);
            let runs = self.codes[8 * (v - 1)..8 * (stop - 1)].chunks_exact(8);
            for (run, p) in runs.zip(&mut self.prefix[v..stop]) {
                acc +=
                    packing::x_in_word(u64::from_le_bytes(run.try_into().expect("8 bytes"))) as u32;
                *p = acc;
            }
            v = stop;
        }
        for v in v..=w {
            acc += packing::x_in_run(&self.codes, v - 1, 16) as u32;
            self.prefix[v] = acc;
        }
        self.counted = w + 1;
    }

    /// Forgets the counts that an edit at allele `i` may change.
    fn edited(&mut self, i: usize) {
        self.counted = self.counted.min(i / 16 + 1);
    }

    /// Its shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Its packed codes.
    pub fn codes(&self) -> &[u8] {
        &self.codes
    }

    /// Its constants, in position order.
    pub fn constants(&self) -> &[i32] {
        &self.consts
    }

    /// Alleles held.
    pub fn len(&self) -> usize {
        self.shape.len()
    }

    /// Whether it holds no allele.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The symbol of allele `i`.
    #[inline]
    pub fn symbol(&self, i: usize) -> Symbol {
        packing::symbol_at(&self.codes, i)
    }

    /// Allele `i`, its constant included.
    pub fn allele(&mut self, i: usize) -> Allele {
        match self.symbol(i) {
            Symbol::X => {
                let k = self.x_before(i);
                Allele::constant(self.consts[k])
            }
            s => Allele::symbol(s),
        }
    }

    /// Makes allele `i` `a`: its symbol's nibble, and its constant inserted, replaced or
    /// removed where either is a constant.
    pub fn set(&mut self, i: usize, a: Allele) {
        let old = self.symbol(i);
        if old == Symbol::X || a.symbol == Symbol::X {
            let k = self.x_before(i);
            match (old == Symbol::X, a.symbol == Symbol::X) {
                (true, true) => self.consts[k] = a.constant,
                (true, false) => {
                    self.consts.remove(k);
                    self.edited(i);
                }
                _ => {
                    self.consts.insert(k, a.constant);
                    self.edited(i);
                }
            }
        }
        packing::set_opcode(&mut self.codes, i, a.symbol as u8);
    }

    /// Exchanges alleles `from .. to` with `other` (of the same shape): their symbols and
    /// the constants among them.
    pub fn exchange(&mut self, other: &mut Packed, from: usize, to: usize) {
        debug_assert_eq!(self.shape, other.shape);
        let ((a0, a1), (b0, b1)) = (
            (self.x_before(from), self.x_before(to)),
            (other.x_before(from), other.x_before(to)),
        );
        self.spare.clear();
        self.spare.extend_from_slice(&self.consts[a0..a1]);
        self.consts
            .splice(a0..a1, other.consts[b0..b1].iter().copied());
        other.consts.splice(b0..b1, self.spare.drain(..));
        packing::exchange(&mut self.codes, &mut other.codes, from, to);
        if a1 > a0 || b1 > b0 {
            self.edited(from);
            other.edited(from);
        }
    }

    /// Counts the constants before every run of 16 alleles, for
    /// [`Packed::x_before_counted`].
    pub fn count_all(&mut self) {
        self.x_before(self.len());
    }

    /// [`Packed::x_before`] once [`Packed::count_all`] has counted.
    pub fn x_before_counted(&self, i: usize) -> usize {
        debug_assert!(self.counted > i / 16);
        self.prefix[i / 16] as usize + packing::x_in_run(&self.codes, i / 16, i % 16)
    }

    /// The open reading frame's length of gene `g`.
    pub fn orf_length(&self, g: usize) -> usize {
        let n = self.shape.gene_len();
        packing::orf_length(&self.codes, g * n, n)
    }

    /// Runs `edit` on its alleles, unpacked, and packs them again: for the operators too
    /// rare to be worth writing over nibbles (transpositions).
    pub fn edit<R>(&mut self, edit: impl FnOnce(&mut [Allele]) -> R) -> R {
        let mut alleles = std::mem::take(&mut self.alleles);
        packing::unpack(&self.codes, &self.consts, self.shape.len(), &mut alleles);
        let r = edit(&mut alleles);
        self.set_alleles(&alleles);
        self.alleles = alleles;
        r
    }

    /// Its alleles, unpacked, into `out`.
    pub fn alleles_into(&self, out: &mut Vec<Allele>) {
        packing::unpack(&self.codes, &self.consts, self.shape.len(), out);
    }
}
