"""The first contact of each replay against its reference demonstration's, from the logs that
``benchmarks/arm_eval.py --out DIR`` keeps.

Per nominal run of each model: when the replay first touched (``|F|`` at least ``--contact-n`` on
:data:`HOLD` consecutive samples)
against when the model's reference demonstration did, how far the setpoint was under the tool
(along -z) at the largest ``|F|`` of the first ``--window-s`` after the touch, that force, and
whether the executor flagged a failure. Per demonstration: when it touched, how fast it was going
down just before (over the 20 ms before), and the largest ``|F|`` it ever read. Reads files only.

Run: python benchmarks/arm_first_contact.py DIR/ROBOT [--json OUT]
(model ``m`` of ``DIR/ROBOT/model{m}_ofN`` has demonstration ``m`` as its reference)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write

HOLD = 10
"""A touch: ``|F|`` at least the contact force on this many consecutive samples (noise is none)."""


def _touch(t: np.ndarray, force: np.ndarray, contact_n: float) -> int | None:
    over = np.linalg.norm(force[:, :3], axis=1) >= contact_n
    runs = np.convolve(over.astype(np.int64), np.ones(HOLD, dtype=np.int64), mode="valid")
    hit = np.flatnonzero(runs == HOLD)
    return int(hit[0]) if hit.size else None


def demonstration(path: Path, contact_n: float) -> dict[str, Any]:
    z = np.load(path)
    t, p, f = z["t"], z["position"], z["force"]
    i = _touch(t, f, contact_n)
    out: dict[str, Any] = {
        "file": path.name,
        "max_force_n": float(np.linalg.norm(f[:, :3], axis=1).max()),
    }
    if i is not None:
        j = int(np.searchsorted(t, t[i] - 0.02))
        out["touch_s"] = float(t[i])
        out["v_z_before_mm_s"] = float(1e3 * (p[i, 2] - p[j, 2]) / max(t[i] - t[j], 1e-9))
    return out


def run(path: Path, contact_n: float, window_s: float) -> dict[str, Any]:
    z = np.load(path)
    t, p, f, c = z["t"], z["position"], z["force"], z["command_position"]
    summary = json.loads(path.with_suffix(".json").read_text())
    s = summary.get("summary", summary)
    out: dict[str, Any] = {"run": path.stem, "flagged": bool(s.get("failure_detected"))}
    i = _touch(t, f, contact_n)
    if i is None:
        return out
    k = int(np.searchsorted(t, t[i] + window_s))
    norm = np.linalg.norm(f[i:k, :3], axis=1)
    j = i + int(norm.argmax())
    out.update(touch_s=float(t[i]), peak_n=float(norm.max()), peak_after_s=float(t[j] - t[i]),
               setpoint_under_mm=float(1e3 * (p[j, 2] - c[j, 2])))  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robot_dir", type=Path, help="DIR/ROBOT of a benchmarks/arm_eval.py run")
    ap.add_argument("--contact-n", type=float, default=1.0, help="|F| of a touch (N)")
    ap.add_argument("--window-s", type=float, default=1.0, help="after the touch (s)")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    demos = sorted((a.robot_dir / "demos").glob("demo*.npz"))
    if not demos:
        raise SystemExit(f"no demonstrations under {a.robot_dir / 'demos'}: is it DIR/ROBOT?")
    report: dict[str, Any] = {"demonstrations": [demonstration(d, a.contact_n) for d in demos],
                              "models": []}  # fmt: skip
    for d in report["demonstrations"]:
        print(f"{d['file']}: touch {d.get('touch_s', float('nan')):.2f} s, going down "
              f"{-d.get('v_z_before_mm_s', float('nan')):.1f} mm/s before it, largest |F| "
              f"{d['max_force_n']:.1f} N")  # fmt: skip
    for m, folder in enumerate(sorted(a.robot_dir.glob("model*_of*"))):
        ref = report["demonstrations"][m] if m < len(report["demonstrations"]) else {}
        runs = [
            run(r, a.contact_n, a.window_s) for r in sorted(folder.glob("trials/*/nominal__*.npz"))
        ]
        report["models"].append(
            {"model": folder.name, "reference_touch_s": ref.get("touch_s"), "runs": runs}
        )
        for r in runs:
            early = ref.get("touch_s", float("nan")) - r.get("touch_s", float("nan"))
            print(f"{folder.name} {r['run']}: touch {r.get('touch_s', float('nan')):.2f} s "
                  f"({early:+.2f} s before the reference), |F| {r.get('peak_n', float('nan')):.1f} N "
                  f"{r.get('peak_after_s', float('nan')):.2f} s later with the setpoint "
                  f"{r.get('setpoint_under_mm', float('nan')):.1f} mm under the tool; "
                  f"{'flagged' if r['flagged'] else 'not flagged'}")  # fmt: skip
    if a.json is not None:
        with atomic_write(a.json) as fh:
            fh.write(json.dumps(report, indent=1).encode())


if __name__ == "__main__":
    main()
