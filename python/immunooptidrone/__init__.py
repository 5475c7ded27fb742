"""The ImmunoOptiDrone engine from Python: worlds, flying populations with NumPy arrays,
runs and ask/tell, with the same answers bit for bit as the command line.

See docs/python.md for the allele coding, the arrays' shapes and dtypes, and the
exceptions (every bad input raises ValueError with the command line's one-line message).
"""

from ._native import (  # noqa: F401
    ALPHABET,
    END_REASONS,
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
    "Evaluator",
    "Optimizer",
    "Programs",
    "Run",
    "World",
    "compile",
    "kexpr",
    "random_genomes",
]
