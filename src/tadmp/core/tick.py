"""The executor's steady tick in one compiled call: packed layout and kernel (numba).

While an execution follows its DMP (no failure to act on, no fault, phase not over), a control
tick is: checks -> features -> posterior -> distance -> frame -> DMP step -> limit -> log row.
The kernels of :mod:`tadmp.core.kernels` do each part in a compiled call; calling them one by one
costs more in dispatch (about 0.1 us per array argument here) than they compute. :func:`dmp_tick`
does the whole tick in one call on three packed vectors:

- ``C`` (float64): constants of the model and the executor's settings (scalars, then arrays);
- ``S`` (float64): the online state of the execution (scalars, then arrays);
- ``at`` (int64): where each array block of ``C`` and ``S`` starts, then ``K``, ``N`` and ``n``.

It returns the stage index (``>= 0``) after a complete tick, or a code that hands the tick back to
the Python executor at the point where something needs the mode logic: :data:`UNUSUAL` before
anything changed (stale or non-finite sample, sensor gap), :data:`ACT` after the perception (force
over the limit, a failure to act on), :data:`END` after the DMP step (the phase has run out: the
end-of-motion checks decide). The Python executor is the reference; ``tests/core/test_tick.py``
checks that both give the same log.
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

import numpy as np

from tadmp.core.kernels import _jit, _perceive, all_finite, dmp_step, move_frame, write_row

__all__ = ["ACT", "END", "UNUSUAL", "TickLayout", "dmp_tick"]

UNUSUAL, ACT, END = -1, -2, -3

# scalar slots of C
(CF_FILTER, CF_TOLERANT, CF_PERSIST, CF_MIN_FORCE, CF_FORCE_LIMIT, CF_TIMEOUT, CF_MAX_STEP,
 CF_DT_NOM, CF_ALPHA, CF_BETA, CF_ALPHA_S, CF_LOG, CF_HAS_WS, CF_MODE) = range(14)  # fmt: skip
C_SCALARS = 14
# scalar slots of S; SF_D..SF_FMAG are the perception's outputs, contiguous
(SF_T_PREV, SF_T_GOOD, SF_DT, SF_TIME, SF_T_DMP, SF_T_RAMP, SF_GRACE, SF_COUNT, SF_RAMP, SF_HOLD,
 SF_K, SF_D, SF_THR, SF_FAIL, SF_FMAG) = range(15)  # fmt: skip
S_SCALARS = 15

C_ARRAYS = ("w", "b", "const", "prior", "dwell", "means", "prec", "thr", "centers", "widths",
            "weights", "ws")  # fmt: skip
S_ARRAYS = ("belief", "post", "goal_f", "frame", "rate", "frame0", "span", "eq", "x", "v", "goal",
            "amp", "cmd", "vel", "hold", "target")  # fmt: skip
# indices into ``at``
(OC_W, OC_B, OC_CONST, OC_PRIOR, OC_DWELL, OC_MEANS, OC_PREC, OC_THR, OC_CENTERS, OC_WIDTHS,
 OC_WEIGHTS, OC_WS) = range(12)  # fmt: skip
(OS_BELIEF, OS_POST, OS_GOAL_F, OS_FRAME, OS_RATE, OS_FRAME0, OS_SPAN, OS_EQ, OS_X, OS_V, OS_GOAL,
 OS_AMP, OS_CMD, OS_VEL, OS_HOLD, OS_TARGET) = range(12, 28)  # fmt: skip
O_K, O_N, O_NF = 28, 29, 30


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
        o = [0] * 31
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


@_jit
def dmp_tick(C, at, S, p, v, f, t, row):
    """One steady tick (see the module docstring): observation ``p, v, f`` (3,) at ``t`` (s);
    fills ``row`` (the log row) when ``C[CF_LOG]``; returns the stage or a hand-back code."""
    K = at[O_K]
    N = at[O_N]
    n = at[O_NF]
    # 1. what the Python tick treats specially; nothing has changed yet
    if not t > S[SF_T_PREV] or not all_finite(p, v, f) or t - S[SF_T_GOOD] > C[CF_TIMEOUT]:
        return UNUSUAL
    dt = t - S[SF_T_PREV]
    S[SF_T_PREV] = t
    S[SF_T_GOOD] = t
    S[SF_DT] = dt
    # 2. perception: posterior (eq. 8 or filtered) and the failure test (eqs. 9-10)
    rate = S[at[OS_RATE] : at[OS_RATE] + 3]
    vv = v
    if S[SF_RAMP] > 0.0:
        vv = np.empty(3)
        for j in range(3):
            vv[j] = v[j] - rate[j]
    w = C[at[OC_W] : at[OC_W] + n * K * n].reshape((n, K * n))
    means = C[at[OC_MEANS] : at[OC_MEANS] + 3 * K].reshape((K, 3))
    prec = C[at[OC_PREC] : at[OC_PREC] + 9 * K].reshape((K, 3, 3))
    post = S[at[OS_POST] : at[OS_POST] + K]
    k = _perceive(
        p, vv, f, S[at[OS_GOAL_F] : at[OS_GOAL_F] + 3], w, C[at[OC_B] : at[OC_B] + K * n],
        C[at[OC_CONST] : at[OC_CONST] + K], C[at[OC_PRIOR] : at[OC_PRIOR] + K], C[CF_FILTER] > 0.0,
        S[at[OS_BELIEF] : at[OS_BELIEF] + K], C[at[OC_DWELL] : at[OC_DWELL] + K], dt, means, prec,
        C[at[OC_THR] : at[OC_THR] + K], C[CF_TOLERANT] > 0.0, C[CF_PERSIST],
        S[SF_COUNT : SF_COUNT + 1], C[CF_MIN_FORCE], post, S[SF_D : SF_D + 4],
    )  # fmt: skip
    S[SF_K] = k
    if S[SF_FMAG] > C[CF_FORCE_LIMIT] or (S[SF_FAIL] > 0.0 and t >= S[SF_GRACE]):
        return ACT
    # 3. the DMP (eq. 1) in its frame
    frame = S[at[OS_FRAME] : at[OS_FRAME] + 3]
    goal = S[at[OS_GOAL] : at[OS_GOAL] + 3]
    if S[SF_RAMP] > 0.0:
        done = move_frame(
            S[at[OS_FRAME0] : at[OS_FRAME0] + 3], S[at[OS_SPAN] : at[OS_SPAN] + 3], S[SF_TIME],
            S[SF_T_RAMP], goal, S[at[OS_EQ] : at[OS_EQ] + 3], frame, rate,
            S[at[OS_GOAL_F] : at[OS_GOAL_F] + 3],
        )  # fmt: skip
        if done:
            S[SF_RAMP] = 0.0
    x = S[at[OS_X] : at[OS_X] + 3]
    S[SF_TIME] = dmp_step(
        x, S[at[OS_V] : at[OS_V] + 3], goal, S[at[OS_AMP] : at[OS_AMP] + 3], S[SF_TIME], S[SF_T_DMP],
        C[CF_ALPHA], C[CF_BETA], C[CF_ALPHA_S], C[at[OC_CENTERS] : at[OC_CENTERS] + N],
        C[at[OC_WIDTHS] : at[OC_WIDTHS] + N],
        C[at[OC_WEIGHTS] : at[OC_WEIGHTS] + 3 * N].reshape((3, N)), dt,
    )  # fmt: skip
    target = S[at[OS_TARGET] : at[OS_TARGET] + 3]
    for j in range(3):
        target[j] = x[j] + frame[j]
    if S[SF_HOLD] > 0.0:
        target[0] = S[at[OS_HOLD]]
        target[1] = S[at[OS_HOLD] + 1]
    if S[SF_TIME] >= S[SF_T_DMP]:
        return END
    # 4. the setpoint step, bounded, inside the workspace; the log row
    cmd = S[at[OS_CMD] : at[OS_CMD] + 3]
    vel = S[at[OS_VEL] : at[OS_VEL] + 3]
    dt_v = max(dt, C[CF_DT_NOM])
    ok = all_finite(target, target, target)  # never pass a non-finite target on
    d0 = target[0] - cmd[0] if ok else 0.0
    d1 = target[1] - cmd[1] if ok else 0.0
    d2 = target[2] - cmd[2] if ok else 0.0
    norm = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    max_step = C[CF_MAX_STEP]
    scale = max_step / norm if norm > max_step else 1.0
    delta = (d0 * scale, d1 * scale, d2 * scale)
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
        write_row(row, t, p, v, f, k, post, S[SF_D], S[SF_THR], S[SF_FAIL], C[CF_MODE], cmd, vel)
    return k


def warm_up() -> None:
    """Compile (or load from the cache) :func:`dmp_tick` for the layout the executor uses."""
    L = TickLayout(2, 4)
    C = np.zeros(L.c_size)
    C[L.c("dwell")] = 1.0
    C[L.c("thr")] = 1.0
    C[CF_TIMEOUT] = 1.0
    S = np.zeros(L.s_size)
    S[SF_T_PREV] = -1.0
    S[SF_T_DMP] = 1.0
    S[SF_T_RAMP] = 1.0
    z3 = np.zeros(3)
    dmp_tick(C, L.offsets, S, z3, z3, z3, 0.0, np.zeros(11 + 2 + 10))
