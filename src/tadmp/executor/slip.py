"""The slip watch: a tool that goes down while it presses straight down has lost its part's place.

A part on the fixture's surface holds the tool where it is: pressing harder does not move it.
A grasp held by friction gives way instead. Once the press passes the grip, the part slides up in
the fingers and the tool goes down over it, at a press no higher than the grip. A force threshold
sees nothing unusual, and neither does the progress watch, since the tool follows its setpoint.
The replay goes on, and the part ends short of its depth by how far it slid.

The rule, judged while the replay or a search runs (not while the probe goes down under a
lighter tool's reading). A search presses on the rim under force control, as hard as its own
contact force, which may pass the grip too; on the rim the tool cannot go down, and where the
search finds the hole the press ends. A span begun in the replay goes on into the search:
the part slides on as the search takes over.

- a tick pressing straight down extends a span: ``F_z`` at least the contact force (the contact
  watch's) and ``F_z >= VERTICAL |F|``. Sliding on a surface with friction ``mu`` keeps
  ``F_z / |F| = 1 / sqrt(1 + mu^2)``, 0.96 at 0.3. A part in the hole pressed on a wall pushes
  mostly sideways. Any other tick ends the span;
- the tool more than ``slip_depth_m`` below its height at the span's first tick: the part slipped
  (``part_slipped``), retract.

The depth must be more than a grasp offset tilts a part on the rim into the hole's mouth (a few
millimetres, as for ``jam_depth_m``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["NONE", "VERTICAL", "SlipWatch"]

FloatArray = NDArray[np.float64]

VERTICAL = 0.9
"""A press straight down: ``F_z`` at least this fraction of ``|F|``."""

NONE = 1e300
"""The span's top when there is no span (the fused tick's state is finite)."""


class SlipWatch:
    """Whether the part has slid in the gripper, from the tool's descent under a vertical press.

    Parameters
    ----------
    force_n : float or None
        The press (N, ``F_z``) a span needs: the contact watch's contact force; None: off.
    depth_m : float or None
        ``slip_depth_m``: the descent (m) under the press that is a slip; None: off.
    """

    def __init__(self, force_n: float | None, depth_m: float | None) -> None:
        self.enabled = force_n is not None and depth_m is not None
        self.force_n = force_n if self.enabled and force_n is not None else math.inf
        self.depth_m = depth_m if depth_m is not None else math.inf
        self.top = NONE
        """The tool's height at the span's first tick (m); :data:`NONE`: no span."""

    def reset(self) -> None:
        """A new execution: no span."""
        self.top = NONE

    def note(self, judged: bool, z: float, force: FloatArray) -> str | None:
        """A tick at height ``z`` (m) with the force ``force`` (F,) (N; its first 3 are the
        force), ``judged`` while the replay or a search runs: the message of ``part_slipped``,
        or None."""
        fz = float(force[2])
        f2 = float(force[0]) ** 2 + float(force[1]) ** 2 + fz * fz
        if not (judged and fz >= self.force_n and fz * fz >= VERTICAL * VERTICAL * f2):
            self.top = NONE
            return None
        if self.top >= NONE:
            self.top = z
            return None
        down = self.top - z
        if not down > self.depth_m:
            return None
        return (f"the tool went {1e3 * down:.1f} mm down while pressing straight down at "
                f"{fz:.1f} N (slip_depth_m {1e3 * self.depth_m:.1f} mm): the part slid up in the "
                "gripper, a grip weaker than the press, or what it rests on gave way: "
                "retracting")  # fmt: skip

    def scores(self, z: FloatArray, force: FloatArray) -> FloatArray:
        """The rule over a whole logged run (replay and search), as a score per sample (n,):
        the descent since the span's first tick over ``slip_depth_m`` on each sample of a span
        (past 1 where the online watch aborts), ``-inf`` elsewhere, for the evaluation's ROC.

        ``z`` (n,) is the tool's height (m), ``force`` (n, 3+) the force (N). The state of the
        watch is untouched."""
        zz = np.asarray(z, dtype=np.float64)
        f = np.asarray(force, dtype=np.float64)[:, :3]
        out = np.full(zz.shape[0], -np.inf)
        if not self.enabled or zz.shape[0] == 0:
            return out
        fz = f[:, 2]
        span = (fz >= self.force_n) & (fz * fz >= VERTICAL * VERTICAL * (f * f).sum(axis=1))
        first = span & ~np.concatenate(([False], span[:-1]))
        top = zz[np.flatnonzero(first)][np.cumsum(first) - 1] if first.any() else zz
        out[span] = (top[span] - zz[span]) / self.depth_m
        return out

    # ------------------------------------------------------------ the fused tick's slots
    def compiled_constants(self) -> dict[str, float]:
        return {"slip_n": self.force_n if math.isfinite(self.force_n) else NONE,
                "slip_depth": self.depth_m if math.isfinite(self.depth_m) else NONE,
                "slip_vertical2": VERTICAL * VERTICAL}  # fmt: skip

    def packed_state(self) -> dict[str, float]:
        """``slip_top``: the span's top (m), :data:`NONE` without one."""
        return {"slip_top": self.top}

    def unpack_state(self, state: dict[str, float]) -> None:
        self.top = float(state["slip_top"])
