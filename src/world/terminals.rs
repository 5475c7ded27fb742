//! The names of the sensors and actions of Table 1, as `docs/model.md` gives them: the
//! words `fly --gene-trace` writes as column names, `fly --trajectory` writes for actions,
//! and `export` writes in readable controllers.

use crate::genome::program::has_action;
use crate::genome::Symbol;
use crate::layout::NUM_SENSORS;

/// The sensors' names, indexed by opcode (`l f k a b c d e g h i j`): what each sensor
/// terminal returns, in the model's integer units (thousandths, `docs/model.md`, "Units").
pub const SENSOR_NAMES: [&str; NUM_SENSORS as usize] = [
    "ascent",
    "facing",
    "velocity",
    "x",
    "y",
    "altitude",
    "power",
    "integrity",
    "heat_angle",
    "movement_angle",
    "heat_distance",
    "movement_distance",
];

/// The name of sensor terminal `s`; `None` for a constant or a function.
pub fn sensor_name(s: Symbol) -> Option<&'static str> {
    SENSOR_NAMES.get(s.opcode() as usize).copied()
}

/// The action terminal `s` chooses in a function's true (3rd, `truth`) or false (4th)
/// argument, if it has one there (Table 1). Facing the heat source or the moving object
/// changes nothing while the sensor detects nothing, but it is still what was chosen.
pub fn action_name(s: Symbol, truth: bool) -> Option<&'static str> {
    if !has_action(s, truth) {
        return None;
    }
    Some(match (s, truth) {
        (Symbol::L, true) => "ascend",
        (Symbol::L, false) => "descend",
        (Symbol::F, true) => "rotate left",
        (Symbol::F, false) => "rotate right",
        (Symbol::K, true) => "accelerate",
        (Symbol::K, false) => "decelerate",
        (Symbol::Gt | Symbol::It, _) => "face the heat source",
        (Symbol::H | Symbol::J, _) => "face the moving object",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sensor_is_named_and_constants_are_not() {
        for s in Symbol::TERMINALS {
            assert_eq!(sensor_name(s).is_some(), s != Symbol::X, "{s:?}");
        }
        assert_eq!(sensor_name(Symbol::C), Some("altitude"));
        assert_eq!(sensor_name(Symbol::I), None);
    }

    #[test]
    fn actions_are_named_exactly_where_table_1_has_them() {
        for s in Symbol::TERMINALS.iter().chain(&Symbol::FUNCTIONS) {
            for truth in [true, false] {
                assert_eq!(
                    action_name(*s, truth).is_some(),
                    has_action(*s, truth),
                    "{s:?} {truth}"
                );
            }
        }
        assert_eq!(action_name(Symbol::F, false), Some("rotate right"));
        assert_eq!(action_name(Symbol::J, true), Some("face the moving object"));
    }
}
