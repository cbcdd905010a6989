"""The peg-in-hole task as a robosuite environment: a robosuite arm, its gripper holding a square
peg by friction, and a fixture with a square hole on robosuite's table.

Built from robosuite's own parts (``ManipulationEnv``, ``TableArena``, ``BoxObject``,
``CompositeObject``, ``ManipulationTask``); the arm runs under robosuite's operational-space
controller (OSC_POSE), with absolute world-frame pose targets. This module imports robosuite:
only :mod:`tadmp.sim.arm` loads it, and only when an arm scene is built (the ``robosuite``
extra, in its own environment: see ``docs/arms.md``).
"""

# mypy: disable-error-code="no-untyped-def,misc,no-any-unimported"

from __future__ import annotations

from typing import Any

import numpy as np
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import TableArena
from robosuite.models.objects import BoxObject, CompositeObject
from robosuite.models.tasks import ManipulationTask
from robosuite.utils.mjcf_utils import array_to_string

__all__ = ["PegHoleTask"]


class PegHoleTask(ManipulationEnv):
    """One arm, a peg in its gripper and a fixture on the table (robosuite environment).

    ``geometry`` holds the task's sizes (m): ``peg_size`` (side), ``peg_length``, ``hole_size``
    (side), ``hole_depth``, ``fixture_xy`` (the hole's centre on the table), ``fixture_height``
    (its top above the table), ``friction`` (sliding, peg and fixture), ``peg_mass`` (kg), and
    ``debris_depth`` (a block in the hole that far below its top; None: a clear hole),
    ``peg_contact`` and ``fixture_contact`` (MuJoCo contact attributes of each), ``table_top``
    (the height of robosuite's table top, m). Every other
    keyword goes to robosuite's ``ManipulationEnv``. The peg is placed in the closed gripper by
    :meth:`place_peg`; the environment has no reward (a task, not a learning problem).
    """

    def __init__(self, robots: str, geometry: dict[str, Any], **kwargs: Any) -> None:
        self.geometry = dict(geometry)
        super().__init__(robots=robots, **kwargs)

    # --------------------------------------------------------------- model
    def _load_model(self) -> None:
        super()._load_model()
        g = self.geometry
        table = (0.8, 0.8, 0.05)
        robot = self.robots[0].robot_model
        robot.set_base_xpos(robot.base_xpos_offset["table"](table[0]))
        arena = TableArena(table_full_size=table, table_friction=(1.0, 0.005, 0.0001),
                           table_offset=(0.0, 0.0, float(g["table_top"])))  # fmt: skip
        arena.set_origin([0, 0, 0])
        friction = (float(g["friction"]), 0.005, 0.0001)
        s, L = float(g["peg_size"]), float(g["peg_length"])
        self.peg = BoxObject(name="peg", size=[s / 2, s / 2, L / 2], rgba=[0.8, 0.5, 0.2, 1.0],
                             friction=friction, density=float(g["peg_mass"]) / (s * s * L))  # fmt: skip
        self.fixture = CompositeObject(name="fixture", joints=None, **self._fixture_geoms(friction))
        for obj, contact in ((self.peg, g["peg_contact"]), (self.fixture, g["fixture_contact"])):
            for geom in obj.get_obj().iter("geom"):  # their contacts set their own stiffness
                for key, value in contact.items():
                    geom.set(key, array_to_string(np.atleast_1d(value)))
        x, y = (float(v) for v in g["fixture_xy"])
        self.fixture.get_obj().set(
            "pos", array_to_string([x, y, float(g["table_top"]) + g["fixture_height"] / 2])
        )
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[robot],
                                      mujoco_objects=[self.peg, self.fixture])  # fmt: skip

    def _fixture_geoms(self, friction: tuple[float, float, float]) -> dict[str, Any]:
        """Four walls round a square hole and a floor under it (and the debris, if any), as the
        boxes of one fixed composite object centred on the hole."""
        g = self.geometry
        h, a, depth = float(g["fixture_height"]), float(g["hole_size"]) / 2, float(g["hole_depth"])
        w = 0.03  # wall thickness (m)
        out = a + w
        locs, sizes = [], []
        for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if sx:
                locs.append((sx * (a + w / 2), 0.0, 0.0))
                sizes.append((w / 2, out, h / 2))
            else:
                locs.append((0.0, sy * (a + w / 2), 0.0))
                sizes.append((a, w / 2, h / 2))
        floor = h - depth  # the floor under the hole, up to the hole's bottom
        locs.append((0.0, 0.0, -h / 2 + floor / 2))
        sizes.append((a, a, floor / 2))
        if g.get("debris_depth") is not None:
            top = h / 2 - float(g["debris_depth"])
            bottom = -h / 2 + floor
            locs.append((0.0, 0.0, (top + bottom) / 2))
            sizes.append((a, a, (top - bottom) / 2))
        n = len(locs)
        return {"total_size": [out, out, h / 2], "geom_types": ["box"] * n,
                "geom_locations": locs, "geom_sizes": sizes,
                "geom_frictions": [friction] * n, "geom_rgbas": [[0.4, 0.4, 0.45, 1.0]] * n,
                "locations_relative_to_center": True, "density": 1000.0}  # fmt: skip

    def _setup_references(self) -> None:
        super()._setup_references()
        self.peg_body = self.sim.model.body_name2id(self.peg.root_body)
        self.peg_joint = self.peg.joints[0]

    def place_peg(self, position: np.ndarray, quat_wxyz: np.ndarray) -> None:
        """Put the peg's centre at ``position`` (3,) (m) with orientation ``quat_wxyz`` (4,),
        at rest."""
        self.sim.data.set_joint_qpos(self.peg_joint, np.concatenate([position, quat_wxyz]))
        self.sim.data.set_joint_qvel(self.peg_joint, np.zeros(6))
        self.sim.forward()

    def reward(self, action=None) -> float:
        return 0.0

    def _check_success(self) -> bool:
        return False
