"""The trials of ``tadmp evaluate``: which simulated executions each experiment runs."""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

from typing import Any

import numpy as np

from tadmp.config import SIM
from tadmp.eval.trials import TrialSpec, trial

__all__ = ["CALIBRATION_RUNS", "ROTATIONAL_GRID", "build_specs"]

CALIBRATION_RUNS = {"full": 10, "quick": 4}
"""Simulated successful runs per demonstration that the calibrated detectors are set on."""


def build_specs(quick: bool, seeds: int) -> list[TrialSpec]:
    """Every trial of the evaluation; the same arguments give the same list."""
    specs: list[TrialSpec] = []
    n_cls = min(seeds, 4) if quick else seeds
    for i in range(n_cls):
        rng = np.random.default_rng(1000 + i)
        specs.append(trial(
            "classification", f"trial{i:02d}", offset_mm=float(rng.uniform(0.0, 0.3)),
            direction_deg=float(rng.uniform(0, 360)), friction=SIM.friction * float(rng.uniform(0.8, 1.2)),
            noise_n=float(rng.uniform(0.02, 0.2)), seed=i, keep_arrays=True))  # fmt: skip
    # successful runs to calibrate the thresholds on: nominal as the classification's, other seeds,
    # and without recovery, so that a false alarm does not change the rest of the run
    for i in range(CALIBRATION_RUNS["quick" if quick else "full"]):
        rng = np.random.default_rng(3000 + i)
        specs.append(trial(
            "calibration", f"run{i:02d}", offset_mm=float(rng.uniform(0.0, 0.3)),
            direction_deg=float(rng.uniform(0, 360)), friction=SIM.friction * float(rng.uniform(0.8, 1.2)),
            noise_n=float(rng.uniform(0.02, 0.2)), seed=500 + i, recovery=False,
            keep_arrays=True))  # fmt: skip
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
    offsets = [0.0, 3.0, 6.0] if quick else [float(v) for v in range(9)]
    dirs = [0.0, 135.0] if quick else [45.0 * k for k in range(8)]
    dirs4 = dirs[:1] if quick else dirs[::2]
    for off in offsets:
        for d in dirs:
            specs.append(trial("recovery", f"paper_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11))  # fmt: skip
        for d in dirs:
            specs.append(trial("recovery", f"norecovery_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11, recovery=False, keep_arrays=True))  # fmt: skip
        for d in dirs4:
            specs.append(trial("recovery", f"constant_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11,
                                   recovery_params=(("pattern", "constant_speed"),)))  # fmt: skip
            specs.append(trial("recovery", f"auto_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                                   direction_deg=d, seed=11, strategy="auto"))  # fmt: skip
    specs += _rotational_specs(quick)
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
