//! The scenario: which landscape, where the drones start, where the target is, the
//! drones' physics, the sensors and the goal; and [`World`], the scenario resolved into
//! the integers the evaluators read.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use super::drone::height_at;
use super::fixed::Tables;
use super::functions::Builtin;
use super::landscape::{self, Heightfield, Source};
use super::{Weights, WorldError};
use crate::layout::{self, FlightParams, GOAL_HIGHEST, GOAL_LOWEST, GOAL_TARGET};

/// What the distance term of equation 4 measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Goal {
    /// Distance to the fixed target (search and rescue; the paper's experiments).
    Target,
    /// Height gap to the landscape's highest point (function maximisation).
    Highest,
    /// Height gap to the landscape's lowest point (function minimisation).
    Lowest,
}

impl Goal {
    /// What the distance term measures, for printouts: `m from the target` and so on.
    pub fn distance_words(self) -> &'static str {
        match self {
            Goal::Target => "m from the target",
            Goal::Highest => "m below the highest point",
            Goal::Lowest => "m above the lowest point",
        }
    }

    fn code(self) -> u32 {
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
    /// Samples per side of a built-in landscape's grid.
    pub resolution: usize,
    /// Start position `[x, y]`, metres.
    pub start: Option<[f64; 2]>,
    /// Start altitude above the ground, metres.
    pub start_altitude: f64,
    /// Start heading, whole degrees counter-clockwise from +x.
    pub start_heading: i32,
    /// Target (the heat source) `[x, y]`, metres; none for pure function optimisation.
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
fn check_map_keys(cfg: &ScenarioConfig, source: &Source) -> Result<(), WorldError> {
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

impl MapInfo {
    fn plain(f: &Heightfield) -> MapInfo {
        MapInfo {
            file_size: [f.w, f.h],
            nodata: 0,
            crs: None,
            origin: None,
            geographic: false,
            heights: None,
        }
    }
}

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
    /// Heights in millimetres, `iy · w + ix`.
    pub heights: Vec<i32>,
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

/// What a map file held beyond its heights.
#[derive(Clone, Debug, PartialEq)]
pub struct MapInfo {
    /// The file's grid `[w, h]`, before any resampling.
    pub file_size: [usize; 2],
    /// Cells that held nodata and were filled from their neighbours.
    pub nodata: usize,
    /// The CRS as the file names it.
    pub crs: Option<String>,
    /// The CRS coordinates of the map's origin corner (the south-west sample's centre).
    pub origin: Option<[f64; 2]>,
    /// Whether the CRS is geographic (degrees converted to metres).
    pub geographic: bool,
    /// The scale, offset and vertical unit applied to a GeoTIFF's samples.
    pub heights: Option<super::geotiff::Heights>,
}

static NEXT_WORLD_ID: AtomicU64 = AtomicU64::new(1);

fn mm(metres: f64) -> i32 {
    (metres * 1000.0).round() as i32
}

fn check(ok: bool, msg: impl FnOnce() -> String) -> Result<(), WorldError> {
    if ok {
        Ok(())
    } else {
        Err(WorldError::Invalid(msg()))
    }
}

fn check_range(name: &str, v: f64, lo: f64, hi: f64) -> Result<(), WorldError> {
    check(v.is_finite() && v >= lo && v <= hi, || {
        format!("{name} = {v} is out of range: it must be between {lo} and {hi}")
    })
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
        if let Some(m) = cfg.max_side {
            check(
                (landscape::MIN_GRID_SIDE..=landscape::MAX_GRID_SIDE).contains(&m),
                || {
                    format!(
                        "max_side = {m} is out of range: it must be {} to {}",
                        landscape::MIN_GRID_SIDE,
                        landscape::MAX_GRID_SIDE
                    )
                },
            )?;
        }
        let limit = if cfg.max_side.is_some() {
            landscape::MAX_SOURCE_SIDE
        } else {
            landscape::MAX_GRID_SIDE
        };
        let read = |p: &std::path::Path| std::fs::read(p).map_err(|e| WorldError::io(p, e));
        let bad = |p: &std::path::Path| {
            let path = p.to_path_buf();
            move |problem: String| WorldError::Heightmap { path, problem }
        };
        let offset = cfg.height_offset.unwrap_or(0.0);
        // The samples, metres per sample unit, and metres between sample centres.
        let (field, scale, cell, map) = match &source {
            Source::Builtin(b) => (
                landscape::sample_builtin(*b, cfg.resolution)?,
                cfg.vertical_scale.expect("resolved"),
                None,
                None,
            ),
            Source::Png(p) => {
                let (f, full) = landscape::parse_png_raw(&read(p)?, limit).map_err(bad(p))?;
                let scale = match cfg.height_scale {
                    Some(s) => s,
                    None => cfg.vertical_scale.expect("resolved") / full,
                };
                let info = MapInfo::plain(&f);
                (f, scale, None, Some(info))
            }
            Source::Csv(p) => {
                let f = landscape::parse_csv_limited(&read(p)?, limit).map_err(bad(p))?;
                let scale = cfg.height_scale.or(cfg.vertical_scale).expect("resolved");
                let info = MapInfo::plain(&f);
                (f, scale, None, Some(info))
            }
            Source::GeoTiff(p) => {
                let hint = if cfg.max_side.is_none() {
                    landscape::RESAMPLE_HINT
                } else {
                    ""
                };
                let r = super::geotiff::parse_geotiff(&read(p)?, limit, hint).map_err(bad(p))?;
                let info = MapInfo {
                    file_size: [r.field.w, r.field.h],
                    nodata: r.nodata,
                    crs: r.georef.crs.clone(),
                    origin: Some(r.georef.origin),
                    geographic: r.georef.geographic,
                    heights: Some(r.heights.clone()),
                };
                (r.field, 1.0, Some(r.georef.cell), Some(info))
            }
        };
        let cell = cell.or(cfg.cell_size.map(|c| [c, c]));
        if let Some(c) = cell {
            check_range("cell_size", c[0], 0.001, 1e5)?;
            check_range("cell_size", c[1], 0.001, 1e5)?;
        }
        // The extent: the config's, or the cells', or one metre per sample.
        let extent = match (cfg.extent, cell) {
            (Some(e), _) => e,
            (None, Some(c)) => [c[0] * (field.w - 1) as f64, c[1] * (field.h - 1) as f64],
            (None, None) => *cfg
                .extent
                .insert([(field.w - 1) as f64, (field.h - 1) as f64]),
        };
        let field = match cfg.max_side {
            Some(m) if field.w > m || field.h > m => {
                let r = landscape::resample(&field, m);
                log::warn!(
                    "{source}: the map's {} × {} samples are resampled to {} × {} (max_side = {m})",
                    field.w,
                    field.h,
                    r.w,
                    r.h
                );
                r
            }
            _ => field,
        };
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

        check_range("vertical_margin", cfg.vertical_margin, 0.0, 100_000.0)?;
        check(cfg.lifespan >= 1 && cfg.lifespan <= MAX_LIFESPAN, || {
            format!(
                "lifespan {} is out of range: it must be 1 to {MAX_LIFESPAN} control cycles",
                cfg.lifespan
            )
        })?;
        check_range("max_speed", cfg.max_speed, 0.0, 100.0)?;
        check_range("acceleration", cfg.acceleration, 0.0, 100.0)?;
        check(cfg.turn_step >= 0 && cfg.turn_step <= 180, || {
            format!("turn_step {} must be 0 to 180 degrees", cfg.turn_step)
        })?;
        check_range("ascent_step", cfg.ascent_step, 0.0, 100.0)?;
        check_range("max_ascent", cfg.max_ascent, 0.0, 100.0)?;
        check_range("power", cfg.power, 0.001, 1_000_000.0)?;
        check_range("power_idle", cfg.power_idle, 0.0, 1000.0)?;
        check_range("power_per_speed", cfg.power_per_speed, 0.0, 20.0)?;
        check_range("power_per_climb", cfg.power_per_climb, 0.0, 20.0)?;
        check_range("collision_damage", cfg.collision_damage, 0.0, 100.0)?;
        check_range(
            "collision_damage_per_speed",
            cfg.collision_damage_per_speed,
            0.0,
            10.0,
        )?;
        let max_range = f64::from(layout::MAX_SENSOR_RANGE_MM) / 1000.0;
        check_range("heat_range", cfg.heat_range, 0.0, max_range)?;
        check_range("movement_range", cfg.movement_range, 0.0, max_range)?;
        check_range("reach", cfg.reach, 0.0, max_range)?;
        check_range("start_altitude", cfg.start_altitude, -100_000.0, 100_000.0)?;
        check_range(
            "target_altitude",
            cfg.target_altitude,
            -100_000.0,
            100_000.0,
        )?;
        check(
            cfg.start_heading >= -360 && cfg.start_heading <= 360,
            || {
                format!(
                    "start_heading {} must be -360 to 360 degrees",
                    cfg.start_heading
                )
            },
        )?;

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
        let start = *cfg
            .start
            .get_or_insert([f64::from(domain_x) * 0.0002, f64::from(domain_y) * 0.0002]);
        let (sx, sy) = in_domain("start", start)?;
        p.start_x = sx;
        p.start_y = sy;
        p.start_z = height_at(&p, &heights, sx, sy) + mm(cfg.start_altitude);
        check(
            p.start_z >= p.domain_z_min && p.start_z <= p.domain_z_max,
            || "start_altitude puts the start outside the vertical domain".into(),
        )?;
        p.start_heading = super::fixed::wrap_deg(cfg.start_heading);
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

        let goal = cfg.goal.expect("resolved");
        if let Some(t) = cfg.target {
            let (tx, ty) = in_domain("target", t)?;
            p.heat_present = 1;
            p.heat_x = tx;
            p.heat_y = ty;
            p.heat_z = height_at(&p, &heights, tx, ty) + mm(cfg.target_altitude);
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
            check_range("mover radius", m.radius, 0.0, 2000.0)?;
            check_range("mover center x", m.center[0], -1e6, 1e6)?;
            check_range("mover center y", m.center[1], -1e6, 1e6)?;
            check_range("mover height", m.height, -100_000.0, 100_000.0)?;
            check(m.speed.abs() <= 360 && m.phase.abs() <= 360, || {
                "mover speed and phase must be -360 to 360 degrees".into()
            })?;
            p.move_present = 1;
            p.move_cx = mm(m.center[0]);
            p.move_cy = mm(m.center[1]);
            p.move_radius = mm(m.radius);
            p.move_speed = m.speed;
            p.move_phase = super::fixed::wrap_deg(m.phase);
            p.move_height = mm(m.height);
            p.move_range = mm(cfg.movement_range);
        }
        Ok(World {
            id: NEXT_WORLD_ID.fetch_add(1, Ordering::Relaxed),
            config: cfg,
            source,
            params: p,
            heights,
            tables: Tables::new(),
            weights,
            min_height,
            max_height,
            map,
        })
    }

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
        for (a, b) in w.heights.iter().zip(&plain.heights) {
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
