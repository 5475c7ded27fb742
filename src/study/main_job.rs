//! The main job, `immunooptidrone` with no subcommand: the paper in miniature on the
//! default terrain. GEP (Table 2, Test 6) and ImmunoOptiDrone (Table 3, Test 2) run seed
//! 1 with run directories (for the plots), then both over seeds 1 to 10 in lockstep, in
//! the paper's design and in a fair replicate (one budget of drones flown, constraints
//! on for both), and the paper's four conclusions are tested over those 10 seeds in each,
//! as `reproduce` tests them. The command line runs the two seed-1 runs through the run
//! API and prints; what it runs and tests is here.

use std::path::Path;

use super::paper::{TABLE2, TABLE3};
use super::reproduce::{fair_design, markdown, reproduce, Design, Report};
use crate::eval::Evaluator;
use crate::persist::dir::write_atomic;
use crate::run::{RunConfig, RunError};

/// Seeds the conclusions are tested over.
pub const SEEDS: u64 = 10;

/// One of the main job's two runs.
#[derive(Clone, Debug)]
pub struct MainRun {
    /// What the report calls it.
    pub name: &'static str,
    /// Its config (the paper's row).
    pub config: RunConfig,
    /// Its seed-1 run directory under the job's folder.
    pub folder: &'static str,
}

/// The two runs: GEP (Table 2, Test 6) and ImmunoOptiDrone (Table 3, Test 2).
pub fn runs() -> [MainRun; 2] {
    [
        MainRun {
            name: "GEP, Table 2 Test 6",
            config: TABLE2[5].config(),
            folder: "gep",
        },
        MainRun {
            name: "ImmunoOptiDrone, Table 3 Test 2",
            config: TABLE3[1].config(),
            folder: "clonal",
        },
    ]
}

/// The designs the conclusions are tested in: the paper's, then a fair replicate (one
/// budget of drones flown, constraints on for both).
pub fn designs(configs: &[RunConfig]) -> [Design; 2] {
    [Design::Paper, fair_design(configs)]
}

/// The paper's conclusions over seeds 1 to [`SEEDS`] in `design`, every run in lockstep.
/// The two rows have different chromosome shapes, so their runs of one seed share no
/// draws; the tests pair them by seed all the same, as `reproduce` does.
pub fn conclusions(
    configs: &[RunConfig],
    design: Design,
    evaluator: &mut dyn Evaluator,
) -> Result<Report, RunError> {
    reproduce(configs, SEEDS, 1, design, evaluator, &mut |_, _| {})
}

/// Writes the reports' markdown to `path` (atomically).
pub fn write_report(path: &Path, reports: &[&Report]) -> Result<(), RunError> {
    write_atomic(path, markdown(reports).as_bytes())
        .map_err(|e| RunError::Output(format!("cannot write {}: {e}", path.display())))
}
