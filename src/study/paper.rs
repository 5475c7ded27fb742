//! The paper's Tables 2 and 3: the configurations and the results it reports, and the
//! run configs that reproduce each row.

use crate::algo::operators::{Recombination, Transposition};
use crate::run::config::{AlgorithmKind, PaperRow, RunConfig};

/// One row of Table 2 (canonical GEP, 30 drones, 50 generations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2Row {
    /// Test number.
    pub test: u8,
    /// nGenes.
    pub genes: usize,
    /// hLength.
    pub head: usize,
    /// mRate.
    pub m_rate: f64,
    /// rOp.
    pub r_op: Recombination,
    /// rRate.
    pub r_rate: f64,
    /// tOp.
    pub t_op: Transposition,
    /// tRate.
    pub t_rate: f64,
    /// Best fitness reported.
    pub best: f64,
    /// Average fitness reported.
    pub average: f64,
}

/// One row of Table 3 (ImmunoOptiDrone, 50 generations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table3Row {
    /// Test number (the paper has no Test 6).
    pub test: u8,
    /// pSize.
    pub p_size: usize,
    /// nGenes.
    pub genes: usize,
    /// hLength.
    pub head: usize,
    /// portion.
    pub portion: usize,
    /// mFactor.
    pub m_factor: f64,
    /// cRate.
    pub c_rate: f64,
    /// Best affinity reported.
    pub best: f64,
    /// Average affinity reported.
    pub average: f64,
}

use Recombination::{OnePoint, TwoPoint};
use Transposition::{Gene, Root};

#[allow(
    clippy::too_many_arguments,
    reason = "one argument per column of the table"
)]
const fn t2(
    test: u8,
    genes: usize,
    head: usize,
    m_rate: f64,
    r_op: Recombination,
    r_rate: f64,
    t_op: Transposition,
    t_rate: f64,
    best: f64,
    average: f64,
) -> Table2Row {
    Table2Row {
        test,
        genes,
        head,
        m_rate,
        r_op,
        r_rate,
        t_op,
        t_rate,
        best,
        average,
    }
}

/// Table 2 as printed.
pub const TABLE2: [Table2Row; 10] = [
    t2(1, 20, 5, 0.04, OnePoint, 1.00, Gene, 0.01, 1836.56, 3204.14),
    t2(2, 20, 5, 0.02, OnePoint, 1.00, Gene, 0.01, 1905.25, 2204.65),
    t2(3, 20, 6, 0.02, OnePoint, 0.7, Gene, 0.01, 2456.15, 3360.75),
    t2(4, 30, 5, 0.02, OnePoint, 1.00, Gene, 0.01, 2304.54, 2980.5),
    t2(5, 30, 5, 0.04, OnePoint, 1.00, Gene, 0.01, 1950.15, 2845.32),
    t2(6, 30, 5, 0.02, TwoPoint, 1.00, Gene, 0.01, 1450.31, 2745.34),
    t2(7, 30, 5, 0.04, TwoPoint, 1.00, Gene, 0.01, 2285.31, 3047.51),
    t2(8, 30, 5, 0.02, OnePoint, 1.00, Root, 0.01, 1845.65, 2403.54),
    t2(9, 30, 6, 0.04, OnePoint, 1.00, Root, 0.01, 2206.45, 3014.68),
    t2(10, 20, 6, 0.04, TwoPoint, 0.8, Root, 0.02, 2050.49, 3405.95),
];

#[allow(
    clippy::too_many_arguments,
    reason = "one argument per column of the table"
)]
const fn t3(
    test: u8,
    p_size: usize,
    genes: usize,
    head: usize,
    portion: usize,
    m_factor: f64,
    c_rate: f64,
    best: f64,
    average: f64,
) -> Table3Row {
    Table3Row {
        test,
        p_size,
        genes,
        head,
        portion,
        m_factor,
        c_rate,
        best,
        average,
    }
}

/// Table 3 as printed.
pub const TABLE3: [Table3Row; 9] = [
    t3(1, 30, 20, 6, 4, 14.0, 0.1, 2952.48, 5046.53),
    t3(2, 30, 20, 6, 4, 12.0, 0.1, 1909.05, 4951.18),
    t3(3, 30, 20, 6, 4, 10.0, 0.1, 3032.0, 4882.0),
    t3(4, 30, 20, 6, 5, 10.0, 0.1, 3035.0, 4827.0),
    t3(5, 30, 20, 6, 5, 10.0, 0.2, 2718.0, 4773.0),
    t3(7, 20, 20, 6, 5, 12.0, 0.2, 2444.0, 7428.0),
    t3(8, 30, 20, 6, 5, 14.0, 0.3, 2337.0, 5048.0),
    t3(9, 30, 20, 6, 5, 20.0, 0.2, 2425.0, 4642.0),
    t3(10, 30, 20, 6, 5, 12.0, 0.2, 2672.0, 4743.0),
];

impl Table2Row {
    /// The run config of this row (seed 1, 50 generations, 30 drones, default terrain).
    pub fn config(&self) -> RunConfig {
        let mut c = RunConfig {
            algorithm: AlgorithmKind::Gep,
            population: 30,
            genes: self.genes,
            head: self.head,
            paper: Some(PaperRow {
                table: 2,
                test: self.test,
            }),
            ..RunConfig::default()
        };
        c.gep.mutation_rate = self.m_rate;
        c.gep.recombination = self.r_op;
        c.gep.recombination_rate = self.r_rate;
        c.gep.transposition = self.t_op;
        c.gep.transposition_rate = self.t_rate;
        c
    }
}

impl Table3Row {
    /// The run config of this row (seed 1, 50 generations, default terrain).
    pub fn config(&self) -> RunConfig {
        let mut c = RunConfig {
            algorithm: AlgorithmKind::Clonal,
            population: self.p_size,
            genes: self.genes,
            head: self.head,
            paper: Some(PaperRow {
                table: 3,
                test: self.test,
            }),
            ..RunConfig::default()
        };
        c.clonal.portion = self.portion;
        c.clonal.m_factor = self.m_factor;
        c.clonal.clone_rate = self.c_rate;
        c
    }
}

/// The paper's reported (best, average) for a row, if it has one.
pub fn reported(row: PaperRow) -> Option<(f64, f64)> {
    match row.table {
        2 => TABLE2
            .iter()
            .find(|r| r.test == row.test)
            .map(|r| (r.best, r.average)),
        3 => TABLE3
            .iter()
            .find(|r| r.test == row.test)
            .map(|r| (r.best, r.average)),
        _ => None,
    }
}
