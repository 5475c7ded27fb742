//! The survivor merge that clonal selection ([`super::clonal`]) and CLONALG
//! ([`super::clonalg`]) share: a population and its evaluated clones ranked as one set
//! ([`merge`]), and the next population assembled from the survivors and new random
//! members ([`assemble`]). Both algorithms keep the best of that set; they differ only in
//! how many.

use super::Population;
use crate::eval::Evaluation;
use crate::genome::store::{Genomes, SEGMENT};

/// Where a member of the merged set is: the population (0) or the clones (1), and its
/// index there.
#[derive(Clone, Copy, Debug)]
pub(super) struct Entry {
    pub(super) fitness: f64,
    pub(super) id: u64,
    clone: bool,
    index: usize,
}

fn entry_cmp(a: &Entry, b: &Entry) -> std::cmp::Ordering {
    a.fitness.total_cmp(&b.fitness).then(a.id.cmp(&b.id))
}

/// The population and its evaluated clones (clone `c` with id `first_id + c`) as one set,
/// best first (by fitness, then id).
pub(super) fn merge(pop: &Population, clone_evals: &[Evaluation], first_id: u64) -> Vec<Entry> {
    let mut merged: Vec<Entry> = (0..pop.len())
        .map(|i| Entry {
            fitness: pop.evals[i].fitness,
            id: pop.ids[i],
            clone: false,
            index: i,
        })
        .chain(clone_evals.iter().enumerate().map(|(c, e)| Entry {
            fitness: e.fitness,
            id: first_id + c as u64,
            clone: true,
            index: c,
        }))
        .collect();
    // Keys are unique (ids are), so a stable sort gives the one order an unstable one
    // would; the standard library's is adaptive, and the population arrives mostly ranked
    // (the survivors of the last merge, best first, then the new members), so it costs
    // about a pass plus the sort of the unranked rest.
    merged.sort_by(entry_cmp);
    merged
}

/// Makes `out` (its store rebuilt) the survivors `kept` (entries of [`merge`]'s set, from
/// `pop` or the clones) followed by the first `fresh_evals.len()` new random members of
/// `fresh`, with ids from `fresh_first` on; its id counter follows theirs.
pub(super) fn assemble(
    pop: &Population,
    kept: &[Entry],
    (clones, clone_evals): (&Genomes, &[Evaluation]),
    (fresh, fresh_evals, fresh_first): (&Genomes, Vec<Evaluation>, u64),
    out: &mut Population,
) {
    let (n, r) = (kept.len(), fresh_evals.len());
    debug_assert!(r <= fresh.len());
    {
        let old = &pop.genomes;
        out.genomes
            .rebuild(&Genomes::segment_lens(n + r), |_, first, w| {
                let len = (n + r - first).min(SEGMENT);
                // Where member d comes from: the population (0), the clones (1) or the
                // new members (2), and its index there.
                let from = |d: usize| match kept.get(d) {
                    Some(m) => (usize::from(m.clone), m.index),
                    None => (2, d - n),
                };
                let stores = [old, clones, fresh];
                // Runs of members that lie side by side in one store are copied whole:
                // a ranked population's survivors keep their order, so most are.
                let mut d = first;
                while d < first + len {
                    let (s, i) = from(d);
                    let mut run = 1;
                    while d + run < first + len && from(d + run) == (s, i + run) {
                        run += 1;
                    }
                    w.copy_run(stores[s], i, run);
                    d += run;
                }
            });
    }
    let mut ids: Vec<u64> = kept.iter().map(|m| m.id).collect();
    ids.extend(fresh_first..fresh_first + r as u64);
    let mut evals: Vec<Evaluation> = kept
        .iter()
        .map(|m| {
            if m.clone {
                clone_evals[m.index]
            } else {
                pop.evals[m.index]
            }
        })
        .collect();
    evals.extend(fresh_evals);
    out.next_id = fresh_first + r as u64;
    out.ids = ids;
    out.evals = evals;
}
