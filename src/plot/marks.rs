//! What every picture of flights shares, in one place so that `landscape.png` (and its
//! SVG), `fly --picture`, `flights.html` and `fly --html` cannot drift apart: which drones
//! a run's pictures show, the drones' numbers, how identical flights are merged, their
//! colours, the symbol of each way a flight ends (and of the start, the target and a
//! collision), where each flight collided (or, without physical constraints, went into
//! the ground), and how dark its line is drawn as its integrity falls.
//!
//! A drone's number is its place in the list of drones given (for `fly`, the line of its
//! file; for a run, see [`run_drones`]), so `fly --trajectory`'s `drone` column and its
//! printed `drone N` agree with every picture. Drones whose every state is the same are
//! one flight, drawn once under the first drone's number, its label naming the others.

use serde::Serialize;

use crate::eval::Evaluation;
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::Chromosome;
use crate::layout::*;
use crate::sim::drone::{start_drone, DroneState};
use crate::world::World;

/// Drone colours, in the order the flights are shown, as RGB.
pub const PALETTE: [(u8, u8, u8); 5] = [
    (214, 39, 40),
    (255, 127, 14),
    (148, 103, 189),
    (23, 190, 207),
    (227, 119, 194),
];

/// The colour of the `i`-th flight shown, as RGB.
pub fn colour(i: usize) -> (u8, u8, u8) {
    PALETTE[i % PALETTE.len()]
}

/// How much darker than its colour a flight's line is drawn where [`Shown::tint`] is 1
/// (0 is the colour itself, 1 black).
pub const DARKEST: f64 = 0.7;

/// The shape of a marker. Each is one of plotly's 3-D marker symbols ([`Shape::plotly`]),
/// and the PNG and SVG pictures draw the same shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Shape {
    /// A filled square.
    Square,
    /// A square outline.
    SquareOpen,
    /// A filled diamond.
    Diamond,
    /// A diamond outline.
    DiamondOpen,
    /// A diagonal cross, ✕.
    X,
    /// An upright cross, +.
    Cross,
    /// A filled disc.
    Circle,
    /// A ring.
    CircleOpen,
}

impl Shape {
    /// plotly's name for it (`scatter3d` marker symbols).
    pub fn plotly(self) -> &'static str {
        match self {
            Shape::Square => "square",
            Shape::SquareOpen => "square-open",
            Shape::Diamond => "diamond",
            Shape::DiamondOpen => "diamond-open",
            Shape::X => "x",
            Shape::Cross => "cross",
            Shape::Circle => "circle",
            Shape::CircleOpen => "circle-open",
        }
    }
}

/// A marker: its shape and the words a legend explains it with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Mark {
    /// The shape.
    pub shape: Shape,
    /// The legend's words.
    pub legend: &'static str,
}

/// The start: a white disc with a black rim.
pub const START: Mark = Mark {
    shape: Shape::Circle,
    legend: "start",
};
/// The target (the heat source): a black upright cross.
pub const TARGET: Mark = Mark {
    shape: Shape::Cross,
    legend: "target",
};
/// A collision (an integrity drop), in the flight's colour.
pub const COLLISION: Mark = Mark {
    shape: Shape::CircleOpen,
    legend: "collision (integrity drops)",
};
/// Without physical constraints: where a flight goes into the ground, drawn as a
/// collision is.
pub const INTO_GROUND: Mark = Mark {
    shape: Shape::CircleOpen,
    legend: "into the ground (no constraints)",
};

/// The ways a flight ends, in the order a legend lists them.
pub const ENDS: [u32; 6] = [
    END_LIFESPAN,
    END_POWER,
    END_DESTROYED,
    END_TARGET,
    END_DOMAIN,
    END_NONE,
];

/// The marker of a flight that ended by `end` (one of the `END_*` constants), in the
/// flight's colour.
pub fn end_mark(end: u32) -> Mark {
    let (shape, legend) = match end {
        END_LIFESPAN => (Shape::Square, "end: lifespan"),
        END_POWER => (Shape::SquareOpen, "end: power exhausted"),
        END_DESTROYED => (Shape::X, "end: destroyed"),
        END_TARGET => (Shape::Diamond, "end: target reached"),
        END_DOMAIN => (Shape::DiamondOpen, "end: left the domain"),
        _ => (Shape::Circle, "end: still flying"),
    };
    Mark { shape, legend }
}

/// The mark of where a flight collided: a collision with physical constraints, else going
/// into the ground.
pub fn hit_mark(world: &World) -> Mark {
    if world.params.constraints != 0 {
        COLLISION
    } else {
        INTO_GROUND
    }
}

/// One drone to show: its fitness (or affinity) and its state at the start and after
/// every control cycle.
#[derive(Clone, Debug)]
pub struct Drone {
    /// Its fitness, as the legend gives it.
    pub fitness: f64,
    /// The state at cycle 0 (the start) and after each cycle.
    pub states: Vec<DroneState>,
}

/// A flight as every picture shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Shown {
    /// The number of the first drone that flew it (1-based).
    pub number: usize,
    /// The numbers of every drone that flew it, the first included.
    pub drones: Vec<usize>,
    /// Legend text: `#2 fitness 114.2 (also #3, #5)`.
    pub label: String,
    /// Its colour's index ([`colour`]): its place among the flights shown.
    pub colour: usize,
    /// The state at cycle 0 (the start) and after each cycle.
    pub states: Vec<DroneState>,
    /// Why it ended: one of the `END_*` constants.
    pub end: u32,
    /// The states (indices into `states`) at which it collided: where its integrity is
    /// lower than the state before; without physical constraints, where it went below the
    /// ground (below it there, above or on it the state before).
    pub hits: Vec<usize>,
    /// How dark each state's line is drawn, 0 (its colour) to 1 ([`DARKEST`]): the
    /// integrity lost, or, without physical constraints, 0.6 below the ground.
    pub tint: Vec<f64>,
}

impl Shown {
    /// The marker of its end.
    pub fn end_mark(&self) -> Mark {
        end_mark(self.end)
    }

    /// How many hits it has had by state `k` (that one included).
    pub fn hits_by(&self, k: usize) -> usize {
        self.hits.partition_point(|&h| h <= k)
    }
}

/// Where a flight collided (see [`Shown::hits`]).
pub fn hits(world: &World, states: &[DroneState]) -> Vec<usize> {
    let below = |s: &DroneState| s.z < world.ground(s.x, s.y);
    (1..states.len())
        .filter(|&k| {
            let (a, b) = (&states[k - 1], &states[k]);
            if world.params.constraints != 0 {
                b.integrity < a.integrity
            } else {
                below(b) && !below(a)
            }
        })
        .collect()
}

/// How dark each state's line is drawn (see [`Shown::tint`]).
pub fn tint(world: &World, states: &[DroneState]) -> Vec<f64> {
    let full = f64::from(100 * MILLI);
    states
        .iter()
        .map(|s| {
            let t = if world.params.constraints != 0 {
                1.0 - f64::from(s.integrity.max(0)) / full
            } else if s.z < world.ground(s.x, s.y) {
                0.6
            } else {
                0.0
            };
            (t.clamp(0.0, 1.0) * 100.0).round() / 100.0
        })
        .collect()
}

/// `#3, #5` for drones 3 and 5; runs of three or more as `#3–#6`.
fn numbers(list: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < list.len() {
        let mut j = i;
        while j + 1 < list.len() && list[j + 1] == list[j] + 1 {
            j += 1;
        }
        if j >= i + 2 {
            parts.push(format!("#{}–#{}", list[i], list[j]));
        } else {
            parts.extend(list[i..=j].iter().map(|n| format!("#{n}")));
        }
        i = j + 1;
    }
    parts.join(", ")
}

/// The flights of `drones` (numbered 1, 2, … in order) as every picture shows them:
/// drones with identical states merged into the first, `objective` (`fitness`,
/// `affinity`) naming the legend's value.
pub fn show(world: &World, objective: &str, drones: Vec<Drone>) -> Vec<Shown> {
    let mut out: Vec<Shown> = Vec::new();
    for (i, d) in drones.into_iter().enumerate() {
        let number = i + 1;
        if let Some(s) = out.iter_mut().find(|s| s.states == d.states) {
            s.drones.push(number);
            continue;
        }
        let end = d.states.last().map_or(END_NONE, |s| s.end);
        out.push(Shown {
            number,
            drones: vec![number],
            label: format!("#{number} {objective} {:.1}", d.fitness),
            colour: out.len(),
            end,
            hits: hits(world, &d.states),
            tint: tint(world, &d.states),
            states: d.states,
        });
    }
    for s in &mut out {
        if s.drones.len() > 1 {
            s.label
                .push_str(&format!(" (also {})", numbers(&s.drones[1..])));
        }
    }
    out
}

/// Flies `chromosome` on the CPU reference, keeping every state (the start first).
pub fn trace_states(world: &World, chromosome: &Chromosome) -> (DroneState, Vec<DroneState>) {
    let batch = ProgramBatch::new(chromosome.shape(), std::slice::from_ref(chromosome));
    let mut states = vec![start_drone(&world.params)];
    let r = crate::eval::cpu::fly(
        &world.params,
        &world.tables,
        &world.heights,
        batch.program(0),
        &mut |s| states.push(*s),
    );
    (r, states)
}

/// `chromosomes` flown again on the CPU reference and shown ([`show`]).
pub fn fly_and_show(world: &World, objective: &str, chromosomes: &[Chromosome]) -> Vec<Shown> {
    let drones = chromosomes
        .iter()
        .map(|c| {
            let (r, states) = trace_states(world, c);
            Drone {
                fitness: Evaluation::of(world, c, r).fitness,
                states,
            }
        })
        .collect();
    show(world, objective, drones)
}

/// The drones a run's pictures show, in order: its final generation's best (`top.kexpr`),
/// preceded by its best drone (`best.kexpr`) only when that one is not among them. So a
/// run's `#k` is line k of `top.kexpr` whenever the best drone survived to the end.
pub fn run_drones(best: Option<&Chromosome>, top: &[Chromosome]) -> Vec<Chromosome> {
    match best {
        Some(b) if !top.contains(b) => std::iter::once(b).chain(top).cloned().collect(),
        _ => top.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_name_runs_compactly() {
        assert_eq!(numbers(&[3]), "#3");
        assert_eq!(numbers(&[3, 5]), "#3, #5");
        assert_eq!(numbers(&[2, 3]), "#2, #3");
        assert_eq!(numbers(&[2, 3, 4, 7]), "#2–#4, #7");
    }

    #[test]
    fn every_end_has_its_own_shape_and_none_is_the_starts_or_a_hits() {
        let mut shapes: Vec<Shape> = ENDS.iter().map(|&e| end_mark(e).shape).collect();
        shapes.sort_by_key(|s| s.plotly());
        shapes.dedup();
        assert_eq!(shapes.len(), ENDS.len());
        for m in [TARGET, COLLISION] {
            assert!(!shapes.contains(&m.shape), "{m:?}");
        }
        assert_eq!(COLLISION.shape, INTO_GROUND.shape);
    }

    #[test]
    fn the_best_drone_leads_only_when_it_is_not_in_the_final_generation() {
        let c = crate::measure::random_population(crate::genome::Shape::new(4, 3).unwrap(), 3, 1);
        assert_eq!(run_drones(Some(&c[1]), &c), c);
        assert_eq!(run_drones(None, &c[1..]), c[1..].to_vec());
        assert_eq!(run_drones(Some(&c[0]), &c[1..]), c);
    }
}
