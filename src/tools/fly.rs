//! Flying controllers again (`immunooptidrone fly`), as a library call: the scenario a
//! run's config and the caller's overrides give ([`Overrides`]), the controllers read from
//! a K-expression or a file of them ([`read_controllers`]), every controller flown on a
//! backend in one call per shape ([`evaluate`]), and, from the CPU reference's flight
//! recorder ([`record`]), what the command writes: the trajectory CSV ([`trajectory_csv`]),
//! the picture and the 3-D viewer ([`Reflown::picture`], [`Reflown::html`]). The
//! trajectory's `actions` and the gene trace name a cycle's actions from the same record
//! ([`crate::eval::gene_trace::Trace::actions`]).

use std::fmt::Write as _;
use std::path::Path;

use crate::eval::gene_trace::{trace, Trace};
use crate::eval::{EvalError, Evaluation, Evaluator, EvaluatorExt};
use crate::genome::kexpr::parse_chromosome;
use crate::genome::Chromosome;
use crate::run::{RunConfig, RunError};
use crate::world::World;

/// What a caller changes in a config's scenario before flying in it.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Another landscape: a built-in name or a map file. How the config read its own map
    /// (extent, cell size, vertical scale, height scale and offset, the moving object's
    /// path) says nothing about another one, so those keys go back to their defaults.
    pub landscape: Option<String>,
    /// Physical constraints on or off (`[scenario] physical_constraints`).
    pub constraints: Option<bool>,
}

impl Overrides {
    /// Applies the overrides to `cfg`.
    pub fn apply(&self, cfg: &mut RunConfig) {
        if let Some(l) = &self.landscape {
            let s = &mut cfg.scenario;
            s.landscape = l.clone();
            s.extent = None;
            s.cell_size = None;
            s.vertical_scale = None;
            s.height_scale = None;
            s.height_offset = None;
            s.mover = None;
        }
        if let Some(c) = self.constraints {
            cfg.scenario.physical_constraints = Some(c);
        }
    }
}

/// Why controllers could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ReadError(pub String);

/// A file's K-expressions, each with its line number (1-based).
pub type KexprLines = Vec<(usize, String)>;

/// The most bytes of a file of K-expressions read ([`kexpr_file`]): 64 MiB, a million
/// controllers of the longest genes; anything larger (`/dev/zero`, say) is refused.
pub const MAX_KEXPR_BYTES: u64 = 64 << 20;

/// All of `from` as text, `name` naming it in messages, at most [`MAX_KEXPR_BYTES`].
fn read_capped(from: impl std::io::Read, name: &str) -> Result<String, ReadError> {
    use std::io::Read as _;
    let mut text = String::new();
    from.take(MAX_KEXPR_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| ReadError(format!("cannot read {name}: {e}")))?;
    if text.len() as u64 > MAX_KEXPR_BYTES {
        return Err(ReadError(format!(
            "{name} is larger than {} MiB, which no file of K-expressions is",
            MAX_KEXPR_BYTES >> 20
        )));
    }
    Ok(text)
}

/// The K-expressions a file named by `spec` holds (blank lines and `#` comments skipped),
/// with the name messages give it, or `None` when `spec` is a K-expression itself. `-`
/// is standard input; pipes, FIFOs and devices (`/dev/stdin`, `/dev/fd/N`) are read as
/// files are. A directory, or a missing file named like a path, is refused in one line.
pub fn kexpr_file(spec: &str) -> Result<Option<(String, KexprLines)>, ReadError> {
    let (name, text) = if spec == "-" {
        let name = "standard input".to_string();
        let text = read_capped(std::io::stdin().lock(), &name)?;
        (name, text)
    } else {
        let path = Path::new(spec);
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(ReadError(format!(
                    "{spec} is a directory, not a K-expression or a file of them (a run's best.kexpr or top.kexpr, say)"
                )))
            }
            Ok(_) => {
                let name = path.display().to_string();
                let file = std::fs::File::open(path)
                    .map_err(|e| ReadError(format!("cannot read {name}: {e}")))?;
                let text = read_capped(file, &name)?;
                (name, text)
            }
            Err(_) => {
                // No K-expression holds a '/' or ends in a file extension.
                let looks_like_a_path = spec.contains('/')
                    || spec.contains('\\')
                    || [".kexpr", ".txt", ".csv"].iter().any(|x| spec.ends_with(x));
                if looks_like_a_path {
                    return Err(ReadError(format!("{spec}: no such file")));
                }
                return Ok(None);
            }
        }
    };
    let lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(i, l)| (i + 1, l.trim().to_string()))
        .collect();
    Ok(Some((name, lines)))
}

/// The controllers `spec` names, with heads of `head`: a K-expression, or a file of one
/// per line ([`kexpr_file`]). Every bad line is refused with its file and line number.
pub fn read_controllers(spec: &str, head: usize) -> Result<Vec<Chromosome>, ReadError> {
    let Some((name, lines)) = kexpr_file(spec)? else {
        return Ok(vec![parse_chromosome(spec.trim(), head)
            .map_err(|e| ReadError(format!("bad K-expression: {e}")))?]);
    };
    if lines.is_empty() {
        return Err(ReadError(format!("{name} holds no K-expression")));
    }
    lines
        .iter()
        .map(|(n, line)| {
            parse_chromosome(line, head).map_err(|e| ReadError(format!("{name} line {n}: {e}")))
        })
        .collect()
}

/// Flies and scores every controller in `world` on `evaluator`, one call per shape (in
/// the order the shapes first appear); the evaluations come in the controllers' order.
pub fn evaluate(
    evaluator: &mut dyn Evaluator,
    world: &World,
    controllers: &[Chromosome],
) -> Result<Vec<Evaluation>, EvalError> {
    let mut evals: Vec<Option<Evaluation>> = vec![None; controllers.len()];
    let mut shapes: Vec<_> = controllers.iter().map(Chromosome::shape).collect();
    shapes.dedup();
    for shape in shapes {
        let idx: Vec<usize> = (0..controllers.len())
            .filter(|&i| controllers[i].shape() == shape && evals[i].is_none())
            .collect();
        let group: Vec<Chromosome> = idx.iter().map(|&i| controllers[i].clone()).collect();
        for (&i, e) in idx.iter().zip(evaluator.evaluate(world, &group)?) {
            evals[i] = Some(e);
        }
    }
    Ok(evals
        .into_iter()
        .map(|e| e.expect("every controller has a shape"))
        .collect())
}

/// Every controller's flight recorded on the CPU reference ([`trace`]), in order.
pub fn record(world: &World, controllers: &[Chromosome]) -> Vec<Trace> {
    controllers.iter().map(|c| trace(world, c)).collect()
}

/// The header of the trajectory CSV ([`trajectory_csv`]).
pub const TRAJECTORY_HEADER: &str =
    "drone,cycle,x,y,z,heading,speed,power,integrity,actions,ground,above_ground";

/// The trajectory CSV of recorded flights: one row per drone (1-based) and cycle (0 is
/// the start), in metres, with the actions chosen during the cycle separated by `;`.
pub fn trajectory_csv(world: &World, traces: &[Trace]) -> String {
    let mut text = String::from(TRAJECTORY_HEADER);
    text.push('\n');
    let m = |v: i32| f64::from(v) / 1000.0;
    for (d, t) in traces.iter().enumerate() {
        for st in &t.states {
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
                t.actions(st.cycles).join(";"),
                m(ground),
                m(st.z - ground)
            );
        }
    }
    text
}

/// One drone's flight as `fly` reports it (`--json` prints every field but `cycles`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FlightReport {
    /// Equation 4.
    pub fitness: f64,
    /// Its components.
    pub components: crate::world::Components,
    /// How the flight ended.
    pub end: &'static str,
    /// Where, in metres.
    pub position: [f64; 3],
    /// After how many control cycles.
    #[serde(skip)]
    pub cycles: u32,
}

/// Controllers flown again: the world, their evaluations on the backend and, where asked
/// for, their flights as the CPU reference recorded them.
#[derive(Debug)]
pub struct Reflown {
    /// The world they flew in.
    pub world: World,
    /// The config's algorithm's objective word (`fitness` or `affinity`), for legends.
    pub objective: &'static str,
    /// Each controller's evaluation, on the backend.
    pub evaluations: Vec<Evaluation>,
    /// Each controller's recorded flight (empty when not recorded).
    pub traces: Vec<Trace>,
}

impl Reflown {
    /// Flies `controllers` in `cfg`'s world on `evaluator`, recording their flights on the
    /// CPU reference too when `record_paths`. With `run`, the run directory the config
    /// came from and whether a changed map is allowed, the map is first checked against
    /// the one the run flew over ([`crate::persist::ending::check_landscape`]): refused
    /// where it changed, unless allowed. Returns the flights and the warning for the user
    /// when a changed map was allowed. A recorded flight whose end differs from the
    /// backend's (a twin out of step) is logged (`log::warn!`).
    pub fn fly(
        cfg: &RunConfig,
        controllers: &[Chromosome],
        evaluator: &mut dyn Evaluator,
        record_paths: bool,
        run: Option<(&Path, bool)>,
    ) -> Result<(Reflown, Option<String>), RunError> {
        let world = cfg.world()?;
        let warning = match run {
            Some((dir, allow)) => crate::persist::ending::check_landscape(dir, &world, allow)
                .map_err(RunError::Other)?,
            None => None,
        };
        let evaluations = evaluate(evaluator, &world, controllers)?;
        let traces = if record_paths {
            record(&world, controllers)
        } else {
            Vec::new()
        };
        let differs = traces
            .iter()
            .zip(&evaluations)
            .any(|(t, e)| t.result != e.result);
        if differs {
            log::warn!(
                "the CPU reference's flight differs from the {} backend's",
                evaluator.backend()
            );
        }
        let objective = crate::plot::objective(cfg.algorithm.name());
        Ok((
            Reflown {
                world,
                objective,
                evaluations,
                traces,
            },
            warning,
        ))
    }

    /// Each controller's flight as `fly` reports it.
    pub fn reports(&self) -> Vec<FlightReport> {
        self.evaluations
            .iter()
            .map(|e| FlightReport {
                fitness: e.fitness,
                components: e.components,
                end: crate::run::driver::end_name(e.result.end),
                position: crate::world::metres(crate::world::position_mm(&e.result)).to_array(),
                cycles: e.result.cycles,
            })
            .collect()
    }

    /// The recorded flights as the picture and the viewer show them, numbered by drone
    /// (the trajectory's `drone`) and merged alike.
    fn shown(&self) -> Vec<crate::plot::marks::Shown> {
        crate::plot::marks::show(
            &self.world,
            self.objective,
            self.traces
                .iter()
                .zip(&self.evaluations)
                .map(|(t, e)| crate::plot::marks::Drone {
                    fitness: e.fitness,
                    states: t.states.clone(),
                })
                .collect(),
        )
    }

    /// "N flight(s)".
    fn flights(&self) -> String {
        let n = self.traces.len();
        format!("{n} flight{}", if n == 1 { "" } else { "s" })
    }

    /// The picture of the recorded flights on the map, with their altitude profiles.
    pub fn picture(&self, format: crate::plot::Format) -> Result<Vec<u8>, String> {
        let w = &self.world;
        let title = format!(
            "{}: {} (heights {:.0} to {:.0} m)",
            w.source.short_name(),
            self.flights(),
            f64::from(w.min_height) / 1000.0,
            f64::from(w.max_height) / 1000.0
        );
        crate::plot::flight_picture(w, &self.shown(), &title, format)
            .map_err(|e| format!("cannot draw the picture: {e}"))
    }

    /// The 3-D viewer page of the recorded flights.
    pub fn html(&self) -> Result<String, String> {
        let title = format!("{}: {}", self.world.source.short_name(), self.flights());
        crate::viewer::flights_html(&self.world, &self.shown(), &title)
            .map_err(|e| format!("cannot write the viewer: {e}"))
    }

    /// The trajectory CSV of the recorded flights ([`trajectory_csv`]).
    pub fn trajectory(&self) -> String {
        trajectory_csv(&self.world, &self.traces)
    }
}
