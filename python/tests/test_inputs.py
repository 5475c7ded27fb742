"""Inputs the engine refuses, or takes, cleanly (issue 35): each refusal one line of the
right exception, raised before anything is allocated or flown."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import immunooptidrone as iod

from conftest import SMALL

HEAD = 4
L = HEAD + 3 * HEAD + 1


def exactly(kind, fn, *args, **kwargs):
    with pytest.raises(Exception) as e:
        fn(*args, **kwargs)
    assert type(e.value) is kind, f"{type(e.value).__name__}: {e.value}"
    assert "\n" not in str(e.value)
    return str(e.value)


def run_limited(code, timeout=120):
    """Runs `code` in a subprocess whose address space is capped at 4 GiB, so that an
    allocation the engine should have refused aborts there rather than here."""
    pre = textwrap.dedent("""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    """)
    try:
        p = subprocess.run([sys.executable, "-c", pre + textwrap.dedent(code)],
                           capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the script ran past {timeout} s")
    assert p.returncode == 0, f"exit {p.returncode}: {p.stderr[-2000:]}"
    return p.stdout


# Sizes


def test_random_genomes_refuses_a_count_whose_alleles_overflow():
    assert "limit" in exactly(ValueError, iod.random_genomes, 2**63, 20, 6)
    out = run_limited("""
        import immunooptidrone as iod
        for n in [2**63, 2**64 - 1, 2**62 + 1, 2**30]:
            try:
                iod.random_genomes(n, 20, 6)
            except ValueError as e:
                print(type(e).__name__)
    """)
    assert out.split() == ["ValueError"] * 4


def test_fly_compile_and_kexpr_refuse_too_many_alleles():
    out = run_limited("""
        import numpy as np
        import immunooptidrone as iod
        ev = iod.Evaluator("cpu")
        world = iod.World.builtin("sar")
        big = np.broadcast_to(np.zeros(500, dtype=np.uint8), (10**7, 500))
        texts = ["l" * 500] * 10**7
        for call in [lambda: ev.fly(world, big, head=6),
                     lambda: ev.fly(world, texts, head=6),
                     lambda: iod.compile(big, 6),
                     lambda: iod.compile(texts, 6),
                     lambda: iod.kexpr(big, 6)]:
            try:
                call()
                print("flew")
            except ValueError as e:
                print("limit" in str(e))
    """)
    assert out.split() == ["True"] * 5


# Start and target


def test_a_start_or_target_of_three_values_is_refused():
    m = exactly(ValueError, iod.World, start=(100, 120, 999))
    assert "start" in m and "2" in m
    m = exactly(ValueError, iod.World, target=(100,))
    assert "target" in m
    m = exactly(ValueError, iod.Run, config={"scenario": {"start": [1.0, 2.0, 3.0]}}, backend="cpu")
    assert "start" in m
    assert iod.World(start=(100, 120)).start == (100.0, 120.0)


# NumPy scalars


def test_numpy_scalars_and_arrays_in_configs():
    w = iod.World(lifespan=np.int64(50), start=np.array([100.0, 120.0]),
                  weights={"dWeight": np.float32(0.5), "hWeight": np.float64(0.25)},
                  max_speed=np.float32(3.0), constraints=np.bool_(False))
    assert w.lifespan == 50 and w.start == (100.0, 120.0)
    assert dict(w.weights)["dWeight"] == 0.5 and not w.constraints
    opt = iod.Optimizer(config={"pSize": np.int64(30), "generations": np.uint8(2),
                                "nGenes": np.int32(3), "hLength": np.int16(4)})
    assert len(opt.ask()["kexpr"]) == 30 and opt.genes == 3
    run = iod.Run(config={"pSize": np.int64(12), "nGenes": 2, "hLength": 3},
                  generations=np.int64(1), seed=np.int64(4), backend="cpu", plots=False)
    assert len(list(run)) == 2


# Missing files


def test_a_missing_file_raises_file_not_found(tmp_path, cli):
    from conftest import cli_error

    missing_map = str(tmp_path / "nowhere.png")
    missing_toml = str(tmp_path / "nowhere.toml")
    _, _, err = cli("fly", "--backend", "cpu", "--head", HEAD, "--landscape", missing_map, "a" * L,
                    check=False)
    assert exactly(FileNotFoundError, iod.World, landscape=missing_map) == cli_error(err)
    assert exactly(FileNotFoundError, iod.Run, config={"scenario": {"landscape": missing_map}},
                   backend="cpu") == cli_error(err)
    _, _, err = cli("run", "--config", missing_toml, "--backend", "cpu", check=False)
    assert exactly(FileNotFoundError, iod.World.from_config, missing_toml) == cli_error(err)
    assert exactly(FileNotFoundError, iod.Run, config=missing_toml, backend="cpu") == cli_error(err)
    assert exactly(FileNotFoundError, iod.Optimizer, config=missing_toml) == cli_error(err)
    exactly(FileNotFoundError, iod.Run.resume, str(tmp_path / "none"))
    with pytest.raises(OSError):
        iod.World(landscape=missing_map)


# Ask/tell


@pytest.fixture
def opt(tmp_path):
    p = tmp_path / "gep.toml"
    p.write_text(SMALL.format(algorithm="gep"))
    return iod.Optimizer(config=str(p))


def test_one_tell_per_ask(opt):
    n = len(opt.ask()["kexpr"])
    opt.tell(np.zeros(n))
    assert opt.generation == 0
    m = exactly(ValueError, opt.tell, np.zeros(n))
    assert "ask" in m
    assert opt.generation == 0
    n = len(opt.ask()["kexpr"])
    opt.tell(np.zeros(n))
    assert opt.generation == 1


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_fitness_or_component_is_refused(opt, bad):
    n = len(opt.ask()["kexpr"])
    f = np.zeros(n)
    f[3] = bad
    m = exactly(ValueError, opt.tell, f)
    assert "3" in m
    c = np.zeros((n, 4))
    c[5, 2] = bad
    m = exactly(ValueError, opt.tell, np.zeros(n), components=c)
    assert "5" in m
    opt.tell(np.zeros(n))
    assert opt.generation == 0


def test_a_negative_fitness_is_taken(opt):
    n = len(opt.ask()["kexpr"])
    opt.tell(-np.arange(n, dtype=np.float64))
    assert opt.best["fitness"] == -(n - 1)


# Compiled programs


def test_head_or_constants_with_compiled_programs_are_refused():
    ev = iod.Evaluator("cpu")
    world = iod.World.builtin("sar")
    g = iod.random_genomes(5, 2, HEAD)
    p = iod.compile(g["alleles"], HEAD, g["constants"])
    assert "compiled" in exactly(ValueError, ev.fly, world, p, head=HEAD)
    assert "compiled" in exactly(ValueError, ev.fly, world, p, constants=g["constants"])
    assert len(ev.fly(world, p)["fitness"]) == 5


# Typed dicts


def test_the_typed_dicts_of_the_stubs_exist_at_runtime():
    from immunooptidrone import Flights, Genomes, Population, Record  # noqa: F401

    ev = iod.Evaluator("cpu")
    g = iod.random_genomes(3, 2, HEAD, strings=True)
    assert set(g) == set(Genomes.__annotations__)
    assert set(ev.fly(iod.World.builtin("sar"), g["kexpr"], head=HEAD)) == set(Flights.__annotations__)
    run = iod.Run(config={"pSize": 6, "nGenes": 2, "hLength": 3}, generations=1, backend="cpu",
                  plots=False)
    assert set(next(iter(run))) == set(Record.__annotations__)
    assert set(run.population()) == set(Population.__annotations__)
    assert Genomes.__total__ is False and Flights.__total__ is True
