//! [`Weights`]: the weights of equation 4, as a config's `[weights]` table writes them,
//! and each goal's defaults. Part of the scenario, not of the fitness
//! ([`crate::world::fitness`]), because a [`super::World`] carries its weights and the
//! fitness reads the world.

use super::schema::Goal;

/// The weights of equation 4.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    /// Weight of the distance to the goal (paper: 10).
    #[serde(rename = "dWeight")]
    pub distance: f64,
    /// Weight of the damage taken (paper: 2).
    #[serde(rename = "hWeight")]
    pub health: f64,
    /// Weight of the power used (paper: 1).
    #[serde(rename = "pWeight")]
    pub power: f64,
    /// Weight of the control cycles used (paper: 0.5).
    #[serde(rename = "cWeight")]
    pub cycles: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            distance: 10.0,
            health: 2.0,
            power: 1.0,
            cycles: 0.5,
        }
    }
}

impl Weights {
    /// The default weights for a goal: the paper's for the target; for the highest or
    /// lowest point (function optimisation) the distance term alone keeps its weight, since
    /// the power and cycles a lymphocyte spends are no part of the function optimised.
    pub fn for_goal(goal: Goal) -> Weights {
        match goal {
            Goal::Target => Weights::default(),
            Goal::Highest | Goal::Lowest => Weights {
                power: 0.0,
                cycles: 0.0,
                ..Weights::default()
            },
        }
    }
}
