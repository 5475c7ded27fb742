//! `immunooptidrone fly`: flies evolved controllers again, on their run's map or another,
//! and reports each flight: its fitness and components, how and where it ended; its path
//! cycle by cycle (`--trajectory`), a picture of the flights (`--picture`) and a 3-D
//! viewer of them (`--html`).

use std::cell::RefCell;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use super::out::outln;
use super::run::ScenarioArgs;
use super::verify::OnOff;
use super::CliError;
use crate::eval::backend::{Backend, BackendKind, Placement};
use crate::eval::{Evaluation, EvaluatorExt};
use crate::genome::kexpr::parse_chromosome;
use crate::genome::program::{ProgramBatch, Programs};
use crate::genome::Chromosome;
use crate::layout::*;
use crate::run::driver::end_name;
use crate::run::RunConfig;
use crate::world::drone::{DroneState, Senses};
use crate::world::World;

/// Arguments of `fly`.
#[derive(Debug, Args)]
pub struct FlyArgs {
    /// The config whose scenario and weights to fly in (a run's `config.toml` gives its
    /// fitness exactly); default: the default experiment's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The head length (hLength); default: the config's. Required without `--config`.
    #[arg(long)]
    pub head: Option<usize>,
    /// The landscape, overriding the config's: a built-in name or a .tif (GeoTIFF),
    /// .png or .csv file.
    #[arg(long)]
    pub landscape: Option<String>,
    /// The start, target and goal, overriding the config's.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Physical constraints (collision damage): sets `[scenario] physical_constraints`;
    /// default: the config's, else as its algorithm flies (on for GEP, off for clonal
    /// selection and CLONALG).
    #[arg(long, value_enum)]
    pub constraints: Option<OnOff>,
    /// Where to evaluate: `auto`, a hardware GPU if there is one (falling back to the CPU,
    /// with a warning, if it fails mid-run), else the CPU; `cpu`, the reference; `gpu`, a
    /// hardware GPU (an error without one); `software`, the shader on a CPU adapter
    /// (lavapipe, llvmpipe). Every backend gives the same results.
    /// The trajectory, picture and viewer always come from the CPU reference.
    #[arg(long, value_parser = super::named::<BackendKind>(), default_value = "auto")]
    pub backend: BackendKind,
    /// Print `{"drones": [{"fitness", "components", "end", "position"}, …]}`.
    #[arg(long)]
    pub json: bool,
    /// Write every drone's path, one row per drone per cycle (cycle 0 is the start).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
    /// Draw the flights on the map, with their altitude profiles under it.
    #[arg(long, value_name = "FILE.png")]
    pub picture: Option<PathBuf>,
    /// Write every gene's turn, one row per drone, cycle and gene: the sensors it read
    /// (integer units) and the actions it chose.
    #[arg(long, value_name = "FILE.csv")]
    pub gene_trace: Option<PathBuf>,
    /// Write the flights as a 3-D viewer: one self-contained HTML page (plotly.js
    /// embedded) of the terrain, the start, the target, the ceiling and every flight.
    #[arg(long, value_name = "FILE.html")]
    pub html: Option<PathBuf>,
    /// The format of `--picture`, `png` or `svg`; default: the picture's extension
    /// (`.svg`, else PNG).
    #[arg(long, value_parser = super::named::<crate::plot::Format>())]
    pub format: Option<crate::plot::Format>,
    /// A K-expression, or a file of one per line (`best.kexpr`, `top.kexpr`).
    #[arg(value_name = "KEXPR_OR_FILE")]
    pub chromosomes: String,
}

/// One drone's flight, as `--json` prints it.
#[derive(Debug, serde::Serialize)]
struct FlightReport {
    fitness: f64,
    components: crate::world::Components,
    end: &'static str,
    position: [f64; 3],
}

/// The header of `--trajectory`.
pub const TRAJECTORY_HEADER: &str =
    "drone,cycle,x,y,z,heading,speed,power,integrity,actions,ground,above_ground";

/// The name of the action of terminal `op` in a true or false position, if it did
/// anything that cycle.
fn action_name(op: u32, truth: bool, sn: &Senses) -> Option<&'static str> {
    Some(match (op, truth) {
        (OP_L, true) => "ascend",
        (OP_L, false) => "descend",
        (OP_F, true) => "rotate left",
        (OP_F, false) => "rotate right",
        (OP_K, true) => "accelerate",
        (OP_K, false) => "decelerate",
        (OP_GT | OP_IT, true) if sn.heat_found => "face the heat source",
        (OP_H | OP_J, true) if sn.move_found => "face the moving object",
        _ => return None,
    })
}

/// One cycle of a flight: the state after it and the actions taken during it.
struct Cycle {
    state: DroneState,
    actions: Vec<&'static str>,
}

/// Flies one chromosome on the CPU reference, recording every cycle's state and actions.
fn trace_actions(world: &World, c: &Chromosome) -> (DroneState, Vec<Cycle>) {
    let batch = ProgramBatch::new(c.shape(), std::slice::from_ref(c));
    let mut cycles = vec![Cycle {
        state: crate::world::drone::start_drone(&world.params),
        actions: Vec::new(),
    }];
    // Actions gather during a cycle; the step closes it.
    let pending: RefCell<Vec<&'static str>> = RefCell::new(Vec::new());
    let mut on_act = |op: u32, truth: bool, sn: &Senses| {
        if let Some(a) = action_name(op, truth, sn) {
            pending.borrow_mut().push(a);
        }
    };
    let mut on_step = |s: &DroneState| {
        cycles.push(Cycle {
            state: *s,
            actions: pending.take(),
        });
    };
    let r = crate::eval::cpu::fly_observed(
        &world.params,
        &world.tables,
        &world.heights,
        batch.program(0),
        &mut on_act,
        &mut on_step,
    );
    (r, cycles)
}

/// A file's K-expressions, each with its line number (1-based).
pub(super) type KexprLines = Vec<(usize, String)>;

/// The K-expressions a file named by `spec` holds (blank lines and `#` comments skipped),
/// or `None` when `spec` is a K-expression itself. A directory, or a missing file named
/// like a path, is refused in one line.
pub(super) fn kexpr_file(spec: &str) -> Result<Option<(&Path, KexprLines)>, CliError> {
    let path = Path::new(spec);
    if path.is_dir() {
        return Err(CliError::new(format!(
            "{spec} is a directory, not a K-expression or a file of them (a run's best.kexpr or top.kexpr, say)"
        )));
    }
    if !path.is_file() {
        // No K-expression holds a '/' or ends in a file extension.
        let looks_like_a_path = spec.contains('/')
            || spec.contains('\\')
            || [".kexpr", ".txt", ".csv"].iter().any(|x| spec.ends_with(x));
        if looks_like_a_path {
            return Err(CliError::new(format!("{spec}: no such file")));
        }
        return Ok(None);
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::new(format!("cannot read {}: {e}", path.display())))?;
    let lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(i, l)| (i + 1, l.trim().to_string()))
        .collect();
    Ok(Some((path, lines)))
}

fn read_chromosomes(spec: &str, head: usize) -> Result<Vec<Chromosome>, CliError> {
    let Some((path, lines)) = kexpr_file(spec)? else {
        return Ok(vec![parse_chromosome(spec.trim(), head)
            .map_err(|e| CliError::new(format!("bad K-expression: {e}")))?]);
    };
    if lines.is_empty() {
        return Err(CliError::new(format!(
            "{} holds no K-expression",
            path.display()
        )));
    }
    lines
        .iter()
        .map(|(n, line)| {
            parse_chromosome(line, head)
                .map_err(|e| CliError::new(format!("{} line {n}: {e}", path.display())))
        })
        .collect()
}

/// Runs `fly`.
pub fn fly(args: &FlyArgs) -> Result<(), CliError> {
    let mut cfg = match &args.config {
        Some(p) => RunConfig::load(p)?,
        None => RunConfig::default(),
    };
    let head = match (args.head, &args.config) {
        (Some(h), _) => h,
        (None, Some(_)) => cfg.head,
        (None, None) => {
            return Err(CliError::new(
                "give the head length with --head, or a run's config with --config",
            ))
        }
    };
    if let Some(l) = &args.landscape {
        cfg.scenario.landscape = l.clone();
        // Another map: how the config read its own map says nothing about this one.
        let s = &mut cfg.scenario;
        s.extent = None;
        s.cell_size = None;
        s.vertical_scale = None;
        s.height_scale = None;
        s.height_offset = None;
        s.mover = None;
    }
    args.scenario.apply(&mut cfg);
    if let Some(c) = args.constraints {
        cfg.scenario.physical_constraints = Some(c == OnOff::On);
    }
    let world = cfg.world()?;
    if let Some(w) = world.reach_warning() {
        eprintln!("{w}");
    }
    let chromosomes = read_chromosomes(&args.chromosomes, head)?;

    // Evaluate with the chosen backend, in groups of one shape.
    let (mut evaluator, note) = Backend::open(args.backend, Placement::default())?.into_parts();
    if let Some(n) = note {
        eprintln!("note: {n}");
    }
    let mut evals: Vec<Option<Evaluation>> = vec![None; chromosomes.len()];
    let mut shapes: Vec<_> = chromosomes.iter().map(|c| c.shape()).collect();
    shapes.dedup();
    for shape in shapes {
        let idx: Vec<usize> = (0..chromosomes.len())
            .filter(|&i| chromosomes[i].shape() == shape && evals[i].is_none())
            .collect();
        let group: Vec<Chromosome> = idx.iter().map(|&i| chromosomes[i].clone()).collect();
        for (i, e) in idx
            .iter()
            .zip(evaluator.evaluate(&world, &group).map_err(CliError::new)?)
        {
            evals[*i] = Some(e);
        }
    }
    let evals: Vec<Evaluation> = evals.into_iter().map(|e| e.expect("evaluated")).collect();

    let need_paths = args.trajectory.is_some() || args.picture.is_some() || args.html.is_some();
    let paths: Vec<Vec<Cycle>> = if need_paths {
        chromosomes
            .iter()
            .zip(&evals)
            .map(|(c, e)| {
                let (r, cycles) = trace_actions(&world, c);
                if r != e.result {
                    log::warn!(
                        "the CPU reference's flight differs from the {} backend's",
                        evaluator.backend()
                    );
                }
                cycles
            })
            .collect()
    } else {
        Vec::new()
    };

    if let Some(path) = &args.trajectory {
        let mut text = String::from(TRAJECTORY_HEADER);
        text.push('\n');
        let m = |v: i32| f64::from(v) / 1000.0;
        for (d, cycles) in paths.iter().enumerate() {
            for s in cycles {
                let st = &s.state;
                let ground = world.ground(st.x, st.y);
                let _ = writeln!(
                    text,
                    "{},{},{},{},{},{},{},{},{},{},{},{}",
                    d + 1,
                    st.cycles,
                    m(st.x),
                    m(st.y),
                    m(st.z),
                    st.heading,
                    m(st.velocity),
                    m(st.power),
                    m(st.integrity),
                    s.actions.join(";"),
                    m(ground),
                    m(st.z - ground)
                );
            }
        }
        std::fs::write(path, text)
            .map_err(|e| CliError::new(format!("cannot write {}: {e}", path.display())))?;
    }
    if let Some(path) = &args.gene_trace {
        super::gene_trace::write(path, &world, &chromosomes)?;
    }
    // The picture and the viewer show the same flights, numbered by drone (the
    // trajectory's `drone`) and merged alike.
    let objective = crate::plot::objective(cfg.algorithm.name());
    let shown = crate::plot::marks::show(
        &world,
        objective,
        paths
            .iter()
            .zip(&evals)
            .map(|(cycles, e)| crate::plot::marks::Drone {
                fitness: e.fitness,
                states: cycles.iter().map(|c| c.state).collect(),
            })
            .collect(),
    );
    let flights = |n: usize| format!("{n} flight{}", if n == 1 { "" } else { "s" });
    if let Some(path) = &args.picture {
        let title = format!(
            "{}: {} (heights {:.0} to {:.0} m)",
            world.source.short_name(),
            flights(paths.len()),
            f64::from(world.min_height) / 1000.0,
            f64::from(world.max_height) / 1000.0
        );
        let format = args
            .format
            .unwrap_or_else(|| crate::plot::Format::of_path(path));
        let bytes = crate::plot::flight_picture(&world, &shown, &title, format)
            .map_err(|e| CliError::new(format!("cannot draw the picture: {e}")))?;
        std::fs::write(path, bytes)
            .map_err(|e| CliError::new(format!("cannot write {}: {e}", path.display())))?;
    }

    if let Some(path) = &args.html {
        let title = format!("{}: {}", world.source.short_name(), flights(paths.len()));
        let page = crate::viewer::flights_html(&world, &shown, &title)
            .map_err(|e| CliError::new(format!("cannot write the viewer: {e}")))?;
        std::fs::write(path, page)
            .map_err(|e| CliError::new(format!("cannot write {}: {e}", path.display())))?;
    }

    let reports: Vec<FlightReport> = evals
        .iter()
        .map(|e| FlightReport {
            fitness: e.fitness,
            components: e.components,
            end: end_name(e.result.end),
            position: crate::world::metres(crate::world::position_mm(&e.result)).to_array(),
        })
        .collect();
    if args.json {
        let v = serde_json::json!({ "drones": reports });
        outln!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(CliError::new)?
        );
    } else {
        let goal = world.config.goal.expect("resolved");
        outln!(
            "{} on {} ({}), goal {:?}, physical constraints {}",
            if reports.len() == 1 {
                "1 drone".to_string()
            } else {
                format!("{} drones", reports.len())
            },
            world.source.short_name(),
            evaluator.backend(),
            goal,
            if world.params.constraints != 0 {
                "on"
            } else {
                "off"
            }
        );
        for (i, (r, e)) in reports.iter().zip(&evals).enumerate() {
            outln!(
                "drone {}: fitness {:.4} = {}; ended: {} at ({:.1}, {:.1}, {:.1}) m after {} cycles",
                i + 1,
                r.fitness,
                r.components.formula(&world.weights, goal),
                r.end,
                r.position[0],
                r.position[1],
                r.position[2],
                e.result.cycles
            );
        }
    }
    Ok(())
}
