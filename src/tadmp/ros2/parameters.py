"""The ROS 2 node's parameters, declared once: the node's settings and some of the executor's.

Each parameter is a field of :class:`~tadmp.config.NodeConfig`, or of
:class:`~tadmp.config.ExecutorConfig` when its name is in :data:`EXECUTOR_PARAMETERS`, with its
default, unit, bounds and help. The node declares exactly these (:func:`ros_default` gives what
rclpy is handed), ``tadmp ros2 run --help`` lists them and ``docs/ros2.md`` holds their table
(:func:`markdown_table`); ``tests/ros2`` fails when one of them drifts. No rclpy here.
"""

from __future__ import annotations

from typing import Any

from tadmp.config import EXECUTOR, NODE, ExecutorConfig, NodeConfig, Setting, settings
from tadmp.config import markdown_table as _table

__all__ = ["EXECUTOR_PARAMETERS", "PARAMETERS", "markdown_table", "names", "ros_type"]

EXECUTOR_PARAMETERS = ("recovery", "max_speed", "force_limit_n", "sensor_timeout_s",
                       "resume_timeout_s", "strategy")  # fmt: skip
"""The executor's settings that the node offers as parameters (the others keep their defaults)."""

PARAMETERS: tuple[Setting, ...] = (
    *settings(NodeConfig),
    *(s for s in settings(ExecutorConfig) if s.name in EXECUTOR_PARAMETERS),
)
"""Every parameter of the node, in the order it declares them."""


def names() -> list[str]:
    return [p.name for p in PARAMETERS]


def ros_type(p: Setting) -> str:
    """The rclpy parameter type of ``p``: ``BOOL``, ``INTEGER``, ``DOUBLE``, ``STRING`` or
    ``DOUBLE_ARRAY``."""
    t = p.type.replace(" ", "")
    if t.startswith("tuple"):
        return "DOUBLE_ARRAY"
    for prefix, kind in (("bool", "BOOL"), ("int", "INTEGER"), ("float", "DOUBLE"),
                         ("str", "STRING")):  # fmt: skip
        if t.startswith(prefix):
            return kind
    raise TypeError(f"no ROS 2 parameter type for {p.name} ({p.type})")


def default(p: Setting) -> Any:
    """The default the node declares: the config's (a list for an array)."""
    value = getattr(NODE, p.name) if hasattr(NODE, p.name) else getattr(EXECUTOR, p.name)
    return list(value) if isinstance(value, tuple) else value


def markdown_table() -> str:
    """The parameters' table of ``docs/ros2.md``."""
    return _table(PARAMETERS)
