"""The ImmunoOptiDrone engine from Python: worlds, flying populations with NumPy arrays,
runs and ask/tell, with the same answers bit for bit as the command line.

Every bad input raises ``ValueError`` with the command line's one-line message, and a
file or directory that does not exist ``FileNotFoundError`` (an ``OSError``) with the
same message; no call raises ``PanicException``. Sizes are checked before anything is
allocated: at most ``MAX_TOTAL_ALLELES`` (2**30) alleles in one call's genomes, as in a
run. ``Evaluator``, ``Run`` and ``Optimizer`` may be shared between threads: their
locks are taken with the GIL released, so a thread reading one never waits on another
that flies. The typed dicts below (``Genomes``, ``Flights``, ``Population``,
``Record``) and the aliases ``Config`` and ``GenomeInput`` are importable at runtime
too. Allele codes are the opcodes: ``ALPHABET[code]`` is the symbol (``l f k a b c d e
g h i j x`` = 0-12, ``I`` = 13, ``G`` = 14).
"""

from os import PathLike
from typing import Any, Iterator, Mapping, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

ALPHABET: str
"""The 15 symbols by allele code: ``ALPHABET[13] == "I"``."""

MAX_TOTAL_ALLELES: int
"""The most alleles one call's genomes may hold in all (n × L), as in a run: 2**30."""

END_REASONS: list[str]
"""End reasons by code (the ``end`` array of a flight): ``flying``, ``lifespan``,
``power exhausted``, ``destroyed``, ``target reached``, ``left the domain``."""

Config = Union[str, PathLike[str], Mapping[str, Any], None]
"""A config: a TOML path, a dict of its keys (NumPy scalars and arrays count as the
Python numbers and lists they hold) or ``None`` (the default experiment's)."""

class Genomes(TypedDict, total=False):
    """Genomes as arrays: ``alleles`` (n, L) uint8 allele codes, ``constants`` (n, L)
    float64 (the value of each ``x``; 0 elsewhere), and ``kexpr`` (n strings) where
    asked for. L = genes × (head + 3·head + 1)."""

    kexpr: list[str]
    alleles: npt.NDArray[np.uint8]
    constants: npt.NDArray[np.float64]

class Flights(TypedDict):
    """One entry per drone: ``fitness`` (n,) float64 (equation 4, minimised); the
    components ``distance``, ``health``, ``power`` (n,) float64 and ``components``
    (n, 4) float64 (distance, health, power, cycles); ``end`` (n,) uint8 (an index into
    ``END_REASONS``); ``position`` (n, 3) float64 metres; ``heading`` (n,) int32 whole
    degrees; ``cycles`` (n,) uint32 control cycles flown; ``nodes`` (n,) uint64 node
    evaluations (cycles × the summed ORF lengths)."""

    fitness: npt.NDArray[np.float64]
    distance: npt.NDArray[np.float64]
    health: npt.NDArray[np.float64]
    power: npt.NDArray[np.float64]
    components: npt.NDArray[np.float64]
    end: npt.NDArray[np.uint8]
    position: npt.NDArray[np.float64]
    heading: npt.NDArray[np.int32]
    cycles: npt.NDArray[np.uint32]
    nodes: npt.NDArray[np.uint64]

class Population(TypedDict):
    """A population: ``kexpr``, ``alleles``, ``constants`` as in ``Genomes``, with
    ``fitness`` (n,) float64, ``island`` (n,) uint32 and ``ids`` (n,) uint64."""

    kexpr: list[str]
    alleles: npt.NDArray[np.uint8]
    constants: npt.NDArray[np.float64]
    fitness: npt.NDArray[np.float64]
    island: npt.NDArray[np.uint32]
    ids: npt.NDArray[np.uint64]

class Record(TypedDict):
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
    distinct_flights: Optional[int]
    """Distinct final fitness values in the population (``None`` in a row resumed from a
    checkpoint of format 4 or 3, which lacked it)."""
    mean_hamming: Optional[float]
    """Mean Hamming distance of the alleles over 256 sampled pairs (``None`` likewise)."""
    evaluation_s: float
    host_s: float
    output_s: float

class World:
    """The world drones fly in: a landscape, the start, the target and the goal, the
    drones' physics and equation 4's weights.

    ``landscape`` is a built-in name (``sar``, ``rastrigin``, ``ackley``,
    ``himmelblau``, ``schwefel``) or a ``.tif``/``.png``/``.csv`` map (a missing one
    raises ``FileNotFoundError``); ``start`` and ``target`` are ``(x, y)`` metres from
    the map's origin corner, exactly two numbers (any other count raises ``ValueError``,
    as the config file's ``[scenario]`` does); ``goal`` is
    ``"target"``, ``"highest"`` or ``"lowest"`` (a target sets ``"target"`` unless
    ``goal`` says otherwise); ``weights`` a dict of ``dWeight``, ``hWeight``, ``pWeight``,
    ``cWeight``; any other key of a config's ``[scenario]`` table may be given by name.
    Bad values raise ``ValueError`` with the config's message."""

    def __init__(
        self,
        landscape: str = "sar",
        start: Optional[Tuple[float, float]] = None,
        target: Optional[Tuple[float, float]] = None,
        goal: Optional[str] = None,
        lifespan: Optional[int] = None,
        constraints: bool = True,
        weights: Optional[Mapping[str, float]] = None,
        **scenario: Any,
    ) -> None: ...
    @staticmethod
    def builtin(name: str) -> World:
        """A built-in landscape with the default config's scenario, as
        ``immunooptidrone fly --landscape NAME`` flies it."""
    @staticmethod
    def from_config(config: Config) -> World:
        """The world of a config (a TOML path or a dict of its keys), as its run flies."""
    @property
    def landscape(self) -> str:
        """The landscape's short name."""
    @property
    def goal(self) -> str:
        """``"target"``, ``"highest"`` or ``"lowest"``."""
    @property
    def start(self) -> Optional[Tuple[float, float]]:
        """The start, metres."""
    @property
    def target(self) -> Optional[Tuple[float, float]]:
        """The target, metres, if there is one."""
    @property
    def lifespan(self) -> int:
        """Control cycles a drone may live."""
    @property
    def constraints(self) -> bool:
        """Whether collisions with the terrain damage the drones."""
    @property
    def weights(self) -> list[Tuple[str, float]]:
        """Equation 4's weights by their config names."""

class Programs:
    """Genomes parsed and compiled once (``compile``), to fly again and again."""

    parse_s: float
    """Seconds spent reading the genomes."""
    compile_s: float
    """Seconds spent compiling them."""
    @property
    def genes(self) -> int:
        """Genes per chromosome."""
    @property
    def head(self) -> int:
        """Head length."""
    def __len__(self) -> int: ...

GenomeInput = Union[Sequence[str], npt.NDArray[np.uint8], Programs]

def compile(
    genomes: Union[Sequence[str], npt.NDArray[np.uint8]],
    head: int,
    constants: Optional[npt.NDArray[np.float64]] = None,
) -> Programs:
    """Parses and compiles genomes with heads of ``head``: a list of K-expressions, or a
    (n, L) uint8 array of allele codes with optional (n, L) float64 constants read at the
    ``x`` positions (a bare ``x`` is 0). A function symbol in a tail, an unknown code, a
    wrong length, a bad constant or more than ``2**30`` alleles in all raises
    ``ValueError``."""

def random_genomes(
    n: int, genes: int, head: int, seed: int = 1, strings: bool = False
) -> Genomes:
    """``n`` random genomes: the population ``immunooptidrone bench --population n
    --genes genes --head head --seed seed`` flies. More than ``2**30`` alleles in all
    (n × L) raises ``ValueError`` before anything is allocated."""

def kexpr(
    alleles: npt.NDArray[np.uint8],
    head: int,
    constants: Optional[npt.NDArray[np.float64]] = None,
) -> list[str]:
    """The K-expressions of genomes given as allele codes."""

class Evaluator:
    """Flies populations on a backend: ``"auto"`` (a hardware GPU if there is one, else
    the CPU; a lost GPU falls back to the CPU), ``"cpu"``, ``"software"`` (wgpu on a CPU
    adapter) or ``"gpu"``. Every backend gives the same results, bit for bit.

    One evaluator may be shared between threads: their flights take turns on the
    backend, chunk by chunk, and reading ``last_timings``, ``backend``, ``adapter`` or
    ``repr()`` never waits on a flight."""

    note: Optional[str]
    """Why ``auto`` evaluates on the CPU, if it does."""
    def __init__(self, backend: str = "auto") -> None: ...
    @property
    def backend(self) -> str:
        """``cpu``, ``software`` or ``gpu``."""
    @property
    def adapter(self) -> str:
        """What runs the flights."""
    @property
    def last_timings(self) -> dict[str, float]:
        """Seconds of the last ``fly``: ``parse_s``, ``compile_s`` (0 for ``Programs``),
        ``flight_s`` (the backend's call alone), ``score_s`` and ``output_s`` (the
        arrays built)."""
    def fly(
        self,
        world: World,
        genomes: GenomeInput,
        head: Optional[int] = None,
        constants: Optional[npt.NDArray[np.float64]] = None,
    ) -> Flights:
        """Flies every genome in ``world`` to the end of its life, the GIL released.
        ``genomes``: K-expression strings, a (n, L) uint8 allele array (with optional
        float64 ``constants``), both with ``head``, or ``Programs`` (compiled with their
        head and constants: ``head`` or ``constants`` with them raises ``ValueError``).
        One call flies one shape, at most ``2**30`` alleles in all.

        The drones fly in chunks (the results equal one flight of them all, bit for
        bit); Ctrl-C stops the call between chunks and raises ``KeyboardInterrupt``."""

class Run:
    """A run of a config, as ``immunooptidrone run`` makes it, on a thread of its own.

    ``config``: a TOML path, a dict of its keys or ``None`` (the default experiment's);
    ``seed``, ``generations``, ``max_evaluations`` override it, as the flags do. With
    ``out``, it writes the same run directory as the command line (``force`` overwrites
    one). Iterating yields one ``Record`` per generation, generation 0 first; the run
    waits for each to be taken. Set-up errors raise ``ValueError`` here
    (``FileNotFoundError`` for a missing config, map or run directory). Another thread
    may read ``outcome``, ``generation``, ``notes`` and the rest while one iterates."""

    dir: Optional[str]
    """The run directory, if it has one."""
    def __init__(
        self,
        config: Config = None,
        seed: Optional[int] = None,
        backend: str = "auto",
        out: Optional[Union[str, PathLike[str]]] = None,
        force: bool = False,
        generations: Optional[int] = None,
        max_evaluations: Optional[int] = None,
        checkpoint_every: int = 10,
        plots: bool = True,
    ) -> None: ...
    @staticmethod
    def resume(
        path: Union[str, PathLike[str]],
        generations: Optional[int] = None,
        max_evaluations: Optional[int] = None,
        backend: str = "auto",
        checkpoint_every: int = 10,
        plots: bool = True,
    ) -> Run:
        """Continues the run in a run directory from its checkpoint, with its own config;
        ``generations`` and ``max_evaluations`` may extend it."""
    def __iter__(self) -> Iterator[Record]: ...
    def __next__(self) -> Record: ...
    def wait(self) -> str:
        """Runs to the end without records; returns the outcome."""
    def stop(self) -> None:
        """Stops after the generation in flight, which is persisted (with ``out``);
        iteration ends with outcome ``"interrupted"``. Ctrl-C while iterating does the
        same and raises ``KeyboardInterrupt``."""
    def population(self) -> Population:
        """The genomes and fitness of the last generation iterated to."""
    @property
    def generation(self) -> Optional[int]:
        """The last generation iterated to."""
    @property
    def outcome(self) -> Optional[str]:
        """``None`` while running; then ``"finished"``, ``"budget spent"``,
        ``"interrupted"`` or ``"faulted"``."""
    @property
    def summary_json(self) -> Optional[str]:
        """What ``summary.json`` holds, once the run is over."""
    @property
    def config_toml(self) -> Optional[str]:
        """The resolved config, as TOML."""
    @property
    def notes(self) -> list[str]:
        """Notes from the run (a backend fallback)."""

class Optimizer:
    """Ask/tell: an evolution whose fitness the caller computes: the run's driver, each
    ``ask()`` one of its evaluation phases (no thread runs behind it): GEP has one a
    generation, ``clonal`` and ``clonalg`` two (the clones, then the fresh ones);
    generation 0 one.
    With the fitness of ``Evaluator.fly`` on ``world``, the populations equal ``Run``'s
    with the same config and seed."""

    def __init__(
        self,
        algorithm: Optional[str] = None,
        config: Config = None,
        seed: Optional[int] = None,
    ) -> None: ...
    def ask(self) -> Optional[Genomes]:
        """The genomes this phase needs evaluated (``kexpr``, ``alleles``,
        ``constants``), or ``None`` once the run is over."""
    def tell(
        self,
        fitness: npt.NDArray[np.float64],
        components: Optional[npt.NDArray[np.float64]] = None,
    ) -> None:
        """Answers the last ``ask()``, once: one float64 fitness per genome (lower is
        better) and optionally their (n, 4) components. A second ``tell`` of one
        ``ask()``, a wrong length, and a NaN or ±inf fitness or component raise
        ``ValueError`` naming the genome (nothing is told).

        A negative fitness is taken and ranks below zero wherever genomes are compared
        (the best ever, GEP's parent-offspring competition, the clonal algorithms'
        survivors; CLONALG's mutation rates scale between the best and the worst). GEP's
        roulette wheel, though, weighs a genome ``1 / (1 + max(f, 0))`` (equation 4 is
        never negative), so every negative fitness weighs as 0 there: shift the fitness
        to be at least 0 for the wheel to tell them apart."""
    def population(self) -> Population:
        """The last complete generation."""
    @property
    def phase(self) -> Optional[tuple[int, int]]:
        """The generation and the evaluation phase (from 0) of the genomes asked for;
        ``None`` before the first ``ask()`` and once the run is over."""
    @property
    def generation(self) -> Optional[int]:
        """The last complete generation's number."""
    @property
    def best(self) -> Optional[dict[str, Any]]:
        """The best genome so far: ``kexpr``, ``fitness``, ``id``."""
    @property
    def done(self) -> bool:
        """Whether the run is over."""
    @property
    def world(self) -> World:
        """The config's world."""
    @property
    def head(self) -> int:
        """Head length."""
    @property
    def genes(self) -> int:
        """Genes per genome."""
    @property
    def algorithm(self) -> str:
        """``gep``, ``clonal`` or ``clonalg``."""
