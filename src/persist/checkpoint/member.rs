//! The member codec: one population member as a checkpoint record ([`MemberRecord`]: id,
//! symbol opcodes packed two per byte, the constants of its `x` alleles, its flight
//! result and, for a drone evaluated over a scenario set, its evaluation), and back,
//! checked against the chromosome shape. Shared by the checkpoint's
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
use crate::world::{Components, World};

/// A member's evaluation as stored where it cannot be computed again from its one flight
/// result: a drone evaluated over a set of training scenarios (its fitness their
/// aggregate, [`crate::run::scenario_sets::SetWorlds::over_set`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredEval {
    /// Its fitness.
    pub fitness: f64,
    /// Its components: distance, health, power, cycles.
    pub components: [f64; 4],
    /// Its node evaluations.
    pub nodes: u64,
    /// Its node evaluations executed.
    pub executed_nodes: u64,
}

impl StoredEval {
    fn of(e: &Evaluation) -> StoredEval {
        let c = e.components;
        StoredEval {
            fitness: e.fitness,
            components: [c.distance, c.health, c.power, c.cycles],
            nodes: e.nodes,
            executed_nodes: e.executed_nodes,
        }
    }

    /// The evaluation, its final state `result`; refused where a number is not finite.
    pub(super) fn evaluation(&self, result: DroneResult) -> Result<Evaluation, String> {
        if !self.fitness.is_finite() || self.components.iter().any(|v| !v.is_finite()) {
            return Err("a member's stored evaluation is not a finite number".into());
        }
        let [distance, health, power, cycles] = self.components;
        Ok(Evaluation {
            result,
            components: Components {
                distance,
                health,
                power,
                cycles,
            },
            fitness: self.fitness,
            nodes: self.nodes,
            executed_nodes: self.executed_nodes,
        })
    }
}

/// A member record of formats 3 to 7: today's without the stored evaluation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct ResultRecord {
    id: u64,
    symbols: Vec<u8>,
    constants: Vec<i32>,
    result: DroneResult,
}

impl ResultRecord {
    /// `rec` as formats 3 to 7 wrote it (its stored evaluation dropped), for tests that
    /// write older checkpoints.
    #[cfg(test)]
    pub(super) fn of(rec: &MemberRecord) -> ResultRecord {
        ResultRecord {
            id: rec.id,
            symbols: rec.symbols.clone(),
            constants: rec.constants.clone(),
            result: rec.result,
        }
    }
}

impl From<ResultRecord> for MemberRecord {
    fn from(r: ResultRecord) -> MemberRecord {
        MemberRecord {
            id: r.id,
            symbols: r.symbols,
            constants: r.constants,
            result: r.result,
            eval: None,
        }
    }
}

/// One member as stored: id, packed symbol opcodes, the constants of its `x` alleles, its
/// flight result and, where it cannot be computed again from that result, its evaluation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MemberRecord {
    /// The member's id.
    pub id: u64,
    /// The alleles' symbol opcodes, two per byte, allele `2k` in the low nibble of byte
    /// `k`; a spare high nibble is 0.
    pub symbols: Vec<u8>,
    /// The constants of the `x` alleles, in allele order.
    pub constants: Vec<i32>,
    /// The member's flight (its first training scenario's, over a set).
    pub result: DroneResult,
    /// Its evaluation, where stored (a drone evaluated over a set of scenarios; none: it
    /// is computed again from `result` in the world).
    pub eval: Option<StoredEval>,
}

/// Fills `rec` with member `m` (reusing its buffers), its evaluation stored.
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
    rec.eval = Some(StoredEval::of(&m.eval));
}

/// Fills `rec` with member `i` of a population, straight from its store (whose allele
/// codes are packed the same way), its evaluation stored if `with_eval` (a population
/// evaluated over a set of scenarios).
pub fn stored_record(pop: &Population, i: usize, rec: &mut MemberRecord, with_eval: bool) {
    rec.id = pop.ids[i];
    rec.symbols.clear();
    rec.symbols.extend_from_slice(pop.genomes.codes(i));
    rec.constants.clear();
    rec.constants.extend_from_slice(pop.genomes.constants(i));
    rec.result = pop.evals[i].result;
    rec.eval = with_eval.then(|| StoredEval::of(&pop.evals[i]));
}

/// The evaluation a record holds, or its flight result's in `world` (`nodes` its
/// chromosome's node counts).
fn evaluation_of(
    rec: &MemberRecord,
    world: &World,
    nodes: crate::genome::program::Nodes,
) -> Result<Evaluation, String> {
    match &rec.eval {
        Some(e) => e.evaluation(rec.result),
        None => Ok(Evaluation::with_nodes(world, rec.result, nodes)),
    }
}

/// The member a record holds, checked against `shape` (length, tails terminal-only,
/// constant range) and evaluated in `world`.
pub fn record_member(rec: &MemberRecord, shape: Shape, world: &World) -> Result<Member, String> {
    let mut alleles = Vec::with_capacity(shape.len());
    record_alleles(rec, shape, &mut alleles)?;
    let chromosome = Chromosome::from_alleles(shape, alleles).ok_or(
        "a member's chromosome is invalid (a function in a tail or a constant out of range)",
    )?;
    let nodes = crate::genome::program::ProgramBatch::new(shape, std::slice::from_ref(&chromosome))
        .nodes(0);
    let eval = evaluation_of(rec, world, nodes)?;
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
        .map(|(i, r)| evaluation_of(r, world, genomes.nodes(i)).expect("checked as read"))
        .collect();
    Population {
        genomes,
        ids: records.iter().map(|r| r.id).collect(),
        evals,
        next_id,
    }
}
