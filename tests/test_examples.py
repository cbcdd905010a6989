"""Every example runs (in a temporary folder) and says what it should."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_quickstart(tmp_path):
    pytest.importorskip("mujoco")
    res = subprocess.run([sys.executable, str(EXAMPLES / "quickstart.py")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "success=True" in res.stdout
    assert "spiral search found the hole" in res.stdout
    assert (tmp_path / "quickstart_run.csv").stat().st_size > 100_000
