"""The documentation's generated parts are up to date, and every declared parameter is shown."""

import subprocess
import sys
from pathlib import Path

from markdown_tables import tables
from tadmp.cli import build_parser
from tadmp.config import ExecutorConfig, LearnConfig, settings
from tadmp.ros2.parameters import PARAMETERS

ROOT = Path(__file__).parents[1]


def test_the_generated_parts_of_every_page_are_up_to_date():
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "generate_docs.py"), "--check"],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr


def _first_column(page, header0="name"):
    names = []
    for _, header, rows in tables(page):
        if header and header[0] == header0:
            names += [r[0].strip("`") for r in rows]
    return names


def test_every_node_parameter_is_in_the_help_and_in_the_ros2_page():
    help_text = build_parser()._subparsers._group_actions[0].choices["ros2"]
    run = help_text._subparsers._group_actions[0].choices["run"].format_help()
    for p in PARAMETERS:
        assert f"  {p.name}: " in run, p.name
    page = (ROOT / "docs" / "ros2.md").read_text()
    assert _first_column(page) == [p.name for p in PARAMETERS]


def test_every_setting_is_in_the_configuration_page():
    page = (ROOT / "docs" / "configuration.md").read_text()
    names = _first_column(page)
    for cls in (LearnConfig, ExecutorConfig):
        for s in settings(cls):
            assert s.name in names, s.name
            assert s.help, f"{s.name} has no help text"


def test_a_parameter_missing_from_a_page_is_seen(tmp_path):
    """The check can fail: a page whose table lost a row is out of date."""
    sys.path.insert(0, str(ROOT / "tools"))
    import generate_docs

    page = (ROOT / "docs" / "ros2.md").read_text()
    line = next(x for x in page.splitlines() if x.startswith("| `twist_timeout_s`"))
    assert generate_docs.render(page.replace(line + "\n", "")) == page


def test_the_readmes_python_example_runs():
    import re

    import pytest

    pytest.importorskip("mujoco")
    text = (ROOT / "README.md").read_text()
    code = re.search(r"## In Python\n\n```python\n(.*?)```", text, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["run"].summary["success"]
