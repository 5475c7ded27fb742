//! Drives a run from the library, as `immunooptidrone run` does but without the binary:
//! Table 2's Test 6 for 20 generations on the CPU, in memory, with a progress line every
//! five generations and an observer that keeps the best fitness each time it improves.
//!
//! `cargo run --release --example session`

use immunooptidrone::eval::CpuEvaluator;
use immunooptidrone::run::RunError;
use immunooptidrone::session::{
    self, EvaluatorSource, Events, Observer, ObserverMode, Outcome, Output, RunRequest, Snapshot,
    Start,
};
use immunooptidrone::study::paper::TABLE2;

/// Prints every fifth generation.
struct Progress;

impl Events for Progress {
    fn generation(&mut self, s: &Snapshot<'_>) {
        if s.generation.is_multiple_of(5) {
            let r = s.row();
            println!(
                "gen {:>3}  best {:>10.2}  average {:>10.2}",
                r.generation, r.best, r.average
            );
        }
    }
}

/// The best fitness each time it improves.
#[derive(Default)]
struct Improvements(Vec<(u64, f64)>);

impl Observer for &mut Improvements {
    fn observe(&mut self, s: &Snapshot<'_>) -> Result<(), RunError> {
        self.0.push((s.generation, s.best_ever()));
        Ok(())
    }
}

fn main() -> Result<(), RunError> {
    let mut config = TABLE2[5].config();
    config.generations = 20;
    let mut cpu = CpuEvaluator::new();
    let mut improvements = Improvements::default();
    let mut request = RunRequest::new(
        Start::New {
            config,
            output: Output::Nowhere,
        },
        EvaluatorSource::Borrowed(&mut cpu),
    );
    request
        .observers
        .push((ObserverMode::NewBest, Box::new(&mut improvements)));
    let result = session::run(request, &mut Progress)?;
    assert_eq!(result.outcome, Outcome::Finished);
    let summary = result.summary.expect("a finished run has a summary");
    println!("best {:.2}: {}", summary.best_ever, summary.best_chromosome);
    for (g, f) in &improvements.0 {
        println!("improved at generation {g}: {f:.2}");
    }
    Ok(())
}
