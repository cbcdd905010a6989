"""Real robot data: train on ONE HIRO snap-assembly success trial, classify the others.

Run: python examples/hiro_real_data.py [--data ../shared/data/hiro]
The data (HIRO snap assembly, Rojas, Wu et al., BIRL/AIST, ODbL 1.0) is read where it lies; this
repository does not copy it. Prints per-trial stage accuracy, transition-time errors and failure
flags for the paper-faithful detector and for tadmp's choices.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from tadmp import Demonstration, TaskModel
from tadmp.core.segments import StageInterval
from tadmp.data.labels import labels_from_intervals
from tadmp.data.streams import align_to, tare_force, unwrap_angles
from tadmp.model.classify import classify_recording

STAGES = ("approach", "rotation", "insertion", "mating")
DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "hiro"


def _table(path: Path) -> np.ndarray:
    return np.loadtxt(path, ndmin=2)


def load_hiro_trial(folder: Path) -> Demonstration:
    """One trial as a Demonstration: world-frame force on the pose clock, four labelled stages.

    The goal is the assembled pose: the position where mating starts.
    """
    pose = _table(folder / "R_CartPos.dat")  # t x y z roll pitch yaw
    wrench_file = folder / ("worldforce.dat" if (folder / "worldforce.dat").exists() else "R_worldTorques.dat")
    wrench = _table(wrench_file)  # t Fx Fy Fz Mx My Mz, a few rows more or less than the pose
    t = pose[:, 0]
    force = align_to(t, wrench[:, 0], wrench[:, 1:4])
    starts = [float(v) for v in np.loadtxt(folder / "R_State.dat", ndmin=1)]
    ends = [*starts[1:], float(t[-1])]
    intervals = [StageInterval(n, s, e) for n, s, e in zip(STAGES, starts, ends, strict=True)]
    labels, names = labels_from_intervals(t - t[0], intervals, source=str(folder))
    goal = pose[np.searchsorted(t, starts[3]), 1:4]
    demo = Demonstration(t=t, position=pose[:, 1:4], velocity=None, force=force,
                         labels=labels, stage_names=names, goal=goal, source=str(folder))  # fmt: skip
    return demo


def load_hiro_orientation(folder: Path) -> np.ndarray:
    """Roll, pitch, yaw (rad), unwrapped: pitch near -pi/2 makes roll and yaw jump by 2 pi."""
    return unwrap_angles(_table(folder / "R_CartPos.dat")[:, 4:7])


def trials(data: Path) -> dict[str, Demonstration]:
    out = {}
    for kind in ("success", "failure"):
        for folder in sorted((data / kind).iterdir()):
            out[f"{kind}/{folder.name}"] = load_hiro_trial(folder)
    return out


DETECTORS = {
    "paper: 0.3 N floor, 1 sample, predicted stage only": dict(
        noise_floor_n=0.3, persistence=1, transition_tolerant=False, force_margin=None),
    "1 N floor, 1 sample, transition tolerant": dict(persistence=1, force_margin=None),
    "distance only: + persistence 10 samples (50 ms here)": dict(force_margin=None),
    "+ 2 N floor, 1 sample": dict(noise_floor_n=2.0, persistence=1, force_margin=None),
    "+ 2 N floor, persistence 10": dict(noise_floor_n=2.0, force_margin=None),
    "+ 3 N floor, persistence 10": dict(noise_floor_n=3.0, force_margin=None),
    "+ shrinkage 0.5, persistence 10": dict(shrinkage=0.5, force_margin=None),
    "+ 12 sigma, persistence 10": dict(n_sigma=12.0, force_margin=None),
    "+ 20 sigma, persistence 10": dict(n_sigma=20.0, force_margin=None),
    "tadmp default: persistence 10 + force margin 1.25": dict(),
    "persistence 10 + force margin 1.1": dict(force_margin=1.1),
    "persistence 10 + force margin 1.5": dict(force_margin=1.5),
}  # fmt: skip
"""Detector settings measured (keyword arguments of TaskModel.learn)."""


def evaluate(data: Path, train_on: str = "success/20121127-HIROSA-S-02", tare_s: float = 0.5) -> dict:
    """Train on one success trial; classify and check every other trial with each detector."""
    all_trials = {k: tare_force(v, tare_s) for k, v in trials(data).items()}
    demo = all_trials[train_on]
    results: dict = {"trained_on": train_on, "detectors": {}}
    for name, kw in DETECTORS.items():
        model = TaskModel.learn(demo, measured_positions=True, **kw)  # HIRO is position-controlled
        rows = {}
        for key, trial in all_trials.items():
            if key == train_on:
                continue
            c = classify_recording(model, trial, goal=trial.goal)
            s = c.summary()
            contact = c.true >= 1  # rotation, insertion, mating
            flags = np.flatnonzero(c.failure)
            in_contact = np.flatnonzero(c.failure & contact)
            rows[key] = {
                "accuracy": s["accuracy"],
                "transition_errors_s": s["transition_errors_s"],
                "flagged": bool(flags.size),
                "first_flag_s": float(c.t[flags[0]]) if flags.size else None,
                "flagged_in_contact": bool(in_contact.size),
                "first_contact_flag_s": float(c.t[in_contact[0]]) if in_contact.size else None,
                "peak_distance_over_threshold": s["max_distance_over_threshold"],
            }
        succ = [r for k, r in rows.items() if k.startswith("success")]
        fail = [r for k, r in rows.items() if k.startswith("failure")]
        results["detectors"][name] = {
            "trials": rows,
            "false_alarms_on_successes": sum(r["flagged"] for r in succ),
            "successes": len(succ),
            "failures_flagged_in_contact": sum(r["flagged_in_contact"] for r in fail),
            "failures": len(fail),
        }
    return results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = evaluate(args.data)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"trained on {res['trained_on']} (one demonstration); stages {', '.join(STAGES)}")
    first = next(iter(res["detectors"].values()))["trials"]
    print("\nstage classification (the same for every detector):")
    for key, r in first.items():
        errs = ", ".join("-" if e is None else f"{e:+.2f}" for e in r["transition_errors_s"])
        print(f"  {key:<32} accuracy {100 * r['accuracy']:5.1f} %   transition errors [{errs}] s")
    print("\nfailure detection (successes must stay quiet; failures must be flagged in contact):")
    for name, d in res["detectors"].items():
        print(f"  {name:<58} false alarms {d['false_alarms_on_successes']}/{d['successes']}   "
              f"failures flagged {d['failures_flagged_in_contact']}/{d['failures']}")  # fmt: skip
        for key, r in d["trials"].items():
            when = f"{r['first_flag_s']:.2f} s" if r["flagged"] else "-"
            print(f"      {key:<32} first flag {when:>8}  peak {r['peak_distance_over_threshold']:5.1f} x threshold")


if __name__ == "__main__":
    main()
