"""The executor's steady tick in one compiled call: packed layout and kernel (numba).

While an execution follows its DMP (no failure to act on, no fault, phase not over) or runs its
spiral search (not ending on this tick), a control tick is: checks -> features -> posterior ->
distance -> (frame -> DMP step) or (spiral step) -> limit -> log row. The kernels of
:mod:`tadmp.core.kernels` do each part in a compiled call; called one by one they cost more in
dispatch (about 0.1 us per array argument here) than they compute. :func:`steady_tick` does the
whole tick in one call on three packed vectors:

- ``C`` (float64): constants of the model and the executor's settings (scalars, then arrays);
- ``S`` (float64): the online state of the execution (scalars, then arrays);
- ``at`` (int64): the dimensions ``K`` (stages), ``Q`` (classifier classes), ``N``, ``n`` and
  where each array block starts.

It returns the stage index (``>= 0``) after a complete tick, or a negative
:class:`tadmp.core.modes.HandBack` code where a row of the mode table may fire: the Python
executor then finishes the tick. ``INPUT`` comes before anything changed (stale or non-finite
sample, sensor gap); ``STAGE_BACK``, ``FORCE_LIMIT``, ``CONTACT``, ``SLIPPED``, ``ENTERED``,
``FAILURE`` (not once a failure is no longer acted on: recovery off and its event said) and
``SEARCH_END`` after the perception (a spiral tick that would end the search
leaves the search's state untouched: the Python :class:`tadmp.core.recovery.SpiralSearch` ends
it); ``PHASE_END`` after the DMP step. The Python
executor is the reference; ``tests/core/test_tick.py`` checks that both give the same log.

The layout of ``C``, ``S`` and ``at`` is declared below, once, by name (:mod:`tadmp.core.layout`).
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

import functools
import math

import numpy as np

from tadmp.core import kernels
from tadmp.core.dmp import BASIS_WINDOW
from tadmp.core.kernels import (
    all_finite,
    bounded_delta,
    dmp_step,
    move_frame,
    perceive,
)
from tadmp.core.layout import Layout
from tadmp.core.modes import HandBack

__all__ = ["LAYOUT", "SPIRAL", "SPIRAL_BLOCKS", "SPIRAL_PARAMS", "SPIRAL_SCALARS", "steady_tick",
           "warm_up"]  # fmt: skip

# hand-back codes (tadmp.core.modes.HandBack) as plain ints: compiled code reads them as constants
INPUT, FORCE_LIMIT, FAILURE = int(HandBack.INPUT), int(HandBack.FORCE_LIMIT), int(HandBack.FAILURE)
SEARCH_END, PHASE_END = int(HandBack.SEARCH_END), int(HandBack.PHASE_END)
CONTACT, STAGE_BACK = int(HandBack.CONTACT), int(HandBack.STAGE_BACK)
SLIPPED, ENTERED = int(HandBack.SLIPPED), int(HandBack.ENTERED)

# the tick compiles the kernels of tadmp.core.kernels into itself: its disk cache is keyed on both
jit = functools.partial(kernels.jit, depends=(kernels.__file__,))

# ------------------------------------------------------------------------- the packed layout
# Every slot is declared here, once, by name (tadmp.core.layout). Roles of S: "state" is packed by
# the executor and taken back, "input" only packed, "output" written by the tick and read back,
# "spiral" the spiral search's state (packed and taken back while searching).
LAYOUT = Layout()
DIM_K = LAYOUT.dim("K")  # stages
DIM_Q = LAYOUT.dim("Q")  # classifier classes: K stages times their phases
DIM_N = LAYOUT.dim("N")  # basis functions
DIM_NF = LAYOUT.dim("n")  # features (P position + F force + P velocity)
DIM_P = LAYOUT.dim("P")  # position axes: the DMP's, the observation's, the command's
DIM_F = LAYOUT.dim("F")  # force axes: the detector's
# where the execution log's columns start in a row: the log declares them (tadmp.data.log), the
# executor reads them from its log into these dimensions, the tick writes by them
LOG_COLUMNS = ("t", "position", "velocity", "force", "stage", "posterior", "distance", "threshold",
               "failure", "mode", "command_position", "command_velocity")  # fmt: skip
"""The log columns the fused tick fills: ``at[COL[name]]`` is where ``name`` starts in a row."""
COL = {name: LAYOUT.dim("col." + name) for name in LOG_COLUMNS}
COL_T, COL_P, COL_V, COL_F = COL["t"], COL["position"], COL["velocity"], COL["force"]
COL_K, COL_POST, COL_D, COL_THR = COL["stage"], COL["posterior"], COL["distance"], COL["threshold"]
COL_FAIL, COL_MODE = COL["failure"], COL["mode"]
COL_CMD, COL_VEL = COL["command_position"], COL["command_velocity"]
_C = LAYOUT.vector("C")  # constants of the model and the executor's settings
_S = LAYOUT.vector("S")  # the online state of one execution

CF_FILTER = _C.scalar("filter")
CF_PHASES = _C.scalar("phases")
CF_TOLERANT = _C.scalar("tolerant")
CF_PERSIST = _C.scalar("persistence")
CF_SUSTAIN = _C.scalar("sustain")
CF_SUSTAIN_SCALE = _C.scalar("sustain_scale")
CF_MIN_FORCE = _C.scalar("min_force")
CF_FORCE_LIMIT = _C.scalar("force_limit")
CF_TIMEOUT = _C.scalar("sensor_timeout")
CF_MAX_STEP = _C.scalar("max_step")
CF_DT_NOM = _C.scalar("dt_nominal")
CF_ALPHA = _C.scalar("alpha")
CF_BETA = _C.scalar("beta")
CF_ALPHA_S = _C.scalar("alpha_s")
CF_LOG = _C.scalar("log")
CF_HAS_WS = _C.scalar("has_workspace")
CF_RECOVERY_CODE = _C.scalar("recovery_code")  # Mode.RECOVERY: S[SF_MODE] equal to it: searching
CF_WATCH_N = _C.scalar("watch_n")  # |F| from which a waiting tick goes back to Python: the
# first contact's (tadmp.executor.contact) or the payload watch's (tadmp.executor.payload)
CF_SEQ_FORWARD = _C.scalar("seq_forward")  # the stage sequencer's dwells (samples)
CF_SEQ_BACK = _C.scalar("seq_back")
CF_PROG_HOLD = _C.scalar("progress_hold")  # the progress watch: a stalled stage has lasted this
CF_PROG_GAP2 = _C.scalar("progress_gap2")  # and the tool this far (squared) from its setpoint
CF_SLIP_N = _C.scalar("slip_n")  # the slip watch (tadmp.executor.slip): the press F_z of a span
CF_SLIP_DEPTH = _C.scalar("slip_depth")  # the descent under it that is a slip
CF_SLIP_VERT2 = _C.scalar("slip_vertical2")  # F_z^2 at least this times |F|^2
CF_ENTRY_N = _C.scalar("entry_n")  # the entry watch (tadmp.executor.entry): |F| under this
CF_ENTRY_HOLD = _C.scalar("entry_hold")  # for this long (s), the tool low: in the hole's mouth
# the spiral search's parameters, under SpiralSearch.get_params() names
CF_SP_K = _C.scalar("spiral.k")
CF_SP_OMEGA = _C.scalar("spiral.omega")
CF_SP_MAX_R = _C.scalar("spiral.max_radius")
CF_SP_CONSTANT = _C.scalar("spiral.pattern")  # 1 for the constant-speed spiral
CF_SP_SPEED = _C.scalar("spiral.speed")
CF_SP_FORCE = _C.scalar("spiral.contact_force_n")
CF_SP_GAIN = _C.scalar("spiral.force_gain")
CF_SP_Z_RATE = _C.scalar("spiral.max_z_rate")
CF_SP_AXIAL = _C.scalar("spiral.align_axial_n")
CF_SP_LATERAL = _C.scalar("spiral.align_lateral_n")
CF_SP_HOLD = _C.scalar("spiral.align_hold_s")
CF_SP_DROP = _C.scalar("spiral.drop_m")
CF_SP_LIMIT = _C.scalar("spiral.force_limit_n")
CF_SP_AXIAL_BOUND = _C.scalar("spiral.axial_bound_m")
CF_SP_DESCENT_BOUND = _C.scalar("spiral.descent_bound_m")
CF_SP_LATERAL_BOUND = _C.scalar("spiral.lateral_bound_m")
CF_SP_TIMEOUT = _C.scalar("spiral.timeout_s")
OC_W = _C.block("w", ("n", "Q", "n"))  # whiteners with the standardisation folded in
OC_B = _C.block("b", ("Q", "n"))
OC_CONST = _C.block("const", "Q")
OC_PRIOR = _C.block("prior", "Q")
OC_DWELL = _C.block("dwell", "Q")
OC_MEANS = _C.block("means", ("K", "F"))
OC_PREC = _C.block("prec", ("K", "F", "F"))
OC_THR = _C.block("thr", "K")
OC_PROGRESS = _C.block("progress_limit", "K")  # the DMP's clock past which a stage stalled
OC_CENTERS = _C.block("centers", "N")
OC_WIDTHS = _C.block("widths", "N")
OC_WEIGHTS = _C.block("weights", ("P", "N"))
OC_WS = _C.block("ws", (2, "P"))  # lower, upper bound

SF_T_PREV = _S.scalar("t_prev")
SF_T_GOOD = _S.scalar("t_good")
SF_TIME = _S.scalar("time")  # the DMP's phase time
SF_COUNT = _S.scalar("count")  # the detector's run of samples over the threshold
SF_COUNT_LONG = _S.scalar("count_long")  # the same without the force margin (next to count)
SF_SEQ = _S.scalar("seq_stage")  # the stage sequencer: SF_SEQ..+2 contiguous
SF_SEQ_CAND = _S.scalar("seq_candidate")
SF_SEQ_COUNT = _S.scalar("seq_count")
SF_RAMP = _S.scalar("ramp")  # 1 while the goal frame moves
SF_PROG_STAGE = _S.scalar("progress_stage")  # the progress watch: the stage it times
SF_PROG_SINCE = _S.scalar("progress_since")  # and the DMP's clock when it began
SF_PROG_FLOOR = _S.scalar("progress_floor", "input")  # the first stage it judges
SF_SLIP_TOP = _S.scalar("slip_top")  # the slip watch: the tool's height where the span began
SF_ENTRY_SINCE = _S.scalar("entry_since")  # the entry watch: since when the part is low (NaN)
SF_T_DMP = _S.scalar("t_dmp", "input")  # tau * duration
SF_T_RAMP = _S.scalar("t_ramp", "input")
SF_GRACE = _S.scalar("grace", "input")
SF_QUIET = _S.scalar("failure_quiet", "input")  # 1: a failure is not acted on (recovery off,
# its event said: tadmp.executor.supervisor.Supervisor), so the tick goes on without handing back
SF_HOLD = _S.scalar("hold_flag", "input")
SF_MODE = _S.scalar("mode", "input")  # the log's mode code
SF_WATCH = _S.scalar("watch", "input")  # 1 while the contact watch waits for the first contact
SF_CONTACT_BY = _S.scalar("contact_by", "input")  # its deadline on the DMP's clock
SF_DEEP_BELOW = _S.scalar("deep_below", "input")  # the tool under this height (m) and over the
SF_DEEP_ABOVE = _S.scalar("deep_above", "input")  # next is deep in the hole: the detector judges
# the last stage alone (tadmp.executor.contact.ContactWatch.deep; -1e300 and 1e300: never)
SF_ENTRY_BELOW = _S.scalar("entry_below", "input")  # the entry watch: the tool under this height
SF_ENTRY_FROM = _S.scalar("entry_from", "input")  # on the DMP's clock from this
SF_ENTRY_UNTIL = _S.scalar("entry_until", "input")  # until this (s)
SF_DT = _S.scalar("dt", "output")
SF_K = _S.scalar("k", "output")
SF_D = _S.scalar("distance", "output")  # SF_D..SF_FMAG: the perception's outputs, contiguous
SF_THR = _S.scalar("threshold", "output")
SF_FAIL = _S.scalar("failure", "output")
SF_FMAG = _S.scalar("fmag", "output")
SP_T0 = _S.scalar("spiral.t0", "spiral")
SP_T_PREV = _S.scalar("spiral.t_prev", "spiral")
SP_Z_START = _S.scalar("spiral.z_start", "spiral")
SP_Z_SET = _S.scalar("spiral.z_set", "spiral")
SP_Z_SET0 = _S.scalar("spiral.z_set0", "spiral")  # the z setpoint when the search started
SP_S_TIME = _S.scalar("spiral.s_time", "spiral")
SP_THETA = _S.scalar("spiral.theta", "spiral")
SP_RADIUS = _S.scalar("spiral.radius", "spiral")
SP_COND = _S.scalar("spiral.cond_since", "spiral")  # NaN: no aligned-looking force yet
OS_BELIEF = _S.block("belief", "Q")
OS_GOAL_F = _S.block("goal_f", "P")
OS_FRAME = _S.block("frame", "P")
OS_RATE = _S.block("rate", "P")
OS_X = _S.block("x", "P")
OS_V = _S.block("v", "P")
OS_CMD = _S.block("cmd", "P")
OS_VEL = _S.block("vel", "P", "output")
OS_FRAME0 = _S.block("frame0", "P", "input")
OS_SPAN = _S.block("span", "P", "input")
OS_EQ = _S.block("eq", "P", "input")
OS_GOAL = _S.block("goal", "P", "input")
OS_AMP = _S.block("amp", "P", "input")
OS_HOLD = _S.block("hold", 2, "input")
OS_POST = _S.block("post", "K", "output")
OS_CPOST = _S.block("class_post", "Q", "scratch")
OS_V_REL = _S.block("v_rel", "P", "scratch")  # velocity relative to the moving goal frame
OS_DELTA = _S.block("delta", "P", "scratch")  # the bounded setpoint step
OS_TARGET = _S.block("target", "P", "output")
OS_CENTER = _S.block("spiral.center", "P", "spiral")
OS_LAST_FORCE = _S.block("spiral.last_force", "F", "spiral")

SPIRAL = "spiral."
"""Prefix of the spiral search's entries: ``SPIRAL + name`` for its parameter or state ``name``."""
SPIRAL_PARAMS = {n.removeprefix(SPIRAL): i for n, i in _C.scalars.items() if n.startswith(SPIRAL)}
"""SpiralSearch.get_params() names -> slots of C."""
SPIRAL_SCALARS = {n.removeprefix(SPIRAL): i for n, i in _S.scalars.items() if n.startswith(SPIRAL)}
"""SpiralSearch.get_state() scalar names -> slots of S (``cond_since`` None <-> NaN)."""
SPIRAL_BLOCKS = tuple(n.removeprefix(SPIRAL) for n in _S.names("spiral") if n not in _S.scalars)
"""SpiralSearch.get_state() array names, blocks of S."""


@jit
def _block(x, at, i, size):
    """The block ``i`` of ``x`` (size ``size``), a view."""
    return x[at[i] : at[i] + size]


@jit
def _stalled(C, at, S, k, p):
    """The progress watch (tadmp.executor.progress): the DMP's clock past stage ``k``'s limit,
    the stage sensed for the hold at least, not before the stage a recovery resumed at, and the
    tool at ``p`` held the gap from the setpoint."""
    time = S[SF_TIME]
    if k < S[SF_PROG_FLOOR] or time <= C[at[OC_PROGRESS] + k]:
        return False
    if time - S[SF_PROG_SINCE] <= C[CF_PROG_HOLD]:
        return False
    cmd = _block(S, at, OS_CMD, at[DIM_P])
    gap2 = 0.0
    for j in range(at[DIM_P]):
        gap2 += (cmd[j] - p[j]) ** 2
    return gap2 > C[CF_PROG_GAP2]


@jit
def _slipped(C, at, S, p, f):
    """The slip watch (tadmp.executor.slip): in the replay or a search, a press straight down
    (``F_z`` over the span's force, at least the vertical fraction of ``|F|``) extends the span
    from the tool's height at its first tick; the tool more than the depth below it is a slip."""
    if at[DIM_P] < 3:
        return False
    fz = f[2]
    f2 = f[0] * f[0] + f[1] * f[1] + fz * fz
    if not fz >= C[CF_SLIP_N] or not fz * fz >= C[CF_SLIP_VERT2] * f2:
        S[SF_SLIP_TOP] = 1e300
        return False
    if S[SF_SLIP_TOP] >= 1e300:
        S[SF_SLIP_TOP] = p[2]
        return False
    return S[SF_SLIP_TOP] - p[2] > C[CF_SLIP_DEPTH]


@jit
def _entered(C, at, S, p, t):
    """The entry watch (tadmp.executor.entry): in the replay's window on the DMP's clock, the
    tool under the entry height with |F| under the watch's bound (half the contact force), for
    the hold: the part entered the hole early."""
    low = (at[DIM_P] >= 3 and S[SF_ENTRY_FROM] <= S[SF_TIME] < S[SF_ENTRY_UNTIL]
           and p[2] < S[SF_ENTRY_BELOW] and S[SF_FMAG] < C[CF_ENTRY_N])  # fmt: skip
    if not low:
        S[SF_ENTRY_SINCE] = math.nan
        return False
    if math.isnan(S[SF_ENTRY_SINCE]):
        S[SF_ENTRY_SINCE] = t
        return False
    return t - S[SF_ENTRY_SINCE] >= C[CF_ENTRY_HOLD]


@jit
def steady_tick(C, at, S, p, v, f, t, row):
    """One steady tick (see the module docstring): observation ``p, v`` (P,), ``f`` (F,) at ``t``
    (s); fills ``row`` (the log row) when ``C[CF_LOG]``; returns the stage or a hand-back code."""
    K = at[DIM_K]
    n = at[DIM_NF]
    P = at[DIM_P]
    F = at[DIM_F]
    # 1. what the Python tick treats specially; nothing has changed yet
    if not t > S[SF_T_PREV] or not all_finite(p, v, f) or t - S[SF_T_GOOD] > C[CF_TIMEOUT]:
        return INPUT
    dt = t - S[SF_T_PREV]
    S[SF_T_PREV] = t
    S[SF_T_GOOD] = t
    S[SF_DT] = dt
    # 2. perception: posterior (eq. 8 or filtered) and the failure test (eqs. 9-10)
    vv = v
    if S[SF_RAMP] > 0.0:  # velocity relative to the moving goal frame
        rate = _block(S, at, OS_RATE, P)
        vv = _block(S, at, OS_V_REL, P)
        for j in range(P):
            vv[j] = v[j] - rate[j]
    post = _block(S, at, OS_POST, K)
    Q = at[DIM_Q]
    before = S[SF_SEQ]
    k = perceive(
        p, vv, f, _block(S, at, OS_GOAL_F, P), _block(C, at, OC_W, n * Q * n).reshape((n, Q * n)),
        _block(C, at, OC_B, Q * n), _block(C, at, OC_CONST, Q), _block(C, at, OC_PRIOR, Q),
        int(C[CF_PHASES]), C[CF_FILTER] > 0.0, _block(S, at, OS_BELIEF, Q),
        _block(C, at, OC_DWELL, Q), dt, _block(C, at, OC_MEANS, F * K).reshape((K, F)),
        _block(C, at, OC_PREC, F * F * K).reshape((K, F, F)), _block(C, at, OC_THR, K),
        C[CF_TOLERANT] > 0.0, C[CF_PERSIST], C[CF_SUSTAIN], C[CF_SUSTAIN_SCALE],
        S[SF_COUNT : SF_COUNT + 2],
        C[CF_MIN_FORCE], S[SF_SEQ : SF_SEQ + 3], C[CF_SEQ_FORWARD], C[CF_SEQ_BACK],
        _block(S, at, OS_CPOST, Q), post, S[SF_D : SF_D + 4],
        P >= 3 and S[SF_DEEP_ABOVE] < p[2] < S[SF_DEEP_BELOW],
    )  # fmt: skip
    S[SF_K] = k
    if k != S[SF_PROG_STAGE]:  # the progress watch times the sensed stage on the DMP's clock
        S[SF_PROG_STAGE] = k
        S[SF_PROG_SINCE] = S[SF_TIME]
    if k < before and C[CF_SEQ_BACK] > 1.0:  # the sequenced stage went back: an event
        return STAGE_BACK
    if S[SF_FMAG] > C[CF_FORCE_LIMIT]:
        return FORCE_LIMIT
    if (S[SF_WATCH] > 0.0 and S[SF_MODE] != C[CF_RECOVERY_CODE]
            and (S[SF_FMAG] >= C[CF_WATCH_N] or S[SF_TIME] >= S[SF_CONTACT_BY])):  # fmt: skip
        return CONTACT
    if _slipped(C, at, S, p, f):
        return SLIPPED
    if S[SF_MODE] != C[CF_RECOVERY_CODE] and _entered(C, at, S, p, t):
        return ENTERED
    # 3. the target: the DMP in its frame, or the spiral search
    target = _block(S, at, OS_TARGET, P)
    if S[SF_MODE] == C[CF_RECOVERY_CODE]:
        if not _spiral_step(C, at, S, p, f, t, target):
            return SEARCH_END
    elif (S[SF_QUIET] == 0.0 and t >= S[SF_GRACE]
          and (S[SF_FAIL] > 0.0 or _stalled(C, at, S, k, p))):  # fmt: skip
        return FAILURE
    elif _dmp_target(C, at, S, dt, target):
        return PHASE_END
    # 4. the setpoint step, bounded, inside the workspace; the log row
    cmd = _block(S, at, OS_CMD, P)
    vel = _block(S, at, OS_VEL, P)
    dt_v = max(dt, C[CF_DT_NOM])
    delta = _block(S, at, OS_DELTA, P)
    bounded_delta(target, cmd, C[CF_MAX_STEP], delta)  # zero for a non-finite target
    if C[CF_HAS_WS] > 0.0:
        ws = at[OC_WS]
        for j in range(P):
            new = min(max(cmd[j] + delta[j], C[ws + j]), C[ws + P + j])
            vel[j] = (new - cmd[j]) / dt_v
            cmd[j] = new
    else:
        for j in range(P):
            cmd[j] += delta[j]
            vel[j] = delta[j] / dt_v
    if C[CF_LOG] > 0.0:
        _write_row(row, at, t, p, v, f, k, post, S[SF_D : SF_D + 3], S[SF_MODE], cmd, vel)
    return k


@jit
def _write_row(row, at, t, p, v, f, k, post, dtf, mode, cmd, vel):
    """Fill an ExecutionLog row where ``at`` says its columns start (:data:`LOG_COLUMNS`);
    ``dtf`` holds the distance, the threshold and the failure flag."""
    row[at[COL_T]] = t
    i, j, m = at[COL_P], at[COL_V], at[COL_CMD]
    c = at[COL_VEL]
    for a in range(p.shape[0]):
        row[i + a] = p[a]
        row[j + a] = v[a]
        row[m + a] = cmd[a]
        row[c + a] = vel[a]
    i = at[COL_F]
    for a in range(f.shape[0]):
        row[i + a] = f[a]
    row[at[COL_K]] = k
    i = at[COL_POST]
    for a in range(post.shape[0]):
        row[i + a] = post[a]
    row[at[COL_D]] = dtf[0]
    row[at[COL_THR]] = dtf[1]
    row[at[COL_FAIL]] = dtf[2]
    row[at[COL_MODE]] = mode


@jit
def _dmp_target(C, at, S, dt, target):
    """The moving frame, one DMP step (eq. 1), its setpoint into ``target`` (the held lateral
    position after a search); True once the phase has run out."""
    N = at[DIM_N]
    P = at[DIM_P]
    frame = _block(S, at, OS_FRAME, P)
    goal = _block(S, at, OS_GOAL, P)
    if S[SF_RAMP] > 0.0:
        done = move_frame(
            _block(S, at, OS_FRAME0, P), _block(S, at, OS_SPAN, P), S[SF_TIME], S[SF_T_RAMP],
            goal, _block(S, at, OS_EQ, P), frame, _block(S, at, OS_RATE, P),
            _block(S, at, OS_GOAL_F, P),
        )  # fmt: skip
        if done:
            S[SF_RAMP] = 0.0
    x = _block(S, at, OS_X, P)
    S[SF_TIME] = dmp_step(
        x, _block(S, at, OS_V, P), goal, _block(S, at, OS_AMP, P), S[SF_TIME], S[SF_T_DMP],
        C[CF_ALPHA], C[CF_BETA], C[CF_ALPHA_S], _block(C, at, OC_CENTERS, N),
        _block(C, at, OC_WIDTHS, N), _block(C, at, OC_WEIGHTS, P * N).reshape((P, N)), dt,
        BASIS_WINDOW,
    )  # fmt: skip
    for j in range(P):
        target[j] = x[j] + frame[j]
    if S[SF_HOLD] > 0.0:
        hold = _block(S, at, OS_HOLD, 2)
        target[0] = hold[0]
        target[1] = hold[1]
    return S[SF_TIME] >= S[SF_T_DMP]


@jit
def _spiral_step(C, at, S, p, f, t, target):
    """:meth:`SpiralSearch.step` on the packed state: True and the setpoint into ``target``, or
    False with nothing changed when this tick ends the search (force limit, aligned, travel bound,
    radius, timeout): the Python search then ends it."""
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
    z0 = S[SP_Z_START]
    if holding and p[2] < z0 - C[CF_SP_DROP]:
        return False
    center = _block(S, at, OS_CENTER, at[DIM_P])
    dz_set, dz = S[SP_Z_SET] - S[SP_Z_SET0], p[2] - z0
    if (max(dz_set, dz) > C[CF_SP_AXIAL_BOUND] or min(dz_set, dz) < -C[CF_SP_DESCENT_BOUND]
            or math.hypot(p[0] - center[0], p[1] - center[1]) > C[CF_SP_LATERAL_BOUND]):  # fmt: skip
        return False  # search_bound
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
    last = _block(S, at, OS_LAST_FORCE, at[DIM_F])
    for j in range(at[DIM_F]):
        last[j] = f[j]
    target[0] = center[0] + radius * math.cos(theta)
    target[1] = center[1] + radius * math.sin(theta)
    target[2] = S[SP_Z_SET]
    return True


def warm_up(columns: dict[str, int], width: int) -> None:
    """Compile (or load from the cache) :func:`steady_tick` for the layout the executor uses;
    ``columns`` are where the log's :data:`LOG_COLUMNS` start in a row of ``width`` values (an
    :class:`~tadmp.data.log.ExecutionLog`'s, for the model's widths)."""
    P = LAYOUT.build(K=2, Q=2, N=4, n=9, P=3, F=3,
                     **{"col." + name: columns[name] for name in LOG_COLUMNS})  # fmt: skip
    C, S = P.zeros("C"), P.zeros("S")
    C[CF_PHASES] = 1.0
    C[P.slice("C", "dwell")] = 1.0
    C[P.slice("C", "thr")] = 1.0
    C[P.slice("C", "progress_limit")] = 1e300
    C[CF_SUSTAIN_SCALE] = 1.0
    C[CF_TIMEOUT] = 1.0
    C[CF_RECOVERY_CODE] = 1.0
    S[SF_T_PREV] = -1.0
    S[SF_DEEP_BELOW] = -1e300
    S[SF_DEEP_ABOVE] = 1e300
    S[SF_T_DMP] = 1.0
    S[SF_T_RAMP] = 1.0
    z3 = np.zeros(3)
    steady_tick(C, P.at, S, z3, z3, z3, 0.0, np.zeros(width))
