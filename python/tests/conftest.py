"""Shared fixtures: the command-line binary (IMMUNOOPTIDRONE_BIN, else the workspace's
target/release/immunooptidrone) and small configs."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures"

SMALL = """\
algorithm = "{algorithm}"
seed = 1
generations = 6
pSize = 24
nGenes = 4
hLength = 4

[scenario]
landscape = "sar"
"""


def binary():
    path = os.environ.get("IMMUNOOPTIDRONE_BIN", str(ROOT / "target" / "release" / "immunooptidrone"))
    if not pathlib.Path(path).is_file():
        pytest.fail(f"no immunooptidrone binary at {path}: set IMMUNOOPTIDRONE_BIN or cargo build --release")
    return path


@pytest.fixture
def cli():
    """Runs the binary; returns (returncode, stdout, stderr)."""

    def run(*args, check=True):
        p = subprocess.run([binary(), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"immunooptidrone {' '.join(map(str, args))}: {p.stderr}")
        return p.returncode, p.stdout, p.stderr

    return run


@pytest.fixture
def cli_json(cli):
    def run(*args):
        return json.loads(cli(*args)[1])

    return run


@pytest.fixture
def small_config(tmp_path):
    """A small config file of an algorithm."""

    def make(algorithm="gep", extra=""):
        p = tmp_path / f"{algorithm}.toml"
        p.write_text(SMALL.format(algorithm=algorithm) + extra)
        return p

    return make


def cli_error(stderr):
    """The CLI's one-line message, less its 'error: ' prefix."""
    line = [l for l in stderr.strip().splitlines() if l.strip()][-1]
    return line.removeprefix("error: ").strip()
