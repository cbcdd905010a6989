"""The layering: no module imports from a layer above its own (the design document's rules)."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).parents[1] / "src" / "tadmp"

# the layers, lowest first; a module may import its own layer and any below it
LAYERS = (
    ("base", ("tadmp._version", "tadmp.errors", "tadmp.config", "tadmp._validation",
              "tadmp._files")),
    ("core", ("tadmp.core",)),
    ("types", ("tadmp.types",)),
    ("data", ("tadmp.data",)),
    ("model", ("tadmp.model",)),
    ("executor", ("tadmp.executor",)),
    ("adapters", ("tadmp.sim", "tadmp.ros2")),
    ("wiring", ("tadmp.eval", "tadmp.cli")),
    ("face", ("tadmp",)),
)  # fmt: skip


def _layer(module):
    best = None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if module == p or module.startswith(p + "."):
                if best is None or len(p) > best[1]:
                    best = (i, len(p))
    return best[0]


def _module(path):
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path):
    """Every tadmp module that ``path`` imports, at the top or inside a function."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.split(".")[0] == "tadmp")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] == "tadmp":
                yield node.module


MODULES = sorted(SRC.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_import_runs_upward(path):
    me = _module(path)
    mine = _layer(me)
    upward = [m for m in _imports(path) if _layer(m) > mine]
    assert upward == [], (f"{me} ({LAYERS[mine][0]}) imports from a higher layer: "
                          f"{[(m, LAYERS[_layer(m)][0]) for m in upward]}")  # fmt: skip


def test_the_simulator_does_not_import_the_ros2_adapter():
    for path in MODULES:
        if _module(path).startswith("tadmp.sim"):
            assert [m for m in _imports(path) if m.startswith("tadmp.ros2")] == [], path


def test_the_simulator_and_fault_injector_build_observations_without_the_loop():
    for name in ("env.py", "faults.py"):
        assert "tadmp.executor" not in set(_imports(SRC / "sim" / name)), name


def test_the_layer_rule_sees_an_upward_import():
    assert _layer("tadmp.core.dmp") < _layer("tadmp.executor") < _layer("tadmp.eval.report")
    assert _layer("tadmp") > _layer("tadmp.cli")
