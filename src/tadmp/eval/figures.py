"""Figures of a run and of a demonstration (matplotlib, Agg backend, PNG files written atomically)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.data.demonstration import Demonstration
from tadmp.data.log import ExecutionLog
from tadmp.eval.names import label

__all__ = ["demonstration_figure", "roc_figure", "run_figures"]

STAGE_COLOURS = ("#cfe3f7", "#fde2b8", "#cdebc6", "#e8d0f0", "#f5c6c6", "#dddddd")


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> None:
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110, bbox_inches="tight")
    _plt().close(fig)


def _bands(ax: Any, t: np.ndarray, labels: np.ndarray, names: tuple[str, ...]) -> None:
    change = np.flatnonzero(np.diff(labels)) + 1
    starts = np.r_[0, change]
    ends = np.r_[change, labels.size - 1]
    seen: set[int] = set()
    for s, e in zip(starts, ends, strict=True):
        k = int(labels[s])
        ax.axvspan(t[s], t[e], color=STAGE_COLOURS[k % len(STAGE_COLOURS)], alpha=0.6, lw=0,
                   label=names[k] if k not in seen else None)  # fmt: skip
        seen.add(k)


def demonstration_figure(demo: Demonstration, path: str | os.PathLike[str]) -> Path:
    """Position, velocity and force of a demonstration over its stage bands (paper Fig. 5)."""
    plt = _plt()
    t = demo.t - demo.t[0]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    rel = 1e3 * (demo.position - demo.goal)
    for ax, data, unit, title in (
        (axes[0], rel, "mm", "position - goal"),
        (axes[1], 1e3 * demo.velocity, "mm/s", "velocity"),
        (axes[2], demo.force, "N", "force"),
    ):
        if demo.labels is not None:
            _bands(ax, t, demo.labels, demo.stage_names)
        for j, axis in enumerate("xyz"):
            ax.plot(t, data[:, j], lw=0.8, label=axis)
        ax.set_ylabel(f"{title} [{unit}]")
    axes[0].legend(loc="upper right", ncol=6, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Demonstration with its labelled stages")
    out = Path(path)
    _save(fig, out)
    return out


def run_figures(
    log: ExecutionLog,
    out_dir: str | os.PathLike[str],
    *,
    title: str = "",
    reference: Demonstration | None = None,
) -> list[Path]:
    """Six PNGs of one execution: trajectory, forces, stages, Mahalanobis distance, the search's
    path (``spiral.png``) and the yaw over time (``yaw.png``)."""
    plt = _plt()
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    t = log["t"] - log["t"][0]
    names = log.stage_names
    gt = log["gt_stage"].astype(int) if "gt_stage" in log.columns else None
    out: list[Path] = []

    fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
    for j, axis in enumerate("xyz"):
        axes[j].plot(t, 1e3 * log["position"][:, j], lw=1.0, label="measured")
        axes[j].plot(t, 1e3 * log["command_position"][:, j], lw=0.8, ls="--", label="command")
        if reference is not None:
            axes[j].plot(reference.t - reference.t[0], 1e3 * reference.position[:, j], lw=0.8,
                         color="grey", alpha=0.7, label="demonstration")  # fmt: skip
        axes[j].set_ylabel(f"{axis} [mm]")
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Trajectory {title}")
    out.append(d / "trajectory.png")
    _save(fig, out[-1])

    fig, ax = plt.subplots(figsize=(9, 3.5))
    if gt is not None:
        _bands(ax, t, gt, names)
    for j, axis in enumerate("xyz"):
        ax.plot(t, log["force"][:, j], lw=0.8, label=f"F{axis}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.legend(loc="upper left", fontsize=8, ncol=6)
    ax.set_title(f"Contact force {title} (bands: true stage)")
    out.append(d / "forces.png")
    _save(fig, out[-1])

    fig, ax = plt.subplots(figsize=(9, 3))
    if gt is not None:
        ax.plot(t, gt, lw=2.5, color="black", alpha=0.35, label="ground truth")
    ax.plot(t, log["stage"], lw=1.0, color="C3", label="QDA prediction")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("time [s]")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"Stage {title}")
    out.append(d / "stages.png")
    _save(fig, out[-1])

    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.semilogy(t, np.maximum(log["distance"], 1e-3), lw=0.8, label="Mahalanobis distance d(F)")
    ax.semilogy(t, log["threshold"], lw=1.2, color="C3", label="threshold mu_d + 6 sigma_d")
    fail = log["failure"] > 0
    if fail.any():
        ax.axvline(t[np.argmax(fail)], color="C3", ls=":", label="failure detected")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"Failure detection {title}")
    out.append(d / "distance.png")
    _save(fig, out[-1])

    fig, ax = plt.subplots(figsize=(5, 5))
    rec = np.asarray(log["mode"]) == 1
    if rec.any():
        c = log["command_position"][rec]
        p = log["position"][rec]
        c0 = c[0, :2]
        ax.plot(1e3 * (c[:, 0] - c0[0]), 1e3 * (c[:, 1] - c0[1]), lw=0.8, label="spiral command")
        ax.plot(1e3 * (p[:, 0] - c0[0]), 1e3 * (p[:, 1] - c0[1]), lw=0.8, alpha=0.7, label="TCP")
        ax.plot([0], [0], "k+", ms=10)
        ax.legend(fontsize=8)
    else:
        ax.text(
            0.5, 0.5, "no recovery in this run", ha="center", va="center", transform=ax.transAxes
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x from the pause point [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"Search path {title}")
    out.append(d / "spiral.png")
    _save(fig, out[-1])

    fig, ax = plt.subplots(figsize=(9, 3))
    if "command_yaw" in log.columns:
        ax.plot(t, np.degrees(log["command_yaw"]), lw=1.0, ls="--", label="commanded yaw")
    if "wrist_yaw" in log.columns:
        ax.plot(t, np.degrees(log["wrist_yaw"]), lw=0.8, label="tool yaw (measured)")
    if rec.any():
        ax.axvspan(t[rec][0], t[rec][-1], color="C1", alpha=0.15, label="search")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("yaw about z [deg]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"Yaw {title}")
    out.append(d / "yaw.png")
    _save(fig, out[-1])
    return out


def roc_figure(roc: dict[str, Any], path: str | os.PathLike[str], title: str = "") -> Path:
    """ROC curves of the detectors (``roc``: :func:`tadmp.eval.detection.compare`'s ``roc``
    table): all failures, then one panel per cause."""
    plt = _plt()
    causes = sorted({c for r in roc.values() for c in r.get("by_cause", {})})
    panels = [("all failures", None), *[(c, c) for c in causes]]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4), squeeze=False)
    for ax, (panel, cause) in zip(axes[0], panels, strict=True):
        for name, r in roc.items():
            cur = r if cause is None else r["by_cause"].get(cause, {})
            if not cur.get("fpr"):
                continue
            ax.step(cur["fpr"], cur["tpr"], where="post",
                    label=f"{label(name).split(' (')[0]} (AUC {cur['auc']:.3f})")  # fmt: skip
        ax.plot([0, 1], [0, 1], color="0.7", lw=0.8, ls="--")
        ax.set_xlabel("false-alarm rate (nominal runs)")
        ax.set_ylabel("detection rate")
        ax.set_title(f"{title} {panel}".strip(), fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
    p = Path(path)
    _save(fig, p)
    return p
