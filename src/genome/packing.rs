//! The 4-bit allele packing: the alphabet has 15 symbols, so an allele's symbol opcode
//! ([`Symbol::opcode`]) fits a nibble, and a chromosome's symbols pack two to a byte,
//! allele `2k` in the low nibble of byte `k`, a spare high nibble 0 (its constants live
//! apart). The population store ([`super::store::Genomes`]) keeps its alleles so, and a
//! checkpoint's member records hold the same bytes; this file is the one place that
//! knows the layout.

use super::{Allele, Symbol};

/// Bytes that hold `alleles` alleles packed: `⌈alleles / 2⌉`.
pub const fn packed_len(alleles: usize) -> usize {
    alleles.div_ceil(2)
}

/// Packs the symbol opcodes of `alleles` into `out`, which must be
/// [`packed_len`]`(alleles.len())` bytes long; every byte of `out` is written.
pub fn pack_into(alleles: &[Allele], out: &mut [u8]) {
    debug_assert_eq!(out.len(), packed_len(alleles.len()));
    let (pairs, rest) = alleles.as_chunks::<2>();
    if let ([a], Some(b)) = (rest, out.last_mut()) {
        *b = a.symbol as u8;
    }
    for (b, [lo, hi]) in out.iter_mut().zip(pairs) {
        *b = lo.symbol as u8 | (hi.symbol as u8) << 4;
    }
}

/// Packs the symbol opcodes of `alleles` into `out`, replacing what it held (its
/// allocation kept).
pub fn pack(alleles: &[Allele], out: &mut Vec<u8>) {
    out.clear();
    out.resize(packed_len(alleles.len()), 0);
    pack_into(alleles, out);
}

/// The opcode of allele `i` in `packed` (0 to 15; 15 is no symbol's).
#[inline]
pub fn opcode(packed: &[u8], i: usize) -> u8 {
    packed[i / 2] >> (4 * (i % 2)) & 0xf
}

/// The spare high nibble of `alleles` alleles packed in `packed`: 0 when it is as
/// written, or when `alleles` is even (there is none).
pub fn spare_nibble(packed: &[u8], alleles: usize) -> u8 {
    if alleles.is_multiple_of(2) {
        return 0;
    }
    packed.get(alleles / 2).map_or(0, |b| b >> 4)
}

/// Symbols by opcode: the inverse of [`Symbol::opcode`], `None` where no symbol has it.
const BY_OPCODE: [Option<Symbol>; 16] = {
    let mut t = [None; 16];
    let mut i = 0;
    while i < Symbol::TERMINALS.len() {
        t[Symbol::TERMINALS[i] as usize] = Some(Symbol::TERMINALS[i]);
        i += 1;
    }
    let mut j = 0;
    while j < Symbol::FUNCTIONS.len() {
        t[Symbol::FUNCTIONS[j] as usize] = Some(Symbol::FUNCTIONS[j]);
        j += 1;
    }
    t
};

/// The symbol whose opcode is `op` (a nibble read by [`opcode`]); `None` for an opcode no
/// symbol has.
#[inline]
pub fn symbol_of(op: u8) -> Option<Symbol> {
    BY_OPCODE.get(usize::from(op)).copied().flatten()
}

/// The two symbols a packed byte holds, low nibble first, by the byte: [`symbol_of`]
/// for both nibbles at once, an opcode no symbol has read as `l` (the store writes known
/// opcodes only).
pub const PAIRS: [[Symbol; 2]; 256] = {
    let mut t = [[Symbol::L; 2]; 256];
    let mut b = 0;
    while b < 256 {
        if let Some(s) = BY_OPCODE[b & 0xf] {
            t[b][0] = s;
        }
        if let Some(s) = BY_OPCODE[b >> 4] {
            t[b][1] = s;
        }
        b += 1;
    }
    t
};

/// [`PAIRS`] as alleles (every constant 0; an `x` gets its value from the constants):
/// decoding copies one 16-byte entry a packed byte.
pub const ALLELE_PAIRS: [[Allele; 2]; 256] = {
    let mut t = [[Allele {
        symbol: Symbol::L,
        constant: 0,
    }; 2]; 256];
    let mut b = 0;
    while b < 256 {
        t[b][0].symbol = PAIRS[b][0];
        t[b][1].symbol = PAIRS[b][1];
        b += 1;
    }
    t
};

/// Which of a packed byte's two alleles are constants (`x`), by the byte: bit 0 for the
/// low nibble, bit 1 for the high one.
pub const X_BITS: [u8; 256] = {
    let mut t = [0u8; 256];
    let x = Symbol::X as usize;
    let mut b = 0;
    while b < 256 {
        t[b] = (b & 0xf == x) as u8 | ((b >> 4 == x) as u8) << 1;
        b += 1;
    }
    t
};

/// For each run of 64 alleles packed in `codes` (32 bytes), a mask of which are constants
/// (`x`): bit `j` of mask `r` for allele `64 r + j`. The spare nibble of an odd count is
/// not an allele: read it only within the alleles. Eight bytes (16 alleles) at a time
/// (`x_mask16`); the same masks as [`X_BITS`] gives byte by byte.
pub fn x_masks(codes: &[u8]) -> impl Iterator<Item = u64> + '_ {
    codes.chunks(32).map(|run| {
        let mut words = run.chunks_exact(8);
        let mut m = 0u64;
        let mut shift = 0;
        for w in &mut words {
            let w = u64::from_le_bytes(w.try_into().expect("eight bytes"));
            m |= x_mask16(w) << shift;
            shift += 16;
        }
        let rest = words.remainder();
        if !rest.is_empty() {
            // Padded with a byte neither of whose nibbles is `x`.
            let mut w = [NOT_X_BYTE; 8];
            w[..rest.len()].copy_from_slice(rest);
            m |= x_mask16(u64::from_le_bytes(w)) << shift;
        }
        m
    })
}

/// The top bit of each nibble of `w` that is `x`'s opcode: a nibble equal to `x` is zero
/// after the exclusive or, and its top bit is then set by no carry from its low three.
#[inline]
fn x_nibbles(w: u64) -> u64 {
    const LOW3: u64 = 0x7777_7777_7777_7777;
    let t = w ^ (0x1111_1111_1111_1111 * u64::from(Symbol::X as u8));
    !(((t & LOW3) + LOW3) | t) & 0x8888_8888_8888_8888
}

/// A byte neither of whose nibbles is the opcode of `x`.
const NOT_X_BYTE: u8 = (!(Symbol::X as u8) & 0xf) * 0x11;

/// Which of the 16 nibbles of `w` (eight packed bytes, little-endian) are `x`: bit `i`
/// for nibble `i`. A nibble equal to `x` is zero after the exclusive or; its top bit is
/// then set by no carry from its low three bits, and the 16 top bits are gathered into
/// the low 16 by halving steps.
#[inline]
fn x_mask16(w: u64) -> u64 {
    let mut v = x_nibbles(w) >> 3;
    v = (v | v >> 3) & 0x0303_0303_0303_0303;
    v = (v | v >> 6) & 0x000f_000f_000f_000f;
    v = (v | v >> 12) & 0x0000_00ff_0000_00ff;
    (v | v >> 24) & 0xffff
}

/// The constants (`x`) among the first `j` (at most 16) of the 16 alleles of run `w`
/// packed in `codes` (its eight bytes from `8 w`; past the end, none): the run's `x`
/// nibbles found as [`x_masks`] finds them, and summed by one multiplication.
#[inline]
pub fn x_in_run(codes: &[u8], w: usize, j: usize) -> usize {
    let word = match codes.get(8 * w..8 * w + 8) {
        Some(b) => u64::from_le_bytes(b.try_into().expect("eight bytes")),
        None => {
            let mut b = [NOT_X_BYTE; 8];
            let rest = codes.get(8 * w..).unwrap_or(&[]);
            b[..rest.len()].copy_from_slice(rest);
            u64::from_le_bytes(b)
        }
    };
    if j >= 16 {
        x_in_word(word)
    } else {
        // One bit a nibble, at the nibble's foot.
        let bits = x_nibbles(word) >> 3;
        // At most fifteen: every partial sum fits its nibble.
        let mine = bits & ((1u64 << (4 * j)) - 1);
        (mine.wrapping_mul(0x1111_1111_1111_1111) >> 60) as usize
    }
}

/// The constants (`x`) among the 16 alleles packed in `word` (eight bytes, little-endian):
/// one bit a nibble, at its foot, summed in byte lanes (sixteen may not fit a nibble).
#[inline]
pub fn x_in_word(word: u64) -> usize {
    let bits = x_nibbles(word) >> 3;
    let lanes = (bits & 0x0f0f_0f0f_0f0f_0f0f) + (bits >> 4 & 0x0f0f_0f0f_0f0f_0f0f);
    (lanes.wrapping_mul(0x0101_0101_0101_0101) >> 56) as usize
}

/// Writes opcode `op` (a nibble) as allele `i` in `packed`.
#[inline]
pub fn set_opcode(packed: &mut [u8], i: usize, op: u8) {
    let shift = 4 * (i % 2);
    let b = &mut packed[i / 2];
    *b = *b & !(0xf << shift) | (op & 0xf) << shift;
}

/// The symbol of allele `i` in `packed` (an opcode no symbol has read as `l`, as in
/// [`PAIRS`]).
#[inline]
pub fn symbol_at(packed: &[u8], i: usize) -> Symbol {
    PAIRS[usize::from(packed[i / 2])][i % 2]
}

/// Exchanges the symbols of alleles `from .. to` between `a` and `b` (of one length): the
/// whole bytes at once, the nibbles at either end alone.
pub fn exchange(a: &mut [u8], b: &mut [u8], from: usize, to: usize) {
    if from >= to {
        return;
    }
    let nibble = |a: &mut [u8], b: &mut [u8], i: usize| {
        let (x, y) = (opcode(a, i), opcode(b, i));
        set_opcode(a, i, y);
        set_opcode(b, i, x);
    };
    if from % 2 == 1 {
        nibble(a, b, from);
    }
    let (lo, hi) = (from.div_ceil(2), to / 2);
    if lo < hi {
        a[lo..hi].swap_with_slice(&mut b[lo..hi]);
    }
    if to % 2 == 1 {
        nibble(a, b, to - 1);
    }
}

/// The open reading frame's length of the gene of `n` alleles that starts at allele
/// `start` in `packed` (Karva: as [`super::karva::orf_length`] reads it).
pub fn orf_length(packed: &[u8], start: usize, n: usize) -> usize {
    let mut need = 1usize;
    let mut i = 0;
    while need > 0 && i < n {
        need = need - 1 + symbol_at(packed, start + i).arity();
        i += 1;
    }
    i
}

/// Writes into `out` (resized to `len`) the `len` alleles packed in `codes` whose
/// constants are `consts`, in position order: a byte at a time, both of its symbols from
/// one table look-up; then the constants, found from masks of the `x`'s (the work goes
/// with the constants).
pub fn unpack(codes: &[u8], consts: &[i32], len: usize, out: &mut Vec<Allele>) {
    if out.len() != len {
        out.clear();
        out.resize(len, Allele::symbol(Symbol::A));
    }
    let (pairs, rest) = out.as_chunks_mut::<2>();
    for (pair, &b) in pairs.iter_mut().zip(codes) {
        *pair = ALLELE_PAIRS[usize::from(b)];
    }
    if let ([a], Some(&b)) = (rest, codes.last()) {
        *a = Allele::symbol_or_zero(PAIRS[usize::from(b)][0]);
    }
    let mut k = 0;
    for (r, mut m) in x_masks(codes).enumerate() {
        while m != 0 {
            let i = 64 * r + m.trailing_zeros() as usize;
            if let (Some(a), Some(&c)) = (out.get_mut(i), consts.get(k)) {
                a.constant = c;
                k += 1;
            }
            m &= m - 1;
        }
    }
    debug_assert_eq!(k, consts.len());
}

/// Appends to `out` the constants of `alleles` (packed: `codes`), in position order:
/// found a run of 64 alleles at a time from a mask of their `x`'s, so that the work goes
/// with the constants, not with the alleles.
pub fn constants_into(alleles: &[Allele], codes: &[u8], out: &mut Vec<i32>) {
    debug_assert_eq!(codes.len(), packed_len(alleles.len()));
    for (r, mut m) in x_masks(codes).enumerate() {
        while m != 0 {
            let i = 64 * r + m.trailing_zeros() as usize;
            if let Some(a) = alleles.get(i) {
                out.push(a.constant);
            }
            m &= m - 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_opcodes_a_byte_low_nibble_first() {
        let alleles = [
            Allele::symbol(Symbol::I),
            Allele::constant(1500),
            Allele::symbol(Symbol::A),
        ];
        let mut out = vec![0xff; 7];
        pack(&alleles, &mut out);
        let (i, x, a) = (Symbol::I as u8, Symbol::X as u8, Symbol::A as u8);
        assert_eq!(out, [i | x << 4, a]);
        assert_eq!(spare_nibble(&out, 3), 0);
        for (k, al) in alleles.iter().enumerate() {
            assert_eq!(opcode(&out, k), al.symbol as u8);
            assert_eq!(symbol_of(opcode(&out, k)), Some(al.symbol));
        }
        assert_eq!(spare_nibble(&[0x3c], 1), 3);
        assert_eq!(spare_nibble(&[0x3c], 2), 0);
    }

    #[test]
    fn every_symbol_and_no_other_has_an_opcode() {
        for s in Symbol::TERMINALS.iter().chain(&Symbol::FUNCTIONS) {
            assert_eq!(symbol_of(s.opcode() as u8), Some(*s));
        }
        let known = Symbol::TERMINALS.len() + Symbol::FUNCTIONS.len();
        assert_eq!((0..16).filter_map(symbol_of).count(), known);
        assert_eq!(symbol_of(15), None);
        assert_eq!(symbol_of(16), None);
    }

    #[test]
    fn constants_come_out_in_order_from_any_chunk() {
        // 601 alleles: several 256-allele chunks and an odd one at the end; a constant
        // wherever i % 7 == 3 or i % 11 == 0.
        let alleles: Vec<Allele> = (0..601)
            .map(|i| {
                if i % 7 == 3 || i % 11 == 0 {
                    Allele::constant(i as i32 - 300)
                } else {
                    Allele::symbol(Symbol::TERMINALS[i % 5])
                }
            })
            .collect();
        let mut codes = Vec::new();
        pack(&alleles, &mut codes);
        let mut got = vec![7];
        constants_into(&alleles, &codes, &mut got);
        let want: Vec<i32> = std::iter::once(7)
            .chain(
                alleles
                    .iter()
                    .filter(|a| a.symbol == Symbol::X)
                    .map(|a| a.constant),
            )
            .collect();
        assert_eq!(got, want);
        assert_eq!(
            X_BITS[usize::from(Symbol::X as u8 | (Symbol::X as u8) << 4)],
            3
        );
        assert_eq!(
            X_BITS[usize::from(Symbol::A as u8 | (Symbol::X as u8) << 4)],
            2
        );
    }

    #[test]
    fn masks_eight_bytes_at_a_time_are_the_byte_tables() {
        // Every byte value at every place of a run, and runs of every length to 70
        // bytes (full, partial and trailing words).
        let by_table = |codes: &[u8]| -> Vec<u64> {
            codes
                .chunks(32)
                .map(|run| {
                    run.iter().enumerate().fold(0u64, |m, (j, &b)| {
                        m | u64::from(X_BITS[usize::from(b)]) << (2 * j)
                    })
                })
                .collect()
        };
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for len in 0..=70 {
            for round in 0..40 {
                let codes: Vec<u8> = (0..len)
                    .map(|i| {
                        state = state
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        if round == 0 {
                            ((i * 37 + len) % 256) as u8
                        } else if round % 3 == 0 {
                            // Many x's: each nibble x or a random one.
                            let r = (state >> 33) as u8;
                            let x = Symbol::X as u8;
                            (if r & 1 == 0 { x } else { r >> 4 & 0xf })
                                | (if r & 2 == 0 { x } else { r & 0xf }) << 4
                        } else {
                            (state >> 40) as u8
                        }
                    })
                    .collect();
                assert_eq!(
                    x_masks(&codes).collect::<Vec<_>>(),
                    by_table(&codes),
                    "{codes:?}"
                );
                // Counts within each run of 16, against the byte table.
                let is_x = |i: usize| X_BITS[usize::from(codes[i / 2])] >> (i % 2) & 1 == 1;
                for w in 0..codes.len().div_ceil(8) + 1 {
                    for j in 0..=16 {
                        let want = (16 * w..(16 * w + j).min(2 * codes.len()))
                            .filter(|&i| is_x(i))
                            .count();
                        assert_eq!(x_in_run(&codes, w, j), want, "{w} {j} {codes:?}");
                    }
                }
            }
        }
        for b in 0..=255u8 {
            let codes = [b; 32];
            assert_eq!(x_masks(&codes).collect::<Vec<_>>(), by_table(&codes));
        }
    }

    #[test]
    fn the_pair_table_reads_both_nibbles() {
        for b in 0..=255u8 {
            let [lo, hi] = PAIRS[usize::from(b)];
            assert_eq!(Some(lo), symbol_of(b & 0xf).or(Some(Symbol::L)));
            assert_eq!(Some(hi), symbol_of(b >> 4).or(Some(Symbol::L)));
            assert_eq!(
                lo as u8,
                if symbol_of(b & 0xf).is_some() {
                    b & 0xf
                } else {
                    Symbol::L as u8
                }
            );
        }
    }
}
