//! [`World`]: the scenario resolved into the integers the evaluators read, and the
//! questions asked of it afterwards (the ground under a point, the landscape's value
//! there, the extreme the goal seeks). It is built in `lower`.

use super::maps::MapInfo;
use super::schema::{Goal, ScenarioConfig};
use super::weights::Weights;
use crate::layout::FlightParams;
use crate::sim::drone::height_at;
use crate::sim::fixed::Tables;
use crate::world::functions::Builtin;
use crate::world::landscape::Source;

/// The scenario resolved for flight: integer parameters, the heightmap in millimetres,
/// the shared tables and the fitness weights.
#[derive(Clone, Debug)]
pub struct World {
    /// Identifies this world among those built in this process (GPU caches key on it).
    pub id: u64,
    /// The resolved scenario.
    pub config: ScenarioConfig,
    /// Where the landscape came from.
    pub source: Source,
    /// Integer parameters shared with the shader.
    pub params: FlightParams,
    /// Heights in millimetres, `iy · w + ix`; shared, not copied, by the worlds of one
    /// map's scenarios ([`World::with_scenario`]).
    pub heights: std::sync::Arc<[i32]>,
    /// Lookup tables shared with the shader.
    pub tables: Tables,
    /// Weights of equation 4.
    pub weights: Weights,
    /// Lowest height of the heightmap, mm.
    pub min_height: i32,
    /// Highest height of the heightmap, mm.
    pub max_height: i32,
    /// What the map file held, for a map.
    pub map: Option<MapInfo>,
}

impl World {
    /// Height of the ground at `(x, y)` (mm), as the drones sense it: the nearest sample.
    pub fn ground(&self, x: i32, y: i32) -> i32 {
        height_at(&self.params, &self.heights, x, y)
    }

    /// The built-in landscape, if this world uses one.
    pub fn builtin(&self) -> Option<Builtin> {
        self.source.builtin()
    }

    /// Maps a world position (mm) to the function's coordinates: the built-in function's
    /// domain, or metres for a map.
    pub fn to_function_coords(&self, x: i32, y: i32) -> (f64, f64) {
        let (fx, fy) = (
            f64::from(x) / f64::from(self.params.domain_x.max(1)),
            f64::from(y) / f64::from(self.params.domain_y.max(1)),
        );
        match self.builtin() {
            Some(b) => {
                let (lo, hi) = b.domain();
                (lo + fx * (hi - lo), lo + fy * (hi - lo))
            }
            None => (f64::from(x) / 1000.0, f64::from(y) / 1000.0),
        }
    }

    /// The landscape's value at a world position: the built-in function's exact value, or
    /// for a map its height in metres at the nearest sample.
    pub fn value_at(&self, x: i32, y: i32) -> f64 {
        match self.builtin() {
            Some(b) => {
                let (u, v) = self.to_function_coords(x, y);
                b.eval(u, v)
            }
            None => f64::from(self.ground(x, y)) / 1000.0,
        }
    }

    /// The true extreme the goal seeks, as a value of [`World::value_at`]: a built-in
    /// function's known minimum (or its grid maximum), a map's lowest or highest sample.
    pub fn goal_extreme(&self) -> Option<f64> {
        let scale = self.config.vertical_scale.unwrap_or(1.0);
        match (self.config.goal?, self.builtin()) {
            (Goal::Target, _) => None,
            (Goal::Lowest, Some(b)) if b.is_test_function() => b.optimum().map(|(_, v)| v),
            (Goal::Lowest, Some(_)) => Some(f64::from(self.min_height) / 1000.0 / scale),
            (Goal::Highest, Some(_)) => Some(f64::from(self.max_height) / 1000.0 / scale),
            (Goal::Lowest, None) => Some(f64::from(self.min_height) / 1000.0),
            (Goal::Highest, None) => Some(f64::from(self.max_height) / 1000.0),
        }
    }
}

impl World {
    /// How far a drone can fly in its life, metres: the lifespan (cycles) times the top
    /// speed (metres a cycle).
    pub fn reach(&self) -> f64 {
        f64::from(self.config.lifespan) * self.config.max_speed
    }

    /// One warning line when the goal is a target farther from the start (horizontally)
    /// than [`World::reach`]: no flight can reach it, and the distance term alone ranks
    /// the drones.
    pub fn reach_warning(&self) -> Option<String> {
        if self.config.goal != Some(Goal::Target) {
            return None;
        }
        let (s, t) = (self.config.start?, self.config.target?);
        let distance = (t[0] - s[0]).hypot(t[1] - s[1]);
        let reach = self.reach();
        (distance > reach).then(|| {
            format!(
                "warning: the target is {distance:.0} m from the start, farther than a drone can fly: its reach is {reach:.0} m (lifespan {} cycles × top speed {} m/cycle); no flight can reach it",
                self.config.lifespan, self.config.max_speed
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_target_beyond_the_reach_is_warned_of() {
        let mut cfg = ScenarioConfig::default();
        let w = World::build(&cfg, true, Weights::default()).unwrap();
        assert_eq!(w.reach(), f64::from(cfg.lifespan) * cfg.max_speed);
        // The default terrain's target is reachable.
        assert_eq!(w.reach_warning(), None);
        // A reach of 300 m; the target 300.8 m away, then 299.2 m.
        cfg.max_speed = 1.0;
        cfg.start = Some([100.0, 100.0]);
        cfg.target = Some([280.0, 341.0]);
        let far = World::build(&cfg, true, Weights::default()).unwrap();
        assert_eq!(far.reach(), 300.0);
        let line = far.reach_warning().expect("beyond the reach");
        assert!(
            line.starts_with("warning: ") && !line.contains('\n'),
            "{line}"
        );
        assert!(
            line.contains("301 m from the start") && line.contains("300 m"),
            "{line}"
        );
        cfg.target = Some([280.0, 339.0]);
        let near = World::build(&cfg, true, Weights::default()).unwrap();
        assert_eq!(near.reach_warning(), None);
    }

    #[test]
    fn functions_default_to_their_lowest_point() {
        let cfg = ScenarioConfig {
            landscape: "rastrigin".into(),
            ..ScenarioConfig::default()
        };
        let w = World::build(&cfg, false, Weights::default()).unwrap();
        assert_eq!(w.config.goal, Some(Goal::Lowest));
        assert_eq!(w.params.heat_present, 0);
        assert_eq!(w.params.move_present, 0);
        assert_eq!(w.goal_extreme(), Some(0.0));
        let (u, v) = w.to_function_coords(w.params.domain_x / 2, w.params.domain_y / 2);
        assert!(u.abs() < 1e-9 && v.abs() < 1e-9);
        assert_eq!(w.min_height, 0);
    }
}
