"""Discrete Dynamic Movement Primitive, one per Cartesian axis (paper eqs. 1-3)."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_float_array, check_positive
from tadmp.config import LEARN
from tadmp.core.signal import smooth_derivatives
from tadmp.errors import ConfigError, DataError, NotFittedError

__all__ = ["DMP", "Rollout"]

FloatArray = NDArray[np.float64]

BASIS_WINDOW = 8
"""Basis functions each side of the phase's nearest centre that the forcing term sums (eq. 2).
Beyond them every Gaussian of eq. (3) is below 6e-12 of the largest one with 50 basis functions,
and below 1e-18 with the default 200 (psi is 0.5 at the neighbour's centre)."""


@dataclass(frozen=True)
class Rollout:
    """An open-loop DMP rollout.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time from the start (s).
    position, velocity, acceleration : ndarray, shape (n, n_dims)
        State of the transformation system (m, m/s, m/s^2).
    orientation : ndarray, shape (n, 4), optional
        Unit quaternions x, y, z, w (a :class:`~tadmp.core.orientation.CartesianDMP`'s).
    angular_velocity : ndarray, shape (n, 3), optional
        Angular velocity, world frame (rad/s).
    """

    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    orientation: FloatArray | None = None
    angular_velocity: FloatArray | None = None


class DMP:
    r"""Discrete DMP with one transformation system per dimension, all driven by one phase.

    .. math::

        T^2 \ddot x = \alpha (\beta (g - x) - T \dot x) + f(s)          \quad (1)

        f(s) = \frac{\sum_i w_i \psi_i(s)}{\sum_i \psi_i(s)} s            \quad (2)

        T \dot s = -\alpha_s s, \qquad \psi_i = \exp(-h_i (s - c_i)^2)    \quad (3)

    from Bhavnashri A. et al., "Task aware Dynamic Movement Primitives for failure detection and
    recovery in contact rich manipulation". ``T = tau * duration`` is the time constant: the
    demonstration has ``tau = 1``; ``tau = 2`` runs the same path in twice the time.

    The forcing term acts over the demonstrated phase, ``0 <= t < T``; after it the DMP is a
    critically damped spring that settles on the goal (outside the data the basis functions would
    extrapolate the least-squares weights of the last centres).

    The forcing term has no ``(g - x0)`` factor by default, as in the paper: an axis that barely moves
    in the demonstration then keeps its shape when its goal moves. ``scaled_forcing=True`` gives the
    Ijspeert variant ``f(s) * (g - x0)``, which stretches the shape with the start-goal distance but
    amplifies it without bound on an axis whose demonstrated ``g - x0`` is near zero.

    Parameters
    ----------
    n_basis : int
        Number of Gaussian basis functions, centred evenly in time (so exponentially in ``s``);
        ``psi`` is 0.5 at a neighbour's centre. 150-250 reproduce a 38 s demonstration to well
        under 0.5 mm (see ``tests/core/test_dmp.py``).
    alpha, beta : float
        Spring-damper gains of eq. (1); ``beta = alpha / 4`` (critically damped) when not given.
        The default ``alpha = 48`` makes a goal shift settle to 0.03 % within 17 s of a 38 s
        demonstration, so a shifted insertion meets its hole aligned.
    alpha_s : float
        Phase decay of eq. (3); ``s`` falls from 1 to ``exp(-alpha_s)`` over the demonstration.
    scaled_forcing : bool
        Multiply the forcing term by ``(g - x0)`` (see above).
    regularization : float
        Ridge factor of the least-squares fit, relative to the mean diagonal of the normal matrix.
    smoothing_s : float
        Savitzky-Golay window (s) for the derivatives of the demonstration.
    """

    def __init__(
        self,
        *,
        n_basis: int = LEARN.n_basis,
        alpha: float = LEARN.alpha,
        beta: float | None = None,
        alpha_s: float = math.log(100.0),
        scaled_forcing: bool = LEARN.scaled_forcing,
        regularization: float = 1e-9,
        smoothing_s: float = 0.05,
    ) -> None:
        self.n_basis = n_basis
        self.alpha = alpha
        self.beta = beta
        self.alpha_s = alpha_s
        self.scaled_forcing = scaled_forcing
        self.regularization = regularization
        self.smoothing_s = smoothing_s
        self._online: _OnlineState | None = None
        self._demo_velocity: tuple[FloatArray, FloatArray] | None = None  # rollout's t, v

    # ------------------------------------------------------------------ fit
    def fit(self, t: FloatArray, Y: FloatArray, goal: FloatArray | None = None) -> DMP:
        """Learn the forcing terms from one demonstration.

        Parameters
        ----------
        t : ndarray, shape (n_samples,)
            Strictly increasing time stamps (s).
        Y : ndarray, shape (n_samples, n_dims)
            Demonstrated positions (m).
        goal : ndarray, shape (n_dims,), optional
            The attractor ``g`` the forcing terms are fit for (eq. 1); the last sample when not
            given. A goal known apart from the recording (the hole, when the measured tool stops
            short of it) is fit here: setting ``goal_`` after the fit would replay another path.

        Returns
        -------
        self
        """
        if int(self.n_basis) < 2:
            raise ConfigError(f"n_basis must be >= 2, got {self.n_basis!r}")
        check_positive(self.alpha, "alpha")
        check_positive(self.alpha_s, "alpha_s")
        t = as_float_array(t, "t", (None,))
        Y = as_float_array(Y, "Y", (t.shape[0], None))
        if t.shape[0] < 4:
            raise DataError(f"a DMP needs at least 4 samples, got {t.shape[0]}")
        if np.any(np.diff(t) <= 0):
            raise DataError("t must be strictly increasing")
        self.beta_ = self.alpha / 4.0 if self.beta is None else float(self.beta)
        self.duration_ = float(t[-1] - t[0])
        self.dt_ = self.duration_ / (t.shape[0] - 1)
        self.n_dims_ = Y.shape[1]
        self._make_basis()

        y, yd, ydd = smooth_derivatives(t, Y, self.smoothing_s)
        self.start_ = Y[0].copy()
        if goal is None:
            self.goal_ = Y[-1].copy()
        else:
            self.goal_ = as_float_array(goal, "goal", (Y.shape[1],)).copy()
        T = self.duration_
        s = np.exp(-self.alpha_s * (t - t[0]) / T)
        f_target = T**2 * ydd - self.alpha * (self.beta_ * (self.goal_ - y) - T * yd)
        f_target /= self._amplitude(self.start_, self.goal_)
        phi = self._features(s)  # sparse (n, n_basis)
        A = (phi.T @ phi).toarray()
        lam = self.regularization * float(np.mean(np.diag(A)))
        self.weights_ = np.linalg.solve(A + lam * np.eye(A.shape[0]), phi.T @ f_target).T
        return self  # weights_: (n_dims, n_basis)

    def _make_basis(self) -> None:
        """Centres evenly spaced in time, widths so that psi is 0.5 at the neighbour's centre.
        Called whenever the fitted DMP changes (fit, load): what was computed from it goes."""
        self._demo_velocity = None
        self.centers_ = np.exp(-self.alpha_s * np.linspace(0.0, 1.0, int(self.n_basis)))
        spacing = np.abs(np.diff(self.centers_))
        self.widths_ = math.log(2.0) / np.append(spacing, spacing[-1]) ** 2

    def _amplitude(self, start: FloatArray, goal: FloatArray) -> FloatArray:
        if not self.scaled_forcing:
            return np.ones_like(goal)
        amp = goal - start
        return np.where(np.abs(amp) > 1e-9, amp, 1.0)

    def _features(self, s: FloatArray) -> Any:
        """Normalised basis times phase, ``psi_i(s) s / sum_j psi_j(s)``: sparse (n, n_basis).

        Each basis function is evaluated only within :data:`BASIS_WINDOW` centre spacings of the
        sample (beyond that psi is below 1e-11 of the largest), so the cost grows with n, not
        with n x n_basis. The online step sums the same window.
        """
        n, N = s.shape[0], self.centers_.shape[0]
        # centres are evenly spaced in time: the nearest one from the phase's time
        u = -np.log(np.clip(s, 1e-300, None)) / self.alpha_s * (N - 1)
        idx = np.clip(np.rint(u).astype(np.int64), 0, N - 1)
        offs = np.arange(-BASIS_WINDOW, BASIS_WINDOW + 1)
        cols = np.clip(idx[:, None] + offs[None, :], 0, N - 1)  # (n, 17)
        valid = (idx[:, None] + offs[None, :] >= 0) & (idx[:, None] + offs[None, :] < N)
        psi = np.exp(-self.widths_[cols] * (s[:, None] - self.centers_[cols]) ** 2) * valid
        from scipy.sparse import csr_matrix

        scale = s / np.maximum(psi.sum(axis=1), 1e-300)
        rows = np.repeat(np.arange(n), offs.size)
        # duplicate (row, col) pairs from clipping carry psi = 0 and are summed away
        return csr_matrix(((psi * scale[:, None]).ravel(), (rows, cols.ravel())), shape=(n, N))

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError("this DMP is not fitted yet; call fit(t, Y) first")

    def forcing(self, s: FloatArray) -> FloatArray:
        """Forcing term ``f(s)`` of eq. (2) without the amplitude factor, shape (n, n_dims)."""
        self._check_fitted()
        return self._features(np.atleast_1d(np.asarray(s, dtype=np.float64))) @ self.weights_.T

    # -------------------------------------------------------------- rollout
    def rollout(
        self,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        tau: float | None = None,
        dt: float | None = None,
        extra_time: float = 0.0,
    ) -> Rollout:
        """Integrate the DMP open loop from ``start`` to ``goal``.

        Parameters
        ----------
        start, goal : ndarray, shape (n_dims,), optional
            Defaults: the demonstration's first and last position (m).
        tau : float, optional
            Temporal scale; the rollout lasts ``tau * duration_ + extra_time`` seconds.
        dt : float, optional
            Integration step (s); defaults to the demonstration's mean sample period.
        extra_time : float
            Time to integrate past the end of the phase (s), to show convergence.
        """
        self.reset(start=start, goal=goal, tau=tau)
        st = self._state()
        h = self.dt_ if dt is None else check_positive(dt, "dt")
        T = st.tau * self.duration_
        n = int(round((T + extra_time) / h)) + 1
        times = np.arange(n) * h
        # the forcing term depends on time only: evaluate it for every step at once
        F = np.zeros((n, self.n_dims_))
        active = times < T
        for lo in range(0, int(active.sum()), 4096):
            sl = slice(lo, min(lo + 4096, int(active.sum())))
            F[sl] = self._features(np.exp(-self.alpha_s * times[sl] / T)) @ self.weights_.T
        F *= st.amplitude
        c1, c2 = self.alpha * self.beta_ / T**2, self.alpha / T
        P, V, A = self._integrate(st.x, st.v, st.goal, F / T**2, c1, c2, h)
        st.x, st.v, st.a, st.time = P[-1].copy(), V[-1].copy(), A[-1].copy(), (n - 1) * h
        return Rollout(times, P, V, A)

    @staticmethod
    def _integrate(
        x0: FloatArray,
        v0: FloatArray,
        goal: FloatArray,
        u: FloatArray,
        c1: float,
        c2: float,
        h: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Semi-implicit Euler of eq. (1) for all steps at once, as a second-order linear filter.

        ``v' = v + h (c1 (g - x) - c2 v + u)``, ``x' = x + h v'`` gives
        ``x[n+2] - (2 - h^2 c1 - h c2) x[n+1] + (1 - h c2) x[n] = h^2 (c1 g + u[n+1])``, the same
        arithmetic as :meth:`step` up to rounding; ``v[n] = (x[n] - x[n-1]) / h``.
        """
        from scipy.signal import lfilter, lfiltic

        n, d = u.shape
        P = np.empty((n, d))
        V = np.empty((n, d))
        a = np.array([1.0, -(2.0 - h * h * c1 - h * c2), 1.0 - h * c2])
        for j in range(d):
            w = c1 * goal[j] + u[:, j]  # (n,)
            x1_v = v0[j] + h * (c1 * (goal[j] - x0[j]) - c2 * v0[j] + u[0, j])
            x1 = x0[j] + h * x1_v
            P[0, j], V[0, j] = x0[j], v0[j]
            if n > 1:
                P[1, j], V[1, j] = x1, x1_v
            if n > 2:
                zi = lfiltic([1.0], a, [x1, x0[j]])
                P[2:, j] = lfilter([1.0], a, h * h * w[1 : n - 1], zi=zi)[0]
                V[2:, j] = np.diff(P[1:, j]) / h
        A = c1 * (goal - P) - c2 * V + u
        return P, V, A

    # --------------------------------------------------------------- online
    def reset(
        self,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        tau: float | None = None,
    ) -> None:
        """Start an online execution at ``start`` (at rest) towards ``goal``."""
        self._check_fitted()
        x0 = self.start_ if start is None else as_float_array(start, "start", (self.n_dims_,))
        g = self.goal_ if goal is None else as_float_array(goal, "goal", (self.n_dims_,))
        tau_v = 1.0 if tau is None else check_positive(tau, "tau")
        self._online = _OnlineState(
            x=x0.copy(),
            v=np.zeros(self.n_dims_),
            a=np.zeros(self.n_dims_),
            goal=g.copy(),
            amplitude=self._amplitude(x0, g),
            tau=tau_v,
            time=0.0,
            paused=False,
        )

    def _state(self) -> _OnlineState:
        if self._online is None:
            raise NotFittedError("call reset() before step()")
        return self._online

    def get_online_state(self) -> dict[str, float | FloatArray]:
        """The online state by name: the phase ``time`` (s), position ``x`` and velocity ``v``
        (n_dims_,), and what stays constant between :meth:`reset` and :meth:`resume`: ``goal``,
        the forcing amplitude ``amp`` (n_dims_,) and the phase's length ``t_dmp`` (tau times
        the duration, s)."""
        st = self._state()
        return {"time": st.time, "x": st.x, "v": st.v, "goal": st.goal, "amp": st.amplitude,
                "t_dmp": st.tau * self.duration_}  # fmt: skip

    def set_online_state(self, *, time: float, x: FloatArray, v: FloatArray) -> None:
        """Continue from the phase ``time`` (s), position ``x`` and velocity ``v`` (n_dims_,)
        that a compiled step reached (see :meth:`get_online_state`)."""
        st = self._state()
        st.time, st.x, st.v = float(time), x, v

    def compiled_constants(self) -> dict[str, Any]:
        """What a compiled :meth:`step` needs, by name: the gains ``alpha``, ``beta``,
        ``alpha_s`` and the basis: ``centers``, ``widths`` (N,), ``weights`` (n_dims_, N)."""
        self._check_fitted()
        return {"alpha": self.alpha, "beta": self.beta_, "alpha_s": self.alpha_s,
                "centers": self.centers_, "widths": self.widths_, "weights": self.weights_}  # fmt: skip

    def _acceleration(self, st: _OnlineState) -> FloatArray:
        T = st.tau * self.duration_
        c1, c2 = self.alpha * self.beta_ / T**2, self.alpha / T
        acc = c1 * (st.goal - st.x) - c2 * st.v
        if st.time < T:  # the forcing term lives on the demonstrated phase only
            s = math.exp(-self.alpha_s * st.time / T)
            N = self.centers_.shape[0]
            mid = math.floor(st.time / T * (N - 1) + 0.5)  # the nearest centre (as in _features)
            sl = slice(max(mid - BASIS_WINDOW, 0), min(mid + BASIS_WINDOW + 1, N))
            psi = np.exp(-self.widths_[sl] * (s - self.centers_[sl]) ** 2)
            f = (self.weights_[:, sl] @ psi) * (s / max(float(psi.sum()), 1e-300)) * st.amplitude
            acc = acc + f / T**2
        return acc

    def step(self, dt: float) -> tuple[FloatArray, FloatArray]:
        """Advance one control tick of ``dt`` seconds (semi-implicit Euler).

        Returns the new position and velocity, each shape (n_dims,). While paused, the phase is
        frozen and the state holds.
        """
        st = self._state()
        if st.paused or dt <= 0:
            return st.x, st.v
        st.a = self._acceleration(st)
        st.v = st.v + st.a * dt
        st.x = st.x + st.v * dt
        st.time += dt
        return st.x, st.v

    def pause(self) -> None:
        """Freeze the phase and hold the state (recovery)."""
        st = self._state()
        st.paused = True
        st.v = np.zeros(self.n_dims_)

    def demonstrated_velocity(self, time: float) -> FloatArray:
        """The velocity (n_dims,) (m/s, at ``tau = 1``) of the open-loop rollout from the
        demonstrated start to its goal at phase time ``time`` (s, clipped to the rollout): the
        state velocity with which :meth:`resume` at ``time`` continues the demonstrated path. The
        rollout runs once per fitted DMP, on a copy: the online state is untouched."""
        self._check_fitted()
        if self._demo_velocity is None:
            r = copy.copy(self).rollout()
            self._demo_velocity = (r.t, r.velocity)
        t, v = self._demo_velocity
        i = min(int(np.searchsorted(t, float(time))), t.shape[0] - 1)
        return np.array(v[i], dtype=np.float64)

    def resume(
        self,
        position: FloatArray,
        velocity: FloatArray | None = None,
        goal_shift: FloatArray | None = None,
        time: float | None = None,
    ) -> None:
        """Resume from a measured state, optionally shifting the goal by ``goal_shift`` (m).

        ``time`` (s along the demonstration's time line, at ``tau = 1``) restarts the phase there
        instead of where it paused, e.g. at the start of the insertion once a search has aligned.

        Because eq. (1) is linear in ``x`` and ``g`` and the forcing term does not depend on them,
        moving both the state and the goal by the same offset continues the demonstrated path
        translated by that offset, when ``velocity`` is the demonstrated one there
        (:meth:`demonstrated_velocity`, divided by ``tau``). From rest (``velocity`` None) the
        path lags it: the gains of eq. (1) are scaled by the demonstration's whole duration, so
        the lag decays slowly (a time constant of about ``T / sqrt(alpha beta)``) and can carry
        the path past the goal.
        """
        st = self._state()
        st.x = as_float_array(position, "position", (self.n_dims_,)).copy()
        st.v = (
            np.zeros(self.n_dims_)
            if velocity is None
            else as_float_array(velocity, "velocity", (self.n_dims_,)).copy()
        )
        if goal_shift is not None:
            st.goal = st.goal + as_float_array(goal_shift, "goal_shift", (self.n_dims_,))
        if time is not None:
            st.time = min(max(float(time), 0.0), self.duration_) * st.tau
        st.paused = False

    @property
    def position(self) -> FloatArray:
        """Current online position, shape (n_dims,)."""
        return self._state().x

    @property
    def velocity(self) -> FloatArray:
        """Current online velocity, shape (n_dims,)."""
        return self._state().v

    @property
    def goal(self) -> FloatArray:
        """Current online goal, shape (n_dims,)."""
        return self._state().goal

    @property
    def time(self) -> float:
        """Time elapsed along the phase (s); stops while paused."""
        return self._state().time

    @property
    def phase(self) -> float:
        """Phase ``s`` of eq. (3), from 1 down to ``exp(-alpha_s)`` at the end."""
        st = self._state()
        return math.exp(-self.alpha_s * st.time / (st.tau * self.duration_))

    @property
    def finished(self) -> bool:
        """True once the phase has run its full duration ``tau * duration_``."""
        st = self._state()
        return st.time >= st.tau * self.duration_

    @property
    def paused(self) -> bool:
        return self._state().paused

    # ---------------------------------------------------------- persistence
    def get_params(self) -> dict[str, float | int | bool | None]:
        """Constructor parameters (JSON-serialisable)."""
        return {
            "n_basis": int(self.n_basis),
            "alpha": float(self.alpha),
            "beta": None if self.beta is None else float(self.beta),
            "alpha_s": float(self.alpha_s),
            "scaled_forcing": bool(self.scaled_forcing),
            "regularization": float(self.regularization),
            "smoothing_s": float(self.smoothing_s),
        }

    def fitted_arrays(self) -> dict[str, FloatArray]:
        """The fitted state as arrays, for the model file."""
        self._check_fitted()
        return {
            "weights": self.weights_,
            "start": self.start_,
            "goal": self.goal_,
            "timing": np.array([self.duration_, self.dt_, self.beta_]),
        }

    @classmethod
    def from_arrays(cls, params: dict[str, object], arrays: dict[str, FloatArray]) -> DMP:
        """Rebuild a fitted DMP from :meth:`get_params` and :meth:`fitted_arrays`."""
        dmp = cls(**params)  # type: ignore[arg-type]
        weights = np.asarray(arrays["weights"], dtype=np.float64)
        dmp.n_dims_ = weights.shape[0]
        if weights.shape[1] != int(dmp.n_basis):
            raise DataError(
                f"DMP weights have {weights.shape[1]} basis functions, n_basis is {dmp.n_basis}"
            )
        dmp.weights_ = weights
        dmp.start_ = np.asarray(arrays["start"], dtype=np.float64)
        dmp.goal_ = np.asarray(arrays["goal"], dtype=np.float64)
        dmp.duration_, dmp.dt_, dmp.beta_ = (float(v) for v in arrays["timing"])
        dmp._make_basis()
        return dmp


@dataclass
class _OnlineState:
    x: FloatArray
    v: FloatArray
    a: FloatArray
    goal: FloatArray
    amplitude: FloatArray
    tau: float
    time: float
    paused: bool
