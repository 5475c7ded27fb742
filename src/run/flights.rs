//! Flying one evaluation phase of many lanes: every lane's batch over one landscape in
//! ONE [`Evaluator::fly_mixed`] call (a mixed batch where worlds or shapes differ), then
//! each lane's flights scored in its own world.
//!
//! A drone's flight does not depend on the drones beside it, so each lane's flights are
//! the same, bit for bit, as flying it alone.

use crate::eval::{same_landscape, score, EvalError, Evaluation, Evaluator, MixedBatch, Part};
use crate::genome::program::{Nodes, Programs};
use crate::layout::DroneResult;

/// Several batches, end to end, read as one.
struct Joined<'a> {
    batches: Vec<&'a dyn Programs>,
    /// Where each batch's first drone lies in the whole; one more entry for the end.
    firsts: Vec<usize>,
}

impl Joined<'_> {
    fn locate(&self, d: usize) -> (usize, usize) {
        let k = self.firsts.partition_point(|&f| f <= d) - 1;
        (k, d - self.firsts[k])
    }
}

impl Programs for Joined<'_> {
    fn len(&self) -> usize {
        *self.firsts.last().expect("one entry at least")
    }
    fn program(&self, d: usize) -> &[u32] {
        let (k, i) = self.locate(d);
        self.batches[k].program(i)
    }
    fn nodes(&self, d: usize) -> Nodes {
        let (k, i) = self.locate(d);
        self.batches[k].nodes(i)
    }
}

/// Flies batches over one landscape, each with its world and shape, in ONE
/// [`Evaluator::fly_mixed`] call: one part per distinct (world, shape), the batches
/// joined end to end (a one-part batch, [`MixedBatch::single`], for one batch).
/// The results come in the batches' order.
fn fly_joined(
    evaluator: &mut dyn Evaluator,
    batches: &[(Part<'_>, &dyn Programs)],
) -> Result<Vec<DroneResult>, EvalError> {
    let mut parts: Vec<Part<'_>> = Vec::new();
    let mut part_of = Vec::new();
    let mut firsts = vec![0];
    for (part, b) in batches {
        let k = match parts
            .iter()
            .position(|p| p.world.id == part.world.id && p.shape == part.shape)
        {
            Some(k) => k,
            None => {
                parts.push(*part);
                parts.len() - 1
            }
        };
        part_of.extend(std::iter::repeat_n(k as u32, b.len()));
        firsts.push(firsts.last().expect("one entry at least") + b.len());
    }
    let joined = Joined {
        batches: batches.iter().map(|(_, b)| *b).collect(),
        firsts,
    };
    if batches.len() == 1 {
        // One lane: a single population's batch, as flying it alone would be.
        part_of.clear();
    }
    Ok(evaluator
        .fly_mixed(&MixedBatch {
            parts: &parts,
            part_of: &part_of,
            programs: &joined,
            hook: None,
        })?
        .results)
}

/// Flies batches as one evaluation phase flies its lanes' asks: grouped by landscape, one
/// [`Evaluator::fly_mixed`] call per landscape, each batch answered with its own flights,
/// in the order given.
pub fn fly_batches(
    evaluator: &mut dyn Evaluator,
    batches: &[(Part<'_>, &dyn Programs)],
) -> Result<Vec<Vec<DroneResult>>, EvalError> {
    fly_counted(evaluator, batches, &mut 0)
}

/// [`fly_batches`], adding the evaluator calls it makes to `calls`.
fn fly_counted(
    evaluator: &mut dyn Evaluator,
    batches: &[(Part<'_>, &dyn Programs)],
    calls: &mut u64,
) -> Result<Vec<Vec<DroneResult>>, EvalError> {
    let mut out: Vec<Vec<DroneResult>> = vec![Vec::new(); batches.len()];
    let mut done = vec![false; batches.len()];
    for first in 0..batches.len() {
        if done[first] {
            continue;
        }
        let group: Vec<usize> = (first..batches.len())
            .filter(|&j| !done[j] && same_landscape(batches[first].0.world, batches[j].0.world))
            .collect();
        let joined: Vec<(Part<'_>, &dyn Programs)> = group.iter().map(|&j| batches[j]).collect();
        *calls += 1;
        let mut flights = fly_joined(evaluator, &joined)?.into_iter();
        for &j in &group {
            out[j] = flights.by_ref().take(batches[j].1.len()).collect();
            done[j] = true;
        }
    }
    Ok(out)
}

/// [`fly_batches`], each batch's flights scored in its part's world ([`score`]), adding
/// the evaluator calls it makes to `calls`.
pub fn evaluate_batches(
    evaluator: &mut dyn Evaluator,
    batches: &[(Part<'_>, &dyn Programs)],
    calls: &mut u64,
) -> Result<Vec<Vec<Evaluation>>, EvalError> {
    let flights = fly_counted(evaluator, batches, calls)?;
    Ok(batches
        .iter()
        .zip(flights)
        .map(|((part, b), f)| score(part.world, *b, f))
        .collect())
}
