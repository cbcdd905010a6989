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

__all__ = ["EXECUTOR_PARAMETERS", "PARAMETERS", "from_ros", "markdown_table", "names", "ros_type"]

EXECUTOR_PARAMETERS = ("recovery", "max_speed", "force_limit_n", "sensor_timeout_s",
                       "resume_timeout_s", "strategy", "contact_tolerance_m", "contact_wait_s",
                       "contact_force_n", "probe_depth_m", "jam_depth_m", "insertion_alone_m",
                       "wedge_ratio", "entry_depth_m", "progress_slack_s",
                       "progress_gap_m", "drop_force_n", "drop_hold_s",
                       "slip_depth_m")  # fmt: skip
"""The executor's settings that the node offers as parameters (the others keep their defaults).
An optional positive one (``float | None``) is a ``DOUBLE`` whose 0 stands for none
(:func:`from_ros`)."""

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


def _zero_is_none(p: Setting) -> bool:
    """An optional positive setting: ROS 2 has no none, and 0 is no valid value of it."""
    return p.positive and "None" in p.type and ros_type(p) == "DOUBLE"


def default(p: Setting) -> Any:
    """The default the node declares: the config's (a list for an array, 0.0 for none where
    :func:`from_ros` reads 0 as none)."""
    value = getattr(NODE, p.name) if hasattr(NODE, p.name) else getattr(EXECUTOR, p.name)
    if value is None and _zero_is_none(p):
        return 0.0
    return list(value) if isinstance(value, tuple) else value


def from_ros(p: Setting, value: Any) -> Any:
    """The setting's value from the parameter's: none for 0 where the setting is optional and
    positive, else as given."""
    if _zero_is_none(p) and value is not None and float(value) == 0.0:
        return None
    return value


def markdown_table() -> str:
    """The parameters' table of ``docs/ros2.md``."""
    return _table(PARAMETERS)
