"""Rewrite the generated parts of the documentation from the code's declarations.

Run: python tools/generate_docs.py [--check]

A generated part of a page sits between ``<!-- generated: NAME -->`` and ``<!-- end generated -->``;
NAME says what fills it (:data:`PARTS`). ``--check`` rewrites nothing and exits 1 when a page is out
of date (``tests/test_docs.py`` runs it so).
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r"(<!-- generated: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)",
                  re.S)  # fmt: skip


def _config(cls_name: str) -> Callable[[], str]:
    def table() -> str:
        import tadmp.config as config

        return config.markdown_table(config.settings(getattr(config, cls_name)))

    return table


def _ros2() -> str:
    from tadmp.ros2.parameters import markdown_table

    return markdown_table()


def _modes() -> str:
    from tadmp.core.modes import markdown_table

    return markdown_table()


PARTS: dict[str, Callable[[], str]] = {
    "ros2-parameters": _ros2,
    "learn-settings": _config("LearnConfig"),
    "executor-settings": _config("ExecutorConfig"),
    "sim-settings": _config("SimConfig"),
    "mode-table": _modes,
}


def render(text: str) -> str:
    """``text`` with every generated part filled anew (an unknown NAME is a ``KeyError``)."""

    def fill(m: re.Match[str]) -> str:
        return m.group(1) + PARTS[m.group("name")]().rstrip("\n") + "\n" + m.group(4)

    return MARK.sub(fill, text)


def stale(root: Path = ROOT) -> list[Path]:
    """The pages under ``root/docs`` (and the README) whose generated parts are out of date."""
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    return [p for p in pages if p.exists() and render(p.read_text()) != p.read_text()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="report out-of-date pages, change none")
    args = ap.parse_args()
    old = stale()
    if args.check:
        for p in old:
            print(f"out of date: {p.relative_to(ROOT)} (run python tools/generate_docs.py)")
        return 1 if old else 0
    for p in old:
        p.write_text(render(p.read_text()))
        print(f"rewrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
