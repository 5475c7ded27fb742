"""The README's Python example runs."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_readme_example_runs(tmp_path):
    text = (ROOT / "README.md").read_text().split("## From Python")[1]
    code = text.split("```python\n")[1].split("```")[0]
    assert len(code.strip().splitlines()) <= 11
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "best random drone" in p.stdout
