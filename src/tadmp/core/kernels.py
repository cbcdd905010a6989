"""Compiled fast paths of the online tick (numba), each checked against the numpy reference.

The numpy implementations in :mod:`tadmp.core.stages`, :mod:`tadmp.core.anomaly`,
:mod:`tadmp.core.dmp` and :class:`tadmp.executor.Executor` are the readable reference; these
kernels compute the same numbers, the online ones as parts of the fused tick
(:mod:`tadmp.core.tick`), the batch ones over whole recordings. They are used only when numba is
installed (``pip install tadmp[fast]``, part of ``sim``); ``AVAILABLE`` tells.
They are compiled ahead, when an executor is built (``warm_up``), and cached on disk, so the first
control tick never pays for compilation.
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

import contextlib
import hashlib
import inspect
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write

__all__ = [
    "AVAILABLE",
    "all_finite",
    "bounded_delta",
    "detect_batch",
    "dmp_step",
    "jit",
    "log_likelihood_batch",
    "move_frame",
    "orientation_command",
    "perceive",
    "warm_up",
]

try:  # pragma: no cover - depends on the environment
    import numba

    AVAILABLE = True

    def jit(fn: Callable[..., Any], depends: Sequence[str] = ()) -> Callable[..., Any]:
        """``fn`` compiled by numba (nopython, cached on disk, without the GIL).

        numba keys a cached function on its own source file only: a kernel of another file
        that ``fn`` calls is compiled into it, and a change to that file alone would leave the
        cached ``fn`` stale. ``depends`` names those files: when the digest of ``fn``'s file
        and theirs differs from the one stored beside the cache, ``fn``'s cached entries are
        dropped (and compiled again at the first call)."""
        dispatcher = numba.njit(cache=True, nogil=True)(fn)
        if depends:
            _drop_stale(dispatcher, fn, [inspect.getsourcefile(fn) or "", *depends])
        return dispatcher

    def _drop_stale(dispatcher: Any, fn: Callable[..., Any], sources: list[str]) -> None:
        digest = hashlib.sha256()
        for source in sources:
            digest.update(Path(source).read_bytes())
        folder = Path(dispatcher.stats.cache_path)
        base = f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__qualname__}"
        stamp = folder / f"{base}.sources"
        with contextlib.suppress(OSError):  # an unreadable or read-only cache: numba's concern
            if stamp.is_file() and stamp.read_text() == digest.hexdigest():
                return
            for entry in folder.glob(f"{base}-*.nb[ic]"):
                entry.unlink(missing_ok=True)
            with atomic_write(stamp, "w") as fh:
                fh.write(digest.hexdigest())

    def _jit_parallel(fn: Callable[..., Any]) -> Callable[..., Any]:
        return numba.njit(cache=True, nogil=True, parallel=True)(fn)

    _range: Any = numba.prange

except ImportError:  # pragma: no cover - depends on the environment
    AVAILABLE = False

    def jit(fn: Callable[..., Any], depends: Sequence[str] = ()) -> Callable[..., Any]:
        """Without numba: ``fn`` itself (the kernels run as Python)."""
        return fn

    _jit_parallel = jit
    _range = range


@jit
def _quad(f, means, prec, k):
    a0 = f[0] - means[k, 0]
    a1 = f[1] - means[k, 1]
    a2 = f[2] - means[k, 2]
    return (
        a0 * (prec[k, 0, 0] * a0 + prec[k, 0, 1] * a1 + prec[k, 0, 2] * a2)
        + a1 * (prec[k, 1, 0] * a0 + prec[k, 1, 1] * a1 + prec[k, 1, 2] * a2)
        + a2 * (prec[k, 2, 0] * a0 + prec[k, 2, 1] * a1 + prec[k, 2, 2] * a2)
    )


@jit
def sequence_step(seq, k, forward, back):
    """The stage sequencer (tadmp.core.sequence.StageSequencer.update) on ``seq`` (3,) in/out:
    reported stage, candidate (-1: none), samples it held; returns the reported stage."""
    if k == seq[0] or (k < seq[0] - 1.0 and back > 1.0):  # two or more back: no candidate
        seq[1] = -1.0
        seq[2] = 0.0
        return int(seq[0])
    target = seq[0] + 1.0 if k > seq[0] and forward > 1.0 else float(k)
    if target != seq[1]:
        seq[1] = target
        seq[2] = 0.0
    seq[2] += 1.0
    if seq[2] >= (forward if target > seq[0] else back):
        seq[0] = target
        seq[1] = -1.0
        seq[2] = 0.0
    return int(seq[0])


@jit
def _judge(f, means, prec, thr, best, tolerant):
    """Eq. (9) under stage ``best`` and, ``tolerant``, under a neighbour whose distance over its
    threshold is smaller: (distance, threshold)."""
    K = thr.shape[0]
    d_best = _quad(f, means, prec, best)
    t_best = thr[best]
    if tolerant:
        for side in range(2):
            k = best - 1 if side == 0 else best + 1
            if 0 <= k < K:
                dk = _quad(f, means, prec, k)
                if dk / thr[k] < d_best / t_best:
                    d_best = dk
                    t_best = thr[k]
    return d_best, t_best


@jit
def perceive(
    p,
    v,
    f,
    goal,  # observation: position (P,), velocity (P,), force (F,); goal (P,)
    w,
    b,
    const,
    log_prior,  # classifier: (n, Q*n), (Q*n,), (Q,), (Q,); n = 2 P + F features, Q classes
    phases,  # classes per stage: Q = K * phases
    use_filter,
    belief,
    dwell,
    dt,  # filter: flag, log belief (Q,) in/out, dwell (Q,), s
    means,
    prec,
    thr,
    tolerant,
    persistence,
    sustain,  # samples over the threshold that fail whatever |F| (0: off)
    sustain_scale,  # ... over this many times the threshold
    count,  # detector (K stages); count (2,) in/out: runs with the margin, and without
    min_force,  # |F| a failure needs besides the distance (N; 0: none)
    seq,
    seq_forward,
    seq_back,  # the stage sequencer: state (3,) in/out, its dwells (samples)
    cpost,  # scratch: the class posterior (Q,)
    post,
    out,  # outputs: stage posterior (K,), [distance, threshold, failure, |F|]
    deep,  # the tool is deep in the hole: the failure test under the last stage alone
):
    """Stage posterior (eq. 8, or forward-filtered; a stage's is its phases' sum), the sequenced
    stage k, and the failure test under k (eqs. 9-10; ``deep``: under the last stage, without
    the neighbours); returns k."""
    Q = const.shape[0]
    K = post.shape[0]
    n = w.shape[0]
    P = goal.shape[0]
    F = f.shape[0]
    u = np.empty(n)  # the features of tadmp.core.features.stage_features
    for i in range(P):
        u[i] = p[i] - goal[i]
        u[P + F + i] = v[i]
    for i in range(F):
        u[P + i] = f[i]
    ll = np.empty(Q)
    for c in range(Q):
        acc = 0.0
        for j in range(n):
            y = -b[c * n + j]
            for i in range(n):
                y += u[i] * w[i, c * n + j]
            acc += y * y
        ll[c] = const[c] - 0.5 * acc
    if use_filter:
        prev = belief.copy()
        for c in range(Q):
            ps = dt / max(dwell[c], dt)
            ps = min(max(ps, 1e-12), 0.5)
            if c == Q - 1:
                ps = 0.0
            stay = prev[c] + (math.log1p(-ps))
            if c > 0:
                pm = dt / max(dwell[c - 1], dt)
                pm = min(max(pm, 1e-12), 0.5)
                move = prev[c - 1] + math.log(pm)
                hi = max(stay, move)
                stay = (
                    hi + math.log(math.exp(stay - hi) + math.exp(move - hi)) if hi > -np.inf else hi
                )
            ll[c] += stay
    else:
        for c in range(Q):
            ll[c] += log_prior[c]
    top = ll[0]
    for c in range(1, Q):
        top = max(top, ll[c])
    total = 0.0
    for c in range(Q):
        cpost[c] = math.exp(ll[c] - top)
        total += cpost[c]
    for k in range(K):
        post[k] = 0.0
    for c in range(Q):
        cpost[c] /= total
        post[c // phases] += cpost[c]
    best = 0
    for k in range(1, K):
        if post[k] > post[best]:
            best = k
    if use_filter:
        lz = top + math.log(total)
        for c in range(Q):
            belief[c] = ll[c] - lz
    best = sequence_step(seq, best, seq_forward, seq_back)
    if deep:
        d_best, t_best = _judge(f, means, prec, thr, K - 1, False)
    else:
        d_best, t_best = _judge(f, means, prec, thr, best, tolerant)
    fmag = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    over = d_best > t_best
    count[0] = count[0] + 1 if over and fmag > min_force else 0
    count[1] = count[1] + 1 if d_best > t_best * sustain_scale else 0
    out[0] = d_best
    out[1] = t_best
    out[2] = 1.0 if count[0] >= persistence or 0 < sustain <= count[1] else 0.0
    out[3] = fmag
    return best


@jit
def all_finite(p, v, f):
    """True when every value of the three vectors is finite."""
    for x in (p, v, f):
        for j in range(x.shape[0]):
            if not math.isfinite(x[j]):
                return False
    return True


@jit
def dmp_step(
    x,
    v,
    goal,
    amp,  # state (P,) in/out, goal (P,), amplitude (P,)
    time,
    T,
    alpha,
    beta,
    alpha_s,  # phase time (s), T = tau * duration
    centers,
    widths,
    weights,  # (N,), (N,), (P, N)
    dt,
    window,  # basis functions each side of the nearest centre (DMP.BASIS_WINDOW)
):
    """One semi-implicit Euler step of eq. (1); returns the new phase time. The forcing term sums
    the basis functions within ``window`` centres of the phase, as the fit does."""
    c1 = alpha * beta / (T * T)
    c2 = alpha / T
    nd = x.shape[0]
    f = np.zeros(nd)
    if time < T:
        s = math.exp(-alpha_s * time / T)
        N = centers.shape[0]
        mid = int(math.floor(time / T * (N - 1) + 0.5))  # centres are evenly spaced in time
        num = np.zeros(nd)
        den = 0.0
        for i in range(max(mid - window, 0), min(mid + window + 1, N)):
            psi = math.exp(-widths[i] * (s - centers[i]) ** 2)
            den += psi
            for j in range(nd):
                num[j] += weights[j, i] * psi
        if den > 1e-300:
            for j in range(nd):
                f[j] = num[j] / den * s * amp[j] / (T * T)
    for j in range(nd):
        a = c1 * (goal[j] - x[j]) - c2 * v[j] + f[j]
        v[j] = v[j] + a * dt
        x[j] = x[j] + v[j] * dt
    return time + dt


@jit
def bounded_delta(target, cmd, max_step, delta):
    """The step from ``cmd`` (P,) towards ``target`` (P,) into ``delta`` (P,), at most
    ``max_step`` (m) long; zero for a non-finite target (the setpoint holds)."""
    ok = True
    for j in range(target.shape[0]):
        if not math.isfinite(target[j]):
            ok = False
    sq = 0.0
    for j in range(target.shape[0]):
        delta[j] = target[j] - cmd[j] if ok else 0.0
        sq += delta[j] * delta[j]
    n = math.sqrt(sq)
    scale = max_step / n if n > max_step else 1.0
    for j in range(target.shape[0]):
        delta[j] *= scale


@jit
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    """The Hamilton product a * b of quaternions (x, y, z, w), as four floats."""
    return (
        a3 * b0 + a0 * b3 + a1 * b2 - a2 * b1,
        a3 * b1 - a0 * b2 + a1 * b3 + a2 * b0,
        a3 * b2 + a0 * b1 - a1 * b0 + a2 * b3,
        a3 * b3 - a0 * b0 - a1 * b1 - a2 * b2,
    )


@jit
def _exp_half(r0, r1, r2):
    """The unit quaternion (x, y, z, w) of the rotation vector r (rad)."""
    a = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if a < 1e-12:
        n = math.sqrt(1.0 + 0.25 * a * a)
        return 0.5 * r0 / n, 0.5 * r1 / n, 0.5 * r2 / n, 1.0 / n
    s = math.sin(0.5 * a) / a
    return s * r0, s * r1, s * r2, math.cos(0.5 * a)


@jit
def orientation_command(table, par, time, dt, state, row, at):
    """:meth:`tadmp.core.orientation_plan.OrientationPlan.command` at phase time ``time`` (s)
    for a tick of ``dt`` (s; at least ``min_dt``).

    ``table`` (n, 8) and ``par`` (21,) are the plan's arrays (its ``params`` hold the tick's
    ``yaw_rate``, ``max_angle``, ``min_dt``, ``moving`` and the tilt rates ``par[19:21]``);
    ``state`` (7,) holds the last
    commanded orientation in ``[0:4]`` and receives the new one there and its angular velocity in
    ``[4:7]``; with ``at >= 0`` they go to ``row[at:at + 7]`` too (a log row's
    ``command_orientation`` and ``command_angular_velocity``).
    """
    yaw_rate, max_angle, moving = par[14], par[15], par[17] > 0.0
    dt = max(dt, par[16])
    i = min(max(int(time / par[18] + 0.5), 0), table.shape[0] - 1)
    h, hv = table[i, 0], table[i, 1]
    r = np.empty(3)
    rd = np.empty(3)
    for j in range(3):
        r[j] = h * par[j] + par[3 + j] * table[i, 2 + j]
        rd[j] = hv * par[j] + par[3 + j] * table[i, 5 + j]
    # q = exp(r / 2) q_g, then turned by the yaw quaternion par[10:14]
    e0, e1, e2, e3 = _exp_half(r[0], r[1], r[2])
    p0, p1, p2, p3 = _qmul(e0, e1, e2, e3, par[6], par[7], par[8], par[9])
    z0, z1, z2, z3 = par[10], par[11], par[12], par[13]
    q0, q1, q2, q3 = _qmul(z0, z1, z2, z3, p0, p1, p2, p3)
    w0 = w1 = w2 = 0.0
    if moving:  # J(r) dr/dt = rd + c1 r x rd + c2 r x (r x rd), then rotated by the yaw
        a2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
        a = math.sqrt(a2)
        if a < 1e-6:
            c1, c2 = 0.5 - a2 / 24.0, 1.0 / 6.0 - a2 / 120.0
        else:
            c1, c2 = (1.0 - math.cos(a)) / a2, (a - math.sin(a)) / (a2 * a)
        x0 = r[1] * rd[2] - r[2] * rd[1]
        x1 = r[2] * rd[0] - r[0] * rd[2]
        x2 = r[0] * rd[1] - r[1] * rd[0]
        y0 = r[1] * x2 - r[2] * x1
        y1 = r[2] * x0 - r[0] * x2
        y2 = r[0] * x1 - r[1] * x0
        v0 = rd[0] + c1 * x0 + c2 * y0
        v1 = rd[1] + c1 * x1 + c2 * y1
        v2 = rd[2] + c1 * x2 + c2 * y2
        # v' = v + 2 w (u x v) + 2 u x (u x v), u = (z0, z1, z2), w = z3
        t0 = z1 * v2 - z2 * v1
        t1 = z2 * v0 - z0 * v2
        t2 = z0 * v1 - z1 * v0
        w0 = v0 + 2.0 * (z3 * t0 + z1 * t2 - z2 * t1)
        w1 = v1 + 2.0 * (z3 * t1 + z2 * t0 - z0 * t2)
        w2 = v2 + 2.0 * (z3 * t2 + z0 * t1 - z1 * t0)
    w0 += par[19]
    w1 += par[20]
    w2 += yaw_rate
    # bound the step from the last command (tadmp.core.orientation_plan.bounded_turn)
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    if s0 * q0 + s1 * q1 + s2 * q2 + s3 * q3 < 0.0:
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
    d0, d1, d2, d3 = _qmul(q0, q1, q2, q3, -s0, -s1, -s2, s3)  # q_target q_prev^-1
    if d3 < 0.0:
        d0, d1, d2, d3 = -d0, -d1, -d2, -d3
    sv = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    angle = 2.0 * math.atan2(sv, d3)
    if angle > max_angle:
        k0, k1, k2 = d0 / sv, d1 / sv, d2 / sv
        e0, e1, e2, e3 = _exp_half(k0 * max_angle, k1 * max_angle, k2 * max_angle)
        q0, q1, q2, q3 = _qmul(e0, e1, e2, e3, s0, s1, s2, s3)
        rate = max_angle / dt
        w0, w1, w2 = k0 * rate, k1 * rate, k2 * rate
    state[0], state[1], state[2], state[3] = q0, q1, q2, q3
    state[4], state[5], state[6] = w0, w1, w2
    if at >= 0:
        for j in range(7):
            row[at + j] = state[j]


def warm_up() -> None:
    """Compile (or load from the cache) every kernel now, outside any control loop."""
    if not AVAILABLE:
        return
    K, n = 2, 9
    post, out, cnt = np.zeros(K), np.zeros(4), np.zeros(2)
    z3 = np.zeros(3)
    perceive(z3, z3, z3, z3, np.eye(n, K * n), np.zeros(K * n), np.zeros(K), np.zeros(K), 1,
             True, np.zeros(K), np.ones(K), 1e-3, np.zeros((K, 3)),
             np.stack([np.eye(3)] * K), np.ones(K), True, 1.0, 0.0, 1.0, cnt, 0.0,
             np.array([0.0, -1.0, 0.0]), 1.0, 1.0, np.zeros(K), post, out, False)  # fmt: skip
    x, vv = np.zeros(3), np.zeros(3)
    dmp_step(x, vv, z3, np.ones(3), 0.0, 1.0, 48.0, 12.0, 4.6, np.ones(4), np.ones(4),
             np.zeros((3, 4)), 1e-3, 8)  # fmt: skip
    all_finite(z3, z3, z3)
    par = np.zeros(19)
    par[9] = par[13] = par[15] = par[16] = par[17] = par[18] = 1.0
    state = np.zeros(7)
    state[3] = 1.0
    orientation_command(np.zeros((2, 8)), par, 0.0, 1e-3, state, state, -1)
    move_frame(z3, z3, 0.5, 1.0, z3, z3, np.zeros(3), np.zeros(3), np.zeros(3))
    X = np.zeros((2, n))
    log_likelihood_batch(X, np.zeros((n, K * n)), np.zeros(K * n), np.kron(np.eye(K), np.ones((n, 1))),
                         np.zeros(K), True, np.zeros((2, K)))  # fmt: skip
    detect_batch(X[:, :3].copy(), np.zeros(2, dtype=np.int64), np.zeros((K, 3)),
                 np.stack([np.eye(3)] * K), np.ones(K), True, np.zeros(2), np.zeros(2))  # fmt: skip


@jit
def move_frame(frame0, span, time, T, dmp_goal, eq_offset, frame, rate, feature_goal):
    """Minimum-jerk frame ``frame0 + s(u) span`` at ``u = time / T``, its rate, and the features'
    goal ``dmp_goal + frame - eq_offset``; returns True once the ramp is complete."""
    u = min(time / T, 1.0)
    shape = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    dshape = 30.0 * u * u * (1.0 - u) * (1.0 - u) / T
    for j in range(frame.shape[0]):
        frame[j] = frame0[j] + shape * span[j]
        rate[j] = dshape * span[j] if u < 1.0 else 0.0
        feature_goal[j] = dmp_goal[j] + frame[j] - eq_offset[j]
    return u >= 1.0


@jit
def filter_sequence(ll, log_stay, log_move, belief, out):
    """Forward filtering of a left-to-right chain over log-likelihoods ``ll`` (n, K), from the log
    ``belief`` (K,); posteriors into ``out`` (n, K). The loop of StageClassifier.predict_proba."""
    n, K = ll.shape
    b = belief.copy()
    prior = np.empty(K)
    for i in range(n):
        for k in range(K):
            stay = b[k] + log_stay[k]
            if k > 0:
                move = b[k - 1] + log_move[k - 1]
                hi = max(stay, move)
                if hi > -np.inf:
                    stay = hi + math.log(math.exp(stay - hi) + math.exp(move - hi))
            prior[k] = stay + ll[i, k]
        top = prior[0]
        for k in range(1, K):
            top = max(top, prior[k])
        total = 0.0
        for k in range(K):
            total += math.exp(prior[k] - top)
        lz = top + math.log(total)
        for k in range(K):
            b[k] = prior[k] - lz
            out[i, k] = math.exp(b[k])


@jit
def monotone_fit(labels, K, out):
    """Dynamic programme of tadmp.core.segments.monotone_fit (see there)."""
    n = labels.shape[0]
    cost = np.empty((n, K), dtype=np.int64)
    back = np.zeros((n, K), dtype=np.bool_)
    for k in range(K):
        cost[0, k] = 0 if labels[0] == k else 1
    for i in range(1, n):
        run = cost[i - 1, 0]
        for k in range(K):
            prev = cost[i - 1, k]
            if prev < run:
                run = prev
            back[i, k] = run < prev  # cheaper to have entered k from an earlier stage
            cost[i, k] = run + (0 if labels[i] == k else 1)
    k = 0
    for j in range(1, K):
        if cost[n - 1, j] < cost[n - 1, k]:
            k = j
    for i in range(n - 1, -1, -1):
        out[i] = k
        if i > 0 and back[i, k]:
            kk = 0
            for j in range(1, k + 1):
                if cost[i - 1, j] < cost[i - 1, kk]:
                    kk = j
            k = kk


# ---------------------------------------------------------------------------------- batch
@_jit_parallel
def log_likelihood_batch(X, w, b, block_sum, const, normalise, out):
    """QDA log-likelihood of every sample under every stage (``normalise``: the posterior of
    eq. 8 instead, with ``const`` holding the log priors too), in blocks of 1024 samples that run
    in parallel and stay in cache.

    ``X`` (n, d) raw features; ``w`` (d, K d) and ``b`` (K d,) the whiteners with the
    standardisation folded in; ``block_sum`` (K d, K) sums each stage's squares; ``const`` (K,).
    ``out`` (n, K) = ``const_k - 0.5 * ||x W_k - b_k||^2``, or its softmax over k.
    """
    n = X.shape[0]
    K = const.shape[0]
    size = 1024
    for blk in _range((n + size - 1) // size):
        s = blk * size
        e = min(n, s + size)
        y = X[s:e] @ w
        y -= b
        y *= y
        ll = y @ block_sum
        for r in range(e - s):
            top = -np.inf
            for k in range(K):
                ll[r, k] = const[k] - 0.5 * ll[r, k]
                top = max(top, ll[r, k])
            if not normalise:
                for k in range(K):
                    out[s + r, k] = ll[r, k]
                continue
            total = 0.0
            for k in range(K):
                v = math.exp(ll[r, k] - top)
                out[s + r, k] = v
                total += v
            for k in range(K):
                out[s + r, k] /= total


@_jit_parallel
def detect_batch(F, stage, means, prec, thr, tolerant, d_out, t_out):
    """Eq. (9) under the given stage per sample (and, tolerantly, the neighbour with the smaller
    distance over threshold), samples in parallel: ``F`` (n, 3), ``stage`` (n,) -> d, thr (n,)."""
    n = F.shape[0]
    for i in _range(n):
        d_best, t_best = _judge(F[i], means, prec, thr, stage[i], tolerant)
        d_out[i] = d_best
        t_out[i] = t_best
