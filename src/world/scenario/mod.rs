//! The scenario: which landscape, where the drones start, where the target is, the
//! drones' physics, the sensors and the goal; and [`World`], the scenario resolved into
//! the integers the evaluators read.
//!
//! One concern a file, each importing only those before it:
//! - `schema`: [`ScenarioConfig`] as a config writes it, its defaults and its checks;
//! - `weights`: [`Weights`], the weights of equation 4 and each goal's defaults;
//! - `maps`: loading the landscape (a built-in or a map file) and [`MapInfo`];
//! - `world`: [`World`] and its queries ([`World::value_at`], [`World::goal_extreme`], …);
//! - `lower`: [`World::build`], the scenario lowered to [`crate::layout::FlightParams`];
//! - `aggregate`: [`Aggregate`], a drone's fitness over a set from its fitness in each
//!   scenario;
//! - `sets`: [`ScenarioSets`], the `[scenarios]` table's training and test sets, drawn
//!   and lowered one scenario at a time ([`World::with_scenario`]).

mod aggregate;
mod lower;
mod maps;
mod schema;
mod sets;
mod weights;
mod world;

pub use aggregate::Aggregate;
pub use maps::MapInfo;
pub use schema::{Goal, MoverConfig, ScenarioConfig, MAX_LIFESPAN};
pub use sets::{
    RandomDraw, Scenario, ScenarioSets, SetConfig, DRAW_TRIES_PER_SCENARIO, MAX_SET_SCENARIOS,
};
pub use weights::Weights;
pub use world::World;
