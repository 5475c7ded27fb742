//! Scenario sets: the `[scenarios]` table ([`ScenarioSets`]), a training set and a test
//! set of scenarios on the one map of `[scenario]`, each given as an explicit list or as a
//! random draw; their checks; and their lowering, one scenario at a time, through the
//! same code that places the world's own start and target ([`World::with_scenario`],
//! [`World::scenario_params`]). The draw takes its generator from the caller (the run
//! layer keys it on the run's seed), so this layer holds no seed.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::aggregate::Aggregate;
use super::lower::{mm, next_world_id, place};
use super::schema::{check, xy, Goal, MoverConfig};
use super::world::World;
use crate::layout::FlightParams;
use crate::world::error::WorldError;

/// Most scenarios one set may hold (listed or drawn).
pub const MAX_SET_SCENARIOS: usize = 4096;

/// Candidates a random draw may try per scenario asked for before it gives up.
pub const DRAW_TRIES_PER_SCENARIO: usize = 1000;

/// One scenario of a set: a start, a target and, optionally, its own moving object (none:
/// the `[scenario]` table's). Metres from the map's south-west corner, as `[scenario]`'s
/// `start` and `target`; everything else (altitudes, heading, physics, sensors) is the
/// `[scenario]` table's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Start position `[x, y]`, metres.
    #[serde(deserialize_with = "start_xy")]
    pub start: [f64; 2],
    /// Target `[x, y]`, metres. Always given in a config; `None` only for the own
    /// scenario ([`World::own_scenario`]) of a world without a target.
    #[serde(
        deserialize_with = "target_xy",
        skip_serializing_if = "Option::is_none"
    )]
    pub target: Option<[f64; 2]>,
    /// This scenario's moving object; none: the `[scenario]` table's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mover: Option<MoverConfig>,
}

fn start_xy<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    xy("scenarios start", Vec::deserialize(d)?)
}

fn target_xy<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    xy("scenarios target", Vec::deserialize(d)?).map(Some)
}

fn region<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 4], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 4]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "a region must be [x0, y0, x1, y1], 4 numbers; got {} value{}",
            v.len(),
            if v.len() == 1 { "" } else { "s" }
        ))
    })
}

/// A random draw of `count` scenarios: starts uniform in `start_region`, targets uniform
/// in `target_region` (whole millimetres, each corner included), at least `min_distance`
/// apart horizontally and reachable ([`World::draw_scenarios`] has the rule).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomDraw {
    /// Scenarios to draw, 1 to [`MAX_SET_SCENARIOS`].
    pub count: usize,
    /// `[x0, y0, x1, y1]`, metres: the starts' rectangle (x0 ≤ x1, y0 ≤ y1).
    #[serde(deserialize_with = "region")]
    pub start_region: [f64; 4],
    /// `[x0, y0, x1, y1]`, metres: the targets' rectangle.
    #[serde(deserialize_with = "region")]
    pub target_region: [f64; 4],
    /// Least horizontal distance from a start to its target, metres (default 0: any
    /// distinct points).
    #[serde(default)]
    pub min_distance: f64,
    /// The seed of the draw, where it is its own (none: the run's seed): the same set for
    /// every seed of a study, a test set shared by every run compared.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// One set: an explicit `list` of scenarios or a `random` draw, not both.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetConfig {
    /// The scenarios, as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub list: Option<Vec<Scenario>>,
    /// The draw.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<RandomDraw>,
}

/// The `[scenarios]` table: a training set and a test set on `[scenario]`'s map. Either
/// may be left out: no `train` is the set of one (the `[scenario]` table's own start and
/// target), no `test` is no test set.
///
/// ```toml
/// [scenarios]
/// aggregate = "mean"
///
/// [scenarios.train]
/// list = [{ start = [250, 250], target = [600, 560] }, { start = [100, 900], target = [700, 300] }]
///
/// [scenarios.test]
/// random = { count = 32, start_region = [50, 50, 974, 974], target_region = [50, 50, 974, 974], min_distance = 200 }
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSets {
    /// The training set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub train: Option<SetConfig>,
    /// The test set (held out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test: Option<SetConfig>,
    /// A drone's fitness over a set from its fitness in each scenario (default: the mean).
    #[serde(default, skip_serializing_if = "is_mean")]
    pub aggregate: Aggregate,
}

fn is_mean(a: &Aggregate) -> bool {
    *a == Aggregate::Mean
}

impl ScenarioSets {
    /// Whether no set is given: the config of today, whose TOML has no `[scenarios]`.
    pub fn is_empty(&self) -> bool {
        self.train.is_none() && self.test.is_none()
    }

    /// Checks what can be checked without the map, one line for the first fault.
    pub fn validate(&self) -> Result<(), String> {
        self.aggregate.validate()?;
        for (name, set) in [("train", &self.train), ("test", &self.test)] {
            if let Some(set) = set {
                set.validate(name)?;
            }
        }
        Ok(())
    }
}

/// `[x0, y0, x1, y1]` as the messages write it.
fn shown_region(r: &[f64; 4]) -> String {
    format!("[{}, {}, {}, {}]", r[0], r[1], r[2], r[3])
}

impl SetConfig {
    /// Checks the set named `name` (`train`, `test`) without the map.
    pub fn validate(&self, name: &str) -> Result<(), String> {
        let key = format!("scenarios.{name}");
        match (&self.list, &self.random) {
            (Some(_), Some(_)) => Err(format!(
                "{key} gives both list and random: a set is one or the other"
            )),
            (None, None) => Err(format!(
                "{key} gives neither list nor random: give one of them"
            )),
            (Some(list), None) => {
                if list.is_empty() || list.len() > MAX_SET_SCENARIOS {
                    return Err(format!(
                        "{key}.list holds {} scenarios: a set holds 1 to {MAX_SET_SCENARIOS}",
                        list.len()
                    ));
                }
                Ok(())
            }
            (None, Some(d)) => d.validate(&format!("{key}.random")),
        }
    }
}

impl RandomDraw {
    fn validate(&self, key: &str) -> Result<(), String> {
        if self.count == 0 || self.count > MAX_SET_SCENARIOS {
            return Err(format!(
                "{key} count = {} is out of range: a set holds 1 to {MAX_SET_SCENARIOS}",
                self.count
            ));
        }
        for (which, r) in [
            ("start_region", &self.start_region),
            ("target_region", &self.target_region),
        ] {
            if r.iter().any(|v| !v.is_finite()) || r[0] > r[2] || r[1] > r[3] {
                return Err(format!(
                    "{key} {which} = {} must be [x0, y0, x1, y1] with x0 <= x1 and y0 <= y1",
                    shown_region(r)
                ));
            }
        }
        if !self.min_distance.is_finite() || self.min_distance < 0.0 {
            return Err(format!(
                "{key} min_distance = {} must be 0 or more metres",
                self.min_distance
            ));
        }
        let farthest = self.farthest();
        if self.min_distance > farthest {
            return Err(format!(
                "{key} min_distance = {} m is impossible: no start of start_region is more than {farthest:.1} m from a target of target_region",
                self.min_distance
            ));
        }
        Ok(())
    }

    /// The largest horizontal distance between a point of the start region and one of the
    /// target region, metres.
    fn farthest(&self) -> f64 {
        let (s, t) = (&self.start_region, &self.target_region);
        let dx = (t[2] - s[0]).abs().max((s[2] - t[0]).abs());
        let dy = (t[3] - s[1]).abs().max((s[3] - t[1]).abs());
        dx.hypot(dy)
    }
}

/// A uniform integer in `lo ..= hi` from one 64-bit draw (a multiply-shift; portable,
/// with a bias below `(hi − lo + 1) / 2⁶⁴`).
fn uniform(rng: &mut impl Rng, lo: i32, hi: i32) -> i32 {
    let span = (i64::from(hi) - i64::from(lo) + 1) as u128;
    let k = (u128::from(rng.next_u64()) * span) >> 64;
    (i64::from(lo) + k as i64) as i32
}

/// A point uniform in `region` (metres), in whole millimetres, returned in metres.
fn point_in(rng: &mut impl Rng, region: &[f64; 4]) -> [f64; 2] {
    let x = uniform(rng, mm(region[0]), mm(region[2]));
    let y = uniform(rng, mm(region[1]), mm(region[3]));
    [f64::from(x) / 1000.0, f64::from(y) / 1000.0]
}

impl World {
    /// The world's own scenario (the `[scenario]` table's start, target and mover) as a
    /// member of a set: the set of one of a config without `[scenarios.train]`.
    pub fn own_scenario(&self) -> Scenario {
        Scenario {
            start: self
                .config
                .start
                .expect("resolved when the world was built"),
            target: self.config.target,
            mover: None,
        }
    }

    /// The flight parameters of this world with `s`'s start, target and mover in place of
    /// its own, lowered and checked by the code that lowers the world's own (the start
    /// and target on the map, the start inside the vertical domain, the mover's ranges);
    /// refused where the start is the target. The heights and tables stay the world's.
    pub fn scenario_params(&self, s: &Scenario) -> Result<FlightParams, WorldError> {
        self.placed(s).map(|(_, p)| p)
    }

    /// This world with `s`'s start, target and mover in place of its own
    /// ([`World::scenario_params`]), under a new [`World::id`]. The heightmap is shared,
    /// not copied: a set of scenarios on a large map costs its flight parameters alone.
    pub fn with_scenario(&self, s: &Scenario) -> Result<World, WorldError> {
        let (config, params) = self.placed(s)?;
        Ok(World {
            id: next_world_id(),
            config,
            params,
            ..self.clone()
        })
    }

    fn placed(
        &self,
        s: &Scenario,
    ) -> Result<(super::schema::ScenarioConfig, FlightParams), WorldError> {
        check(Some(s.start) != s.target, || {
            format!(
                "start and target are the same point [{}, {}]",
                s.start[0], s.start[1]
            )
        })?;
        let mut cfg = self.config.clone();
        cfg.start = Some(s.start);
        cfg.target = s.target;
        if let Some(m) = &s.mover {
            cfg.mover = Some(m.clone());
        }
        let mut p = self.params;
        (p.heat_present, p.heat_x, p.heat_y, p.heat_z, p.heat_range) = (0, 0, 0, 0, 0);
        place(&mut cfg, &mut p, &self.heights)?;
        Ok((cfg, p))
    }

    /// The scenarios of set `name` (`train`, `test`; it names the set in messages),
    /// checked one by one as [`World::scenario_params`] checks them: a list as written,
    /// a draw drawn from `rng` ([`World::draw_scenarios`]). Sets need goal `target`.
    pub fn resolve_set(
        &self,
        name: &str,
        set: &SetConfig,
        rng: &mut impl Rng,
    ) -> Result<Vec<Scenario>, WorldError> {
        set.validate(name).map_err(WorldError::Invalid)?;
        check(self.config.goal == Some(Goal::Target), || {
            format!(
                "scenarios.{name}: scenario sets need goal = \"target\" (each scenario has a target)"
            )
        })?;
        match (&set.list, &set.random) {
            (Some(list), _) => {
                for (i, s) in list.iter().enumerate() {
                    self.scenario_params(s).map_err(|e| in_set(name, i, e))?;
                }
                Ok(list.clone())
            }
            (None, Some(d)) => self.draw_scenarios(&format!("scenarios.{name}.random"), d, rng),
            (None, None) => unreachable!("validated"),
        }
    }

    /// Draws `d.count` scenarios from `rng` by rejection sampling. Each candidate takes
    /// four draws (start x, y, target x, y, each uniform over the region's whole
    /// millimetres) and is kept when it is *reachable*: the start and target pass the
    /// checks of [`World::scenario_params`] (on the map, start inside the vertical
    /// domain, distinct), their horizontal distance is at least `min_distance` and at
    /// most [`World::reach`] (lifespan × top speed: a drone could fly there), compared in
    /// whole millimetres squared (integers, the same on every platform). At most
    /// [`DRAW_TRIES_PER_SCENARIO`] × `count` candidates are tried; `key` names the draw
    /// in messages.
    pub fn draw_scenarios(
        &self,
        key: &str,
        d: &RandomDraw,
        rng: &mut impl Rng,
    ) -> Result<Vec<Scenario>, WorldError> {
        d.validate(key).map_err(WorldError::Invalid)?;
        let (wx, wy) = (
            f64::from(self.params.domain_x) / 1000.0,
            f64::from(self.params.domain_y) / 1000.0,
        );
        for (which, r) in [
            ("start_region", &d.start_region),
            ("target_region", &d.target_region),
        ] {
            check(
                r[0] >= 0.0
                    && r[1] >= 0.0
                    && mm(r[2]) <= self.params.domain_x
                    && mm(r[3]) <= self.params.domain_y,
                || {
                    format!(
                        "{key} {which} = {} lies off the map: positions are metres from its south-west corner, within [0, {wx}] × [0, {wy}]",
                        shown_region(r)
                    )
                },
            )?;
        }
        let reach = self.reach();
        check(d.min_distance <= reach, || {
            format!(
                "{key} min_distance = {} m is beyond the drone's reach of {reach} m (lifespan × max_speed): no target could be reached",
                d.min_distance
            )
        })?;
        // Distances compared as integers (squared whole millimetres), so that every
        // platform keeps the same candidates.
        let (least, most) = (
            i64::from(mm(d.min_distance)).pow(2),
            i64::from(mm(reach)).pow(2),
        );
        let tries = DRAW_TRIES_PER_SCENARIO * d.count;
        let mut out = Vec::with_capacity(d.count);
        for _ in 0..tries {
            if out.len() == d.count {
                break;
            }
            let start = point_in(rng, &d.start_region);
            let target = point_in(rng, &d.target_region);
            let s = Scenario {
                start,
                target: Some(target),
                mover: None,
            };
            let d2 = squared_mm(start, target);
            if d2 >= least && d2 <= most && self.scenario_params(&s).is_ok() {
                out.push(s);
            }
        }
        check(out.len() == d.count, || {
            format!(
                "{key} drew only {} of {} scenarios in {tries} tries: its regions hold too few start and target pairs at least {} m apart within the drone's reach of {reach} m",
                out.len(),
                d.count,
                d.min_distance
            )
        })?;
        Ok(out)
    }
}

/// The squared horizontal distance from `a` to `b` (metres, on the millimetre grid), in
/// square millimetres.
fn squared_mm(a: [f64; 2], b: [f64; 2]) -> i64 {
    let dx = i64::from(mm(b[0]) - mm(a[0]));
    let dy = i64::from(mm(b[1]) - mm(a[1]));
    dx * dx + dy * dy
}

/// Error `e` of scenario `i` (from 0) of set `name`, named.
fn in_set(name: &str, i: usize, e: WorldError) -> WorldError {
    let what = match e {
        WorldError::Invalid(m) => m,
        other => other.to_string(),
    };
    WorldError::Invalid(format!("scenarios.{name}.list[{i}]: {what}"))
}
