"""The trials of ``tadmp evaluate``: which simulated executions each experiment runs."""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

from typing import Any

import numpy as np

from tadmp.config import SIM
from tadmp.eval.trials import TrialSpec, trial

__all__ = [
    "CALIBRATION_RUNS",
    "FAILURE_GRID",
    "ROTATIONAL_GRID",
    "WATCH_OFF",
    "build_specs",
    "nominal_draw",
]

CALIBRATION_RUNS = {"full": 10, "quick": 4}
"""Simulated successful runs per demonstration that the calibrated detectors are set on."""


def nominal_draw(rng: np.random.Generator) -> dict[str, Any]:
    """A nominal execution's scene, drawn from ``rng``: a grasp offset under 0.3 mm at any
    angle, friction 0.8-1.2 times the default, sensor noise 0.02-0.2 N (the fields of
    :func:`~tadmp.eval.trials.trial`)."""
    return {"offset_mm": float(rng.uniform(0.0, 0.3)), "direction_deg": float(rng.uniform(0, 360)),
            "friction": SIM.friction * float(rng.uniform(0.8, 1.2)),
            "noise_n": float(rng.uniform(0.02, 0.2))}  # fmt: skip


def build_specs(quick: bool, seeds: int) -> list[TrialSpec]:
    """Every trial of the evaluation; the same arguments give the same list."""
    specs: list[TrialSpec] = []
    n_cls = min(seeds, 4) if quick else seeds
    for i in range(n_cls):
        specs.append(trial("classification", f"trial{i:02d}", seed=i, keep_arrays=True,
                           **nominal_draw(np.random.default_rng(1000 + i))))  # fmt: skip
    # successful runs to calibrate the thresholds on: nominal as the classification's, other seeds,
    # and without recovery, so that a false alarm does not change the rest of the run
    for i in range(CALIBRATION_RUNS["quick" if quick else "full"]):
        specs.append(trial("calibration", f"run{i:02d}", seed=500 + i, recovery=False,
                           keep_arrays=True, **nominal_draw(np.random.default_rng(3000 + i))))  # fmt: skip
    goals = [(-400.0, -100.0, 200.0)]
    if not quick:
        # +-150 mm in x and y (the four corners and the axis points) and +-50 mm in z
        for dx in (-150.0, 0.0, 150.0):
            for dy in (-150.0, 0.0, 150.0):
                if dx or dy:
                    goals.append((-400.0 + dx, dy, 200.0))
        goals += [(-400.0, 0.0, 250.0), (-400.0, 0.0, 150.0)]
    for g in goals:
        specs.append(trial("goal", "goal_{:+.0f}_{:+.0f}_{:+.0f}".format(*g), goal_mm=g,
                               seed=7, keep_arrays=True))  # fmt: skip
    offsets = [0.0, 3.0] if quick else [float(v) for v in range(9)]
    dirs = [0.0, 135.0] if quick else [45.0 * k for k in range(8)]
    dirs4 = dirs[:1] if quick else dirs[::2]
    for off in offsets:
        # without an offset the direction means nothing: one run, not copies of it
        for d in dirs if off else dirs[:1]:
            specs.append(trial("recovery", f"paper_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11))  # fmt: skip
        for d in dirs if off else dirs[:1]:
            specs.append(trial("recovery", f"norecovery_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11, recovery=False, keep_arrays=True))  # fmt: skip
        for d in dirs4 if off else dirs4[:1]:
            specs.append(trial("recovery", f"constant_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11,
                                   recovery_params=(("pattern", "constant_speed"),)))  # fmt: skip
            specs.append(trial("recovery", f"auto_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11, strategy="auto"))  # fmt: skip
    specs += _rotational_specs(quick)
    specs += _failure_specs(quick)
    return specs


FAILURE_GRID: dict[str, dict[str, tuple[float, ...]]] = {
    "full": {"no_peg": (0.0,), "dropped": (3.0, 8.0, 13.0, 25.0), "slip": (2.0, 3.0, 5.0),
             "blocked": (10.0, 15.0, 20.0), "fixture_high": (3.0, 5.0, 10.0), "fixture_low": (3.0, 5.0, 10.0),
             "tilt": (1.0, 3.0, 5.0), "light_contact": (3.0, 4.0, 5.0)},
    "quick": {"no_peg": (0.0,), "dropped": (8.0,), "slip": (3.0,), "blocked": (15.0,), "fixture_high": (5.0,),
              "tilt": (3.0,),
              "light_contact": (4.0,)},
}  # fmt: skip
"""The scene's failures (:data:`tadmp.sim.case.SCENE_FAILURES`) and their sizes: when a part
drops from the gripper (s into the execution: during the approach, and at 25 s after the first
contact, found at the goal), the grip on a part that
can slide in the fingers (N, beyond its weight; the grasp offset :data:`LIGHT_OFFSET_MM` puts it
on the rim, where the press passes the grip), debris depth
below the hole's top (mm), the fixture's height change (mm), the grasp's pitch (deg), the
controller's press limit (N, under every demonstration's largest |F|; the grasp offset
:data:`LIGHT_OFFSET_MM` puts the part on the rim); an empty gripper has none. ``--quick`` leaves
out the lowered fixture, whose runs touch nothing, as an empty gripper's (within the quick run's
90 s)."""

LIGHT_OFFSET_MM = 3.0
"""The grasp offset (mm) of a light contact: past the hole's clearance, the part on the rim."""

WATCH_OFF = (("contact_tolerance_m", None), ("contact_wait_s", None), ("jam_depth_m", None),
             ("drop_force_n", None), ("slip_depth_m", None))  # fmt: skip
"""The executor's settings that turn the contact, payload and slip watches off: a run the
detectors judge offline from start to end (the watches would end it)."""


def _failure_case(failure: str, size: float) -> dict[str, Any]:
    """The :func:`trial` fields of one scene failure of size ``size`` (see :data:`FAILURE_GRID`)."""
    cases: dict[str, dict[str, Any]] = {"no_peg": {"peg": False}, "dropped": {"drop_s": size},
            "slip": {"grip_n": size, "offset_mm": LIGHT_OFFSET_MM},
            "blocked": {"debris_mm": size},
            "fixture_high": {"fixture_dz_mm": size}, "fixture_low": {"fixture_dz_mm": -size},
            "tilt": {"pitch_deg": size},
            "light_contact": {"press_limit_n": size, "offset_mm": LIGHT_OFFSET_MM}}  # fmt: skip
    return cases[failure]


def _failure_specs(quick: bool) -> list[TrialSpec]:
    """Each scene failure: the executor's default (``auto``, the contact watch on), and without
    recovery or watch, logged, for the detectors' offline comparison. Two noise seeds each."""
    specs = []
    for failure, sizes in FAILURE_GRID["quick" if quick else "full"].items():
        for size in sizes:
            for seed in (21,) if quick else (21, 22):
                kw = {**_failure_case(failure, size), "seed": seed}
                name = f"{failure}_{size:g}_s{seed}"
                specs.append(trial("failures", "auto_" + name, strategy="auto", **kw))
                specs.append(trial("failures", "norecovery_" + name, recovery=False,
                                   executor_settings=WATCH_OFF, keep_arrays=True, **kw))  # fmt: skip
    return specs


ROTATIONAL_GRID = {
    "full": ([float(v) for v in range(-10, 11, 2)], [0.0, 2.0, 4.0], [0.0, 90.0, 180.0, 270.0]),
    "quick": ([0.0, 6.0], [0.0, 4.0], [45.0]),
}
"""Grasp yaw (deg), lateral offsets (mm) and their directions (deg) of the rotational section
(``--quick``: the spiral only without an offset)."""


def _rotational_specs(quick: bool) -> list[TrialSpec]:
    """Grasp yaw x lateral offset: the executor's default rule (``auto``: the rotational search
    with the sensor's torque) on the whole grid; no recovery in the first direction of each
    offset (a jam does not depend on it); the paper's spiral at 0 and 6 deg there."""
    yaws, offsets, dirs = ROTATIONAL_GRID["quick" if quick else "full"]
    specs = []
    for yaw in yaws:
        for off in offsets:
            for d in dirs if off else dirs[:1]:
                name = f"{yaw:+.0f}deg_{off:.0f}mm_{d:.0f}deg"
                kw: dict[str, Any] = dict(offset_mm=off, direction_deg=d, yaw_deg=yaw, seed=13)
                specs.append(trial("rotational", "auto_" + name, strategy="auto", **kw))
                if d != dirs[0]:
                    continue
                specs.append(trial("rotational", "norecovery_" + name, recovery=False,
                                       keep_arrays=True, **kw))  # fmt: skip
                if yaw in (0.0, 6.0) and not (quick and off):
                    specs.append(trial("rotational", "spiral_" + name, strategy="spiral", **kw))
    return specs
