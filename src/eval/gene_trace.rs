//! The flight recorder: for every control cycle of one drone's flight, the state after it
//! (`fly --trajectory`) and, for every gene, the sensor snapshot the gene read and the
//! actions it chose (`fly --gene-trace`). Both files name a cycle's actions from the same
//! record ([`Trace::actions`]), in the words of [`crate::world::terminals::action_name`].
//!
//! It comes from the CPU reference flight itself ([`crate::sim::fly::fly`], whose hooks
//! cost nothing when off), not from a second simulator. A gene compiled away (it cannot
//! change any action) has no record there; its row reads the same snapshot as the next
//! gene (nothing ran between them) and chose nothing.

use std::cell::RefCell;

use crate::genome::program::{compile_gene, ProgramBatch, Programs};
use crate::genome::{Chromosome, Symbol};
use crate::layout::{DroneResult, NUM_SENSORS};
use crate::sim::drone::{start_drone, DroneState, Senses};
use crate::sim::fly::fly;
use crate::world::terminals::action_name;
use crate::world::World;

/// One gene's turn in one control cycle.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneRow {
    /// The control cycle, 1-based: the trajectory row of cycle N lists the actions of the
    /// gene rows of cycle N that did something.
    pub cycle: u32,
    /// The gene, 1-based.
    pub gene: usize,
    /// The readings the gene read, indexed by opcode (`l f k a b c d e g h i j`).
    pub sensors: [i32; NUM_SENSORS as usize],
    /// The actions it chose, in the order performed.
    pub actions: Vec<&'static str>,
    /// Those of them that changed nothing: a "face …" while its sensor detects nothing.
    pub unchanged: Vec<&'static str>,
}

struct Recorder {
    /// The gene of each live record.
    live: Vec<usize>,
    genes: usize,
    cycle: u32,
    /// The next gene without a row this cycle.
    next: usize,
    rows: Vec<GeneRow>,
}

impl Recorder {
    fn row(&mut self, gene: usize, sensors: &[i32]) {
        self.rows.push(GeneRow {
            cycle: self.cycle,
            gene: gene + 1,
            sensors: sensors.try_into().expect("12 readings"),
            actions: Vec::new(),
            unchanged: Vec::new(),
        });
    }

    fn gene(&mut self, record: usize, sensors: &[i32]) {
        let upto = self.live.get(record).copied().unwrap_or(self.genes);
        while self.next < upto {
            self.row(self.next, sensors);
            self.next += 1;
        }
        if record < self.live.len() {
            self.row(upto, sensors);
            self.next = upto + 1;
        } else {
            self.next = 0;
            self.cycle += 1;
        }
    }
}

/// One drone's flight, cycle by cycle ([`trace`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// The final state.
    pub result: DroneResult,
    /// The state at the start (`states[0]`) and after every cycle (`states[n]` after
    /// cycle n).
    pub states: Vec<DroneState>,
    /// Every gene's turn in every cycle, cycle by cycle.
    pub genes: Vec<GeneRow>,
}

impl Trace {
    /// The actions chosen during cycle `cycle` (1-based; none for cycle 0, the start),
    /// gene by gene, in the order performed.
    pub fn actions(&self, cycle: u32) -> Vec<&'static str> {
        let from = self.genes.partition_point(|r| r.cycle < cycle);
        self.genes[from..]
            .iter()
            .take_while(|r| r.cycle == cycle)
            .flat_map(|r| r.actions.iter().copied())
            .collect()
    }
}

/// Flies `chromosome` on the CPU reference and records its gene trace.
pub fn gene_trace(world: &World, chromosome: &Chromosome) -> (DroneResult, Vec<GeneRow>) {
    let t = trace(world, chromosome);
    (t.result, t.genes)
}

/// Flies `chromosome` on the CPU reference and records every cycle: its state and every
/// gene's turn.
pub fn trace(world: &World, chromosome: &Chromosome) -> Trace {
    let batch = ProgramBatch::new(chromosome.shape(), std::slice::from_ref(chromosome));
    let mut scratch = Vec::new();
    let live = chromosome
        .genes()
        .enumerate()
        .filter(|(_, g)| compile_gene(g, &mut scratch).1)
        .map(|(i, _)| i)
        .collect();
    let rec = RefCell::new(Recorder {
        live,
        genes: chromosome.shape().genes(),
        cycle: 1,
        next: 0,
        rows: Vec::new(),
    });
    let mut states = vec![start_drone(&world.params)];
    let r = fly(
        &world.params,
        &world.tables,
        &world.heights,
        batch.program(0),
        &mut |record, sensors| rec.borrow_mut().gene(record, sensors),
        &mut |op: u32, truth: bool, sn: &Senses| {
            let symbol = Symbol::from_opcode(op);
            let name = symbol.and_then(|s| action_name(s, truth));
            // Facing what the sensor does not detect leaves the heading as it is.
            let idle = match symbol {
                Some(Symbol::Gt | Symbol::It) => !sn.heat_found,
                Some(Symbol::H | Symbol::J) => !sn.move_found,
                _ => false,
            };
            let mut rec = rec.borrow_mut();
            if let (Some(name), Some(row)) = (name, rec.rows.last_mut()) {
                row.actions.push(name);
                if idle {
                    row.unchanged.push(name);
                }
            }
        },
        &mut |s: &DroneState| states.push(*s),
    );
    Trace {
        result: r,
        states,
        genes: rec.into_inner().rows,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genome::kexpr::parse_chromosome;
    use crate::run::RunConfig;
    use crate::sim::drone::read_sensors;

    #[test]
    fn every_gene_of_every_cycle_has_a_row_and_the_flight_is_unchanged() {
        let world = RunConfig::default().world().unwrap();
        // Gene 1 always accelerates (altitude <= altitude), gene 2 cannot act (its root
        // is a terminal), gene 3 always rotates left (velocity >= 0).
        let c = parse_chromosome("Iccka kabcd Gk(0)fl", 1).unwrap();
        let (r, rows) = gene_trace(&world, &c);
        let batch = ProgramBatch::new(c.shape(), std::slice::from_ref(&c));
        let plain = crate::eval::cpu::fly(
            &world.params,
            &world.tables,
            &world.heights,
            batch.program(0),
            &mut |_| {},
        );
        assert_eq!(r, plain);
        assert_eq!(rows.len(), 3 * r.cycles as usize);
        let start = crate::sim::drone::start_drone(&world.params);
        let sn =
            crate::sim::drone::sense_cycle(&world.params, &world.tables, &world.heights, &start);
        let first = read_sensors(&start, &sn);
        assert_eq!(rows[0].sensors, first);
        assert_eq!(rows[0].actions, vec!["accelerate"]);
        // Gene 2 reads what gene 1 left: one acceleration more.
        assert_eq!(rows[1].sensors[2], first[2] + world.params.accel_step);
        assert_eq!(rows[1].actions, Vec::<&str>::new());
        assert_eq!(rows[2].sensors, rows[1].sensors);
        assert_eq!(rows[2].actions, vec!["rotate left"]);
        assert_eq!(rows[3].cycle, 2);
        assert_eq!(rows[3].gene, 1);
    }
}
