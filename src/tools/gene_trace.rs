//! `fly --gene-trace FILE.csv`: one row per drone, control cycle and gene, with the sensor
//! snapshot the gene read (in the model's integer units), the actions it chose, those of
//! them that changed nothing (`unchanged`: a "face …" while its sensor detects nothing)
//! and every executed function's comparison and outcome (`branches`: `I0(5<=3)=false`,
//! functions numbered breadth-first from the root, values in the model's integer units),
//! which explain the choice ([`crate::world::controller_eval::evaluate`]).

use std::path::Path;

use super::ToolError;
use crate::eval::gene_trace::gene_trace;
use crate::genome::Chromosome;
use crate::world::controller::Controller;
use crate::world::controller_eval::evaluate;
use crate::world::terminals::SENSOR_NAMES;
use crate::world::World;

/// The columns of `--gene-trace`: `drone,cycle,gene`, the 12 sensors, `actions`,
/// `unchanged`, `branches`.
pub fn header() -> Vec<&'static str> {
    let mut h = vec!["drone", "cycle", "gene"];
    h.extend(SENSOR_NAMES);
    h.extend(["actions", "unchanged", "branches"]);
    h
}

/// Flies every chromosome on the CPU reference and writes its gene trace to `path`.
pub fn write(path: &Path, world: &World, chromosomes: &[Chromosome]) -> Result<(), ToolError> {
    let fail =
        |e: &dyn std::fmt::Display| ToolError(format!("cannot write {}: {e}", path.display()));
    let mut w = csv::Writer::from_path(path).map_err(|e| fail(&e))?;
    w.write_record(header()).map_err(|e| fail(&e))?;
    for (d, c) in chromosomes.iter().enumerate() {
        let (_, rows) = gene_trace(world, c);
        let genes: Vec<_> = c.genes().map(<[_]>::to_vec).collect();
        let view = Controller::new(&genes, Some(c.shape().head())).map_err(ToolError::of)?;
        for r in rows {
            let mut rec = vec![(d + 1).to_string(), r.cycle.to_string(), r.gene.to_string()];
            rec.extend(r.sensors.iter().map(ToString::to_string));
            rec.push(r.actions.join(";"));
            rec.push(r.unchanged.join(";"));
            let branches = evaluate(&view.genes[r.gene - 1], &r.sensors).branches;
            let branches: Vec<String> = branches.iter().map(|b| b.text()).collect();
            rec.push(branches.join(";"));
            w.write_record(&rec).map_err(|e| fail(&e))?;
        }
    }
    w.flush().map_err(|e| fail(&e))
}
