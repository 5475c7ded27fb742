//! The scenario as a config writes it: [`ScenarioConfig`] (the `[scenario]` table), its
//! goal and moving object, the landscape-dependent defaults ([`ScenarioConfig::resolved`])
//! and the checks of its settings, in the config's own units (metres, degrees). Loading
//! the map lives in `maps`, lowering to flight integers in `lower`.

use serde::{Deserialize, Serialize};

use crate::layout::{self, GOAL_HIGHEST, GOAL_LOWEST, GOAL_TARGET};
use crate::world::error::WorldError;
use crate::world::functions::Builtin;
use crate::world::landscape::Source;

/// What the distance term of equation 4 measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Goal {
    /// Distance to the fixed target (search and rescue; the paper's experiments).
    Target,
    /// Height gap to the landscape's highest point (function maximisation).
    Highest,
    /// Height gap to the landscape's lowest point (function minimisation).
    Lowest,
}

impl crate::names::Named for Goal {
    const WHAT: &'static str = "goal";
    const ALL: &'static [Goal] = &[Goal::Target, Goal::Highest, Goal::Lowest];
    fn name(self) -> &'static str {
        match self {
            Goal::Target => "target",
            Goal::Highest => "highest",
            Goal::Lowest => "lowest",
        }
    }
}

crate::by_name!(Goal);

impl Goal {
    /// What the distance term measures, for printouts: `m from the target` and so on.
    pub fn distance_words(self) -> &'static str {
        match self {
            Goal::Target => "m from the target",
            Goal::Highest => "m below the highest point",
            Goal::Lowest => "m above the lowest point",
        }
    }

    /// The goal's code in [`crate::layout::FlightParams`].
    pub(super) fn code(self) -> u32 {
        match self {
            Goal::Target => GOAL_TARGET,
            Goal::Highest => GOAL_HIGHEST,
            Goal::Lowest => GOAL_LOWEST,
        }
    }
}

/// The moving object sensed by `h` and `j`: it circles a centre at a constant angular
/// speed, a fixed height above the ground.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoverConfig {
    /// Centre of the circle, metres.
    #[serde(deserialize_with = "center_xy")]
    pub center: [f64; 2],
    /// Radius of the circle, metres (at most 2000).
    pub radius: f64,
    /// Degrees per control cycle, whole (negative: clockwise).
    pub speed: i32,
    /// Angle at cycle 0, degrees.
    #[serde(default)]
    pub phase: i32,
    /// Height above the ground, metres.
    #[serde(default = "default_mover_height")]
    pub height: f64,
}

fn default_mover_height() -> f64 {
    2.0
}

/// The scenario as written in a config's `[scenario]` table. Lengths are metres, speeds
/// metres per control cycle, angles degrees. Settings left out take the landscape's
/// defaults; [`ScenarioConfig::resolved`] fills them in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// A built-in name or a `.tif` / `.tiff` (GeoTIFF), `.png` or `.csv` path.
    pub landscape: String,
    /// Horizontal extent `[x, y]` of the landscape, metres: from the first to the last
    /// sample centre. Not for a GeoTIFF, whose georeferencing fixes it.
    #[serde(deserialize_with = "extent_xy")]
    pub extent: Option<[f64; 2]>,
    /// Metres between neighbouring sample centres of a PNG or CSV map (instead of
    /// `extent`).
    pub cell_size: Option<f64>,
    /// Metres of height per sample unit (PNG: per full white; CSV: per unit).
    pub vertical_scale: Option<f64>,
    /// Metres of height per sample value of a PNG (per grey level) or CSV map: height =
    /// `height_offset` + `height_scale` × value (instead of `vertical_scale`).
    pub height_scale: Option<f64>,
    /// Metres added to every height of a PNG or CSV map.
    pub height_offset: Option<f64>,
    /// Largest side of a map file's grid: a larger map is resampled to it (with a
    /// warning) instead of refused. At most 8192.
    pub max_side: Option<usize>,
    /// Fly over a GeoTIFF of depths (its vertical CRS's axis points down, e.g. EPSG:5715
    /// MSL depth) with the depths negated into heights; without it such a map is refused.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub negate_depths: bool,
    /// Samples per side of a built-in landscape's grid.
    pub resolution: usize,
    /// Start position `[x, y]`, metres.
    #[serde(deserialize_with = "start_xy")]
    pub start: Option<[f64; 2]>,
    /// Start altitude above the ground, metres.
    pub start_altitude: f64,
    /// Start heading, whole degrees counter-clockwise from +x.
    pub start_heading: i32,
    /// Target (the heat source) `[x, y]`, metres; none for pure function optimisation.
    #[serde(deserialize_with = "target_xy")]
    pub target: Option<[f64; 2]>,
    /// Target altitude above the ground, metres.
    pub target_altitude: f64,
    /// What the distance term measures.
    pub goal: Option<Goal>,
    /// Whether collisions with the terrain damage the drone; none: the algorithm's
    /// default (on for GEP, off for clonal selection's lymphocytes).
    pub physical_constraints: Option<bool>,
    /// Control cycles a drone may live.
    pub lifespan: u32,
    /// Highest horizontal speed.
    pub max_speed: f64,
    /// Speed change of one accelerate or decelerate.
    pub acceleration: f64,
    /// Whole degrees of one rotate left or right.
    pub turn_step: i32,
    /// Ascent change of one ascend or descend.
    pub ascent_step: f64,
    /// Largest ascent or descent speed.
    pub max_ascent: f64,
    /// Power at the start, units.
    pub power: f64,
    /// Power used every cycle.
    pub power_idle: f64,
    /// Power per cycle per m/cycle of speed (at most 20).
    pub power_per_speed: f64,
    /// Power per cycle per m/cycle of ascent or descent (at most 20).
    pub power_per_climb: f64,
    /// Integrity lost per collision, percentage points.
    pub collision_damage: f64,
    /// Further integrity lost per collision per m/cycle of impact speed (at most 10).
    pub collision_damage_per_speed: f64,
    /// Range of the heat sensor, metres (0: blind).
    pub heat_range: f64,
    /// The moving object; none: the landscape's default.
    pub mover: Option<MoverConfig>,
    /// Range of the movement sensor, metres (0: blind).
    pub movement_range: f64,
    /// A drone this close to the target ends its flight, metres (0: never).
    pub reach: f64,
    /// Room above the highest and below the lowest terrain before the domain ends, metres.
    pub vertical_margin: f64,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            landscape: "sar".into(),
            extent: None,
            cell_size: None,
            vertical_scale: None,
            height_scale: None,
            height_offset: None,
            max_side: None,
            negate_depths: false,
            resolution: 257,
            start: None,
            start_altitude: 15.0,
            start_heading: 225,
            target: None,
            target_altitude: 0.0,
            goal: None,
            physical_constraints: None,
            lifespan: 300,
            max_speed: 4.0,
            acceleration: 0.5,
            turn_step: 15,
            ascent_step: 0.5,
            max_ascent: 2.0,
            power: 300.0,
            power_idle: 0.2,
            power_per_speed: 0.1,
            power_per_climb: 0.2,
            collision_damage: 10.0,
            collision_damage_per_speed: 2.0,
            heat_range: 30.0,
            mover: None,
            movement_range: 80.0,
            reach: 5.0,
            vertical_margin: 100.0,
        }
    }
}

/// An `[x, y]` pair of the config, `key` naming it: exactly two numbers, so that a third
/// value is refused rather than dropped.
pub(super) fn xy<E: serde::de::Error>(key: &str, v: Vec<f64>) -> Result<[f64; 2], E> {
    <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
        E::custom(format!(
            "{key} must be [x, y], 2 numbers; got {} value{}",
            v.len(),
            if v.len() == 1 { "" } else { "s" }
        ))
    })
}

fn center_xy<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    xy("scenario.mover.center", Vec::deserialize(d)?)
}

fn optional_xy<'de, D: serde::Deserializer<'de>>(
    key: &str,
    d: D,
) -> Result<Option<[f64; 2]>, D::Error> {
    Option::<Vec<f64>>::deserialize(d)?
        .map(|v| xy(key, v))
        .transpose()
}

fn extent_xy<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    optional_xy("scenario.extent", d)
}

fn start_xy<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    optional_xy("scenario.start", d)
}

fn target_xy<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    optional_xy("scenario.target", d)
}

/// Largest lifespan, in control cycles.
pub const MAX_LIFESPAN: u32 = 100_000;

impl ScenarioConfig {
    /// The scenario with every landscape-dependent default filled in, as written to a
    /// run's resolved config.
    pub fn resolved(&self) -> Result<ScenarioConfig, WorldError> {
        let source = Source::parse(&self.landscape)?;
        let mut c = self.clone();
        let builtin = source.builtin();
        if c.vertical_scale.is_none() && c.height_scale.is_none() {
            c.vertical_scale = match (&source, builtin) {
                (_, Some(b)) => Some(b.default_vertical_scale()),
                (Source::Png(_), _) => Some(100.0),
                (Source::GeoTiff(_), _) => None,
                _ => Some(1.0),
            };
        }
        let sar = builtin == Some(Builtin::Sar);
        if sar {
            c.extent.get_or_insert([1024.0, 1024.0]);
            c.start.get_or_insert([250.0, 250.0]);
            if self.target.is_none() && self.goal.is_none() {
                c.target = Some([600.0, 560.0]);
            }
            if c.mover.is_none() {
                c.mover = Some(MoverConfig {
                    center: [310.0, 170.0],
                    radius: 50.0,
                    speed: 3,
                    phase: 0,
                    height: 2.0,
                });
            }
        } else if builtin.is_some() {
            c.extent.get_or_insert([1024.0, 1024.0]);
        }
        if c.goal.is_none() {
            c.goal = Some(if c.target.is_some() {
                Goal::Target
            } else {
                Goal::Lowest
            });
        }
        Ok(c)
    }
}

/// Refuses keys that contradict the map file: a GeoTIFF's georeferencing and heights are
/// its own; `extent` and `cell_size`, `vertical_scale` and `height_scale` say the same
/// thing twice; a built-in has no file samples to scale.
pub(super) fn check_map_keys(cfg: &ScenarioConfig, source: &Source) -> Result<(), WorldError> {
    let given = |k: &[(&'static str, bool)]| -> Vec<&'static str> {
        k.iter().filter(|(_, g)| *g).map(|(n, _)| *n).collect()
    };
    match source {
        Source::GeoTiff(_) => {
            let keys = given(&[
                ("extent", cfg.extent.is_some()),
                ("cell_size", cfg.cell_size.is_some()),
                ("vertical_scale", cfg.vertical_scale.is_some()),
                ("height_scale", cfg.height_scale.is_some()),
                ("height_offset", cfg.height_offset.is_some()),
            ]);
            check(keys.is_empty(), || {
                format!(
                    "{} contradicts the GeoTIFF {}, whose own georeferencing and heights (metres) are used; remove {}",
                    keys.join(" and "),
                    source.short_name(),
                    if keys.len() == 1 { "it" } else { "them" }
                )
            })
        }
        Source::Builtin(_) => {
            let keys = given(&[
                ("cell_size", cfg.cell_size.is_some()),
                ("height_scale", cfg.height_scale.is_some()),
                ("height_offset", cfg.height_offset.is_some()),
                ("max_side", cfg.max_side.is_some()),
                ("negate_depths", cfg.negate_depths),
            ]);
            check(keys.is_empty(), || {
                format!(
                    "{} applies to map files, not to the built-in landscape {} (use extent, vertical_scale and resolution)",
                    keys.join(" and "),
                    source.short_name()
                )
            })
        }
        Source::Png(_) | Source::Csv(_) => {
            check(!cfg.negate_depths, || {
                "negate_depths applies to GeoTIFF maps, whose vertical CRS can say they hold depths; a PNG or CSV map has none".into()
            })?;
            check(cfg.extent.is_none() || cfg.cell_size.is_none(), || {
                "extent and cell_size contradict each other: give one of them".into()
            })?;
            check(
                cfg.vertical_scale.is_none() || cfg.height_scale.is_none(),
                || "vertical_scale and height_scale contradict each other: give one of them".into(),
            )
        }
    }
}

impl ScenarioConfig {
    /// Checks the start, drone and sensor settings against their ranges, in the order
    /// [`crate::world::World::build`] reports them.
    pub(super) fn check_ranges(&self) -> Result<(), WorldError> {
        check_range("vertical_margin", self.vertical_margin, 0.0, 100_000.0)?;
        check(self.lifespan >= 1 && self.lifespan <= MAX_LIFESPAN, || {
            format!(
                "lifespan {} is out of range: it must be 1 to {MAX_LIFESPAN} control cycles",
                self.lifespan
            )
        })?;
        check_range("max_speed", self.max_speed, 0.0, 100.0)?;
        check_range("acceleration", self.acceleration, 0.0, 100.0)?;
        check(self.turn_step >= 0 && self.turn_step <= 180, || {
            format!("turn_step {} must be 0 to 180 degrees", self.turn_step)
        })?;
        check_range("ascent_step", self.ascent_step, 0.0, 100.0)?;
        check_range("max_ascent", self.max_ascent, 0.0, 100.0)?;
        check_range("power", self.power, 0.001, 1_000_000.0)?;
        check_range("power_idle", self.power_idle, 0.0, 1000.0)?;
        check_range("power_per_speed", self.power_per_speed, 0.0, 20.0)?;
        check_range("power_per_climb", self.power_per_climb, 0.0, 20.0)?;
        check_range("collision_damage", self.collision_damage, 0.0, 100.0)?;
        check_range(
            "collision_damage_per_speed",
            self.collision_damage_per_speed,
            0.0,
            10.0,
        )?;
        let max_range = f64::from(layout::MAX_SENSOR_RANGE_MM) / 1000.0;
        check_range("heat_range", self.heat_range, 0.0, max_range)?;
        check_range("movement_range", self.movement_range, 0.0, max_range)?;
        check_range("reach", self.reach, 0.0, max_range)?;
        check_range("start_altitude", self.start_altitude, -100_000.0, 100_000.0)?;
        check_range(
            "target_altitude",
            self.target_altitude,
            -100_000.0,
            100_000.0,
        )?;
        check(
            self.start_heading >= -360 && self.start_heading <= 360,
            || {
                format!(
                    "start_heading {} must be -360 to 360 degrees",
                    self.start_heading
                )
            },
        )?;
        Ok(())
    }
}

impl MoverConfig {
    /// Checks the moving object's settings against their ranges.
    pub(super) fn check(&self) -> Result<(), WorldError> {
        check_range("mover radius", self.radius, 0.0, 2000.0)?;
        check_range("mover center x", self.center[0], -1e6, 1e6)?;
        check_range("mover center y", self.center[1], -1e6, 1e6)?;
        check_range("mover height", self.height, -100_000.0, 100_000.0)?;
        check(self.speed.abs() <= 360 && self.phase.abs() <= 360, || {
            "mover speed and phase must be -360 to 360 degrees".into()
        })?;
        Ok(())
    }
}

/// `Ok` if `ok`, else the scenario is invalid with `msg`.
pub(super) fn check(ok: bool, msg: impl FnOnce() -> String) -> Result<(), WorldError> {
    if ok {
        Ok(())
    } else {
        Err(WorldError::Invalid(msg()))
    }
}

/// `Ok` if `v` is finite and within `lo ..= hi`.
pub(super) fn check_range(name: &str, v: f64, lo: f64, hi: f64) -> Result<(), WorldError> {
    check(v.is_finite() && v >= lo && v <= hi, || {
        format!(
            "{name} = {} is out of range: it must be between {lo} and {hi}",
            shown(v)
        )
    })
}

/// `v` as a message shows it: as written for everyday magnitudes, in scientific notation
/// beyond them (`-1e308`, not 309 digits).
fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-6..1e15).contains(&v.abs()) {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}
