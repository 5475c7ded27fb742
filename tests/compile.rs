//! `compile_gene` against the compiler it replaced (issue 21), kept here as the oracle:
//! the same words and the same (ORF length, live) for random genes of every head length
//! to the largest, with every head function probability, so that the faster compiler
//! changes no program that either evaluator runs.

use immunooptidrone::algo::operators::Alphabet;
use immunooptidrone::algo::rng::{Op, Streams};
use immunooptidrone::genome::program::{compile_gene, has_action, mask_words};
use immunooptidrone::genome::{Allele, Shape, Symbol};
use immunooptidrone::layout::{MAX_GENE_LEN, MAX_HEAD, NUM_SENSORS};

#[test]
fn the_compiler_writes_what_the_one_it_replaced_wrote() {
    let streams = Streams::new(21);
    let mut genes = 0;
    let mut live = 0;
    for head in 1..=MAX_HEAD as usize {
        let shape = Shape::new(1, head).expect("a valid shape");
        for (k, p) in [0.0, 0.2, 0.5, 0.8, 1.0].into_iter().enumerate() {
            let alphabet = Alphabet {
                head_function_prob: p,
                ..Alphabet::default()
            };
            for who in 0..200u64 {
                let mut rng = streams.rng(head as u64, 1000 * k as u64 + who, Op::Init);
                let gene: Vec<Allele> = alphabet.chromosome(shape, &mut rng).alleles().to_vec();
                let (mut got, mut want) = (vec![7u32], vec![7u32]);
                let g = compile_gene(&gene, &mut got);
                let w = reference(&gene, &mut want);
                assert_eq!((g, &got), (w, &want), "head {head}, p {p}, gene {who}");
                genes += 1;
                live += usize::from(w.1);
            }
        }
    }
    // Both kinds of gene were seen many times.
    assert!(live > genes / 5 && live < genes, "{live} live of {genes}");
}

/// The compiler before issue 21's rewrite, as it was.
fn reference(gene: &[Allele], out: &mut Vec<u32>) -> (usize, bool) {
    const N: usize = MAX_GENE_LEN as usize;
    const F: usize = MAX_HEAD as usize;
    // One pass over the ORF: each position's register, counting functions and constants.
    let mut reg = [0u8; N];
    let mut fn_pos = [0u8; F];
    let (mut n_fn, mut n_const) = (0usize, 0usize);
    let mut need = 1usize;
    let mut len = 0usize;
    while need > 0 {
        let a = gene[len];
        need = need - 1 + a.symbol.arity();
        if a.symbol.is_function() {
            fn_pos[n_fn] = len as u8;
            n_fn += 1;
        } else if a.symbol == Symbol::X {
            n_const += 1;
        }
        len += 1;
    }
    let orf = &gene[..len];
    if n_fn == 0 {
        return (len, false);
    }
    let results = NUM_SENSORS as usize + n_const;
    let (mut c, mut f) = (0usize, 0usize);
    for (i, a) in orf.iter().enumerate() {
        reg[i] = if a.symbol.is_function() {
            f += 1;
            (results + f - 1) as u8
        } else if a.symbol == Symbol::X {
            c += 1;
            (NUM_SENSORS as usize + c - 1) as u8
        } else {
            a.symbol.opcode() as u8
        };
    }
    // Path masks, root first: function j's arguments are at 4j + 1 … 4j + 4. Sites come
    // out in position order, since positions grow with (j, slot).
    let mut masks = [(0u32, 0u32); F];
    let mut sites = [0u32; 2 * F];
    let mut n_sites = 0usize;
    for j in 0..n_fn {
        let (t, fm) = masks[j];
        for slot in 0..4 {
            let pos = 4 * j + 1 + slot;
            let (ct, cf) = match slot {
                2 => (t | 1 << j, fm),
                3 => (t, fm | 1 << j),
                _ => (t, fm),
            };
            let s = orf[pos].symbol;
            if s.is_function() {
                masks[reg[pos] as usize - results] = (ct, cf);
            } else if slot >= 2 && has_action(s, slot == 2) {
                sites[n_sites] = s.opcode() | (j as u32) << 5 | u32::from(slot == 2) << 10;
                n_sites += 1;
            }
        }
    }
    if n_sites == 0 {
        return (len, false); // nothing this gene computes is ever used
    }
    // Only functions whose outcome or value something uses are kept: those on the path to
    // an action site (their outcomes decide it), and those whose values the kept ones
    // compare or pass on, transitively. A parent comes before its arguments, so one pass
    // in order finds them all. The kept ones are renumbered in order.
    let mut keep = [false; F];
    let mut value = [false; F];
    // The functions on some site's path, as bits, gathered first and spread once.
    let on_paths = sites[..n_sites].iter().fold(0u32, |acc, &site| {
        let f = (site >> 5 & 0x1f) as usize;
        acc | masks[f].0 | masks[f].1 | 1 << f
    });
    for (j, k) in keep.iter_mut().enumerate().take(n_fn) {
        *k = on_paths >> j & 1 == 1;
    }
    let mut renumber = [0u8; F];
    let mut kept = 0usize;
    for j in 0..n_fn {
        if !(keep[j] || value[j]) {
            continue;
        }
        keep[j] = true;
        renumber[j] = kept as u8;
        kept += 1;
        for slot in 0..4 {
            let pos = 4 * j + 1 + slot;
            if orf[pos].symbol.is_function() && (slot < 2 || value[j]) {
                value[reg[pos] as usize - results] = true;
            }
        }
    }
    // A dropped function's register is never read by a kept one's comparison; a kept
    // function that passes on a dropped one's value is kept for its outcome alone, so
    // what it reads there (register 0) does not matter.
    // Every function kept (the common case): numbers and masks stay as they are.
    let identity = kept == n_fn;
    let remap = |r: u8| -> u32 {
        let r = usize::from(r);
        if identity || r < results {
            r as u32
        } else if keep[r - results] {
            (results + usize::from(renumber[r - results])) as u32
        } else {
            0
        }
    };
    let bits = |m: u32| -> u32 {
        if identity {
            return m;
        }
        (0..n_fn)
            .filter(|&j| m >> j & 1 == 1)
            .fold(0, |acc, j| acc | 1 << renumber[j])
    };
    out.push(kept as u32 | (n_const as u32) << 8 | (n_sites as u32) << 16);
    // Arguments: function j (the j-th function in position order) takes positions
    // 4j + 1 … 4j + 4.
    for (j, &p) in fn_pos[..n_fn].iter().enumerate() {
        if !keep[j] {
            continue;
        }
        let args = 4 * j + 1;
        let mut r = [reg[args], reg[args + 1], reg[args + 2], reg[args + 3]].map(remap);
        if orf[p as usize].symbol == Symbol::G {
            r.swap(0, 1);
        }
        out.push((0..4).fold(0u32, |w, k| w | r[k] << (8 * k)));
    }
    let kept_masks = (0..n_fn)
        .filter(|&j| keep[j])
        .map(|j| (bits(masks[j].0), bits(masks[j].1)));
    if mask_words(kept as u32) == 1 {
        out.extend(kept_masks.map(|(t, f)| t | f << 16));
    } else {
        for (t, f) in kept_masks {
            out.extend([t, f]);
        }
    }
    for site in &mut sites[..n_sites] {
        let f = (*site >> 5 & 0x1f) as usize;
        *site = (*site & !(0x1f << 5)) | u32::from(renumber[f]) << 5;
    }
    out.extend(
        orf.iter()
            .filter(|a| a.symbol == Symbol::X)
            .map(|a| a.constant as u32),
    );
    for pair in sites[..n_sites].chunks(2) {
        out.push(pair[0] | pair.get(1).map_or(0, |s| s << 16));
    }
    (len, true)
}
