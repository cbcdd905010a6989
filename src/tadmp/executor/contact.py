"""The contact watch: the demonstration touched the part at a known phase and height; a run that
touches elsewhere, or not at all, has a failure that no force threshold sees.

The demonstration's first contact stage (the alignment of the paper's three) starts at phase
``t_c`` (s) with the tool ``h`` above the goal along +z (``TaskModel.stage_start_positions``).
While the replay has not touched yet, the watch compares each tick with that:

- ``|F|`` reaches the contact force (half the magnitude of the demonstrated contact stage's mean
  force, or the executor's ``contact_force_n``): the first contact. Its height above this
  execution's goal, against ``h``: more than ``contact_tolerance_m`` higher is a displaced
  fixture or an obstacle (``fixture_displaced``; a contact beyond :data:`FIXTURE_RANGE_M` is no
  fixture at all, a sensor bias or a collision, and is left to the failure detector). A lower
  first contact is not judged: a grasp offset can put the part into the hole's mouth past the
  rim, where it touches later and lower, as on a lowered fixture;
- the phase passes ``t_c + contact_wait_s`` without a contact: the part is missing or the fixture
  is lower than demonstrated (``no_contact``). Off by default: a part that enters the hole
  without touching its rim reads the same, and an empty gripper cannot be told from it by force
  and position. An execution at its goal with nothing touched probes below it instead
  (:mod:`tadmp.executor.probe`): a touch there ends ``done``, none ``no_contact``
  (:meth:`unseated`); with the probe off it ends ``done`` saying so (:meth:`untouched`, the
  event ``untouched`` before ``done``).

After the first contact the watch knows where the fixture's surface is, so a failure flagged with
the tool more than ``jam_depth_m`` below it is a jam inside the hole (``blocked``): no lateral
search can help there, unless the tool is within ``jam_depth_m`` of the goal: the part is at the
bottom. (A grasp offset tilts the part on the rim by a few millimetres: the depth
of a jam must be more than that.) The supervisor names the jam only once the tool has stopped
going down: a part sliding up in the gripper presses as hard as a blocked one, but the tool goes
on down over it.

With ``insertion_alone_m`` (5 mm by default), that far below the first contact and above the
goal (:meth:`ContactWatch.deep`) the part can only be inserting, so the failure detector judges
the force under the last stage (the insertion) alone, without the transition rule's neighbours:
a blocked insertion presses like the alignment before it, and a press that fits the alignment's
force Gaussian would otherwise pass for a stage the part has left. Near the goal the part may
press on the hole's floor, which the insertion's Gaussian does not know.

A part held short of its depth more than ``jam_depth_m`` below the first contact with a side
force of at least ``wedge_ratio`` of its press (:meth:`ContactWatch.wedged`) is wedged between
the walls (a tilted grasp's two-point contact), not stopped by something under it: a blocked
hole's debris pushes straight up.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from tadmp.model import TaskModel

__all__ = ["FIXTURE_RANGE_M", "PRESS_FRACTION", "ContactWatch"]

FloatArray = NDArray[np.float64]

FIXTURE_RANGE_M = 0.015
"""A first contact farther than this from the demonstrated height (m) is not a displaced fixture."""

CONTACT_FRACTION = 0.5
"""The contact force, as a fraction of the magnitude of the demonstrated contact stage's mean
force."""

PRESS_FRACTION = 0.5
"""A part presses on something when ``|F|`` is at least this fraction of the contact force
(:attr:`ContactWatch.press_n`): under it, a part low in the hole's mouth presses nothing (the
entry watch); at or over it, a part held short of its goal with a side force is wedged
(:meth:`ContactWatch.wedged`), however far its press has faded."""

MIN_CONTACT_N = 1.0
"""A demonstration whose stages' mean forces all stay under this (N) touched nothing: no watch."""


class ContactWatch:
    """Where and when this execution should first touch, and what its first contact says.

    Parameters
    ----------
    model : TaskModel
    goal : ndarray, shape (3,)
        This execution's goal (m); the fixture is expected to follow it.
    tau : float
        The execution's temporal scale: the phase runs ``tau`` times slower than demonstrated.
    tolerance_m : float or None
        ``contact_tolerance_m``; None: the height is not judged.
    wait_s : float or None
        ``contact_wait_s`` (demonstration seconds); None: a missing contact is not judged.
    force_n : float or None
        The contact force (N); None: :data:`CONTACT_FRACTION` of the demonstrated one.
    jam_depth_m : float or None
        ``jam_depth_m``; None: no failure is judged a jam inside the hole.
    alone_m : float or None
        ``insertion_alone_m``; None: the detector judges the transition rule everywhere.
    wedge_ratio : float or None
        ``wedge_ratio``; None: no part is judged wedged.
    """

    def __init__(
        self,
        model: TaskModel,
        goal: FloatArray,
        tau: float,
        *,
        tolerance_m: float | None,
        wait_s: float | None,
        force_n: float | None,
        jam_depth_m: float | None = None,
        alone_m: float | None = None,
        wedge_ratio: float | None = None,
    ) -> None:
        self.stage, demonstrated = _contact_stage(model)
        self.enabled = self.stage is not None and model.position_dim == 3
        self.names = model.stage_names
        k = self.stage or 0
        self.phase_s = float(model.stage_starts[k])
        """When the demonstration first touched (s from its start)."""
        self.height_m = float(model.stage_start_positions[k][2] - model.goal[2])
        """The tool's height above the goal then (m)."""
        self.goal_z = float(goal[2])
        self.expected_z = self.goal_z + self.height_m if self.enabled else math.nan
        self.force_n = CONTACT_FRACTION * demonstrated if force_n is None else float(force_n)
        self.press_n = PRESS_FRACTION * self.force_n
        """The ``|F|`` (N) at and over which the part presses on something."""
        self.tolerance_m = tolerance_m
        self.wait_s = wait_s
        self.jam_depth_m = jam_depth_m
        self.alone_m = alone_m
        self.wedge_ratio = wedge_ratio
        self.tau = float(tau)
        self.deadline = math.inf if wait_s is None else tau * (self.phase_s + wait_s)
        """The phase time (execution seconds, the DMP's clock) by which the contact must come."""
        self.watching = False
        """Still waiting for the first contact."""
        self.contact_z: float | None = None
        """The tool's height at the first contact (m), once it came."""
        self.reset()

    def reset(self) -> None:
        """A new execution: waiting for its first contact (when there is a rule to judge it)."""
        self.watching = self.enabled and (self.tolerance_m is not None or self.wait_s is not None)
        self.contact_z = None

    def due(self, time: float, force_norm: float) -> bool:
        """A tick the watch must judge: watching, and the contact force reached or the deadline
        passed on the DMP's clock ``time`` (s)."""
        return self.watching and (force_norm >= self.force_n or time >= self.deadline)

    def judge(self, z: float, force_norm: float, phase_s: float) -> tuple[str, str] | None:
        """A due tick at height ``z`` (m), ``|F|`` (N), the replay at ``phase_s`` (demonstration
        seconds): the abort it calls for, ``(reason, message)``, or None (the watch ends)."""
        if force_norm < self.force_n:
            return self.absent(phase_s)
        self.touched(z)
        dz = z - self.expected_z
        if self.tolerance_m is None or dz <= self.tolerance_m or dz > FIXTURE_RANGE_M:
            return None  # lower: the part may be in the hole's mouth, not on a lower fixture
        return ("fixture_displaced", f"first contact {1e3 * dz:.1f} mm higher than "
                f"demonstrated ({phase_s:.1f} s into the replay; the demonstration touched at "
                f"{self.phase_s:.1f} s): the fixture is displaced {1e3 * dz:+.1f} mm, or an "
                "obstacle is in the way: retracting")  # fmt: skip

    def touched(self, z: float) -> None:
        """The first contact came at height ``z`` (m): the watch ends."""
        self.watching = False
        self.contact_z = z

    def absent(self, phase_s: float) -> tuple[str, str]:
        """``no_contact`` with its message, the replay at ``phase_s`` (demonstration seconds)
        and nothing touched yet; the watch ends."""
        self.watching = False
        stage = self.names[self.stage or 0]
        late = phase_s - self.phase_s
        when = (f"{late:.1f} s after the demonstration touched" if late >= 0 else
                f"{-late:.1f} s before the demonstration touched")  # fmt: skip
        return ("no_contact", f"no contact {when} ({stage} began {self.phase_s:.1f} s in; |F| "
                f"stays under {self.force_n:.1f} N): the part is missing from the gripper, or "
                "the fixture is lower than demonstrated: retracting")  # fmt: skip

    def untouched(self) -> str:
        """What to say of an execution that ended with nothing touched (the watch still waiting):
        no contact proves no insertion, but the part may also have gone in without touching."""
        return (f"no contact was felt at any time (the demonstration touched {self.phase_s:.1f} s "
                f"in; |F| stayed under {self.force_n:.1f} N): the part may be missing from the "
                "gripper or the fixture lower than demonstrated, unless the part went in without "
                "touching")  # fmt: skip

    def came_lower(self) -> float | None:
        """How far below the demonstrated contact's height the first contact came (m), when it
        was more than ``contact_tolerance_m``: a fixture lower than demonstrated, or a part that
        dipped into the hole's mouth or went in and touched a wall; else None."""
        if self.contact_z is None or self.tolerance_m is None:
            return None
        dz = self.expected_z - self.contact_z
        return dz if dz > self.tolerance_m else None

    def unseated(self, probe_m: float) -> tuple[str, str]:
        """``no_contact`` with its message: nothing touched by the probe ``probe_m`` (m) past
        the goal (:mod:`tadmp.executor.probe`), nor at any time before, or (:meth:`came_lower`)
        since a first contact lower than demonstrated; the watch ends."""
        self.watching = False
        low = self.came_lower()
        if low is not None:
            return ("no_contact", f"no seat within {1e3 * probe_m:.0f} mm below the goal, after a "
                    f"first contact {1e3 * low:.1f} mm lower than demonstrated (|F| stayed under "
                    f"{self.force_n:.1f} N): the part is not seated; the fixture may be lower than "
                    "demonstrated: retracting")  # fmt: skip
        return ("no_contact", f"no contact was felt at any time, nor by a probe "
                f"{1e3 * probe_m:.0f} mm down past the goal (the demonstration touched "
                f"{self.phase_s:.1f} s in; |F| stayed under {self.force_n:.1f} N): the part is "
                "missing from the gripper, or the fixture is more than that lower than "
                "demonstrated: retracting")  # fmt: skip

    def height_above(self, z: float) -> float | None:
        """How far height ``z`` (m) is above the demonstrated contact's height (m), when it is
        within :data:`FIXTURE_RANGE_M` above it (a fixture set that much higher is possible);
        else None."""
        dz = z - self.expected_z
        return dz if self.enabled and 0.0 <= dz <= FIXTURE_RANGE_M else None

    def near_fixture(self, z: float) -> str:
        """What to add to a flag raised at height ``z`` (m) before any contact: within
        :data:`FIXTURE_RANGE_M` above the demonstrated contact's height, a fixture set higher
        than demonstrated may be what holds the tool up; elsewhere nothing."""
        dz = self.height_above(z)
        if dz is None:
            return ""
        return (f" (the tool is {1e3 * dz:.1f} mm above the demonstrated contact's height: a "
                "fixture set that much higher, under a setpoint at rest, reads the same)")  # fmt: skip

    def depth_below_contact(self, z: float) -> float | None:
        """How far the tool is below the first contact (m), once there was one."""
        if self.contact_z is None:
            return None
        return self.contact_z - z

    @property
    def deep_below(self) -> float:
        """The height (m) under which the tool is deep in the hole: ``insertion_alone_m`` below
        the first contact; ``-inf`` before it, or without ``insertion_alone_m``."""
        if self.contact_z is None or self.alone_m is None:
            return -math.inf
        return self.contact_z - self.alone_m

    @property
    def deep_above(self) -> float:
        """The height (m) over which the tool is deep in the hole rather than at its bottom:
        ``insertion_alone_m`` above the goal (``inf`` without it)."""
        return math.inf if self.alone_m is None else self.goal_z + self.alone_m

    def deep(self, z: float) -> bool:
        """The tool at height ``z`` (m) is deep in the hole (between :attr:`deep_above` and
        :attr:`deep_below`): the failure detector judges the force under the last stage
        alone."""
        return self.deep_above < z < self.deep_below

    def deep_mask(self, z: FloatArray, force_norm: FloatArray) -> NDArray[np.bool_]:
        """:meth:`deep` over a whole logged run (n,), from its heights ``z`` (n,) (m) and ``|F|``
        (n,) (N): after the first contact (:meth:`first_contact`), ``insertion_alone_m`` below
        it and above the goal. The state of the watch is untouched."""
        z = np.asarray(z, dtype=np.float64)
        out = np.zeros(z.shape[0], dtype=bool)
        c = self.first_contact(force_norm)
        watched = self.tolerance_m is not None or self.wait_s is not None  # as reset() has it
        if self.enabled and watched and self.alone_m is not None and c < z.shape[0]:
            out[c:] = (z[c:] < z[c] - self.alone_m) & (z[c:] > self.deep_above)
        return out

    def jammed_inside(self, z: float) -> bool:
        """A failure at height ``z`` (m) is a jam inside the hole: more than ``jam_depth_m`` below
        where the tool first touched, and still more than ``jam_depth_m`` above the goal (nearer
        the goal the part has reached the bottom: no jam)."""
        below = self.depth_below_contact(z)
        if below is None or self.jam_depth_m is None:
            return False
        return below > self.jam_depth_m and z - self.goal_z > self.jam_depth_m

    def wedged(self, z: float, force: FloatArray) -> float | None:
        """The side force's share of ``|F|`` of a part wedged at height ``z`` (m) under the
        force ``force`` (3+,) (N): more than ``jam_depth_m`` below the first contact, pressing
        (``|F|`` at least :attr:`press_n`) with ``|F_xy|`` at least ``wedge_ratio |F|``; else
        None (or without ``wedge_ratio``). The press need not reach the contact force: held by
        the walls, a wedged part's press fades as the controller's pull does short of the goal."""
        below = self.depth_below_contact(z)
        if self.wedge_ratio is None or self.jam_depth_m is None or below is None:
            return None
        fx, fy, fz = float(force[0]), float(force[1]), float(force[2])
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if below <= self.jam_depth_m or norm < self.press_n:
            return None
        share = math.hypot(fx, fy) / norm
        return share if share >= self.wedge_ratio else None

    def first_contact(self, force_norm: FloatArray) -> int:
        """The first sample of a logged run whose ``|F|`` (n,) (N) reaches the contact force;
        ``n`` when none does."""
        hit = np.flatnonzero(np.asarray(force_norm, dtype=np.float64) >= self.force_n)
        return int(hit[0]) if hit.size else int(np.shape(force_norm)[0])

    def scores(self, time: FloatArray, z: FloatArray, force_norm: FloatArray) -> FloatArray:
        """The watch's rule over a whole logged run, as a score per sample (n,): over 1 where
        the online watch aborts, ``-inf`` where it judges nothing (for the evaluation's ROC).

        ``time`` (n,) is the DMP's clock (s; the execution's time in a run without stalls),
        ``z`` (n,) the tool's height (m), ``force_norm`` (n,) ``|F|`` (N). Before the first
        contact the score is the lateness ``(time - tau t_c) / (tau wait_s)`` (1 at the
        deadline); at the first contact ``(z - expected) / contact_tolerance_m`` where it is
        higher than expected (``-inf`` lower, or beyond :data:`FIXTURE_RANGE_M`); after it
        ``-inf``. The state of the watch is untouched.
        """
        t = np.asarray(time, dtype=np.float64)
        out = np.full(t.shape[0], -np.inf)
        if not (self.enabled and (self.tolerance_m is not None or self.wait_s is not None)):
            return out
        c = self.first_contact(force_norm)
        if self.wait_s is not None:
            out[:c] = (t[:c] - self.tau * self.phase_s) / (self.tau * self.wait_s)
        if c < t.shape[0] and self.tolerance_m is not None:
            dz = float(np.asarray(z)[c]) - self.expected_z
            out[c] = dz / self.tolerance_m if 0.0 < dz <= FIXTURE_RANGE_M else -np.inf
        return out

    # ------------------------------------------------------------ the fused tick's slots
    def packed_state(self) -> dict[str, float]:
        """``watch`` (1 while watching), ``contact_by`` (the deadline, on the DMP's clock),
        ``deep_below`` and ``deep_above`` (:attr:`deep_below`, :attr:`deep_above`; -1e300 and
        1e300 for never)."""
        return {"watch": float(self.watching),
                "contact_by": self.deadline if math.isfinite(self.deadline) else 1e300,
                "deep_below": max(self.deep_below, -1e300),
                "deep_above": min(self.deep_above, 1e300)}  # fmt: skip


def _contact_stage(model: TaskModel) -> tuple[int | None, float]:
    """The first stage after the first whose demonstrated mean force reaches
    :data:`MIN_CONTACT_N`, and that force's magnitude (N); ``(None, 0)`` when none does."""
    means = np.asarray(model.detector.means_, dtype=np.float64)[:, :3]
    for k in range(1, means.shape[0]):
        f = float(np.linalg.norm(means[k]))
        if f >= MIN_CONTACT_N:
            return k, f
    return None, 0.0
