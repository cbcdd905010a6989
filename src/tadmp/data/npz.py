"""Recordings as NPZ (numeric arrays only; loaded with ``allow_pickle=False``)."""

from __future__ import annotations

import os
import zipfile

import numpy as np

from tadmp._files import atomic_write
from tadmp.data.demonstration import Demonstration
from tadmp.errors import DataError

__all__ = ["read_npz", "write_npz"]

_REQUIRED = ("t", "position", "force")


def write_npz(demo: Demonstration, path: str | os.PathLike[str]) -> None:
    """Write a Demonstration as NPZ, atomically."""
    arrays = {
        "t": demo.t,
        "position": demo.position,
        "velocity": demo.velocity,
        "force": demo.force,
        "goal": demo.goal,
        "stage_names": np.array(demo.stage_names, dtype=np.str_),
    }
    if demo.labels is not None:
        arrays["labels"] = demo.labels
    for name in ("stiffness", "orientation", "torque", "command"):
        value = getattr(demo, name)
        if value is not None:
            arrays[name] = value
    with atomic_write(path, "wb") as fh:
        np.savez(fh, **arrays)  # type: ignore[arg-type]


def read_npz(path: str | os.PathLike[str]) -> Demonstration:
    """Read a recording NPZ written by :func:`write_npz` (or with the same array names)."""
    src = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise DataError("no such file", path=src) from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DataError(f"not a readable NPZ recording ({exc})", path=src) from None
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise DataError(f"missing array(s) {missing}; present: {sorted(data)}", path=src)
    names = tuple(str(s) for s in data["stage_names"]) if "stage_names" in data else None
    kwargs = {"stage_names": names} if names else {}
    return Demonstration(
        t=data["t"],
        position=data["position"],
        velocity=data.get("velocity"),
        force=data["force"],
        labels=data.get("labels"),
        goal=data.get("goal"),
        source=src,
        stiffness=data.get("stiffness"),
        orientation=data.get("orientation"),
        torque=data.get("torque"),
        command=data.get("command"),
        **kwargs,  # type: ignore[arg-type]
    )
