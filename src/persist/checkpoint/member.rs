//! The member codec: one population member as a checkpoint record ([`MemberRecord`]: id,
//! symbol opcodes packed two per byte, the constants of its `x` alleles, its flight
//! result), and back, checked against the chromosome shape. Shared by the checkpoint's
//! body and by MPI migration, which sends members between ranks in the same records.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::algo::{Member, Population};
use crate::eval::Evaluation;
use crate::genome::packing;
use crate::genome::program::Programs;
use crate::genome::store::{all_changed, Genomes, SEGMENT};
use crate::genome::{Allele, Chromosome, Shape, Symbol};
use crate::layout::DroneResult;
use crate::world::World;

/// One member as stored: id, packed symbol opcodes, the constants of its `x` alleles, and
/// its flight result.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MemberRecord {
    /// The member's id.
    pub id: u64,
    /// The alleles' symbol opcodes, two per byte, allele `2k` in the low nibble of byte
    /// `k`; a spare high nibble is 0.
    pub symbols: Vec<u8>,
    /// The constants of the `x` alleles, in allele order.
    pub constants: Vec<i32>,
    /// The member's flight.
    pub result: DroneResult,
}

/// Fills `rec` with member `m` (reusing its buffers).
pub fn member_record(m: &Member, rec: &mut MemberRecord) {
    let alleles = m.chromosome.alleles();
    rec.id = m.id;
    packing::pack(alleles, &mut rec.symbols);
    rec.constants.clear();
    rec.constants.extend(
        alleles
            .iter()
            .filter(|a| a.symbol == Symbol::X)
            .map(|a| a.constant),
    );
    rec.result = m.eval.result;
}

/// Fills `rec` with member `i` of a population, straight from its store (whose allele
/// codes are packed the same way).
pub fn stored_record(pop: &Population, i: usize, rec: &mut MemberRecord) {
    rec.id = pop.ids[i];
    rec.symbols.clear();
    rec.symbols.extend_from_slice(pop.genomes.codes(i));
    rec.constants.clear();
    rec.constants.extend_from_slice(pop.genomes.constants(i));
    rec.result = pop.evals[i].result;
}

/// The member a record holds, checked against `shape` (length, tails terminal-only,
/// constant range) and evaluated in `world`.
pub fn record_member(rec: &MemberRecord, shape: Shape, world: &World) -> Result<Member, String> {
    let mut alleles = Vec::with_capacity(shape.len());
    record_alleles(rec, shape, &mut alleles)?;
    let chromosome = Chromosome::from_alleles(shape, alleles).ok_or(
        "a member's chromosome is invalid (a function in a tail or a constant out of range)",
    )?;
    let eval = Evaluation::of(world, &chromosome, rec.result);
    Ok(Member {
        id: rec.id,
        chromosome,
        eval,
    })
}

/// The alleles a record holds, into `alleles`, checked against `shape` (length, tails
/// terminal-only, constant range).
pub fn record_alleles(
    rec: &MemberRecord,
    shape: Shape,
    alleles: &mut Vec<Allele>,
) -> Result<(), String> {
    let n = shape.len();
    if rec.symbols.len() != packing::packed_len(n) {
        return Err("a member does not have the config's chromosome length".into());
    }
    if packing::spare_nibble(&rec.symbols, n) != 0 {
        return Err("a member's spare nibble is not zero".into());
    }
    let mut constants = rec.constants.iter();
    alleles.clear();
    for i in 0..n {
        let op = packing::opcode(&rec.symbols, i);
        let symbol = packing::symbol_of(op)
            .ok_or_else(|| format!("a member has an unknown symbol opcode {op}"))?;
        let constant = if symbol == Symbol::X {
            *constants
                .next()
                .ok_or("a member has fewer constants than x alleles")?
        } else {
            0
        };
        alleles.push(Allele { symbol, constant });
    }
    if constants.next().is_some() {
        return Err("a member has more constants than x alleles".into());
    }
    let valid = alleles.iter().enumerate().all(|(i, a)| {
        (shape.is_head(i) || !a.symbol.is_function())
            && a.constant.abs() <= crate::layout::MAX_CONST_MILLI
    });
    if !valid {
        return Err(
            "a member's chromosome is invalid (a function in a tail or a constant out of range)"
                .into(),
        );
    }
    Ok(())
}

/// The population of checked member records, compiled into a store in parallel.
pub(super) fn population_of(
    records: &[MemberRecord],
    shape: Shape,
    world: &World,
    next_id: u64,
) -> Population {
    let mut genomes = Genomes::new(shape);
    let origins = all_changed(shape.genes());
    genomes.rebuild(&Genomes::segment_lens(records.len()), |_, first, w| {
        let mut alleles = Vec::with_capacity(shape.len());
        let len = (records.len() - first).min(SEGMENT);
        for rec in &records[first..first + len] {
            record_alleles(rec, shape, &mut alleles).expect("checked as read");
            w.push(&alleles, &origins, None);
        }
    });
    let evals = records
        .par_iter()
        .enumerate()
        .map(|(i, r)| Evaluation::with_nodes(world, r.result, genomes.nodes(i)))
        .collect();
    Population {
        genomes,
        ids: records.iter().map(|r| r.id).collect(),
        evals,
        next_id,
    }
}
