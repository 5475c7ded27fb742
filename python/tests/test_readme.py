"""The README's Python example runs."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_readme_example_runs(tmp_path):
    text = (ROOT / "README.md").read_text().split("## From Python")[1]
    code = text.split("```python\n")[1].split("```")[0]
    assert len(code.strip().splitlines()) <= 13
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "best random drone" in p.stdout
    # The ask/tell optimiser it creates is used: it ran its generations.
    assert "clonal selection's best after 2 generations" in p.stdout, p.stdout


def test_importing_from_inside_python_says_why_not():
    """From inside python/ the source folder shadows the installed package; its import
    fails with a message that says so and what to do, not a bare ModuleNotFoundError."""
    p = subprocess.run([sys.executable, "-c", "import immunooptidrone"], capture_output=True, text=True,
                       cwd=ROOT / "python", timeout=60)
    assert p.returncode != 0
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: ") and "source folder" in last and "outside python/" in last, p.stderr
