"""The interop examples run: DEAP's eaSimple with one fly call per generation, and
ask/tell with a fitness computed in NumPy."""

import pathlib
import subprocess
import sys

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def run(name, *args):
    p = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True,
                       text=True, timeout=300, cwd=EXAMPLES.parents[1])
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_deap_batch():
    out = run("deap_batch.py", "--generations", "3", "--population", "30")
    assert "one fly call per generation" in out and "best fitness" in out
    assert len([l for l in out.splitlines() if l.strip()[:1].isdigit()]) == 4


def test_external_fitness():
    for algorithm in ["gep", "clonal"]:
        out = run("external_fitness.py", "--generations", "3", "--algorithm", algorithm)
        asks = 1 + 3 * (1 if algorithm == "gep" else 2)
        assert f"{asks} asks" in out
