//! Lowering a scenario to flight: [`World::build`] resolves the config, loads the
//! landscape (`maps`), and turns metres and degrees into the integer
//! [`FlightParams`] the CPU reference and the shader share, with the heights in
//! millimetres and the shared lookup tables.

use std::sync::atomic::{AtomicU64, Ordering};

use super::maps::{self, Loaded, MapInfo};
use super::schema::{check, check_map_keys, check_range, Goal, ScenarioConfig};
use super::weights::Weights;
use super::world::World;
use crate::layout::FlightParams;
use crate::sim::drone::height_at;
use crate::sim::fixed::{wrap_deg, Tables};
use crate::world::error::WorldError;
use crate::world::landscape::{Heightfield, Source};

static NEXT_WORLD_ID: AtomicU64 = AtomicU64::new(1);

/// Metres as whole millimetres.
pub(super) fn mm(metres: f64) -> i32 {
    (metres * 1000.0).round() as i32
}

impl World {
    /// Builds the world of a scenario. `constraints` is the algorithm's default for
    /// `physical_constraints`: collision damage on (GEP) or off (clonal selection's
    /// lymphocytes fly through the terrain).
    pub fn build(
        cfg: &ScenarioConfig,
        constraints: bool,
        weights: Weights,
    ) -> Result<World, WorldError> {
        let source = Source::parse(&cfg.landscape)?;
        check_map_keys(cfg, &source)?;
        let mut cfg = cfg.resolved()?;
        let constraints = *cfg.physical_constraints.get_or_insert(constraints);
        let offset = cfg.height_offset.unwrap_or(0.0);
        let Loaded {
            field,
            scale,
            extent,
            map,
        } = maps::load(&mut cfg, &source)?;
        Self::from_field(
            cfg,
            source,
            &field,
            (scale, offset),
            extent,
            map,
            constraints,
            weights,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn from_field(
        mut cfg: ScenarioConfig,
        source: Source,
        field: &Heightfield,
        (scale, offset): (f64, f64),
        extent: [f64; 2],
        map: Option<MapInfo>,
        constraints: bool,
        weights: Weights,
    ) -> Result<World, WorldError> {
        for (name, w) in [
            ("dWeight", weights.distance),
            ("hWeight", weights.health),
            ("pWeight", weights.power),
            ("cWeight", weights.cycles),
        ] {
            check_range(name, w, 0.0, 1e6)?;
        }
        check_range("vertical_scale", scale, -1e6, 1e6)?;
        check_range("height_offset", offset, -1e5, 1e5)?;
        check_range("extent x", extent[0], 0.001, 1e6)?;
        check_range("extent y", extent[1], 0.001, 1e6)?;
        let cell_x = mm(extent[0] / (field.w - 1) as f64).max(1);
        let cell_y = mm(extent[1] / (field.h - 1) as f64).max(1);
        let domain_x = cell_x * (field.w as i32 - 1);
        let domain_y = cell_y * (field.h as i32 - 1);

        let mut heights = Vec::with_capacity(field.samples.len());
        for (i, s) in field.samples.iter().enumerate() {
            let m = offset + s * scale;
            if !m.is_finite() || m.abs() > 100_000.0 {
                return Err(WorldError::Invalid(format!(
                    "height {m} m at column {}, row {} (from the south-west corner) is beyond ±100 km",
                    i % field.w,
                    i / field.w
                )));
            }
            heights.push(mm(m));
        }
        let min_height = *heights.iter().min().expect("at least 2×2");
        let max_height = *heights.iter().max().expect("at least 2×2");

        cfg.check_ranges()?;

        let mut p = FlightParams {
            grid_w: field.w as u32,
            grid_h: field.h as u32,
            cell_x,
            cell_y,
            domain_x,
            domain_y,
            domain_z_min: min_height - mm(cfg.vertical_margin),
            domain_z_max: max_height + mm(cfg.vertical_margin),
            lifespan: cfg.lifespan,
            ..FlightParams::default()
        };
        p.start_heading = wrap_deg(cfg.start_heading);
        p.v_max = mm(cfg.max_speed);
        p.accel_step = mm(cfg.acceleration);
        p.turn_step = cfg.turn_step;
        p.ascent_step = mm(cfg.ascent_step);
        p.ascent_max = mm(cfg.max_ascent);
        p.power_start = mm(cfg.power);
        p.power_idle = mm(cfg.power_idle);
        p.power_per_speed = mm(cfg.power_per_speed);
        p.power_per_climb = mm(cfg.power_per_climb);
        p.constraints = u32::from(constraints);
        p.damage_base = mm(cfg.collision_damage);
        p.damage_per_speed = mm(cfg.collision_damage_per_speed);
        place(&mut cfg, &mut p, &heights)?;
        Ok(World {
            id: next_world_id(),
            config: cfg,
            source,
            params: p,
            heights: heights.into(),
            tables: Tables::new(),
            weights,
            min_height,
            max_height,
            map,
        })
    }
}

/// A new world id ([`World::id`]).
pub(super) fn next_world_id() -> u64 {
    NEXT_WORLD_ID.fetch_add(1, Ordering::Relaxed)
}

/// Places the scenario's start, target and moving object in `p`, whose domain and grid
/// are set, over `heights`, and checks them: the start and target inside the domain, the
/// start inside the vertical domain, a target for goal `target`, the mover's ranges. The
/// one place these are lowered and checked, for the world's own scenario
/// ([`World::build`]) and for each member of a scenario set ([`World::with_scenario`]).
pub(super) fn place(
    cfg: &mut ScenarioConfig,
    p: &mut FlightParams,
    heights: &[i32],
) -> Result<(), WorldError> {
    let (domain_x, domain_y) = (p.domain_x, p.domain_y);
    let in_domain = |name: &str, p: [f64; 2]| -> Result<(i32, i32), WorldError> {
        let (x, y) = (p[0], p[1]);
        let ok = x.is_finite()
            && y.is_finite()
            && x >= 0.0
            && y >= 0.0
            && mm(x) <= domain_x
            && mm(y) <= domain_y;
        check(ok, || {
            format!(
                "{name} [{x}, {y}] lies off the map: positions are metres from its south-west corner, within [0, {}] × [0, {}]",
                f64::from(domain_x) / 1000.0,
                f64::from(domain_y) / 1000.0
            )
        })?;
        Ok((mm(x), mm(y)))
    };

    let start = *cfg
        .start
        .get_or_insert([f64::from(domain_x) * 0.0002, f64::from(domain_y) * 0.0002]);
    let (sx, sy) = in_domain("start", start)?;
    p.start_x = sx;
    p.start_y = sy;
    p.start_z = height_at(p, heights, sx, sy) + mm(cfg.start_altitude);
    check(
        p.start_z >= p.domain_z_min && p.start_z <= p.domain_z_max,
        || "start_altitude puts the start outside the vertical domain".into(),
    )?;
    let goal = cfg.goal.expect("resolved");
    if let Some(t) = cfg.target {
        let (tx, ty) = in_domain("target", t)?;
        p.heat_present = 1;
        p.heat_x = tx;
        p.heat_y = ty;
        p.heat_z = height_at(p, heights, tx, ty) + mm(cfg.target_altitude);
        p.heat_range = mm(cfg.heat_range);
    } else {
        check(goal != Goal::Target, || {
            "goal = \"target\" needs a target [x, y]".into()
        })?;
    }
    p.goal = goal.code();
    p.reach = if goal == Goal::Target {
        mm(cfg.reach)
    } else {
        0
    };
    if let Some(m) = &cfg.mover {
        m.check()?;
        p.move_present = 1;
        p.move_cx = mm(m.center[0]);
        p.move_cy = mm(m.center[1]);
        p.move_radius = mm(m.radius);
        p.move_speed = m.speed;
        p.move_phase = wrap_deg(m.phase);
        p.move_height = mm(m.height);
        p.move_range = mm(cfg.movement_range);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_world_resolves() {
        let w = World::build(&ScenarioConfig::default(), true, Weights::default()).unwrap();
        assert_eq!(w.params.grid_w, 257);
        assert_eq!(w.params.cell_x, 4000);
        assert_eq!(w.params.domain_x, 1_024_000);
        assert_eq!(w.config.goal, Some(Goal::Target));
        assert_eq!(w.params.heat_present, 1);
        assert_eq!(w.params.move_present, 1);
        assert_eq!(w.params.start_x, 250_000);
        assert_eq!(w.params.start_z, w.ground(250_000, 250_000) + 15_000);
        // Resolving twice changes nothing.
        let again = w.config.resolved().unwrap();
        assert_eq!(again, w.config);
    }

    #[test]
    fn invalid_settings_are_named() {
        let cases: Vec<(ScenarioConfig, &str)> = vec![
            (
                ScenarioConfig {
                    lifespan: 0,
                    ..Default::default()
                },
                "lifespan",
            ),
            (
                ScenarioConfig {
                    start: Some([2000.0, 10.0]),
                    ..Default::default()
                },
                "start",
            ),
            (
                ScenarioConfig {
                    heat_range: 5000.0,
                    ..Default::default()
                },
                "heat_range",
            ),
            (
                ScenarioConfig {
                    landscape: "ackley".into(),
                    goal: Some(Goal::Target),
                    ..Default::default()
                },
                "needs a target",
            ),
            (
                ScenarioConfig {
                    max_speed: f64::NAN,
                    ..Default::default()
                },
                "max_speed",
            ),
        ];
        for (cfg, needle) in cases {
            let e = World::build(&cfg, true, Weights::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{e}");
        }
    }

    fn map(name: &str) -> String {
        format!("{}/fixtures/maps/{name}", env!("CARGO_MANIFEST_DIR"))
    }

    #[test]
    fn png_and_csv_maps_take_metres_and_cell_sizes() {
        // basin.csv: 17 × 11 values; heights = 5 + 2 × value, 10 m between centres.
        let plain = World::build(
            &ScenarioConfig {
                landscape: map("basin.csv"),
                ..Default::default()
            },
            true,
            Weights::default(),
        )
        .unwrap();
        let cfg = ScenarioConfig {
            landscape: map("basin.csv"),
            cell_size: Some(10.0),
            height_scale: Some(2.0),
            height_offset: Some(5.0),
            ..Default::default()
        };
        let w = World::build(&cfg, true, Weights::default()).unwrap();
        assert_eq!((w.params.cell_x, w.params.cell_y), (10_000, 10_000));
        assert_eq!((w.params.domain_x, w.params.domain_y), (160_000, 100_000));
        for (a, b) in w.heights.iter().zip(plain.heights.iter()) {
            assert_eq!(*a, 5000 + 2 * b);
        }
        // The resolved scenario (as a run writes it) builds the same world.
        let again = World::build(&w.config, true, Weights::default()).unwrap();
        assert_eq!(again.params, w.params);
        assert_eq!(again.heights, w.heights);
        // A 16-bit PNG of grey levels: height_scale 1 gives the grey values as metres.
        let png = World::build(
            &ScenarioConfig {
                landscape: map("dunes16.png"),
                height_scale: Some(1.0),
                ..Default::default()
            },
            true,
            Weights::default(),
        )
        .unwrap();
        assert_eq!((png.min_height, png.max_height), (9_830_000, 54_410_000));
        assert_eq!(png.params.cell_x, 1000);
    }

    #[test]
    fn contradictory_map_keys_are_refused() {
        for (cfg, needle) in [
            (
                ScenarioConfig {
                    landscape: map("basin.csv"),
                    extent: Some([10.0, 10.0]),
                    cell_size: Some(1.0),
                    ..Default::default()
                },
                "extent and cell_size contradict",
            ),
            (
                ScenarioConfig {
                    landscape: map("hills8.png"),
                    vertical_scale: Some(10.0),
                    height_scale: Some(1.0),
                    ..Default::default()
                },
                "vertical_scale and height_scale contradict",
            ),
            (
                ScenarioConfig {
                    landscape: "ackley".into(),
                    cell_size: Some(1.0),
                    ..Default::default()
                },
                "cell_size applies to map files",
            ),
        ] {
            let e = World::build(&cfg, true, Weights::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
