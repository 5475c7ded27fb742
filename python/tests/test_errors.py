"""Every bad input raises ValueError with the command line's one-line message, never a
PanicException."""

import numpy as np
import pytest

import immunooptidrone as iod

from conftest import cli_error

HEAD = 4
L = HEAD + 3 * HEAD + 1


@pytest.fixture(scope="module")
def ev():
    return iod.Evaluator("cpu")


@pytest.fixture(scope="module")
def world():
    return iod.World.builtin("sar")


def raises(fn, *args, _kind=ValueError, **kwargs):
    with pytest.raises(Exception) as e:
        fn(*args, **kwargs)
    assert type(e.value) is _kind, f"{type(e.value).__name__}: {e.value}"
    message = str(e.value)
    assert "\n" not in message
    return message


def raises_missing(fn, *args, **kwargs):
    """A file that does not exist: FileNotFoundError (an OSError), the same one line."""
    return raises(fn, *args, _kind=FileNotFoundError, **kwargs)


def test_a_bad_kexpression_says_what_the_cli_says(ev, world, cli):
    bad = "IZaaaaaaaaaaaaaaa"
    code, _, err = cli("fly", "--backend", "cpu", "--head", HEAD, bad, check=False)
    assert code != 0
    m = raises(ev.fly, world, [bad], head=HEAD)
    assert cli_error(err) in m


def test_a_function_in_a_tail_says_what_the_cli_says(ev, world, cli):
    text = "I" * HEAD + "I" + "a" * (L - HEAD - 1)
    code, _, err = cli("fly", "--backend", "cpu", "--head", HEAD, text, check=False)
    assert code != 0
    assert cli_error(err) in raises(ev.fly, world, [text], head=HEAD)
    codes = np.zeros((1, L), dtype=np.uint8)
    codes[0, HEAD] = 13
    m = raises(ev.fly, world, codes, head=HEAD)
    assert cli_error(err).removeprefix("bad K-expression: ") in m


def test_a_wrong_length_says_what_the_cli_says(ev, world, cli):
    text = "a" * (L + 1)
    _, _, err = cli("fly", "--backend", "cpu", "--head", HEAD, text, check=False)
    want = cli_error(err).removeprefix("bad K-expression: ")
    assert want in raises(ev.fly, world, np.zeros((2, L + 1), dtype=np.uint8), head=HEAD)


def test_wrong_dtypes_and_shapes(ev, world):
    assert "int64" in raises(ev.fly, world, np.zeros((2, L), dtype=np.int64), head=HEAD)
    assert "shape" in raises(ev.fly, world, np.zeros(L, dtype=np.uint8), head=HEAD)
    raises(ev.fly, world, np.zeros((2, L), dtype=np.uint8), head=HEAD,
           constants=np.zeros((2, L), dtype=np.float32))
    raises(ev.fly, world, np.zeros((2, L), dtype=np.uint8), head=HEAD,
           constants=np.zeros((3, L)))
    raises(ev.fly, world, np.full((2, L), 15, dtype=np.uint8), head=HEAD)
    raises(ev.fly, world, np.full((2, L), 12, dtype=np.uint8), head=HEAD,
           constants=np.full((2, L), np.nan))
    raises(ev.fly, world, np.full((2, L), 12, dtype=np.uint8), head=HEAD,
           constants=np.full((2, L), 1e9))
    raises(ev.fly, world, "a" * L, head=HEAD)
    raises(ev.fly, world, [1, 2], head=HEAD)
    raises(ev.fly, world, ["a" * L])
    raises(ev.fly, world, ["a" * L], head=0)
    raises(iod.random_genomes, 10, 0, HEAD)
    raises(iod.Evaluator, "tpu")


def test_a_bad_config_key_says_what_the_cli_says(tmp_path, cli, small_config):
    cfg = small_config(extra="colour = 3\n")
    code, _, err = cli("run", "--config", cfg, "--out", tmp_path / "r", "--backend", "cpu", check=False)
    assert code != 0
    want = cli_error(err)
    assert raises(iod.Run, config=str(cfg), backend="cpu") == want
    assert raises(iod.World.from_config, str(cfg)) == want
    assert raises(iod.Optimizer, config=str(cfg)) == want
    assert "unknown field `colour`" in raises(iod.Run, config={"colour": 3})
    assert "pSize" in raises(iod.Run, config={"pSize": 0})
    raises(iod.Optimizer, algorithm="annealing")


def test_a_missing_map_says_what_the_cli_says(tmp_path, cli):
    missing = str(tmp_path / "nowhere.png")
    code, _, err = cli("fly", "--backend", "cpu", "--head", HEAD, "--landscape", missing, "a" * L, check=False)
    assert code != 0
    assert raises_missing(iod.World, landscape=missing) == cli_error(err)
    assert raises_missing(iod.Run, config={"scenario": {"landscape": missing}}, backend="cpu") == cli_error(err)


def test_bad_scenario_values(cli):
    raises(iod.World, start=(100, 120, 999))
    raises(iod.World, lifespan=0)
    raises(iod.World, goal="sideways")
    raises(iod.World, weights={"zWeight": 1.0})
    raises(iod.World.builtin, "nowhere")
    raises(iod.World, start=(1e9, 0.0))


def test_bad_tells(small_config):
    opt = iod.Optimizer(config=str(small_config()))
    raises(opt.tell, np.zeros(3))  # no ask yet
    asked = opt.ask()
    n = len(asked["kexpr"])
    raises(opt.tell, np.zeros(n + 1))
    raises(opt.tell, np.zeros(n, dtype=np.float32))
    raises(opt.tell, [0.0] * n)
    raises(opt.tell, np.full(n, np.nan))
    raises(opt.tell, np.zeros(n), components=np.zeros((n, 3)))
    opt.tell(np.zeros(n))
    assert opt.generation == 0


def test_an_existing_run_directory_is_refused(tmp_path, small_config, cli):
    cfg = small_config()
    out = tmp_path / "r"
    iod.Run(config=str(cfg), out=str(out), backend="cpu", plots=False).wait()
    code, _, err = cli("run", "--config", cfg, "--out", out, "--backend", "cpu", check=False)
    assert code != 0
    assert raises(iod.Run, config=str(cfg), out=str(out), backend="cpu") == cli_error(err)
    raises_missing(iod.Run.resume, str(tmp_path / "none"))
