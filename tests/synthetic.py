"""A synthetic 38 s, 1 kHz peg-in-hole demonstration with a contact phase, for unit tests.

Approach 0-17 s in free space, alignment 17-32.8 s pressing on the rim while sliding towards the
hole, insertion 32.8-38 s: centre over the hole, then down 30 mm. Forces follow a simple contact model.
"""

from __future__ import annotations

import numpy as np

from tadmp.data import Demonstration

GOAL = np.array([-0.400, 0.000, 0.200])
Z_TOP = GOAL[2] + 0.030  # peg tip meets the hole's top surface 30 mm above the goal
STAGES = ("approach", "alignment", "insertion")


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


def synthetic_demo(seed: int = 0, rate_hz: float = 1000.0, duration: float = 38.0) -> Demonstration:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + 0.5 / rate_hz, 1.0 / rate_hz)
    scale = duration / 38.0
    t1, t2 = 17.0 * scale, 32.8 * scale
    start = GOAL + np.array([0.080, 0.030, 0.120])
    contact = GOAL + np.array([0.0025, 0.0018, 0.030])
    aligned_xy = GOAL[:2] + np.array([0.0014, 0.0012])  # still on the rim: clearance is 1 mm
    p = np.empty((t.size, 3))
    a = _smoothstep(t / t1)[:, None]
    p[:] = start + a * (contact - start)
    # alignment: slide to the hole axis while resting on the rim
    b = _smoothstep((t - t1) / (t2 - t1))[:, None]
    in_align = (t >= t1) & (t < t2)
    aligned = contact + b * (np.array([*aligned_xy, contact[2]]) - contact)
    p[in_align] = aligned[in_align]
    c = _smoothstep((t - t2) / (duration - t2))[:, None]
    top = np.array([*aligned_xy, Z_TOP])
    cxy = _smoothstep((t - t2) / 0.5)[:, None]  # centre in the first 0.5 s, then go down
    inserted = top + np.column_stack([cxy, cxy, c]) * (GOAL - top)
    p[t >= t2] = inserted[t >= t2]
    # a small tremor, as a human teleoperator would have
    p += 1e-4 * np.sin(2 * np.pi * 0.7 * t)[:, None] * np.array([1.0, 0.6, 0.3])
    v = np.gradient(p, t, axis=0)
    f = rng.normal(0.0, 0.15, size=(t.size, 3))
    press = np.where(in_align, 4.0 + 1.5 * np.sin(2 * np.pi * 0.3 * t), 0.0)
    f[:, 2] += press
    f[:, 0] += np.where(in_align, -0.9 * np.sign(v[:, 0]) * press * 0.3, 0.0)
    f[:, :2] += np.where((t >= t2)[:, None], rng.normal(0, 0.5, (t.size, 2)), 0.0)
    labels = np.where(t < t1, 0, np.where(t < t2, 1, 2))
    return Demonstration(
        t=t, position=p, velocity=v, force=f, labels=labels, stage_names=STAGES, goal=GOAL.copy()
    )


TURN = np.array([0.06, -0.04, 0.35])
"""The rotation vector (rad) that :func:`with_orientation`'s demonstration turns by (21 deg)."""


def with_orientation(demo: Demonstration, turn: np.ndarray = TURN) -> Demonstration:
    """``demo`` with a TCP orientation: from the identity it turns by ``turn`` (rotation vector)
    during the approach (minimum jerk over its first 17 s), then holds."""
    from dataclasses import replace

    from scipy.spatial.transform import Rotation

    u = np.clip((demo.t - demo.t[0]) / 17.0, 0.0, 1.0)
    r = _smoothstep(u)[:, None] * turn
    return replace(demo, orientation=Rotation.from_rotvec(r).as_quat())
