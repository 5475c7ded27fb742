//! Flying populations from Python: `Evaluator` (a backend, chosen as `--backend` does),
//! `compile` (`Programs`: genomes parsed and compiled once, as `bench` and a run keep
//! them), `random_genomes` (the population `bench` draws) and `kexpr` (codes to text).

use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

use immunooptidrone::eval::backend::{Backend, Placement};
use immunooptidrone::eval::{score, Evaluation, Evaluator, EvaluatorExt};
use immunooptidrone::genome::program::{ProgramBatch, Programs};
use immunooptidrone::genome::Shape;
use immunooptidrone::measure::random_population;
use immunooptidrone::world::{metres, position_mm};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{check_alleles, chromosomes, genomes_dict};
use crate::chunks::{fly_in_chunks, Part};
use crate::config::PyWorld;
use crate::run::backend_kind;
use crate::value_error;

/// Genomes parsed and compiled once, for flying again and again (`compile`).
#[pyclass(name = "Programs", module = "immunooptidrone", frozen)]
pub struct PyPrograms {
    batch: ProgramBatch,
    shape: Shape,
    /// Seconds spent reading the genomes into chromosomes.
    #[pyo3(get)]
    parse_s: f64,
    /// Seconds spent compiling them.
    #[pyo3(get)]
    compile_s: f64,
}

#[pymethods]
impl PyPrograms {
    fn __len__(&self) -> usize {
        self.batch.len()
    }

    /// Genes per chromosome.
    #[getter]
    fn genes(&self) -> usize {
        self.shape.genes()
    }

    /// Head length.
    #[getter]
    fn head(&self) -> usize {
        self.shape.head()
    }

    fn __repr__(&self) -> String {
        format!(
            "Programs({} drones, {} genes, head {})",
            self.batch.len(),
            self.shape.genes(),
            self.shape.head()
        )
    }
}

fn compile_programs(
    py: Python<'_>,
    genomes: &Bound<'_, PyAny>,
    head: Option<usize>,
    constants: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyPrograms> {
    let head = head.ok_or_else(|| value_error("give the head length: head=H"))?;
    let t = Instant::now();
    let c = chromosomes(genomes, head, constants)?;
    let parse_s = t.elapsed().as_secs_f64();
    let shape = match c.first() {
        Some(first) => first.shape(),
        None => Shape::new(1, head).map_err(value_error)?,
    };
    let t = Instant::now();
    let batch = py.detach(|| ProgramBatch::new(shape, &c));
    Ok(PyPrograms {
        batch,
        shape,
        parse_s,
        compile_s: t.elapsed().as_secs_f64(),
    })
}

/// Parses and compiles genomes (a list of K-expressions, or a uint8 array of allele codes
/// with optional float64 constants) with heads of `head`, once.
#[pyfunction]
#[pyo3(signature = (genomes, head, constants = None))]
pub fn compile(
    py: Python<'_>,
    genomes: Bound<'_, PyAny>,
    head: usize,
    constants: Option<Bound<'_, PyAny>>,
) -> PyResult<PyPrograms> {
    compile_programs(py, &genomes, Some(head), constants.as_ref())
}

/// What an `Evaluator` tells about itself and its last `fly`: kept apart from the
/// backend, so that reading it never waits on a thread that flies.
#[derive(Clone)]
struct Info {
    name: &'static str,
    adapter: String,
    timings: Vec<(&'static str, f64)>,
}

/// Flies populations on a backend: `"auto"` (a hardware GPU if there is one, else the
/// CPU; a lost GPU falls back to the CPU), `"cpu"`, `"software"` or `"gpu"`.
///
/// Shared between threads, flights take turns on the backend, a chunk at a time. Every
/// lock is taken with the GIL released, so that no thread holding the GIL waits on one
/// that flies (which needs the GIL back to return).
#[pyclass(name = "Evaluator", module = "immunooptidrone", frozen)]
pub struct PyEvaluator {
    /// The backend's evaluator ([`Backend::open`]: `auto` falls back to the CPU when its
    /// GPU is lost).
    backend: Mutex<Box<dyn Evaluator + Send>>,
    info: Mutex<Info>,
    /// Why `auto` evaluates on the CPU, if it does.
    #[pyo3(get)]
    note: Option<String>,
}

#[pymethods]
impl PyEvaluator {
    #[new]
    #[pyo3(signature = (backend = "auto"))]
    fn new(py: Python<'_>, backend: &str) -> PyResult<PyEvaluator> {
        let kind = backend_kind(backend)?;
        let Backend {
            evaluator: backend,
            note,
        } = py
            .detach(move || Backend::open(kind, Placement::default()))
            .map_err(value_error)?;
        let info = Info {
            name: backend.backend(),
            adapter: backend.adapter(),
            timings: Vec::new(),
        };
        Ok(PyEvaluator {
            backend: Mutex::new(backend),
            info: Mutex::new(info),
            note,
        })
    }

    /// `cpu`, `software` or `gpu`.
    #[getter]
    fn backend(&self, py: Python<'_>) -> String {
        self.info(py).name.into()
    }

    /// What runs the flights (thread count, or the wgpu adapter's name).
    #[getter]
    fn adapter(&self, py: Python<'_>) -> String {
        self.info(py).adapter
    }

    /// Seconds of the last `fly`'s parts: `parse_s` and `compile_s` (0 for `Programs`),
    /// `flight_s` (the backend's flight calls alone), `score_s` and `output_s`.
    #[getter]
    fn last_timings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.info(py).timings {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Flies every genome in `world` to the end of its life and returns a dict of
    /// arrays, one entry per drone (see the stubs). It flies in chunks, the GIL
    /// released, and stops between them on Ctrl-C (`KeyboardInterrupt`).
    #[pyo3(signature = (world, genomes, head = None, constants = None))]
    fn fly<'py>(
        &self,
        py: Python<'py>,
        world: &PyWorld,
        genomes: Bound<'py, PyAny>,
        head: Option<usize>,
        constants: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let owned;
        let fresh = !genomes.is_instance_of::<PyPrograms>();
        let programs: &PyPrograms = match genomes.cast::<PyPrograms>() {
            Ok(p) => {
                refuse_for_programs(head, constants.as_ref())?;
                owned = p.clone();
                owned.get()
            }
            Err(_) => {
                let p = compile_programs(py, &genomes, head, constants.as_ref())?;
                owned = Bound::new(py, p)?;
                owned.get()
            }
        };
        let (parse_s, compile_s) = if fresh {
            (programs.parse_s, programs.compile_s)
        } else {
            (0.0, 0.0)
        };
        let world = &world.world;
        let (shape, batch) = (programs.shape, &programs.batch);
        let fly_part = |range| {
            let part = Part { batch, range };
            self.lock_backend().fly_programs(world, shape, &part)
        };
        let (results, flight_s) = fly_in_chunks(py, batch.len(), &fly_part)?;
        let (evals, score_s) = py.detach(|| {
            let t = Instant::now();
            let evals = score(world, batch, results);
            (evals, t.elapsed().as_secs_f64())
        });
        let t = Instant::now();
        let d = flights_dict(py, &evals)?;
        let output_s = t.elapsed().as_secs_f64();
        py.detach(|| {
            let (name, adapter) = {
                let b = self.lock_backend();
                (b.backend(), b.adapter())
            };
            *lock(&self.info) = Info {
                name,
                adapter,
                timings: vec![
                    ("parse_s", parse_s),
                    ("compile_s", compile_s),
                    ("flight_s", flight_s),
                    ("score_s", score_s),
                    ("output_s", output_s),
                ],
            };
        });
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let i = self.info(py);
        format!("Evaluator({:?}: {})", i.name, i.adapter)
    }
}

/// Refuses `head` and `constants` with `Programs`, whose genomes were read (with their
/// head and constants) when compiled.
fn refuse_for_programs(head: Option<usize>, constants: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
    let given = |what: &str| {
        value_error(format!(
            "{what} cannot apply to compiled programs: their genomes were read with their head and constants by compile(); fly them without it"
        ))
    };
    if head.is_some() {
        return Err(given("head"));
    }
    if constants.is_some_and(|c| !c.is_none()) {
        return Err(given("constants"));
    }
    Ok(())
}

/// A lock, poisoned or not (a panic in a flight leaves its data usable).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl PyEvaluator {
    /// The backend; only with the GIL released (inside `py.detach`).
    fn lock_backend(&self) -> MutexGuard<'_, Box<dyn Evaluator + Send>> {
        lock(&self.backend)
    }

    /// What the evaluator tells, read with the GIL released.
    fn info(&self, py: Python<'_>) -> Info {
        py.detach(|| lock(&self.info).clone())
    }
}

/// The arrays of a batch of evaluations.
pub fn flights_dict<'py>(py: Python<'py>, evals: &[Evaluation]) -> PyResult<Bound<'py, PyDict>> {
    let n = evals.len();
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&Evaluation) -> f64| evals.iter().map(f).collect::<Vec<f64>>();
    d.set_item("fitness", col(&|e| e.fitness).into_pyarray(py))?;
    d.set_item("distance", col(&|e| e.components.distance).into_pyarray(py))?;
    d.set_item("health", col(&|e| e.components.health).into_pyarray(py))?;
    d.set_item("power", col(&|e| e.components.power).into_pyarray(py))?;
    let mut comps = Vec::with_capacity(n * 4);
    let mut pos = Vec::with_capacity(n * 3);
    for e in evals {
        let c = e.components;
        comps.extend([c.distance, c.health, c.power, c.cycles]);
        pos.extend(metres(position_mm(&e.result)).to_array());
    }
    let comps = Array2::from_shape_vec((n, 4), comps).map_err(value_error)?;
    let pos = Array2::from_shape_vec((n, 3), pos).map_err(value_error)?;
    d.set_item("components", comps.into_pyarray(py))?;
    d.set_item("position", pos.into_pyarray(py))?;
    let ends: Vec<u8> = evals.iter().map(|e| e.result.end.min(255) as u8).collect();
    d.set_item("end", ends.into_pyarray(py))?;
    let heading: Vec<i32> = evals.iter().map(|e| e.result.heading).collect();
    d.set_item("heading", heading.into_pyarray(py))?;
    let cycles: Vec<u32> = evals.iter().map(|e| e.result.cycles).collect();
    d.set_item("cycles", cycles.into_pyarray(py))?;
    let nodes: Vec<u64> = evals.iter().map(|e| e.nodes).collect();
    d.set_item("nodes", nodes.into_pyarray(py))?;
    Ok(d)
}

/// `n` random genomes of `genes` genes with heads of `head`, drone `i` drawn from the
/// stream of individual `i` of `seed`'s generation 0: the population `immunooptidrone
/// bench --seed SEED` flies. Returns `{"alleles": (n, L) uint8, "constants": (n, L)
/// float64}` (and `"kexpr"`, a list of strings, with `strings=True`).
#[pyfunction]
#[pyo3(signature = (n, genes, head, seed = 1, strings = false))]
pub fn random_genomes<'py>(
    py: Python<'py>,
    n: usize,
    genes: usize,
    head: usize,
    seed: u64,
    strings: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let shape = Shape::new(genes, head).map_err(value_error)?;
    check_alleles(n, shape.len())?;
    let c = py.detach(|| random_population(shape, n, seed));
    genomes_dict(py, &c, shape, strings)
}

/// The K-expressions of genomes given as allele codes (and constants), heads of `head`.
#[pyfunction]
#[pyo3(signature = (alleles, head, constants = None))]
pub fn kexpr(
    alleles: Bound<'_, PyAny>,
    head: usize,
    constants: Option<Bound<'_, PyAny>>,
) -> PyResult<Vec<String>> {
    let c = chromosomes(&alleles, head, constants.as_ref())?;
    Ok(c.iter()
        .map(immunooptidrone::genome::kexpr::format_chromosome)
        .collect())
}
