"""Training time on a 38 s, 1 kHz demonstration, position only and with orientation (6-DoF).

Run: python benchmarks/learn_6dof.py [--repeats 5]
The demonstration is the tests' synthetic one (tests/synthetic.py); the 6-DoF one adds a yaw that
turns 8 deg over the first 20 s. Prints the median of ``repeats`` timings of ``TaskModel.learn``
(with the stiffness, as ``tadmp train`` learns a simulated recording) and the orientation RMSE.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from fake_robot import K
from synthetic import synthetic_demo
from tadmp import TaskModel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    demo = synthetic_demo()
    yaw = np.radians(8.0) * np.clip((demo.t - demo.t[0]) / 20.0, 0.0, 1.0) ** 2
    six = demo.replace(orientation=Rotation.from_euler("z", yaw[:, None]).as_quat())
    out = {"samples": demo.n_samples}
    for name, d in (("position_only", demo), ("six_dof", six)):
        TaskModel.learn(d, stiffness=K)  # warm-up
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            model = TaskModel.learn(d, stiffness=K)
            times.append(time.perf_counter() - t0)
        out[name] = {"learn_ms_median": 1e3 * float(np.median(times)),
                     "orientation_rmse_deg": model.info.get("orientation_rmse_deg")}  # fmt: skip
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
