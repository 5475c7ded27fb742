"""The ImmunoOptiDrone engine from Python: worlds, flying populations with NumPy arrays,
runs and ask/tell, with the same answers bit for bit as the command line.

See docs/python.md for the allele coding, the arrays' shapes and dtypes, and the
exceptions (every bad input raises ValueError with the command line's one-line message).
"""

import pathlib as _pathlib

try:
    from . import _native  # noqa: F401
except ImportError as _e:  # pragma: no cover - only without a built extension
    _here = _pathlib.Path(__file__).resolve().parent
    if any(_here.glob("_native*")):
        raise
    raise ImportError(
        f"immunooptidrone was imported from its source folder {_here}, which has no compiled "
        "extension (_native): run Python from outside python/ after `pip install ./python`, "
        "or build it in place with `maturin develop` in python/"
    ) from _e

from ._native import (  # noqa: F401
    ALPHABET,
    END_REASONS,
    MAX_TOTAL_ALLELES,
    Evaluator,
    Optimizer,
    Programs,
    Run,
    World,
    __version__,
    compile,
    kexpr,
    random_genomes,
)

# The typed dicts and aliases of the stubs (__init__.pyi), at runtime: the keys of what
# fly(), random_genomes(), ask(), Run's records and population() return.
from os import PathLike as _PathLike
from typing import Any as _Any
from typing import Mapping as _Mapping
from typing import Optional as _Optional
from typing import Sequence as _Sequence
from typing import TypedDict as _TypedDict
from typing import Union as _Union

import numpy as _np

_Array = _np.ndarray

Config = _Union[str, _PathLike, _Mapping[str, _Any], None]
GenomeInput = _Union[_Sequence[str], _Array, Programs]


class Genomes(_TypedDict, total=False):
    """Genomes as arrays: ``alleles`` (n, L) uint8, ``constants`` (n, L) float64 and,
    where asked for, ``kexpr`` (n strings)."""

    kexpr: "list[str]"
    alleles: _Array
    constants: _Array


class Flights(_TypedDict):
    """One entry per drone of a ``fly`` (see the stubs for each array's dtype)."""

    fitness: _Array
    distance: _Array
    health: _Array
    power: _Array
    components: _Array
    end: _Array
    position: _Array
    heading: _Array
    cycles: _Array
    nodes: _Array


class Population(_TypedDict):
    """A population: ``Genomes``' arrays with ``fitness``, ``island`` and ``ids``."""

    kexpr: "list[str]"
    alleles: _Array
    constants: _Array
    fitness: _Array
    island: _Array
    ids: _Array


class Record(_TypedDict):
    """One generation of a run, as a row of ``history.csv`` and of ``timings.csv``."""

    generation: int
    population: int
    best: float
    average: float
    worst: float
    best_distance: float
    best_health: float
    best_power: float
    best_cycles: float
    evaluations: int
    distinct_flights: _Optional[int]
    mean_hamming: _Optional[float]
    evaluation_s: float
    host_s: float
    output_s: float


__all__ = [
    "Config",
    "Flights",
    "GenomeInput",
    "Genomes",
    "Population",
    "Record",
    "ALPHABET",
    "END_REASONS",
    "MAX_TOTAL_ALLELES",
    "Evaluator",
    "Optimizer",
    "Programs",
    "Run",
    "World",
    "compile",
    "kexpr",
    "random_genomes",
]
