"""``tadmp demo``: simulated demonstration -> train -> nominal, shifted-goal and misaligned runs."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.data.io import save_demonstration
from tadmp.data.labels import write_labels
from tadmp.eval.figures import demonstration_figure, run_figures
from tadmp.eval.markdown import table
from tadmp.model import TaskModel
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

__all__ = ["DEMO_RUNS", "SUMMARY_COLUMNS", "run_showcase", "summary_row"]

DEMO_RUNS: tuple[tuple[str, str, SimCase], ...] = (
    ("nominal", "nominal goal, peg centred in the gripper", SimCase()),
    ("shifted_goal", "goal moved to (-400, -100, 200) mm, no retraining",
     SimCase(goal=(-0.400, -0.100, 0.200))),
    ("misaligned_3mm", "peg 3 mm off in the gripper, with recovery", SimCase(offset_m=0.003)),
    ("misaligned_3mm_no_recovery", "peg 3 mm off, recovery switched off",
     SimCase(offset_m=0.003, recovery=False)),
    ("yawed_6deg", "peg turned 6 deg in the gripper and 2 mm off, with recovery",
     SimCase(yaw_deg=6.0, offset_m=0.002, direction_deg=90.0)),
)  # fmt: skip


SUMMARY_COLUMNS = ("run", "success", "status", "depth [mm]", "failure detected", "recovery",
                   "stage accuracy", "max force [N]", "duration [s]")  # fmt: skip
"""The columns of ``summary.md``'s table, one per cell of :func:`summary_row`."""


def summary_row(name: str, s: dict[str, Any]) -> list[str]:
    rec = s["recovery"]
    det = f"{s['detection_time_s']:.2f} s" if s["failure_detected"] else "no"
    turned = f", yaw {rec['yaw_deg']:+.1f} deg" if rec.get("yaw_deg") else ""
    recov = (f"{rec['strategy']}: found at r = {rec['radius_mm']:.1f} mm{turned} in "
             f"{rec['duration_s']:.1f} s"
             if rec["succeeded"] else ("failed" if rec["attempted"] else "-"))  # fmt: skip
    acc = "-" if s["stage_accuracy"] is None else f"{100 * s['stage_accuracy']:.1f} %"
    status = s["status"] + (f" ({s['abort_reason']})" if s["abort_reason"] else "")
    return [name, "yes" if s["success"] else "NO", status, f"{s['final_depth_mm']:.1f}", det,
            recov, acc, f"{s['max_force_n']:.1f}", f"{s['duration_s']:.1f}"]  # fmt: skip


def run_showcase(
    out_dir: str | os.PathLike[str],
    *,
    seed: int = 0,
    progress: Callable[[str, float], None] | None = None,
) -> dict[str, Any]:
    """Run the whole showcase into ``out_dir``; return the summary record."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall = time.perf_counter()
    scene = SceneParams()
    say = progress or (lambda stage, sim_s: None)
    say("demonstration", 0.0)
    demo = teleop_demonstration(seed, scene)
    save_demonstration(demo, out / "demonstration.csv")
    write_labels(demo.stage_intervals(), out / "labels.yaml")
    demonstration_figure(demo, out / "demonstration.png")
    say("train", demo.duration)
    model = TaskModel.learn(demo, stiffness=np.array(scene.stiffness))
    model.save(out / "model.npz")
    runs: dict[str, Any] = {}
    for name, what, case in DEMO_RUNS:

        def tick(t: float, n: str = name) -> None:
            say(n, t)

        run = run_case(model, case, progress=tick)
        d = out / name
        run.log.to_csv(d / "log.csv")
        run_figures(run.log, d, title=f"({name})", reference=demo)
        run.summary["description"] = what
        runs[name] = run.summary
        with atomic_write(d / "summary.json", "w") as fh:
            json.dump(run.summary, fh, indent=2)
    record = {
        "out_dir": str(out),
        "demonstration": {
            "duration_s": demo.duration,
            "stages": [
                {"stage": iv.name, "start_s": iv.start, "end_s": iv.end}
                for iv in demo.stage_intervals()
            ],
        },
        "model": {
            "reproduction_rmse_mm": [1e3 * v for v in model.info["reproduction_rmse_m"]],
            "thresholds": model.thresholds(),
        },
        "runs": runs,
        "wall_time_s": time.perf_counter() - t_wall,
    }
    _write_summary(out, record)
    with atomic_write(out / "summary.json", "w") as fh:
        json.dump(record, fh, indent=2)
    return record


def _write_summary(out: Path, record: dict[str, Any]) -> None:
    demo = record["demonstration"]
    stages = ", ".join(
        f"{s['stage']} {s['start_s']:.1f}-{s['end_s']:.1f} s" for s in demo["stages"]
    )
    rmse = " / ".join(f"{v:.3f}" for v in record["model"]["reproduction_rmse_mm"])
    lines = [
        "# tadmp demo",
        "",
        f"One simulated teleoperated demonstration ({demo['duration_s']:.1f} s: {stages}) trained "
        f"a DMP per axis (reproduction RMSE x/y/z {rmse} mm), a QDA stage classifier and a "
        "Mahalanobis failure detector; then five executions in the MuJoCo peg-in-hole "
        "(33 mm peg, 35 mm hole).",
        "",
        "![demonstration](demonstration.png)",
        "",
        *table(SUMMARY_COLUMNS, [summary_row(name, s) for name, s in record["runs"].items()]),
    ]
    lines += ["", "What happened, in the executor's words:", ""]
    for name, s in record["runs"].items():
        lines.append(f"- **{name}** ({s['description']}):")
        lines += [f"  - {e['t']:.1f} s: {e['message']}" for e in s["events"]]
    lines += ["", "Figures per run: `trajectory.png`, `forces.png`, `stages.png`, `distance.png`, "
              "`spiral.png` (the search's path), `yaw.png` in the run's folder.", ""]  # fmt: skip
    for name in record["runs"]:
        lines += [f"### {name}", "", f"![stages]({name}/stages.png)",
                  f"![distance]({name}/distance.png)", ""]  # fmt: skip
        if record["runs"][name]["recovery"]["attempted"]:
            lines[-1:-1] = [f"![search]({name}/spiral.png) ![yaw]({name}/yaw.png)"]
    lines.append(f"Wall time: {record['wall_time_s']:.1f} s.")
    with atomic_write(out / "summary.md", "w") as fh:
        fh.write("\n".join(lines) + "\n")
