"""Real HIRO trials: does the payload watch (tadmp.executor.payload) stay quiet in free space?

Each trial is tared over its first 0.5 s, as the ROS 2 node tares at the start. Over its
approach (the samples before the first labelled contact stage) the watch's own rule judges every
sample at the executor's defaults (drop_force_n, drop_hold_s); a flag there is a false alarm,
since every trial held its part. Also per trial: the largest departure of the force's 0.5 s mean
from zero, upward and in norm, against drop_force_n.

Run: python benchmarks/payload_hiro.py [--data ../shared/data/hiro] [--out payload_hiro.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from hiro_real_data import DEFAULT_DATA, trials  # noqa: E402

from tadmp._files import atomic_write  # noqa: E402
from tadmp.config import EXECUTOR  # noqa: E402
from tadmp.data.streams import tare_force  # noqa: E402
from tadmp.executor.payload import PayloadWatch  # noqa: E402

WINDOW_S = 0.5


def judge(name: str, t: np.ndarray, force: np.ndarray) -> dict[str, object]:
    """The watch's rule over one trial's free-space samples, and its force's departures."""
    watch = PayloadWatch(EXECUTOR.drop_force_n, EXECUTOR.drop_hold_s)
    flags = int(np.count_nonzero(watch.scores(t, force, force.shape[0]) > 1.0))  # aborts
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(WINDOW_S / dt)))
    kernel = np.ones(k) / k
    mean = np.stack([np.convolve(force[:, j], kernel, mode="valid") for j in range(3)], axis=1)
    return {"trial": name, "free_space_s": float(t[-1] - t[0]), "flags": flags,
            "max_mean_up_n": float(mean[:, 2].max()),
            "max_mean_norm_n": float(np.linalg.norm(mean, axis=1).max())}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--tare-s", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=Path("payload_hiro.json"))
    args = ap.parse_args()
    rows = []
    for name, demo in trials(args.data).items():
        d = tare_force(demo, args.tare_s)
        free = d.require_labels() == 0
        first = int(np.argmin(free)) if not free.all() else free.shape[0]
        rows.append(judge(name, d.t[:first] - d.t[0], np.asarray(d.force)[:first, :3]))
    result = {"drop_force_n": EXECUTOR.drop_force_n, "drop_hold_s": EXECUTOR.drop_hold_s,
              "trials": rows, "flagged": sum(r["flags"] > 0 for r in rows),
              "max_mean_up_n": max(r["max_mean_up_n"] for r in rows),
              "max_mean_norm_n": max(r["max_mean_norm_n"] for r in rows)}  # fmt: skip
    with atomic_write(args.out, "w") as fh:
        json.dump(result, fh, indent=1)
    for r in rows:
        print(f"{r['trial']:42s} free {r['free_space_s']:5.2f} s  flags {r['flags']}  "
              f"0.5 s mean: up {r['max_mean_up_n']:+.2f} N, |F| {r['max_mean_norm_n']:.2f} N")
    print(f"flagged {result['flagged']}/{len(rows)} trials; largest 0.5 s mean: up "
          f"{result['max_mean_up_n']:+.2f} N, |F| {result['max_mean_norm_n']:.2f} N "
          f"(drop_force_n {EXECUTOR.drop_force_n} N); written to {args.out}")


if __name__ == "__main__":
    main()
