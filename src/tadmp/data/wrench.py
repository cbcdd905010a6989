"""A force/torque sensor's reading, brought to tadmp's convention: the world frame, tared, without
the tool's weight.

A sensor at the flange reads in its own frame, with a bias and the weight of what hangs below it.
The convention (``f_env``: the force the environment applies to the tool, world frame, the force of
an :class:`~tadmp.executor.Observation`):

.. math::

    f_s = R_{ws}^T (f_{env} + m g) + b_f, \\qquad
    \\tau_s = R_{ws}^T (\\tau_{env} + (R_{ws} c) \\times m g) + b_\\tau

with ``g = (0, 0, -9.81) m/s^2``, ``m`` the tool's mass, ``c`` its centre of mass (sensor frame),
``b`` a constant bias and ``R_ws = R_wt R_ts`` the sensor's orientation in the world: the TCP's
(the robot's pose) times the sensor's in the TCP frame. ``tau_env`` is the environment's torque
about the sensor's origin; with ``offset_m`` (the sensor's origin in the TCP frame) it is moved to
the TCP: ``tau_tcp = tau_env + (R_wt o) x f_env``. With ``frame="world"`` the sensor's frame is the
world's (``R_ws = I``): a driver that already rotates, only the bias and the weight to remove.

:meth:`SensorModel.tare` estimates ``b`` from readings taken while the tool hangs free and still
(``f_env = 0``). The bag reader and the ROS 2 node use this module; the executor and the core see
only ``f_env``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_float_array
from tadmp.core.rotation import as_matrix
from tadmp.errors import ConfigError, DataError

__all__ = ["GRAVITY", "STILL_M", "WRENCH_FRAMES", "SensorModel", "compensate"]

FloatArray = NDArray[np.float64]

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity in the world frame (m/s^2)."""
STILL_M = 5e-4
"""A recording's tare window must hold the tool within this (m) along every axis."""
WRENCH_FRAMES = ("world", "tool")
"""``world``: the reading is in the world frame. ``tool``: in a sensor frame fixed to the TCP."""


Rows = tuple[tuple[float, float, float], ...]


def _rows(q: tuple[float, float, float, float] | None) -> Rows:
    """The rotation matrix of ``q`` (x, y, z, w; any norm) as rows of floats."""
    if q is None:
        raise DataError("wrench_frame 'tool' needs the TCP's orientation (the pose stream)")
    x, y, z, w = (float(v) for v in q)
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 1e-18 else 0.0
    return (
        (1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)),
        (s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)),
        (s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)),
    )


def _apply(R: Rows, v: tuple[float, float, float]) -> tuple[float, float, float]:
    a, b, c = R
    return (a[0] * v[0] + a[1] * v[1] + a[2] * v[2], b[0] * v[0] + b[1] * v[1] + b[2] * v[2],
            c[0] * v[0] + c[1] * v[1] + c[2] * v[2])  # fmt: skip


def _unit(q: FloatArray, name: str) -> FloatArray:
    q = as_float_array(q, name, (4,))
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > 1e-3:
        raise ConfigError(f"{name} must be a unit quaternion x, y, z, w, got {q.tolist()} "
                          f"(norm {n:.4f})")  # fmt: skip
    return q / n


@dataclass(frozen=True)
class SensorModel:
    """Where the sensor sits, what hangs below it, and its bias; see the module docstring.

    Attributes
    ----------
    frame : str
        ``world`` or ``tool`` (:data:`WRENCH_FRAMES`).
    rotation : ndarray, shape (4,)
        The sensor frame's orientation in the TCP frame (x, y, z, w); ``tool`` only.
    offset_m : ndarray, shape (3,)
        The sensor's origin in the TCP frame (m); moves the torque to the TCP.
    tool_mass_kg : float
        Mass below the sensor (kg).
    tool_com_m : ndarray, shape (3,)
        Its centre of mass in the sensor frame (m).
    bias : ndarray, shape (6,)
        Force (N) and torque (N m) bias in the sensor frame; :meth:`tare` estimates it.
    """

    frame: str = "world"
    rotation: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    offset_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    tool_mass_kg: float = 0.0
    tool_com_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias: FloatArray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        if self.frame not in WRENCH_FRAMES:
            raise ConfigError(f"wrench_frame must be one of {list(WRENCH_FRAMES)}, got "
                              f"{self.frame!r}")  # fmt: skip
        mass = float(self.tool_mass_kg)
        if not (math.isfinite(mass) and mass >= 0):
            raise ConfigError(f"tool_mass_kg must be >= 0, got {self.tool_mass_kg!r}")
        set_ = object.__setattr__
        set_(self, "tool_mass_kg", mass)
        set_(self, "rotation", _unit(self.rotation, "sensor_rotation"))
        try:
            set_(self, "offset_m", as_float_array(self.offset_m, "sensor_offset_m", (3,)))
            set_(self, "tool_com_m", as_float_array(self.tool_com_m, "tool_com_m", (3,)))
            set_(self, "bias", as_float_array(self.bias, "bias", (6,)))
        except DataError as exc:
            raise ConfigError(str(exc)) from None
        set_(self, "_R_ts", as_matrix(self.rotation))
        set_(self, "_weight", self.tool_mass_kg * GRAVITY)
        # for force_one: plain floats
        set_(self, "_weight_z", float(self.tool_mass_kg * GRAVITY[2]))
        set_(self, "_b3", tuple(float(v) for v in self.bias[:3]))
        set_(self, "_R_ts_rows", tuple(tuple(float(v) for v in row) for row in self._R_ts))  # type: ignore[attr-defined]
        set_(self, "_bt3", tuple(float(v) for v in self.bias[3:]))
        set_(self, "_com3", tuple(float(v) for v in self.tool_com_m))
        set_(self, "_com_t", tuple(float(v) for v in self._R_ts @ self.tool_com_m))  # type: ignore[attr-defined]
        set_(self, "_off3", tuple(float(v) for v in self.offset_m))
        set_(self, "_has_offset", bool(np.any(self.offset_m)))

    @property
    def identity(self) -> bool:
        """Nothing to do: world frame, no tool mass, no bias (the reading is ``f_env``)."""
        return self.frame == "world" and self.tool_mass_kg == 0.0 and not np.any(self.bias)

    def with_bias(self, bias: FloatArray) -> SensorModel:
        """The same sensor with another bias (6,)."""
        return replace(self, bias=np.asarray(bias, dtype=np.float64))

    def sensor_rotation(self, tcp_orientation: FloatArray | None) -> FloatArray:
        """``R_ws`` (..., 3, 3) for TCP orientations (..., 4) (x, y, z, w); ``tool`` needs them."""
        if self.frame == "world":
            return np.eye(3)
        if tcp_orientation is None:
            raise DataError("wrench_frame 'tool' needs the TCP's orientation (the pose stream)")
        R_ts: FloatArray = self._R_ts  # type: ignore[attr-defined]
        return as_matrix(tcp_orientation) @ R_ts

    def force(self, force_s: FloatArray, tcp_orientation: FloatArray | None = None) -> FloatArray:
        """``f_env`` (..., 3) (N, world) from the sensor's force (..., 3) (N, sensor frame) at the
        TCP orientations (..., 4): ``R_ws (f_s - b_f) - m g``."""
        R = self.sensor_rotation(tcp_orientation)
        f = np.asarray(force_s, dtype=np.float64) - self.bias[:3]
        weight: FloatArray = self._weight  # type: ignore[attr-defined]
        return np.einsum("...ij,...j->...i", R, f) - weight

    def force_one(
        self,
        force_s: FloatArray | tuple[float, float, float],
        q: tuple[float, float, float, float] | None,
    ) -> FloatArray:
        """:meth:`force` for one reading (3,) at one TCP orientation ``q`` (x, y, z, w): the
        node's per-tick path, in plain floats; tested equal to :meth:`force`."""
        b = self._b3  # type: ignore[attr-defined]
        fx, fy, fz = float(force_s[0]) - b[0], float(force_s[1]) - b[1], float(force_s[2]) - b[2]
        if self.frame == "tool":
            if q is None:
                raise DataError("wrench_frame 'tool' needs the TCP's orientation (the pose stream)")
            x, y, z, w = q
            n = x * x + y * y + z * z + w * w
            s = 2.0 / n if n > 1e-18 else 0.0
            # R_wt (the TCP's rotation) applied to R_ts f (the reading in the TCP frame)
            (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = self._R_ts_rows  # type: ignore[attr-defined]
            u = a0 * fx + a1 * fy + a2 * fz
            v = b0 * fx + b1 * fy + b2 * fz
            r = c0 * fx + c1 * fy + c2 * fz
            fx = (1 - s * (y * y + z * z)) * u + s * (x * y - z * w) * v + s * (x * z + y * w) * r
            fy = s * (x * y + z * w) * u + (1 - s * (x * x + z * z)) * v + s * (y * z - x * w) * r
            fz = s * (x * z - y * w) * u + s * (y * z + x * w) * v + (1 - s * (x * x + y * y)) * r
        return np.array([fx, fy, fz - self._weight_z])  # type: ignore[attr-defined]

    def torque(
        self,
        force_s: FloatArray,
        torque_s: FloatArray,
        tcp_orientation: FloatArray | None = None,
    ) -> FloatArray:
        """``tau_env`` about the TCP (..., 3) (N m, world) from the sensor's reading: the tool's
        weight's moment and the bias removed, rotated to the world, moved to the TCP."""
        R = self.sensor_rotation(tcp_orientation)
        tau = np.einsum(
            "...ij,...j->...i", R, np.asarray(torque_s, dtype=np.float64) - self.bias[3:]
        )
        weight: FloatArray = self._weight  # type: ignore[attr-defined]
        tau = tau - np.cross(np.einsum("...ij,...j->...i", R, self.tool_com_m), weight)
        if np.any(self.offset_m):
            R_wt = R @ self._R_ts.T if self.frame == "tool" else R  # type: ignore[attr-defined]
            arm = np.einsum("...ij,...j->...i", R_wt, self.offset_m)
            tau = tau + np.cross(arm, self.force(force_s, tcp_orientation))
        return np.asarray(tau)

    def torque_one(
        self,
        torque_s: FloatArray | tuple[float, float, float],
        q: tuple[float, float, float, float] | None,
        force_env: FloatArray,
    ) -> FloatArray:
        """:meth:`torque` for one reading (3,) at one TCP orientation ``q`` (x, y, z, w), in plain
        floats, given the reading's ``f_env`` (3,) from :meth:`force_one`: the node's per-tick
        path; tested equal to :meth:`torque`."""
        b = self._bt3  # type: ignore[attr-defined]
        tau = (float(torque_s[0]) - b[0], float(torque_s[1]) - b[1], float(torque_s[2]) - b[2])
        com: tuple[float, float, float] = self._com3  # type: ignore[attr-defined]
        R_wt: Rows | None = None
        if self.frame == "tool":  # R_ws = R_wt R_ts
            R_wt = _rows(q)
            tau = _apply(R_wt, _apply(self._R_ts_rows, tau))  # type: ignore[attr-defined]
            com = _apply(R_wt, self._com_t)  # type: ignore[attr-defined]
        tx, ty, tz = tau
        wz = self._weight_z  # type: ignore[attr-defined]
        if wz:  # the weight's moment: (R c) x (0, 0, m g_z)
            tx, ty = tx - com[1] * wz, ty + com[0] * wz
        if self._has_offset:  # type: ignore[attr-defined]
            off = self._off3  # type: ignore[attr-defined]
            ax, ay, az = off if R_wt is None else _apply(R_wt, off)
            fx, fy, fz = float(force_env[0]), float(force_env[1]), float(force_env[2])
            tx, ty, tz = tx + ay * fz - az * fy, ty + az * fx - ax * fz, tz + ax * fy - ay * fx
        return np.array([tx, ty, tz])

    def reading(
        self,
        force_env: FloatArray,
        tcp_orientation: FloatArray | None = None,
        torque_env: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """What this sensor reads, force and torque (..., 3) (sensor frame), when the environment
        applies ``force_env`` (..., 3) (N, world) at the TCP, with the torque ``torque_env``
        (..., 3) (N m, world) about it (none if None): the convention of the module docstring run
        forwards (a simulated sensor; the tests)."""
        R = self.sensor_rotation(tcp_orientation)
        f = np.asarray(force_env, dtype=np.float64)
        weight: FloatArray = self._weight  # type: ignore[attr-defined]
        Rt = np.swapaxes(np.broadcast_to(R, (*f.shape[:-1], 3, 3)), -1, -2)
        f_s = np.einsum("...ij,...j->...i", Rt, f + weight) + self.bias[:3]
        tau = np.cross(np.einsum("...ij,...j->...i", R, self.tool_com_m), weight)
        if torque_env is not None:
            tau = tau + np.asarray(torque_env, dtype=np.float64)
        if np.any(self.offset_m):  # the force at the TCP has a moment about the sensor
            R_wt = R @ self._R_ts.T if self.frame == "tool" else R  # type: ignore[attr-defined]
            tau = tau - np.cross(np.einsum("...ij,...j->...i", R_wt, self.offset_m), f)
        tau_s = np.einsum("...ij,...j->...i", Rt, tau) + self.bias[3:]
        return f_s, tau_s

    def tare(
        self,
        force_s: FloatArray,
        torque_s: FloatArray | None = None,
        tcp_orientation: FloatArray | None = None,
    ) -> SensorModel:
        """The sensor with the bias estimated from readings (n, 3) taken while the tool hung free
        (``f_env = 0``) at the TCP orientations (n, 4): ``b = mean(f_s - R_ws^T m g)``.

        Torque readings (n, 3) give the torque bias too (else it stays as it was).
        """
        f = as_float_array(force_s, "tare force", (None, 3))
        if f.shape[0] == 0:
            raise DataError("the tare needs at least one wrench reading")
        R = np.broadcast_to(self.sensor_rotation(tcp_orientation), (f.shape[0], 3, 3))
        weight: FloatArray = self._weight  # type: ignore[attr-defined]
        g_s = np.einsum("nji,j->ni", R, weight)  # the weight in the sensor frame, R^T m g
        bias = self.bias.copy()
        bias[:3] = np.mean(f - g_s, axis=0)
        if torque_s is not None:
            tau = as_float_array(torque_s, "tare torque", (f.shape[0], 3))
            bias[3:] = np.mean(tau - np.cross(self.tool_com_m, g_s), axis=0)
        return self.with_bias(bias)


def compensate(
    sensor: SensorModel,
    t: FloatArray,
    force: FloatArray,
    *,
    torque: FloatArray | None = None,
    orientation: FloatArray | None = None,
    position: FloatArray | None = None,
    tare_s: float | None = None,
    source: str | None = None,
) -> tuple[FloatArray, FloatArray | None]:
    """A recording's raw force (n, 3) at times ``t`` (n,) (s) as ``f_env`` (n, 3) (N, world),
    and its raw torque (n, 3), when given, as the environment's about the TCP (N m, world).

    With ``tare_s`` the bias comes from the recording's first ``tare_s`` seconds, in which the
    tool must hang free and stand still (``position`` (n, 3), within :data:`STILL_M`); the TCP
    orientations (n, 4) are needed with a ``tool`` frame. A :class:`DataError` names ``source``.
    """
    if sensor.frame == "tool" and orientation is None:
        raise DataError("wrench_frame 'tool' needs the TCP's orientation: a bag's poses, or a "
                        "recording's orientation (CSV columns qx,qy,qz,qw; NPZ 'orientation')",
                        path=source)  # fmt: skip
    if tare_s is not None:
        if not tare_s > 0:
            raise DataError(f"the tare time must be positive, got {tare_s}", path=source)
        k = int(np.searchsorted(t, t[0] + tare_s, side="right"))
        if t[-1] - t[0] < tare_s or k < 2:
            raise DataError(f"the recording is shorter than the {tare_s} s tare", path=source)
        if position is not None:
            moved = float(np.ptp(position[:k], axis=0).max())
            if moved > STILL_M:
                raise DataError(f"the tool moved {1e3 * moved:.1f} mm in the first {tare_s} s "
                                f"(limit {1e3 * STILL_M:.1f} mm): the tare needs it still in free "
                                "space; record a still moment first or give a shorter --tare",
                                path=source)  # fmt: skip
        sensor = sensor.tare(force[:k], None if torque is None else torque[:k],
                             None if orientation is None else orientation[:k])  # fmt: skip
    f_env = np.asarray(sensor.force(force, orientation), dtype=np.float64)
    if torque is None:
        return f_env, None
    return f_env, np.asarray(sensor.torque(force, torque, orientation), dtype=np.float64)
