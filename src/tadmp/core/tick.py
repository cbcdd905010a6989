"""The executor's steady tick in one compiled call: packed layout and kernel (numba).

While an execution follows its DMP (no failure to act on, no fault, phase not over) or runs its
spiral search (not ending on this tick), a control tick is: checks -> features -> posterior ->
distance -> (frame -> DMP step) or (spiral step) -> limit -> log row. The kernels of
:mod:`tadmp.core.kernels` do each part in a compiled call; called one by one they cost more in
dispatch (about 0.1 us per array argument here) than they compute. :func:`steady_tick` does the
whole tick in one call on three packed vectors:

- ``C`` (float64): constants of the model and the executor's settings (scalars, then arrays);
- ``S`` (float64): the online state of the execution (scalars, then arrays);
- ``at`` (int64): where each array block of ``C`` and ``S`` starts, then ``K``, ``N`` and ``n``.

It returns the stage index (``>= 0``) after a complete tick, or a code that hands the tick back to
the Python executor where the mode logic is needed: :data:`UNUSUAL` before anything changed
(stale or non-finite sample, sensor gap), :data:`ACT` after the perception (force over the limit,
a failure to act on, or a spiral tick that would end the search: the search's state is left
untouched and the Python :class:`tadmp.core.spiral.SpiralSearch` ends it), :data:`END` after the
DMP step (the phase has run out: the end-of-motion checks decide). The Python executor is the
reference; ``tests/core/test_tick.py`` checks that both give the same log.
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

import math

import numpy as np

from tadmp.core.dmp import BASIS_WINDOW
from tadmp.core.kernels import (
    all_finite,
    bounded_delta,
    dmp_step,
    jit,
    move_frame,
    perceive,
    write_row,
)

__all__ = ["ACT", "END", "UNUSUAL", "TickLayout", "steady_tick"]

UNUSUAL, ACT, END = -1, -2, -3

# scalar slots of C; CF_SP_* are the spiral search's parameters (tadmp.core.spiral)
(CF_FILTER, CF_TOLERANT, CF_PERSIST, CF_MIN_FORCE, CF_FORCE_LIMIT, CF_TIMEOUT, CF_MAX_STEP,
 CF_DT_NOM, CF_ALPHA, CF_BETA, CF_ALPHA_S, CF_LOG, CF_HAS_WS, CF_SP_K, CF_SP_OMEGA, CF_SP_MAX_R,
 CF_SP_CONSTANT, CF_SP_SPEED, CF_SP_FORCE, CF_SP_GAIN, CF_SP_Z_RATE, CF_SP_AXIAL, CF_SP_LATERAL,
 CF_SP_HOLD, CF_SP_DROP, CF_SP_LIMIT, CF_SP_TIMEOUT, CF_RECOVERY_CODE) = range(28)  # fmt: skip
C_SCALARS = 28
# scalar slots of S: SF_D..SF_FMAG are the perception's outputs (contiguous), SF_MODE the log's
# mode code (searching when it equals C[CF_RECOVERY_CODE]), SP_* the spiral's state (SP_COND NaN:
# no aligned-looking force yet)
(SF_T_PREV, SF_T_GOOD, SF_DT, SF_TIME, SF_T_DMP, SF_T_RAMP, SF_GRACE, SF_COUNT, SF_RAMP, SF_HOLD,
 SF_K, SF_D, SF_THR, SF_FAIL, SF_FMAG, SF_MODE, SP_T0, SP_T_PREV, SP_Z_START, SP_Z_SET, SP_S_TIME,
 SP_THETA, SP_RADIUS, SP_COND) = range(24)  # fmt: skip
S_SCALARS = 24

SPIRAL_PARAMS = {"k": CF_SP_K, "omega": CF_SP_OMEGA, "max_radius": CF_SP_MAX_R,
                 "pattern": CF_SP_CONSTANT, "speed": CF_SP_SPEED, "contact_force_n": CF_SP_FORCE,
                 "force_gain": CF_SP_GAIN, "max_z_rate": CF_SP_Z_RATE,
                 "align_axial_n": CF_SP_AXIAL, "align_lateral_n": CF_SP_LATERAL,
                 "align_hold_s": CF_SP_HOLD, "drop_m": CF_SP_DROP, "force_limit_n": CF_SP_LIMIT,
                 "timeout_s": CF_SP_TIMEOUT}  # fmt: skip
"""SpiralSearch.get_params() names -> slots of C (``pattern``: 1 for the constant-speed spiral)."""
SPIRAL_SCALARS = {"t0": SP_T0, "t_prev": SP_T_PREV, "z_start": SP_Z_START, "z_set": SP_Z_SET,
                  "s_time": SP_S_TIME, "theta": SP_THETA, "radius": SP_RADIUS,
                  "cond_since": SP_COND}  # fmt: skip
"""SpiralSearch.get_state() scalar names -> slots of S (``cond_since`` None <-> NaN); ``center``
and ``last_force`` are array blocks of the same names."""

C_ARRAYS = ("w", "b", "const", "prior", "dwell", "means", "prec", "thr", "centers", "widths",
            "weights", "ws")  # fmt: skip
S_ARRAYS = ("belief", "post", "goal_f", "frame", "rate", "frame0", "span", "eq", "x", "v", "goal",
            "amp", "cmd", "vel", "hold", "target", "center", "last_force")  # fmt: skip
# indices into ``at``
(OC_W, OC_B, OC_CONST, OC_PRIOR, OC_DWELL, OC_MEANS, OC_PREC, OC_THR, OC_CENTERS, OC_WIDTHS,
 OC_WEIGHTS, OC_WS) = range(12)  # fmt: skip
(OS_BELIEF, OS_POST, OS_GOAL_F, OS_FRAME, OS_RATE, OS_FRAME0, OS_SPAN, OS_EQ, OS_X, OS_V, OS_GOAL,
 OS_AMP, OS_CMD, OS_VEL, OS_HOLD, OS_TARGET, OS_CENTER, OS_LAST_FORCE) = range(12, 30)  # fmt: skip
O_K, O_N, O_NF = 30, 31, 32


class TickLayout:
    """Offsets of the blocks of ``C`` and ``S`` for ``K`` stages, ``N`` basis functions and
    ``n`` features (3 position + 3 force + 3 velocity).

    ``c(name)`` / ``s(name)`` are the slices of an array block, ``offsets`` is ``at``.
    """

    def __init__(self, K: int, N: int, n: int = 9) -> None:
        self.K, self.N, self.n = K, N, n
        c_sizes = {"w": n * K * n, "b": K * n, "const": K, "prior": K, "dwell": K,
                   "means": 3 * K, "prec": 9 * K, "thr": K, "centers": N, "widths": N,
                   "weights": 3 * N, "ws": 6}  # fmt: skip
        s_sizes = {name: 3 for name in S_ARRAYS}
        s_sizes.update(belief=K, post=K, hold=2)
        self._c: dict[str, slice] = {}
        self._s: dict[str, slice] = {}
        o = [0] * 33
        at = C_SCALARS
        for i, name in enumerate(C_ARRAYS):
            self._c[name] = slice(at, at + c_sizes[name])
            o[i] = at
            at += c_sizes[name]
        self.c_size = at
        at = S_SCALARS
        for i, name in enumerate(S_ARRAYS):
            self._s[name] = slice(at, at + s_sizes[name])
            o[OS_BELIEF + i] = at
            at += s_sizes[name]
        self.s_size = at
        o[O_K], o[O_N], o[O_NF] = K, N, n
        self.offsets = np.array(o, dtype=np.int64)

    def c(self, name: str) -> slice:
        return self._c[name]

    def s(self, name: str) -> slice:
        return self._s[name]


@jit
def _block(x, at, i, size):
    """The block ``i`` of ``x`` (size ``size``), a view."""
    return x[at[i] : at[i] + size]


@jit
def steady_tick(C, at, S, p, v, f, t, row):
    """One steady tick (see the module docstring): observation ``p, v, f`` (3,) at ``t`` (s);
    fills ``row`` (the log row) when ``C[CF_LOG]``; returns the stage or a hand-back code."""
    K = at[O_K]
    n = at[O_NF]
    # 1. what the Python tick treats specially; nothing has changed yet
    if not t > S[SF_T_PREV] or not all_finite(p, v, f) or t - S[SF_T_GOOD] > C[CF_TIMEOUT]:
        return UNUSUAL
    dt = t - S[SF_T_PREV]
    S[SF_T_PREV] = t
    S[SF_T_GOOD] = t
    S[SF_DT] = dt
    # 2. perception: posterior (eq. 8 or filtered) and the failure test (eqs. 9-10)
    vv = v
    if S[SF_RAMP] > 0.0:  # velocity relative to the moving goal frame
        rate = _block(S, at, OS_RATE, 3)
        vv = np.empty(3)
        for j in range(3):
            vv[j] = v[j] - rate[j]
    post = _block(S, at, OS_POST, K)
    k = perceive(
        p, vv, f, _block(S, at, OS_GOAL_F, 3), _block(C, at, OC_W, n * K * n).reshape((n, K * n)),
        _block(C, at, OC_B, K * n), _block(C, at, OC_CONST, K), _block(C, at, OC_PRIOR, K),
        C[CF_FILTER] > 0.0, _block(S, at, OS_BELIEF, K), _block(C, at, OC_DWELL, K), dt,
        _block(C, at, OC_MEANS, 3 * K).reshape((K, 3)),
        _block(C, at, OC_PREC, 9 * K).reshape((K, 3, 3)), _block(C, at, OC_THR, K),
        C[CF_TOLERANT] > 0.0, C[CF_PERSIST], S[SF_COUNT : SF_COUNT + 1], C[CF_MIN_FORCE], post,
        S[SF_D : SF_D + 4],
    )  # fmt: skip
    S[SF_K] = k
    if S[SF_FMAG] > C[CF_FORCE_LIMIT]:
        return ACT
    # 3. the target: the DMP in its frame, or the spiral search
    target = _block(S, at, OS_TARGET, 3)
    if S[SF_MODE] == C[CF_RECOVERY_CODE]:
        if not _spiral_step(C, at, S, p, f, t, target):
            return ACT
    elif S[SF_FAIL] > 0.0 and t >= S[SF_GRACE]:
        return ACT
    elif _dmp_target(C, at, S, dt, target):
        return END
    # 4. the setpoint step, bounded, inside the workspace; the log row
    cmd = _block(S, at, OS_CMD, 3)
    vel = _block(S, at, OS_VEL, 3)
    dt_v = max(dt, C[CF_DT_NOM])
    delta = bounded_delta(target, cmd, C[CF_MAX_STEP])  # zero for a non-finite target
    if C[CF_HAS_WS] > 0.0:
        ws = at[OC_WS]
        for j in range(3):
            new = min(max(cmd[j] + delta[j], C[ws + j]), C[ws + 3 + j])
            vel[j] = (new - cmd[j]) / dt_v
            cmd[j] = new
    else:
        for j in range(3):
            cmd[j] += delta[j]
            vel[j] = delta[j] / dt_v
    if C[CF_LOG] > 0.0:
        write_row(row, t, p, v, f, k, post, S[SF_D], S[SF_THR], S[SF_FAIL], S[SF_MODE], cmd, vel)
    return k


@jit
def _dmp_target(C, at, S, dt, target):
    """The moving frame, one DMP step (eq. 1), its setpoint into ``target`` (the held lateral
    position after a search); True once the phase has run out."""
    N = at[O_N]
    frame = _block(S, at, OS_FRAME, 3)
    goal = _block(S, at, OS_GOAL, 3)
    if S[SF_RAMP] > 0.0:
        done = move_frame(
            _block(S, at, OS_FRAME0, 3), _block(S, at, OS_SPAN, 3), S[SF_TIME], S[SF_T_RAMP],
            goal, _block(S, at, OS_EQ, 3), frame, _block(S, at, OS_RATE, 3),
            _block(S, at, OS_GOAL_F, 3),
        )  # fmt: skip
        if done:
            S[SF_RAMP] = 0.0
    x = _block(S, at, OS_X, 3)
    S[SF_TIME] = dmp_step(
        x, _block(S, at, OS_V, 3), goal, _block(S, at, OS_AMP, 3), S[SF_TIME], S[SF_T_DMP],
        C[CF_ALPHA], C[CF_BETA], C[CF_ALPHA_S], _block(C, at, OC_CENTERS, N),
        _block(C, at, OC_WIDTHS, N), _block(C, at, OC_WEIGHTS, 3 * N).reshape((3, N)), dt,
        BASIS_WINDOW,
    )  # fmt: skip
    for j in range(3):
        target[j] = x[j] + frame[j]
    if S[SF_HOLD] > 0.0:
        hold = _block(S, at, OS_HOLD, 2)
        target[0] = hold[0]
        target[1] = hold[1]
    return S[SF_TIME] >= S[SF_T_DMP]


@jit
def _spiral_step(C, at, S, p, f, t, target):
    """:meth:`SpiralSearch.step` on the packed state: True and the setpoint into ``target``, or
    False with nothing changed when this tick ends the search (force limit, aligned, radius,
    timeout): the Python search then ends it."""
    dt = max(t - S[SP_T_PREV], 0.0)
    fx, fy, fz = f[0], f[1], f[2]
    if math.sqrt(fx * fx + fy * fy + fz * fz) > C[CF_SP_LIMIT]:
        return False
    cond = S[SP_COND]
    if abs(fz) < C[CF_SP_AXIAL] and math.hypot(fx, fy) < C[CF_SP_LATERAL]:
        if math.isnan(cond):
            cond = t
    else:
        cond = math.nan
    holding = not math.isnan(cond) and t - cond >= C[CF_SP_HOLD]
    if holding and p[2] < S[SP_Z_START] - C[CF_SP_DROP]:
        return False
    s_time, theta, radius = S[SP_S_TIME], S[SP_THETA], S[SP_RADIUS]
    if math.isnan(cond):  # eq. 11 (or the constant-speed spiral) advances
        if C[CF_SP_CONSTANT] > 0.0:
            b = C[CF_SP_K] / C[CF_SP_OMEGA]
            theta += C[CF_SP_SPEED] * dt / math.hypot(b * theta, b)
            radius = b * theta
        else:
            s_time += dt
            theta = C[CF_SP_OMEGA] * s_time
            radius = C[CF_SP_K] * s_time
    if radius > C[CF_SP_MAX_R] or t - S[SP_T0] > C[CF_SP_TIMEOUT]:
        return False
    dz = -C[CF_SP_GAIN] * (C[CF_SP_FORCE] - fz) * dt  # integral force control of the press
    lim = C[CF_SP_Z_RATE] * dt
    S[SP_Z_SET] += min(max(dz, -lim), lim)
    S[SP_T_PREV] = t
    S[SP_COND] = cond
    S[SP_S_TIME] = s_time
    S[SP_THETA] = theta
    S[SP_RADIUS] = radius
    last = _block(S, at, OS_LAST_FORCE, 3)
    last[0] = fx
    last[1] = fy
    last[2] = fz
    center = _block(S, at, OS_CENTER, 3)
    target[0] = center[0] + radius * math.cos(theta)
    target[1] = center[1] + radius * math.sin(theta)
    target[2] = S[SP_Z_SET]
    return True


def warm_up() -> None:
    """Compile (or load from the cache) :func:`steady_tick` for the layout the executor uses."""
    L = TickLayout(2, 4)
    C = np.zeros(L.c_size)
    C[L.c("dwell")] = 1.0
    C[L.c("thr")] = 1.0
    C[CF_TIMEOUT] = 1.0
    C[CF_RECOVERY_CODE] = 1.0
    S = np.zeros(L.s_size)
    S[SF_T_PREV] = -1.0
    S[SF_T_DMP] = 1.0
    S[SF_T_RAMP] = 1.0
    z3 = np.zeros(3)
    steady_tick(C, L.offsets, S, z3, z3, z3, 0.0, np.zeros(11 + 2 + 10))
