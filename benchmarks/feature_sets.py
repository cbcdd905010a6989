"""Do torque, orientation error and angular velocity help the stage classifier and the failure
detector? Measured on the real HIRO trials and on simulated demonstrations.

Feature sets (each standardised, then QDA with the model's regularisation, per sample):

- ``paper``: ``[p - p_g, F, v]`` (eq. 4, 9-D);
- ``+torque``: and the torque (N m);
- ``+orientation``: and the goal-relative orientation error, the rotation vector of ``q_g^-1 q``;
- ``+angular velocity``: and the angular velocity (rad/s, finite differences of the orientation,
  smoothed like the linear velocity);

each block as ``tadmp.TaskModel.learn(features=...)`` computes it (:mod:`tadmp.core.features`);
- ``all``.

HIRO: leave one out among the three successes of the batch whose trials show every stage (the
other batch's rotation lasts one sample); orientation from ``R_CartPos`` (roll, pitch, yaw:
extrinsic x-y-z), torque from the world-frame wrench, both tared over the first 0.5 s like the
force. Detection: tadmp's ``FailureDetector`` (a per-stage Mahalanobis distance) on the force
alone against the wrench (``detector_features="force+torque"``), the threshold ``mu_d + 6
sigma_d`` of the demonstration's own distances, 10 samples in a row, without and with tadmp's
force margin (1.25 x the demonstrations' peak ``|F|``); false alarms on the held-out success, the two failures flagged?

Simulation: models from simulated demonstration 0, and from demonstrations 0-2, classify
demonstrations 3-7 (other home poses, aims, timing): the case where one demonstration does not
classify another.

Run: python benchmarks/feature_sets.py [--data ../shared/data/hiro]
Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from hiro_real_data import DEFAULT_DATA, _table, align_to, trials  # noqa: E402

from tadmp.core.anomaly import FailureDetector  # noqa: E402
from tadmp.core.features import angular_velocity, orientation_error  # noqa: E402
from tadmp.core.segments import accuracy  # noqa: E402
from tadmp.core.stages import StageClassifier  # noqa: E402
from tadmp.sim.scene import SceneParams  # noqa: E402
from tadmp.sim.teleop import teleop_demonstration  # noqa: E402

SETS = {
    "paper": ("p", "f", "v"),
    "+torque": ("p", "f", "v", "m"),
    "+orientation": ("p", "f", "v", "r"),
    "+angular velocity": ("p", "f", "v", "w"),
    "all": ("p", "f", "v", "m", "r", "w"),
}


def blocks(t, p, f, v, goal, torque=None, rot=None, q_goal=None) -> dict[str, np.ndarray]:
    """The feature blocks, computed as tadmp computes them (tadmp.core.features)."""
    out = {"p": p - goal, "f": f, "v": v}
    if torque is not None:
        out["m"] = torque
    if rot is not None:
        q = rot.as_quat()
        out["r"] = orientation_error(q, q_goal.as_quat())
        out["w"] = angular_velocity(t, q)
    return out


def features(b: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray:
    return np.hstack([b[k] for k in names])


def classify(train: list[tuple[dict, np.ndarray]], test: dict, names) -> np.ndarray:
    X = np.vstack([features(b, names) for b, _ in train])
    y = np.concatenate([lab for _, lab in train])
    clf = StageClassifier(reg_param=0.01).fit(X, y, n_recordings=len(train))
    return clf.predict(features(test, names))


def detector(F: np.ndarray, labels: np.ndarray, margin: float | None) -> FailureDetector:
    """tadmp's detector on the force (n, 3) or the wrench (n, 6): per-stage Mahalanobis distance,
    6 sigma, 10 samples in a row, with or without the force margin."""
    return FailureDetector(persistence=10, force_margin=margin).fit(F, labels, n_stages=4)


def flags(det: FailureDetector, F: np.ndarray, stages: np.ndarray) -> bool:
    """Whether the detector flags a failure anywhere in a trial, judged under its true stages."""
    return bool(det.is_failure(F, np.minimum(stages, det.means_.shape[0] - 1)).any())


def hiro(data: Path) -> dict:
    loaded = trials(data)
    rows: dict[str, dict] = {}
    for key, demo in loaded.items():
        folder = data / key
        pose = _table(folder / "R_CartPos.dat")
        wf = folder / ("worldforce.dat" if (folder / "worldforce.dat").exists() else "R_worldTorques.dat")
        wrench = _table(wf)
        t = demo.t
        torque = align_to(t, wrench[:, 0], wrench[:, 4:7])
        rest = t - t[0] < 0.5
        f = demo.force - demo.force[rest].mean(axis=0)
        torque = torque - torque[rest].mean(axis=0)
        rot = Rotation.from_euler("xyz", pose[:, 4:7])
        i_goal = int(np.argmin(np.linalg.norm(demo.position - demo.goal, axis=1)))
        rows[key] = {"b": blocks(t, demo.position, f, demo.velocity, demo.goal, torque, rot, rot[i_goal]),
                     "labels": demo.labels}  # fmt: skip
    full = [k for k in rows if k.startswith("success")
            and np.all(np.bincount(rows[k]["labels"], minlength=4) >= 2)]  # fmt: skip
    fails = [k for k in rows if k.startswith("failure")]
    out: dict = {"held_out": full, "classification": {}, "detection": {}}
    for name, names in SETS.items():
        accs = []
        for held in full:
            train = [(rows[k]["b"], rows[k]["labels"]) for k in full if k != held]
            pred = classify(train, rows[held]["b"], names)
            accs.append(accuracy(rows[held]["labels"], pred))
        out["classification"][name] = [round(a, 4) for a in accs]
    variants = [(f"{name}, {'no margin' if margin is None else f'margin {margin}'}", keys, margin)
                for name, keys in (("force", ("f",)), ("force+torque", ("f", "m")))
                for margin in (None, 1.25)]  # fmt: skip
    for name, keys, margin in variants:
        fa, hit = [], []
        for held in full:
            train = [k for k in full if k != held]
            F = np.vstack([features(rows[k]["b"], keys) for k in train])
            lab = np.concatenate([rows[k]["labels"] for k in train])
            det = detector(F, lab, margin)
            fa.append(flags(det, features(rows[held]["b"], keys), rows[held]["labels"]))
            hit += [flags(det, features(rows[k]["b"], keys), rows[k]["labels"]) for k in fails]
        out["detection"][name] = {"false_alarms": f"{sum(fa)}/{len(fa)}",
                                  "failures_flagged": f"{sum(hit)}/{len(hit)}"}  # fmt: skip
    return out


def simulation(n_demos: int = 8, n_train: int = 3) -> dict:
    """One model from demonstration 0 and one from demonstrations 0..n_train-1, each classifying
    the demonstrations after n_train (other home poses, aims, timing)."""
    scene = SceneParams()
    demos = [teleop_demonstration(s, scene, record_wrench_and_pose=True) for s in range(n_demos)]

    def b(d):
        rot = Rotation.from_quat(d.orientation)
        return blocks(d.t, d.position, d.force, d.velocity, d.goal, d.torque, rot, rot[-1])

    B = [b(d) for d in demos]
    held = list(range(n_train, n_demos))
    out: dict = {"held_out": held, "one_demonstration": {}, f"{n_train}_demonstrations": {}}
    for key, members in (("one_demonstration", [0]), (f"{n_train}_demonstrations", list(range(n_train)))):
        train = [(B[i], demos[i].labels) for i in members]
        for name, names in SETS.items():
            out[key][name] = [round(accuracy(demos[i].labels, classify(train, B[i], names)), 4)
                              for i in held]  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    args = ap.parse_args()
    print(json.dumps({"hiro": hiro(args.data), "simulation": simulation()}, indent=1))


if __name__ == "__main__":
    main()
