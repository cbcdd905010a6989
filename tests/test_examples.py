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
    assert "search found the hole" in res.stdout
    assert (tmp_path / "quickstart_run.csv").stat().st_size > 100_000


def test_ros2_bag(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("rosbags")
    res = subprocess.run([sys.executable, str(EXAMPLES / "ros2_bag.py")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "trained on demo.mcap" in res.stdout
    accuracy = float(res.stdout.split("stage accuracy ")[1].split(" %")[0])
    assert accuracy > 90.0
    assert (tmp_path / "other.mcap").is_file() and (tmp_path / "model.npz").is_file()
