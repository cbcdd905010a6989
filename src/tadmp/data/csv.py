"""Recording CSV: ``t,x,y,z,vx,vy,vz,fx,fy,fz`` in SI units, optional ``stage``.

Extra columns are allowed and ignored. The velocity columns may be absent (all three); velocity is
then estimated from position (:mod:`tadmp.core.signal`). Optional ``qx,qy,qz,qw``: the TCP's
orientation, a unit quaternion, scalar last as in ROS, in the position's frame; optional
``tx,ty,tz``: the torque (N m) about the TCP, in the force's frame and sign convention; optional
``command_x,command_y,command_z``: the controller's setpoint (m) at each sample
(:class:`~tadmp.data.demonstration.Demonstration`'s ``command``). Errors name the file, the line
and the column.
"""

from __future__ import annotations

import csv
import io
import os
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tadmp._files import atomic_write
from tadmp._validation import as_stiffness
from tadmp.core.rotation import UNIT_TOLERANCE, first_non_unit
from tadmp.data.demonstration import DEFAULT_STAGES, MIN_SAMPLES, Demonstration
from tadmp.errors import DataError, TadmpWarning

__all__ = ["STIFFNESS_KEY", "UnitsWarning", "read_csv", "write_csv"]

POSITION = ("x", "y", "z")
VELOCITY = ("vx", "vy", "vz")
FORCE = ("fx", "fy", "fz")
ORIENTATION = ("qx", "qy", "qz", "qw")
TORQUE = ("tx", "ty", "tz")
COMMAND = ("command_x", "command_y", "command_z")
REQUIRED = ("t", *POSITION, *FORCE)
OPTIONAL = (("velocity", VELOCITY), ("orientation", ORIENTATION), ("torque", TORQUE),
            ("command", COMMAND))  # fmt: skip
"""The optional column groups, each all there or not at all."""
STIFFNESS_KEY = "stiffness_n_per_m"
"""Key of the comment line before the header that gives the controller's stiffness (N/m)."""


class UnitsWarning(TadmpWarning):
    """Magnitudes suggest the file is not in SI units (e.g. millimetres)."""


def _column(
    rows: list[list[str]], j: int, name: str, src: str, first: int = 2
) -> NDArray[np.float64]:
    """Column ``j`` of the body ``rows`` as numbers; ``first`` is the file line of the first row."""
    cells = [r[j] if j < len(r) else "" for r in rows]
    try:
        values = np.array(cells, dtype=np.float64)
    except ValueError:
        for i, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                raise DataError(
                    f"column {name!r}: {cell!r} is not a number", path=src, line=first + i
                ) from None
        raise  # pragma: no cover - one cell above must have failed
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.argmax(bad))
        raise DataError(f"column {name!r}: {cells[i]!r} is not finite", path=src, line=first + i)
    return values


def read_csv(
    path: str | os.PathLike[str],
    *,
    stage_names: tuple[str, ...] | None = None,
    goal: NDArray[np.float64] | None = None,
) -> Demonstration:
    """Read a recording CSV into a :class:`Demonstration`.

    Parameters
    ----------
    path : path
        The CSV file.
    stage_names : tuple of str, optional
        The stage order, when the file has a ``stage`` column. Default: the paper's three stages
        if the column uses exactly those, else the order of first appearance.
    goal : ndarray, shape (3,), optional
        Goal position (m); the last position when not given.
    """
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise DataError(f"cannot read recording: {exc.strerror}", path=src) from exc
    except UnicodeDecodeError:
        raise DataError("not a text CSV file (binary content)", path=src) from None
    lines = text.splitlines(keepends=True)
    meta = 0  # "# key: value" lines before the header: what is known about the recording
    while meta < len(lines) and lines[meta].lstrip().startswith("#"):
        meta += 1
    stiffness = _stiffness_line(lines[:meta], src)
    try:
        rows = list(csv.reader(io.StringIO("".join(lines[meta:]))))
    except csv.Error as exc:
        raise DataError(f"malformed CSV: {exc}", path=src) from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise DataError("empty file: expected a header 't,x,y,z,vx,vy,vz,fx,fy,fz'", path=src)
    header = [h.strip().lower() for h in rows[0]]
    body = rows[1:]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise DataError(
            f"missing column(s) {missing}; the header has {header}, the recording needs "
            f"{list(REQUIRED)} (and optionally vx,vy,vz and stage)",
            path=src,
            line=meta + 1,
        )
    present = {}
    for what, group in OPTIONAL:
        found = [c for c in group if c in header]
        if found and len(found) != len(group):
            raise DataError(f"{what} columns must be all of {list(group)} or none; found {found}",
                            path=src, line=meta + 1)  # fmt: skip
        present[what] = bool(found)
    vel_present = present["velocity"]
    if len(body) < MIN_SAMPLES:
        raise DataError(f"too few samples: {len(body)}, need at least {MIN_SAMPLES}", path=src)
    for i, r in enumerate(body):
        if len(r) < len(header):
            raise DataError(
                f"row has {len(r)} fields, the header has {len(header)}",
                path=src,
                line=meta + i + 2,
            )
    col = {name: j for j, name in enumerate(header)}

    def block(names: tuple[str, ...]) -> NDArray[np.float64]:
        return np.column_stack([_column(body, col[c], c, src, meta + 2) for c in names])

    t = _column(body, col["t"], "t", src, meta + 2)
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        what = "repeats" if dt[i - 1] == 0 else "goes back to"
        raise DataError(
            f"time must increase strictly: t {what} {t[i]:.9g} s after {t[i - 1]:.9g} s",
            path=src,
            line=meta + i + 2,
        )
    position, force = block(POSITION), block(FORCE)
    velocity = block(VELOCITY) if vel_present else None
    torque = block(TORQUE) if present["torque"] else None
    command = block(COMMAND) if present["command"] else None
    orientation = block(ORIENTATION) if present["orientation"] else None
    if orientation is not None:
        bad = first_non_unit(orientation)
        if bad is not None:
            raise DataError(f"columns {','.join(ORIENTATION)}: norm "
                            f"{np.linalg.norm(orientation[bad]):.4g}, not a unit quaternion "
                            f"(tolerance {UNIT_TOLERANCE})", path=src, line=meta + bad + 2)  # fmt: skip
    _warn_units(position, force, src)
    labels = None
    names = DEFAULT_STAGES if stage_names is None else tuple(stage_names)
    if "stage" in col:
        raw = [r[col["stage"]].strip() for r in body]
        for i, s in enumerate(raw):
            if not s:
                raise DataError("empty stage name", path=src, line=meta + i + 2)
        if stage_names is None:
            order = list(dict.fromkeys(raw))
            names = DEFAULT_STAGES if set(order) == set(DEFAULT_STAGES) else tuple(order)
        unknown = sorted(set(raw) - set(names))
        if unknown:
            i = next(k for k, s in enumerate(raw) if s in unknown)
            raise DataError(
                f"unknown stage {raw[i]!r}; stages: {list(names)}", path=src, line=meta + i + 2
            )
        labels = np.array(raw)
    return Demonstration(
        t=t,
        position=position,
        velocity=velocity,
        force=force,
        labels=labels,
        stage_names=names,
        goal=goal,
        source=src,
        stiffness=stiffness,
        orientation=orientation,
        torque=torque,
        command=command,
    )


def _stiffness_line(lines: list[str], src: str) -> NDArray[np.float64] | None:
    """The ``# stiffness_n_per_m: KX,KY,KZ`` line among the comment lines before the header."""
    for i, line in enumerate(lines):
        key, _, value = line.lstrip("# \t").partition(":")
        if key.strip() != STIFFNESS_KEY:
            continue
        try:
            numbers: list[float] | str = [float(v) for v in value.split(",")]
        except ValueError:
            numbers = value.strip()
        return as_stiffness(numbers, STIFFNESS_KEY, path=src, line=i + 1)
    return None


def _warn_units(position: NDArray[np.float64], force: NDArray[np.float64], src: str) -> None:
    if float(np.max(np.abs(position))) > 5.0:
        warnings.warn(
            f"{src}: positions reach {np.max(np.abs(position)):.4g}; tadmp expects metres "
            "(is the file in millimetres?)",
            UnitsWarning,
            stacklevel=3,
        )
    if float(np.max(np.abs(force))) > 2000.0:
        warnings.warn(
            f"{src}: forces reach {np.max(np.abs(force)):.4g} N; is the file in SI units?",
            UnitsWarning,
            stacklevel=3,
        )


def write_csv(demo: Demonstration, path: str | os.PathLike[str]) -> None:
    """Write a Demonstration as a recording CSV (with a ``stage`` column when labelled), atomically."""
    cols = [demo.t[:, None], demo.position, demo.velocity, demo.force]
    header = ["t", *POSITION, *VELOCITY, *FORCE]
    if demo.orientation is not None:
        cols.append(demo.orientation)
        header += ORIENTATION
    if demo.torque is not None:
        cols.append(demo.torque)
        header += TORQUE
    if demo.command is not None:
        cols.append(demo.command)
        header += COMMAND
    data = np.hstack(cols)
    labels = demo.stage_label_names() if demo.has_labels else None
    with atomic_write(path, "w") as fh:
        if demo.stiffness is not None:
            fh.write(f"# {STIFFNESS_KEY}: {','.join(f'{k:.9g}' for k in demo.stiffness)}\n")
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow([*header, "stage"] if labels else header)
        for i, row in enumerate(data):
            cells = [f"{v:.9g}" for v in row]
            writer.writerow([*cells, labels[i]] if labels else cells)
