"""The entry watch: the part went into the hole before the demonstrated insertion began.

The demonstration's stages between its first contact and the insertion (the alignment) press
the part on the fixture's surface until it finds the hole. A replay whose part meets the hole at
once (a grasp offset that cancels the demonstrated aim, an arm that lags to another place) has it
drop into the hole's mouth while the replay's alignment still runs: nothing presses, the tool
follows its setpoint below the surface, and the stage estimate reads free flight or the
alignment for the rest of it (the seconds the demonstration spent searching), while the part is
in the hole.

The rule, judged in the replay (not in a search, nor while the probe runs): the DMP's clock
between the demonstrated first contact and the start of the stage a search resumes
(:class:`~tadmp.core.recovery.ResumePolicy`'s, the insertion), after a first contact (the
contact watch's, :attr:`ContactWatch.contact_z <tadmp.executor.contact.ContactWatch.contact_z>`),
the tool more than ``entry_depth_m`` below where it touched, pressing nothing (``|F|`` under
:attr:`ContactWatch.press_n <tadmp.executor.contact.ContactWatch.press_n>`) on every tick for
:data:`HOLD_S`: the part is in the hole's mouth. The supervisor then resumes the insertion
from its start right above where the part is, as after a search that found the hole (the event
``entered``). A tilted part on the rim is as low, but it
presses; a part sliding up in a weak grip presses as hard as the grip (a tared sensor then reads
a tool lighter by the part's weight, as when the part drops: the same bound leaves both to their
own watches).

Before any contact the rule does not judge: a tool below the demonstrated contact's height with
nothing touched may hold a part already in the hole, but also a part over a fixture lower than
demonstrated, still short of the demonstrated alignment's sideways slide to the hole, which
replaying the insertion from there would put on the lowered rim. Such a part waits for the
replay's alignment to run out, and the seat probe finds what is below the goal.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from tadmp.executor.contact import ContactWatch

__all__ = ["HOLD_S", "NEVER", "EntryWatch"]

FloatArray = NDArray[np.float64]

HOLD_S = 0.2
"""How long (s) the part must stay low without a press to be in the hole's mouth."""

NEVER = 1e300
"""The fused tick's slots for a rule that cannot fire (its state is finite)."""


class EntryWatch:
    """Whether the part entered the hole before the demonstrated insertion.

    Parameters
    ----------
    contact : ContactWatch
        This execution's contact watch: the surface's height, the contact force, the phase of the
        demonstrated first contact.
    stage_starts : ndarray, shape (K,)
        When each stage starts in the demonstration (s).
    resume_stage : int or None
        The stage a search resumes (the insertion); None: no rule.
    tau : float
        The execution's temporal scale.
    depth_m : float or None
        ``entry_depth_m``; None: off.
    """

    def __init__(
        self,
        contact: ContactWatch,
        stage_starts: FloatArray,
        resume_stage: int | None,
        tau: float,
        depth_m: float | None,
    ) -> None:
        self._contact = contact
        k = contact.stage
        self.enabled = (depth_m is not None and contact.enabled and resume_stage is not None
                        and k is not None and resume_stage > k)  # fmt: skip
        self.depth_m = math.inf if depth_m is None else float(depth_m)
        self.start = tau * contact.phase_s
        """The DMP's clock (s) from which the rule is judged: the demonstrated first contact."""
        self.end = tau * float(stage_starts[resume_stage]) if self.enabled and resume_stage else 0.0
        """And until which: the resume stage's start."""
        self.force_n = contact.press_n
        """The ``|F|`` (N) under which the part presses nothing."""
        self.since = math.nan
        """When the part was first seen low without a press (s; NaN: not now)."""
        self.fired = False

    def reset(self) -> None:
        """A new execution: nothing seen."""
        self.since = math.nan
        self.fired = False

    @property
    def below(self) -> float:
        """The height (m) under which the part is in the hole's mouth: ``entry_depth_m`` under the
        first contact; ``-inf`` before it, without the rule, or once it fired."""
        touched = self._contact.contact_z
        if not self.enabled or self.fired or touched is None:
            return -math.inf
        return touched - self.depth_m

    def note(self, t: float, time: float, z: float, force_norm: float) -> bool:
        """A replay tick at ``t`` (s), the DMP's clock at ``time`` (s), the tool at height ``z``
        (m) under ``|F|`` ``force_norm`` (N): True once the part has stayed in the hole's mouth
        for :data:`HOLD_S` (the rule then fires, once)."""
        low = self.start <= time < self.end and z < self.below and force_norm < self.force_n
        if not low:
            self.since = math.nan
            return False
        if math.isnan(self.since):
            self.since = t
            return False
        return t - self.since >= HOLD_S

    def entered(self, z: float) -> str:
        """The rule fired with the tool at height ``z`` (m): what to say of it."""
        self.fired = True
        self.since = math.nan
        touched = self._contact.contact_z
        below = 0.0 if touched is None else touched - z
        return (f"the part entered the hole before the demonstrated insertion: the tool is "
                f"{1e3 * below:.1f} mm below its first contact, pressing nothing (|F| under "
                f"{self.force_n:.1f} N for {1e3 * HOLD_S:.0f} ms)")  # fmt: skip

    # ------------------------------------------------------------ the fused tick's slots
    def compiled_constants(self) -> dict[str, float]:
        return {"entry_n": self.force_n if self.enabled else 0.0, "entry_hold": HOLD_S}

    def packed_state(self) -> dict[str, float]:
        """``entry_below`` (:attr:`below`; -1e300 for never), ``entry_from`` and
        ``entry_until`` (the DMP's clock), ``entry_since`` (NaN: not now)."""
        return {"entry_below": max(self.below, -NEVER), "entry_from": self.start,
                "entry_until": self.end, "entry_since": self.since}  # fmt: skip

    def unpack_state(self, state: dict[str, float]) -> None:
        self.since = float(state["entry_since"])
