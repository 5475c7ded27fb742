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

__all__ = [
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
