//! `Optimizer`: ask/tell over `run::asktell` (the run's driver, its phases answered by
//! the caller), for a fitness computed outside the engine.

use std::sync::Mutex;

use immunooptidrone::eval::Evaluation;
use immunooptidrone::layout::DroneResult;
use immunooptidrone::run::asktell::AskTell;
use immunooptidrone::run::config::AlgorithmKind;
use immunooptidrone::world::Components;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{genomes_dict, populations_dict};
use crate::config::PyWorld;
use crate::{error, value_error};

/// An evolution whose fitness the caller computes: `ask()` the genomes of each
/// evaluation phase, `tell(fitness)` their fitness (see the stubs).
#[pyclass(name = "Optimizer", module = "immunooptidrone", frozen)]
///
/// Its lock is taken with the GIL released, so that a thread reading `phase` never waits
/// on one asking or telling while holding the GIL.
pub struct PyOptimizer {
    inner: Mutex<AskTell>,
}

impl PyOptimizer {
    /// `f` of the ask/tell run, its lock taken with the GIL released.
    fn with<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut AskTell) -> R + Send) -> R {
        py.detach(|| f(&mut self.inner.lock().unwrap_or_else(|p| p.into_inner())))
    }
}

fn describe(a: &Bound<'_, PyAny>) -> String {
    match a.cast::<PyUntypedArray>() {
        Ok(u) => format!(
            "a {} array of shape {:?}",
            u.dtype().str().map(|s| s.to_string()).unwrap_or_default(),
            u.shape()
        ),
        Err(_) => format!(
            "a {}",
            a.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ),
    }
}

#[pymethods]
impl PyOptimizer {
    #[new]
    #[pyo3(signature = (algorithm = None, config = None, seed = None))]
    fn new(
        py: Python<'_>,
        algorithm: Option<&str>,
        config: Option<Bound<'_, PyAny>>,
        seed: Option<u64>,
    ) -> PyResult<PyOptimizer> {
        let mut cfg = crate::config::with_seed(crate::config::config_of(config.as_ref())?, seed);
        if let Some(a) = algorithm {
            cfg.algorithm = a.parse::<AlgorithmKind>().map_err(value_error)?;
        }
        if cfg.islands.count > 1 {
            return Err(value_error(
                "ask/tell drives a single population: set [islands] count = 1",
            ));
        }
        let at = py.detach(move || AskTell::new(cfg)).map_err(error)?;
        Ok(PyOptimizer {
            inner: Mutex::new(at),
        })
    }

    /// The genomes this evaluation phase needs evaluated, `{"kexpr", "alleles",
    /// "constants"}`, or `None` once the run is over. Asking again before telling returns
    /// the same genomes.
    fn ask<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let asked = self.with(py, |at| {
            let shape = at.config().shape();
            at.ask().map(|c| (c.to_vec(), shape))
        });
        match asked {
            Some((c, shape)) => Ok(Some(genomes_dict(py, &c, shape, true)?)),
            None => Ok(None),
        }
    }

    /// Answers the last `ask()`, once: a float64 array of one fitness per genome (lower
    /// is better; NaN and ±inf refused), and optionally the (n, 4) float64 components
    /// (distance, health, power, cycles) that the generation records report.
    #[pyo3(signature = (fitness, components = None))]
    fn tell(
        &self,
        py: Python<'_>,
        fitness: Bound<'_, PyAny>,
        components: Option<Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let f = fitness.cast::<PyArray1<f64>>().map_err(|_| {
            value_error(format!(
                "fitness must be a 1-D float64 array; got {}",
                describe(&fitness)
            ))
        })?;
        let f: Vec<f64> = f.try_readonly().map_err(value_error)?.as_array().to_vec();
        let comps: Option<Vec<[f64; 4]>> = match &components {
            Some(c) if !c.is_none() => {
                let a = c.cast::<PyArray2<f64>>().map_err(|_| {
                    value_error(format!(
                        "components must be a float64 array of shape (n, 4); got {}",
                        describe(c)
                    ))
                })?;
                let ro = a.try_readonly().map_err(value_error)?;
                let v = ro.as_array();
                if v.dim() != (f.len(), 4) {
                    return Err(value_error(format!(
                        "components must be a float64 array of shape ({}, 4); got {}",
                        f.len(),
                        describe(c)
                    )));
                }
                Some(
                    v.rows()
                        .into_iter()
                        .map(|r| [r[0], r[1], r[2], r[3]])
                        .collect(),
                )
            }
            _ => None,
        };
        let evals: Vec<Evaluation> = f
            .iter()
            .enumerate()
            .map(|(i, &fit)| {
                let [distance, health, power, cycles] = comps.as_ref().map_or([0.0; 4], |c| c[i]);
                Evaluation {
                    result: DroneResult::default(),
                    components: Components {
                        distance,
                        health,
                        power,
                        cycles,
                    },
                    fitness: fit,
                    nodes: 0,
                    executed_nodes: 0,
                }
            })
            .collect();
        self.with(py, |at| at.tell(evals)).map_err(value_error)
    }

    /// The driver's phase of the genomes asked for: `(generation, phase)`, the phase from
    /// 0 within its generation; `None` before the first `ask()` and once the run is over.
    #[getter]
    fn phase(&self, py: Python<'_>) -> Option<(u64, usize)> {
        self.with(py, |at| at.phase())
    }

    /// The last complete generation (`None` before generation 0 is told).
    #[getter]
    fn generation(&self, py: Python<'_>) -> Option<u64> {
        self.with(py, |at| at.state().map(|s| s.generation))
    }

    /// The best genome so far, `{"kexpr", "fitness", "id"}` (`None` before generation 0).
    #[getter]
    fn best<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let best = self.with(py, |at| {
            at.state().map(|s| {
                let b = &s.best_ever;
                let text = immunooptidrone::genome::kexpr::format_chromosome(&b.chromosome);
                (text, b.eval.fitness, b.id)
            })
        });
        let Some((text, fitness, id)) = best else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("kexpr", text)?;
        d.set_item("fitness", fitness)?;
        d.set_item("id", id)?;
        Ok(Some(d))
    }

    /// Whether the run is over (its generations done, or its budget spent).
    #[getter]
    fn done(&self, py: Python<'_>) -> bool {
        self.with(py, |at| at.is_over())
    }

    /// The last complete generation's genomes and fitness, as `Run.population()`.
    fn population<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let population = self
            .with(py, |at| at.state().map(|s| s.population.clone()))
            .ok_or_else(|| value_error("no generation yet: ask() and tell() generation 0"))?;
        populations_dict(py, std::slice::from_ref(&population))
    }

    /// The config's world, for flying the asked genomes with `Evaluator.fly`.
    #[getter]
    fn world(&self, py: Python<'_>) -> PyWorld {
        PyWorld {
            world: self.with(py, |at| at.world().clone()),
        }
    }

    /// Head length of the genomes.
    #[getter]
    fn head(&self, py: Python<'_>) -> usize {
        self.with(py, |at| at.config().head)
    }

    /// Genes per genome.
    #[getter]
    fn genes(&self, py: Python<'_>) -> usize {
        self.with(py, |at| at.config().genes)
    }

    /// `gep`, `clonal` or `clonalg`.
    #[getter]
    fn algorithm(&self, py: Python<'_>) -> &'static str {
        self.with(py, |at| at.config().algorithm.name())
    }
}
