//! Configs and worlds from Python: a TOML path or a dict read as the config file is
//! (unknown keys refused, every value validated), and `World`.

use std::path::PathBuf;

use immunooptidrone::run::RunConfig;
use immunooptidrone::world::World;
use numpy::PyUntypedArray;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::{error, value_error};

/// A Python value as TOML, `key` naming it in messages. NumPy scalars (`np.int64(30)`,
/// `np.float32(0.5)`, `np.bool_(True)`) count as the Python values they hold, and NumPy
/// arrays as lists.
fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Some(plain) = numpy_as_python(v)? {
        return to_toml(&plain, key);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| value_error(format!("invalid config: {key} is out of range")));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k.extract().map_err(|_| {
                value_error(format!("invalid config: a key of {key} is not a string"))
            })?;
            let name = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            if x.is_none() {
                continue;
            }
            t.insert(k, to_toml(&x, &name)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, x) in v.try_iter()?.enumerate() {
            a.push(to_toml(&x?, &format!("{key}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    Err(value_error(format!(
        "invalid config: {key} is a {}, which a config cannot hold",
        v.get_type().name()?
    )))
}

/// A NumPy scalar as the Python value it holds (`item()`), a NumPy array as a list
/// (`tolist()`); `None` for anything else.
fn numpy_as_python<'py>(v: &Bound<'py, PyAny>) -> PyResult<Option<Bound<'py, PyAny>>> {
    if v.cast::<PyUntypedArray>().is_ok() {
        return v.call_method0("tolist").map(Some);
    }
    let py = v.py();
    let Ok(numpy) = py.import("numpy") else {
        return Ok(None);
    };
    if v.is_instance(&numpy.getattr("generic")?)? {
        return v.call_method0("item").map(Some);
    }
    Ok(None)
}

/// A config from a dict, as a config file with those keys would read.
pub fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<RunConfig> {
    let value = to_toml(d, "")?;
    let text = toml::to_string(&value).map_err(value_error)?;
    let cfg: RunConfig = toml::from_str(&text).map_err(|e| {
        value_error(format!(
            "invalid config: {}",
            e.message().replace('\n', " ")
        ))
    })?;
    cfg.validate()
        .map_err(|m| value_error(format!("invalid config: {m}")))?;
    Ok(cfg)
}

/// A config from `None` (the default experiment's), a TOML path or a dict.
pub fn config_of(config: Option<&Bound<'_, PyAny>>) -> PyResult<RunConfig> {
    match config {
        None => Ok(RunConfig::default()),
        Some(c) if c.is_none() => Ok(RunConfig::default()),
        Some(c) if c.is_instance_of::<PyDict>() => from_dict(c),
        Some(c) => {
            let path: PathBuf = c.extract().map_err(|_| {
                value_error("config must be a path to a TOML file, a dict of its keys, or None")
            })?;
            RunConfig::load(&path).map_err(error)
        }
    }
}

/// Sets the seed of a config, if one is given.
pub fn with_seed(mut cfg: RunConfig, seed: Option<u64>) -> RunConfig {
    if let Some(s) = seed {
        cfg.seed = s;
    }
    cfg
}

/// The world drones fly in: a landscape (built in, or a map file), the start, the target
/// and the goal, the drones' physics and equation 4's weights.
///
/// `World(landscape="sar", start=None, target=None, goal=None, lifespan=None,
/// constraints=True, weights=None, **scenario)`: any other key of a config's
/// `[scenario]` table may be given by name; `weights` is a dict of `dWeight`, `hWeight`,
/// `pWeight` and `cWeight`. A target sets the goal to `"target"` unless `goal` says
/// otherwise. Bad values raise `ValueError` with the config's message.
#[pyclass(name = "World", module = "immunooptidrone", frozen)]
pub struct PyWorld {
    pub world: World,
}

impl PyWorld {
    fn of_config(cfg: &RunConfig) -> PyResult<PyWorld> {
        Ok(PyWorld {
            world: cfg.world().map_err(error)?,
        })
    }
}

#[pymethods]
impl PyWorld {
    #[new]
    #[pyo3(signature = (landscape = "sar", start = None, target = None, goal = None, lifespan = None, constraints = true, weights = None, **scenario))]
    #[allow(
        clippy::too_many_arguments,
        reason = "the keyword arguments of World()"
    )]
    fn new(
        py: Python<'_>,
        landscape: &str,
        start: Option<Bound<'_, PyAny>>,
        target: Option<Bound<'_, PyAny>>,
        goal: Option<&str>,
        lifespan: Option<Bound<'_, PyAny>>,
        constraints: bool,
        weights: Option<Bound<'_, PyAny>>,
        scenario: Option<Bound<'_, PyDict>>,
    ) -> PyResult<PyWorld> {
        let s = PyDict::new(py);
        if let Some(extra) = scenario {
            for (k, v) in extra.iter() {
                s.set_item(k, v)?;
            }
        }
        s.set_item("landscape", landscape)?;
        if let Some(p) = start {
            s.set_item("start", p)?;
        }
        let has_target = target.is_some();
        if let Some(t) = target {
            s.set_item("target", t)?;
        }
        match goal {
            Some(g) => s.set_item("goal", g)?,
            None if has_target => s.set_item("goal", "target")?,
            None => {}
        }
        if let Some(l) = lifespan {
            s.set_item("lifespan", l)?;
        }
        s.set_item("physical_constraints", constraints)?;
        let d = PyDict::new(py);
        d.set_item("scenario", s)?;
        if let Some(w) = weights {
            d.set_item("fitness", w)?;
        }
        PyWorld::of_config(&from_dict(d.as_any())?)
    }

    /// A built-in landscape (`sar`, `rastrigin`, `ackley`, `himmelblau`, `schwefel`) with
    /// the default config's scenario, as `immunooptidrone fly --landscape NAME` flies.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<PyWorld> {
        let mut cfg = RunConfig::default();
        cfg.scenario.landscape = name.to_string();
        PyWorld::of_config(&cfg)
    }

    /// The world of a config (a TOML path or a dict), as its run flies.
    #[staticmethod]
    fn from_config(config: Bound<'_, PyAny>) -> PyResult<PyWorld> {
        PyWorld::of_config(&config_of(Some(&config))?)
    }

    /// The landscape's short name (a built-in's name, or the map file's name).
    #[getter]
    fn landscape(&self) -> String {
        self.world.source.short_name()
    }

    /// `"target"`, `"highest"` or `"lowest"`.
    #[getter]
    fn goal(&self) -> String {
        match self.world.config.goal {
            Some(g) => format!("{g:?}").to_lowercase(),
            None => "target".into(),
        }
    }

    /// The start `(x, y)`, metres.
    #[getter]
    fn start(&self) -> Option<(f64, f64)> {
        self.world.config.start.map(|p| (p[0], p[1]))
    }

    /// The target `(x, y)`, metres, if there is one.
    #[getter]
    fn target(&self) -> Option<(f64, f64)> {
        self.world.config.target.map(|p| (p[0], p[1]))
    }

    /// Control cycles a drone may live.
    #[getter]
    fn lifespan(&self) -> u32 {
        self.world.config.lifespan
    }

    /// Whether collisions with the terrain damage the drones.
    #[getter]
    fn constraints(&self) -> bool {
        self.world.config.physical_constraints.unwrap_or(true)
    }

    /// Equation 4's weights, by their config names.
    #[getter]
    fn weights(&self) -> Vec<(&'static str, f64)> {
        let w = self.world.weights;
        vec![
            ("dWeight", w.distance),
            ("hWeight", w.health),
            ("pWeight", w.power),
            ("cWeight", w.cycles),
        ]
    }

    fn __repr__(&self) -> String {
        format!(
            "World(landscape={:?}, goal={:?}, lifespan={}, constraints={})",
            self.landscape(),
            self.goal(),
            self.lifespan(),
            if self.constraints() { "True" } else { "False" }
        )
    }
}
