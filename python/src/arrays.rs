//! Genomes between NumPy and the engine: K-expression strings or a `uint8` array of
//! allele codes (the opcodes, `ALPHABET`) with an optional `float64` array of constants
//! read at the `x` positions, into chromosomes; and populations back into arrays.

use immunooptidrone::algo::Population;
use immunooptidrone::genome::kexpr::{
    format_chromosome, format_milli, parse_chromosome, KexprError,
};
use immunooptidrone::genome::{Allele, Chromosome, Shape, Symbol};
use immunooptidrone::layout::{MAX_CONST_MILLI, MILLI};
use immunooptidrone::run::config::MAX_TOTAL_ALLELES;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use rayon::prelude::*;

use crate::value_error;

/// What a genome argument must be, for messages.
const GENOMES_ARE: &str = "genomes must be a list of K-expression strings or a uint8 array of shape (n, genes × gene length)";

/// The chromosomes of `genomes` (strings or codes), all with heads of `head`.
pub fn chromosomes(
    genomes: &Bound<'_, PyAny>,
    head: usize,
    constants: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Chromosome>> {
    Shape::new(1, head).map_err(value_error)?;
    if let Ok(a) = genomes.cast::<PyUntypedArray>() {
        return from_codes(a, head, constants);
    }
    if genomes.is_instance_of::<PyString>() {
        return Err(value_error(format!(
            "{GENOMES_ARE}; got a str (put one K-expression in a list)"
        )));
    }
    if !(genomes.is_instance_of::<PyList>() || genomes.is_instance_of::<PyTuple>()) {
        return Err(value_error(format!(
            "{GENOMES_ARE}; got a {}",
            genomes.get_type().name()?
        )));
    }
    if constants.is_some_and(|c| !c.is_none()) {
        return Err(value_error(
            "constants go with an allele array; K-expressions carry their own, in parentheses",
        ));
    }
    let items: Vec<Bound<'_, PyAny>> = genomes.try_iter()?.collect::<PyResult<_>>()?;
    let strings = items
        .iter()
        .enumerate()
        .map(|(i, g)| {
            g.cast::<PyString>().map_err(|_| {
                value_error(format!(
                    "{GENOMES_ARE}; genome {i} is a {}",
                    g.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                ))
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let texts = strings
        .iter()
        .map(|s| s.to_str())
        .collect::<PyResult<Vec<&str>>>()?;
    let parse = |i: usize, t: &str| {
        parse_chromosome(t.trim(), head).map_err(|e| format!("genome {i}: bad K-expression: {e}"))
    };
    // One call flies one shape: genome 0's length sizes them all, checked before the
    // rest are parsed.
    if let Some(first) = texts.first() {
        let first = parse(0, first).map_err(value_error)?;
        check_alleles(texts.len(), first.shape().len())?;
    }
    let out: Result<Vec<Chromosome>, String> = texts
        .par_iter()
        .enumerate()
        .map(|(i, t)| parse(i, t))
        .collect();
    let out = out.map_err(value_error)?;
    check_one_shape(&out)?;
    Ok(out)
}

/// Refuses `n` genomes of `len` alleles each beyond the engine's limit of
/// `MAX_TOTAL_ALLELES` alleles in all (a run's, `bench`'s), before anything is allocated.
pub fn check_alleles(n: usize, len: usize) -> PyResult<()> {
    match n.checked_mul(len) {
        Some(total) if total as u64 <= MAX_TOTAL_ALLELES => Ok(()),
        _ => Err(value_error(format!(
            "{n} genomes of {len} alleles exceed the limit of {MAX_TOTAL_ALLELES} alleles"
        ))),
    }
}

/// Refuses a population of several shapes: one call flies one.
fn check_one_shape(c: &[Chromosome]) -> PyResult<()> {
    if let Some(first) = c.first() {
        if let Some(i) = c.iter().position(|x| x.shape() != first.shape()) {
            return Err(value_error(format!(
                "genome {i} has {} genes; genome 0 has {} (one call flies one shape)",
                c[i].shape().genes(),
                first.shape().genes()
            )));
        }
    }
    Ok(())
}

/// Describes an array's dtype and shape, for messages.
fn describe(a: &Bound<'_, PyUntypedArray>) -> String {
    let dtype = a
        .dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into());
    format!("a {dtype} array of shape {:?}", a.shape())
}

fn from_codes(
    a: &Bound<'_, PyUntypedArray>,
    head: usize,
    constants: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Chromosome>> {
    let codes: PyReadonlyArray2<'_, u8> = a
        .cast::<PyArray2<u8>>()
        .map_err(|_| value_error(format!("{GENOMES_ARE}; got {}", describe(a))))?
        .try_readonly()
        .map_err(value_error)?;
    let codes = codes.as_array();
    let (n, len) = codes.dim();
    let one = Shape::new(1, head).map_err(value_error)?;
    let gene_len = one.gene_len();
    if len == 0 || len % gene_len != 0 {
        return Err(value_error(KexprError::WrongLength {
            length: len,
            head,
            tail: one.tail(),
            gene_len,
        }));
    }
    let shape = Shape::new(len / gene_len, head).map_err(value_error)?;
    check_alleles(n, len)?;
    let consts_ro: Option<PyReadonlyArray2<'_, f64>> = match constants {
        Some(c) if !c.is_none() => {
            let u = c.cast::<PyUntypedArray>().map_err(|_| {
                value_error("constants must be a float64 array of the alleles' shape")
            })?;
            let f = u.cast::<PyArray2<f64>>().map_err(|_| {
                value_error(format!(
                    "constants must be a float64 array of the alleles' shape {:?}; got {}",
                    [n, len],
                    describe(u)
                ))
            })?;
            if f.shape() != [n, len] {
                return Err(value_error(format!(
                    "constants must be a float64 array of the alleles' shape {:?}; got {}",
                    [n, len],
                    describe(u)
                )));
            }
            Some(f.try_readonly().map_err(value_error)?)
        }
        _ => None,
    };
    let consts = consts_ro.as_ref().map(|c| c.as_array());
    let rows: Result<Vec<Chromosome>, String> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut alleles = Vec::with_capacity(len);
            for j in 0..len {
                let op = codes[[i, j]];
                let Some(s) = Symbol::from_opcode(u32::from(op)) else {
                    return Err(format!(
                        "genome {i} position {}: {op} is no allele code: the codes are 0 to 14 (immunooptidrone.ALPHABET)",
                        j + 1
                    ));
                };
                if s.is_function() && !shape.is_head(j) {
                    return Err(format!(
                        "genome {i}: {}",
                        KexprError::FunctionInTail {
                            symbol: s.letter(),
                            gene: j / gene_len + 1,
                            position: j % gene_len + 1,
                            first_tail: head + 1,
                            gene_len,
                        }
                    ));
                }
                alleles.push(if s == Symbol::X {
                    let v = consts.as_ref().map_or(0.0, |c| c[[i, j]]);
                    Allele::constant(milli(v).map_err(|e| format!("genome {i} position {}: {e}", j + 1))?)
                } else {
                    Allele::symbol(s)
                });
            }
            Chromosome::from_alleles(shape, alleles)
                .ok_or_else(|| format!("genome {i} is not a valid chromosome"))
        })
        .collect();
    rows.map_err(value_error)
}

/// A constant in thousandths, as a K-expression's `(v)` reads.
fn milli(v: f64) -> Result<i32, String> {
    if !v.is_finite() {
        return Err(format!("constant {v} is not a finite number"));
    }
    let m = (v * f64::from(MILLI)).round();
    if m.abs() > f64::from(MAX_CONST_MILLI) {
        return Err(format!(
            "constant {v} is out of range: |c| must be at most {}",
            format_milli(MAX_CONST_MILLI)
        ));
    }
    Ok(m as i32)
}

/// Codes and constants of chromosomes of one shape: `(n, L)` each.
pub fn codes_of(chromosomes: &[Chromosome], len: usize) -> (Array2<u8>, Array2<f64>) {
    let n = chromosomes.len();
    let mut codes = vec![0u8; n * len];
    let mut consts = vec![0f64; n * len];
    codes
        .par_chunks_mut(len.max(1))
        .zip(consts.par_chunks_mut(len.max(1)))
        .zip(chromosomes.par_iter())
        .for_each(|((c, k), ch)| {
            for (j, a) in ch.alleles().iter().enumerate() {
                c[j] = a.symbol.opcode() as u8;
                k[j] = f64::from(a.constant) / f64::from(MILLI);
            }
        });
    (
        Array2::from_shape_vec((n, len), codes).expect("n × len codes"),
        Array2::from_shape_vec((n, len), consts).expect("n × len constants"),
    )
}

/// `{"kexpr": [...], "alleles": (n, L) uint8, "constants": (n, L) float64}` of
/// chromosomes of `shape`.
pub fn genomes_dict<'py>(
    py: Python<'py>,
    chromosomes: &[Chromosome],
    shape: Shape,
    strings: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (codes, consts) = codes_of(chromosomes, shape.len());
    let d = PyDict::new(py);
    if strings {
        let texts: Vec<String> = chromosomes.par_iter().map(format_chromosome).collect();
        d.set_item("kexpr", texts)?;
    }
    d.set_item("alleles", codes.into_pyarray(py))?;
    d.set_item("constants", consts.into_pyarray(py))?;
    Ok(d)
}

/// The genomes and fitness of populations (islands, in order), as arrays.
pub fn populations_dict<'py>(py: Python<'py>, pops: &[Population]) -> PyResult<Bound<'py, PyDict>> {
    let shape = pops
        .first()
        .map(|p| p.genomes.shape())
        .ok_or_else(|| value_error("no population yet"))?;
    let mut all = Vec::new();
    let mut fitness = Vec::new();
    let mut island = Vec::new();
    let mut ids = Vec::new();
    for (k, p) in pops.iter().enumerate() {
        all.extend((0..p.len()).map(|d| p.genomes.chromosome(d)));
        fitness.extend(p.evals.iter().map(|e| e.fitness));
        island.extend(std::iter::repeat_n(k as u32, p.len()));
        ids.extend_from_slice(&p.ids);
    }
    let d = genomes_dict(py, &all, shape, true)?;
    d.set_item("fitness", fitness.into_pyarray(py))?;
    d.set_item("island", island.into_pyarray(py))?;
    d.set_item("ids", ids.into_pyarray(py))?;
    Ok(d)
}
