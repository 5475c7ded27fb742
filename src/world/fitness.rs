//! The fitness of equation 4, minimised:
//!
//! `fitness = dWeight · distance + hWeight · health + pWeight · power + cWeight · cycles`
//!
//! with, for a drone's final state:
//! - `distance`: metres from the goal. For the target goal, the straight-line 3-D distance
//!   from the drone to the target; for the highest (lowest) point, the height of that
//!   point minus (over) the ground under the drone, in metres.
//! - `health`: structural integrity lost, in percentage points (0 ..= 100).
//! - `power`: power used, in units.
//! - `cycles`: control cycles used.
//!
//! The host computes these from the final integers, so every backend gives the same
//! floats.

pub use super::scenario::Weights;

use super::scenario::{Goal, World};
use super::units::position_mm;
use crate::layout::{DroneResult, GOAL_HIGHEST, GOAL_LOWEST, GOAL_TARGET, MILLI};

/// The four components of equation 4 for one drone.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Components {
    /// Metres from the goal.
    pub distance: f64,
    /// Integrity lost, percentage points.
    pub health: f64,
    /// Power used, units.
    pub power: f64,
    /// Control cycles used.
    pub cycles: f64,
}

impl Components {
    /// The components of a drone's final state in `world`.
    pub fn of(world: &World, r: &DroneResult) -> Components {
        let p = &world.params;
        let milli = f64::from(MILLI);
        let distance = match p.goal {
            GOAL_TARGET => {
                let d = position_mm(r).as_dvec3()
                    - glam::IVec3::new(p.heat_x, p.heat_y, p.heat_z).as_dvec3();
                d.length() / milli
            }
            GOAL_HIGHEST => f64::from(world.max_height - world.ground(r.x, r.y)) / milli,
            GOAL_LOWEST => f64::from(world.ground(r.x, r.y) - world.min_height) / milli,
            _ => unreachable!("goal is one of the GOAL_* constants"),
        };
        Components {
            distance,
            health: f64::from(100 * MILLI - r.integrity) / milli,
            power: f64::from(p.power_start - r.power) / milli,
            cycles: f64::from(r.cycles),
        }
    }

    /// Equation 4 written out with the weights that are not 0, for printouts:
    /// `10 × 12.30 m from the target + 2 × 0.00 damage + …`.
    pub fn formula(&self, w: &Weights, goal: Goal) -> String {
        let terms: Vec<String> = [
            (
                w.distance,
                format!("{:.2} {}", self.distance, goal.distance_words()),
            ),
            (w.health, format!("{:.2} damage", self.health)),
            (w.power, format!("{:.2} power", self.power)),
            (w.cycles, format!("{} cycles", self.cycles)),
        ]
        .into_iter()
        .filter(|(weight, _)| *weight != 0.0)
        .map(|(weight, what)| format!("{weight} × {what}"))
        .collect();
        if terms.is_empty() {
            "0 (every weight is 0)".into()
        } else {
            terms.join(" + ")
        }
    }

    /// Equation 4.
    pub fn fitness(&self, w: &Weights) -> f64 {
        w.distance * self.distance
            + w.health * self.health
            + w.power * self.power
            + w.cycles * self.cycles
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_formula_names_the_weights_in_use() {
        let c = Components {
            distance: 1.5,
            health: 10.0,
            power: 3.25,
            cycles: 40.0,
        };
        assert_eq!(
            c.formula(&Weights::default(), Goal::Target),
            "10 × 1.50 m from the target + 2 × 10.00 damage + 1 × 3.25 power + 0.5 × 40 cycles"
        );
        assert_eq!(
            c.formula(&Weights::for_goal(Goal::Lowest), Goal::Lowest),
            "10 × 1.50 m above the lowest point + 2 × 10.00 damage"
        );
        let w = Weights {
            distance: 3.0,
            health: 0.0,
            power: 0.0,
            cycles: 0.25,
        };
        assert_eq!(
            c.formula(&w, Goal::Highest),
            "3 × 1.50 m below the highest point + 0.25 × 40 cycles"
        );
    }
}
