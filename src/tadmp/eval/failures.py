"""The scene's failures in ``tadmp evaluate`` (section ``failures``): what the executor does with
each, and the detectors side by side on the same runs.

Each failure of :data:`tadmp.eval.plan.FAILURE_GRID` runs twice: as the executor runs it by
default (``auto_``: the contact watch on, recovery on), for its outcome and diagnosis; and logged
without recovery or watch (``norecovery_``), for the offline comparison of the detectors of
:mod:`tadmp.eval.detection` (the watch among them, as :class:`WithContactWatch`) against the
nominal runs. Every run of a failure of the set-up (an empty gripper, a dropped part, a blocked
hole, a displaced fixture) is a failure, whether or not the part would have ended in the hole; a
tilted grasp and a grasp that lets the part slide are failures only where the part did not go in
without recovery (:data:`GO_IN`).

The onset a detection delay counts from (s from the start): the drop for a part that leaves
the gripper, the demonstrated contact for an empty gripper and a lowered fixture (contact was
due then), the first contact of the ground truth for a raised fixture, the moment the insertion
stops for a blocked hole (the tool within 0.5 mm of its lowest point), the demonstrated insertion
for a tilt, a slipping part and a part resting on the rim (until then the demonstration itself was searching
for the hole on the rim).
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tadmp.config import EXECUTOR
from tadmp.errors import DataError
from tadmp.eval.detection import Detector, Run, StageDistance, WithContactWatch, compare
from tadmp.eval.names import WATCH_DETECTOR
from tadmp.eval.stats import wilson
from tadmp.eval.trials import TrialSpec, load_arrays
from tadmp.executor.contact import ContactWatch
from tadmp.executor.payload import PayloadWatch
from tadmp.executor.progress import ProgressWatch
from tadmp.executor.slip import SlipWatch
from tadmp.model import TaskModel

__all__ = [
    "EXPECTED",
    "GO_IN",
    "NO_SEARCH",
    "PROBED",
    "UNTOUCHED",
    "WAIT_S",
    "failure_section",
    "onset_s",
    "outcome",
]

UNTOUCHED = "done, untouched"
"""The outcome of an execution that ended ``done`` with the event ``untouched`` (the probe off)."""

PROBED = "done, probed"
"""The outcome of an execution that reached its goal with nothing touched, and that the probe
below it (:mod:`tadmp.executor.probe`) seated: ended ``done``, the part at its depth."""

EXPECTED: dict[str, tuple[str, ...]] = {
    "no_peg": ("no_contact",),
    "dropped": ("part_dropped",),
    "slip": ("part_slipped", "done", PROBED),
    "fixture_low": (PROBED, "no_contact", "fixture_displaced"),
    "fixture_high": ("fixture_displaced",),
    "blocked": ("blocked",),
    "tilt": ("done", PROBED),
    "light_contact": ("done", PROBED),
}
"""The outcomes (:func:`outcome`) that name each failure rightly: an abort reason, ``done`` (a
tilt or a part on the rim that the default search recovers, a tilt that goes in, a slipping part
that the search puts in before it slid far), or :data:`PROBED` (a fixture lower than
demonstrated: nothing touched on the way, and the probe below the goal found the hole's floor
there and ended done, saying how far down it touched).

Where ``done`` names a failure rightly (the part may go in), so does :data:`PROBED`: both are
an execution that ended ``done`` with the part at its depth by the simulator's ground truth;
:data:`PROBED` adds that the seat probe checked it first (a tool that read lighter at the goal:
a wedged part whose weight the walls carry reads as a part that left, and the probe's press
tells them apart). Only ``done, short`` (``done`` with the part short) is a wrong ``done``."""

GO_IN = frozenset({"tilt", "slip"})
"""The failures a part may survive: a run of them that went in without recovery is no failure."""

NO_SEARCH = frozenset(name for name, ends in EXPECTED.items() if "done" not in ends)
"""The failures where no contact search can help (a missing or dropped part, a displaced
fixture, a blocked hole): a search started on one of them is a wrong answer."""

WAIT_S = 2.0
"""The missing-contact rule the detectors' comparison measures (``contact_wait_s``, s): off in
the executor by default, since a part that enters the hole without touching its rim reads the
same."""

STOPPED_M = 0.5e-3
"""A blocked insertion has stopped once the tool is this close to its lowest point (m)."""


def onset_s(
    failure: str,
    a: dict[str, np.ndarray],
    watch: ContactWatch,
    insertion_s: float,
    drop_s: float | None = None,
) -> float:
    """When ``failure`` starts in the logged run ``a`` (s from its start; see the module);
    ``drop_s`` is when a dropped part left the gripper."""
    t = a["t"] - a["t"][0]
    if failure == "dropped":
        if drop_s is None:
            raise DataError("a dropped part's onset needs the time it dropped")
        return drop_s
    if failure in ("no_peg", "fixture_low"):
        return watch.phase_s
    if failure == "fixture_high":
        touched = np.flatnonzero(a["gt_stage"] >= 1)
        return float(t[touched[0]]) if touched.size else watch.phase_s
    if failure == "blocked":
        z = a["position"][:, 2]
        return float(t[np.flatnonzero(z <= z.min() + STOPPED_M)[0]])
    return insertion_s


def _failure(spec: TrialSpec) -> str:
    name = spec.case.failure
    if name is None:
        raise DataError(f"trial {spec.key} has no scene failure")
    return name


def outcome(summary: dict[str, Any]) -> str:
    """The confusion matrix's column of a run: its abort reason, :data:`UNTOUCHED`,
    :data:`PROBED`, ``done``, or ``done, short`` (ended done with the part short of its depth,
    saying nothing, or after a probe that touched something else than the part's seat)."""
    if summary["abort_reason"]:
        return str(summary["abort_reason"])
    kinds = {e["kind"] for e in summary["events"]}
    if "untouched" in kinds:
        return UNTOUCHED
    if not summary["success"]:
        return "done, short"
    return PROBED if "probe" in kinds else "done"


def failure_section(
    model: TaskModel,
    detectors: Sequence[Detector],
    nominal: Sequence[Run],
    specs: Sequence[TrialSpec],
    results: dict[str, dict[str, Any]],
    out: Path,
    make_run: Callable[[dict[str, np.ndarray], float | None], Run],
) -> dict[str, Any]:
    """The ``failures`` section: per failure the executor's outcome (``classes``), the
    confusion of causes and outcomes (``confusion``, ``diagnosis_accuracy``) and the detectors'
    comparison on the logged runs (``detectors``: :func:`compare`'s tables; ``tadmp_watch`` is
    tadmp's detector with the contact, progress, payload and slip watches)."""
    mine = [(s, results[s.key]["summary"]) for s in specs if s.experiment == "failures"]
    if not mine:
        return {}
    # the watch of the auto_ runs (the executor's defaults, the model's goal, no slowing down)
    # with the missing-contact rule at WAIT_S
    watch = ContactWatch(model, model.goal, 1.0, tolerance_m=EXECUTOR.contact_tolerance_m,
                         wait_s=WAIT_S, force_n=EXECUTOR.contact_force_n,
                         jam_depth_m=EXECUTOR.jam_depth_m,
                         alone_m=EXECUTOR.insertion_alone_m)  # fmt: skip
    ins = model.stage_names.index("insertion") if "insertion" in model.stage_names else -1
    insertion_s = float(model.stage_starts[ins])
    tadmp = next((d for d in detectors if d.name == "tadmp"), None)
    if not isinstance(tadmp, StageDistance):
        raise DataError("the failures section needs tadmp's stage-distance detector")
    progress = ProgressWatch(model, 1.0, slack_s=EXECUTOR.progress_slack_s,
                             gap_m=EXECUTOR.progress_gap_m)  # fmt: skip
    payload = PayloadWatch(EXECUTOR.drop_force_n, EXECUTOR.drop_hold_s)
    slip = SlipWatch(watch.force_n if watch.enabled else None, EXECUTOR.slip_depth_m)
    every = [*detectors, WithContactWatch(WATCH_DETECTOR, tadmp, watch, progress, payload, slip)]

    classes: dict[str, Any] = {}
    confusion: dict[str, dict[str, int]] = {}
    positives: dict[str, list[Run]] = {}
    for failure in EXPECTED:
        auto = [(s, r) for s, r in mine if s.name.startswith("auto_") and _failure(s) == failure]
        logged = [(s, r) for s, r in mine
                  if s.name.startswith("norecovery_") and _failure(s) == failure]  # fmt: skip
        if not auto:
            continue
        runs = [r for _s, r in auto]
        right = sum(outcome(r) in EXPECTED[failure] for r in runs)
        flagged = sum(bool(r["failure_detected"]) for r in runs)
        t_flag = [r["detection_time_s"] for r in runs if r["detection_time_s"] is not None]
        went_in = [r for _s, r in logged if r["success"]]
        classes[failure] = {
            "runs": len(runs),
            "flagged": flagged, "flagged_ci95": list(wilson(flagged, len(runs))),
            "right_outcome": right, "right_outcome_ci95": list(wilson(right, len(runs))),
            "search_started": sum(bool(r["recovery"]["attempted"]) for r in runs),
            "success": sum(bool(r["success"]) for r in runs),
            "detection_time_s_median": float(np.median(t_flag)) if t_flag else None,
            "max_force_n_median": float(np.median([r["max_force_n"] for r in runs])),
            "max_force_n_max": float(np.max([r["max_force_n"] for r in runs])),
            "without_watch": {
                "runs": len(logged), "went_in": len(went_in),
                "done_short": sum(r["status"] == "done" and not r["success"] for _s, r in logged),
                "flagged": sum(bool(r["failure_detected"]) for _s, r in logged),
                "max_force_n_max": float(np.max([r["max_force_n"] for _s, r in logged]))
                if logged else None,
            },
            "messages": sorted({r["message"] for r in runs})[:3],
        }  # fmt: skip
        row: dict[str, int] = {}
        for r in runs:
            row[outcome(r)] = row.get(outcome(r), 0) + 1
        confusion[failure] = row
        failed = [(s, r) for s, r in logged if failure not in GO_IN or not r["success"]]
        positives[failure] = []
        for s, _r in failed:
            a = load_arrays(out, s)
            onset = onset_s(failure, a, watch, insertion_s, s.case.drop_s)
            positives[failure].append(make_run(a, onset))
    n = sum(c["runs"] for c in classes.values())
    right = sum(c["right_outcome"] for c in classes.values())
    return {
        "classes": classes,
        "confusion": confusion,
        "diagnosis_accuracy": right / n if n else None,
        "diagnosis_ci95": list(wilson(right, n)),
        "demonstration_max_force_n": float(tadmp.detector.max_force_n_),
        "detectors": compare(every, nominal, {c: rs for c, rs in positives.items() if rs}),
    }
