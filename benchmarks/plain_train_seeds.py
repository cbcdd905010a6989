"""A new user's first five minutes, over many demonstration seeds.

For each seed: ``tadmp sim-demo`` (the recording carries the simulated controller's stiffness),
plain ``tadmp train`` as a user types it first, and ``tadmp run --sim`` of the model, nominal.
Beside it the same with ``train --no-stiffness`` (the measured positions: the replay does not press
as demonstrated). Prints one JSON object: stage accuracy, success and peak force per seed, and the
range over the seeds.

Run: python benchmarks/plain_train_seeds.py [--seeds 12] [--jobs 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any


def tadmp(*args: str, cwd: Path) -> str:
    res = subprocess.run([sys.executable, "-m", "tadmp.cli", *args], cwd=cwd, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return res.stdout


def one_seed(seed: int, root: Path) -> dict[str, Any]:
    d = root / f"seed{seed}"
    d.mkdir()
    tadmp("sim-demo", "--seed", str(seed), "--out", "d.csv", "--labels-out", "l.yaml", cwd=d)
    out: dict[str, Any] = {"seed": seed}
    for name, extra in (("plain", ()), ("no_stiffness", ("--no-stiffness",))):
        tadmp("train", "d.csv", "--labels", "l.yaml", "--out", f"{name}.npz", *extra, cwd=d)
        run = json.loads(tadmp("run", f"{name}.npz", "--sim", "--json", cwd=d))
        out[name] = {"stage_accuracy": run["stage_accuracy"], "success": run["success"],
                     "max_force_n": run["max_force_n"]}  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(lambda s: one_seed(s, Path(tmp)), range(args.seeds)))
    summary = {}
    for name in ("plain", "no_stiffness"):
        acc = [r[name]["stage_accuracy"] for r in rows]
        summary[name] = {"stage_accuracy_min": min(acc), "stage_accuracy_max": max(acc),
                         "stage_accuracy_mean": sum(acc) / len(acc),
                         "successes": sum(r[name]["success"] for r in rows)}  # fmt: skip
    print(json.dumps({"seeds": args.seeds, "summary": summary, "per_seed": rows}, indent=1))


if __name__ == "__main__":
    main()
