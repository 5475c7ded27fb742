//! A run's rows in memory, one per generation from 0 (its `history.csv` rows, its
//! `timings.csv` rows): every one, or, where a run directory's files hold them (appended
//! as each generation completes, by `persist`), only generation 0's and the latest few, so
//! that the memory of a long run stays flat ([`Keep`]).

/// How many of the latest rows a run that keeps only the latest holds (besides
/// generation 0's): two, so that the generation before the one in progress is still
/// there when its output time is complete (a timing row is appended one generation late).
pub const LATEST: usize = 2;

/// Which rows a run keeps in memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Keep {
    /// Every row (a run without a directory: `compare`, `reproduce`, the library's
    /// in-memory runs).
    #[default]
    Every,
    /// Generation 0's and the [`LATEST`] latest: the run directory's files hold the rest.
    Latest,
}

/// Rows, one per generation from 0: all of them, or generation 0's and the latest
/// [`LATEST`] ([`Keep::Latest`]), with the count of every row there has been.
#[derive(Clone, Debug, PartialEq)]
pub struct Rows<T> {
    /// The rows held: every row, or the first and the latest.
    kept: Vec<T>,
    /// Rows there have been, held or not.
    total: usize,
    keep: Keep,
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Rows {
            kept: Vec::new(),
            total: 0,
            keep: Keep::Every,
        }
    }
}

impl<T> From<Vec<T>> for Rows<T> {
    /// Every row, held.
    fn from(kept: Vec<T>) -> Self {
        Rows {
            total: kept.len(),
            kept,
            keep: Keep::Every,
        }
    }
}

impl<T> Rows<T> {
    /// Rows that keep only the latest: `kept` (the first row there has been, then the
    /// latest, at most 1 + [`LATEST`]) of `total`; `None` where they cannot be those.
    pub fn latest_of(kept: Vec<T>, total: usize) -> Option<Rows<T>> {
        let fits =
            kept.len() <= total && kept.len() <= 1 + LATEST && (total == 0) == kept.is_empty();
        fits.then_some(Rows {
            kept,
            total,
            keep: Keep::Latest,
        })
    }

    /// From now on, keeps only the first row and the latest (dropping those between).
    pub fn keep(&mut self, keep: Keep) {
        self.keep = keep;
        self.trim();
    }

    /// Which rows it keeps.
    pub fn keeping(&self) -> Keep {
        self.keep
    }

    /// Adds the next row.
    pub fn push(&mut self, row: T) {
        self.kept.push(row);
        self.total += 1;
        self.trim();
    }

    fn trim(&mut self) {
        if self.keep == Keep::Latest && self.kept.len() > 1 + LATEST {
            let extra = self.kept.len() - 1 - LATEST;
            self.kept.drain(1..1 + extra);
        }
    }

    /// Rows there have been, held or not.
    pub fn len(&self) -> usize {
        self.total
    }

    /// Whether there have been none.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The first row (generation 0's).
    pub fn first(&self) -> Option<&T> {
        self.kept.first()
    }

    /// The latest row.
    pub fn last(&self) -> Option<&T> {
        self.kept.last()
    }

    /// The latest row, to complete it.
    pub fn last_mut(&mut self) -> Option<&mut T> {
        self.kept.last_mut()
    }

    /// Row `i` (of every row there has been), where it is held.
    pub fn get(&self, i: usize) -> Option<&T> {
        if i >= self.total {
            return None;
        }
        let dropped = self.total - self.kept.len();
        match i {
            0 => self.kept.first(),
            _ if i > dropped => self.kept.get(i - dropped),
            _ if dropped == 0 => self.kept.get(i),
            _ => None,
        }
    }

    /// Every row, where every row is held (none where only the latest are).
    pub fn whole(&self) -> Option<&[T]> {
        (self.kept.len() == self.total).then_some(&self.kept[..])
    }

    /// The rows held, oldest first.
    pub fn held(&self) -> &[T] {
        &self.kept
    }

    /// The index (among every row) of each row held, oldest first.
    pub fn held_indices(&self) -> impl Iterator<Item = usize> + '_ {
        let dropped = self.total - self.kept.len();
        (0..self.kept.len()).map(move |k| if k == 0 { 0 } else { k + dropped })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_or_the_first_and_the_latest() {
        let mut every = Rows::default();
        let mut latest = Rows::default();
        latest.keep(Keep::Latest);
        for g in 0..10u64 {
            every.push(g);
            latest.push(g);
        }
        assert_eq!(every.len(), 10);
        assert_eq!(latest.len(), 10);
        assert_eq!(every.whole(), Some(&(0..10).collect::<Vec<_>>()[..]));
        assert_eq!(latest.whole(), None);
        assert_eq!(latest.held(), [0, 8, 9]);
        assert_eq!(latest.held_indices().collect::<Vec<_>>(), [0, 8, 9]);
        for i in 0..10 {
            assert_eq!(every.get(i), Some(&(i as u64)));
            let held = [0, 8, 9].contains(&i);
            assert_eq!(latest.get(i), held.then_some(&(i as u64)), "{i}");
        }
        assert_eq!(latest.get(10), None);
        assert_eq!((latest.first(), latest.last()), (Some(&0), Some(&9)));
        // Switching drops the rows between.
        every.keep(Keep::Latest);
        assert_eq!(every, latest);
        // Short runs keep everything either way.
        let mut short = Rows::default();
        short.keep(Keep::Latest);
        short.push(0);
        short.push(1);
        assert_eq!(short.whole(), Some(&[0, 1][..]));
        assert_eq!(short.get(1), Some(&1));
    }

    #[test]
    fn rows_read_back_are_checked() {
        assert!(Rows::latest_of(vec![0, 8, 9], 10).is_some());
        assert!(Rows::latest_of(vec![0, 7, 8, 9], 10).is_none());
        assert!(Rows::latest_of(vec![0, 1], 1).is_none());
        assert!(Rows::latest_of(Vec::<u8>::new(), 3).is_none());
        assert!(Rows::latest_of(Vec::<u8>::new(), 0).is_some());
    }
}
