"""Latency compensation of the real-time loop: the plant model predicted forward.

In real time the control computed from sample k (taken at t_k) reaches the plant a little
later and is applied from the plant's next sample period on: from t_{k+m}, m >= 1 periods
after the sample it was computed from.  Evaluating the law at (t_k, x_k) then acts with a
state m periods old, and the gains of a prescribed-time law grow like 1/(tp - t): that age is
what loses the prescribed time near tp.  With ``latency.compensation: model`` the controller
predicts the state at the application time with the known model (eq. 1 without its unknown
disturbance),

.. math::

    \\dot x = A x + B u,\\qquad A = J_n + e_n a^\\top,\\ B = e_n,

integrated exactly over each period with the control the plant holds there (the controls
already sent, zero-order hold):  x_{j+1} = Phi x_j + Gamma u_j with
Phi = exp(A dt), Gamma = int_0^dt exp(A s) B ds (one matrix exponential of the augmented
matrix [[A, B], [0, 0]]), and evaluates the law at (t_{k+m}, x_{k+m}).  The same for output
feedback: the observer's estimate at t_k is predicted forward.

With ``latency.compensation: plan`` (what the default ``auto`` does on the plant's state)
the controller does not guess m: it sends the controls of the next samples, each the law at
its own sample time and predicted state (:class:`ControlPlanner`), and the plant applies at
each sample the newest plan's entry for it (:class:`HeldControl`): a delay that changes
from one control to the next changes which plan an entry comes from, never the time the
law was evaluated for.

:class:`ModelPredictor` holds that integrator; :class:`ApplicationDelay` measures m from
the arrival times of the inputs alone (the plant's timer sets the pace: the earliest arrival
relative to the sample time marks its tick) and says when a sample must not be predicted
(duplicate, out of order, a jump of the sample clock, late, a delay estimate negative or
beyond :data:`MAX_PERIODS`).  The controller then evaluates the law without prediction
for that sample and counts the cause.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Callable, NamedTuple, Optional, Sequence

import numpy as np
from scipy.linalg import expm

from .params import SYSTEM_A, ParamSpec

__all__ = ["ModelPredictor", "ApplicationDelay", "AppliedControls", "LatencyCompensator",
           "Prediction", "ControlPlanner", "HeldControl", "plan_entry", "held_by_stamp",
           "observe_over",
           "COMPENSATION", "PERIODS", "SETTLE", "PLAN_STEPS", "TRIGGER", "PARAMS",
           "COMPENSATION_MODES", "TRIGGERS", "MAX_PERIODS", "MAX_PLAN_STEPS",
           "compensation_mode"]

COMPENSATION_MODES = ("auto", "plan", "none", "model")
TRIGGERS = ("input", "timer")
#: A delay estimate above this many sample periods is absurd: no prediction for that sample.
MAX_PERIODS = 10
#: The longest plan a controller sends or a plant takes (``latency.plan_steps``).
MAX_PLAN_STEPS = 1000

COMPENSATION = ParamSpec(
    "latency.compensation", "string", "auto",
    "Real time: auto (plan with feedback: state, none with feedback: state_estimate, where "
    "plans of estimates of different ages carry the observer's corrections into u: "
    "docs/realtime.md) | plan (with each answer also send control_plan: the controls of the next "
    "latency.plan_steps samples, the law evaluated on the input predicted with the known "
    "model (system.a) from the control the plant reports on applied_control; a plant that "
    "takes plans applies the entry of each sample, whatever the loop's delay) | none "
    "(evaluate the law on the input as it is) | model (predict the input to the time the "
    "control will be applied, measured from the plant's reports, and evaluate the law "
    "there; see latency.settle). Lockstep ignores it.",
    choices=COMPENSATION_MODES)
PERIODS = ParamSpec(
    "latency.periods", "int", 0,
    "Real time, latency.compensation: model: periods from an input's sample time to the "
    "application of the control computed from it (0 = measured: from the plant's "
    "applied_control reports, or without them from the arrival times of the inputs).",
    lo=0, hi=MAX_PERIODS)
SETTLE = ParamSpec(
    "latency.settle", "int", 20,
    "Real time, latency.compensation: model: the prediction horizon becomes a measured delay "
    "only once this many consecutive controls had it (no prediction before the first; 1 = "
    "follow every measurement). Each change of the horizon moves the law's time by whole "
    "periods, which near tp costs more than the prediction gains (docs/realtime.md).",
    lo=1, hi=100000)


def compensation_mode(compensation: str, feedback: str) -> str:
    """What ``latency.compensation`` does for a controller fed ``feedback`` (``state`` |
    ``state_estimate``): ``auto`` is ``plan`` on the plant's state and ``none`` on an
    observer's estimate; the other values are themselves.
    """
    if compensation != "auto":
        return compensation
    return "plan" if feedback == "state" else "none"


PLAN_STEPS = ParamSpec(
    "latency.plan_steps", "int", 20,
    "Real time, latency.compensation: plan: samples each control_plan covers, from the one "
    "after its input on. A loop delay up to this many periods is absorbed exactly; after "
    "the last entry the plant holds it. Read-only: the layout of control_plan.",
    lo=1, hi=MAX_PLAN_STEPS, read_only=True)
TRIGGER = ParamSpec(
    "trigger", "string", "input",
    "Real time: input (compute on the arrival of each input: the plant's timer sets the "
    "pace) | timer (compute on the controller's own rate_hz timer, on the latest input). "
    "Lockstep always answers each input.", read_only=True, choices=TRIGGERS)
#: The controller's parameters of this module (declared in :mod:`pt_core.nodes`).
PARAMS = (COMPENSATION, PERIODS, SETTLE, PLAN_STEPS, TRIGGER)


def _system(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = a.size
    A = np.zeros((n, n))
    A[np.arange(n - 1), np.arange(1, n)] = 1.0
    A[n - 1, :] += a
    B = np.zeros(n)
    B[-1] = 1.0
    return A, B


def zoh_matrices(a: Sequence[float], h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of x(t + h) = Phi x(t) + Gamma u for the model with u held over h.

    Both from one matrix exponential: exp([[A, B], [0, 0]] h) = [[Phi, Gamma], [0, 1]].
    """
    a = np.asarray(SYSTEM_A.check(list(map(float, a))), dtype=float)
    if not (math.isfinite(h) and h >= 0.0):
        raise ValueError(f"h: must be a finite time >= 0, got {h}")
    A, B = _system(a)
    n = a.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = B
    E = expm(M * h)
    return E[:n, :n], E[:n, n]


class ModelPredictor:
    """Exact zero-order-hold integrator of the model over whole sample periods.

    Parameters
    ----------
    a : sequence of float
        System vector (x_n' = a.x + u), length n (``system.a``).
    dt : float
        Sample period (s), > 0.
    """

    def __init__(self, a: Sequence[float], dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt}")
        self.a = np.asarray(SYSTEM_A.check(list(map(float, a))), dtype=float)
        self.n = self.a.size
        self.dt = float(dt)
        Phi, Gamma = zoh_matrices(self.a, self.dt)
        # plain floats: a few periods of a small state in a 1 kHz loop (numpy costs more)
        self._phi = Phi.tolist()
        self._gamma = Gamma.tolist()

    def predict(self, x: Sequence[float], controls: Sequence[float]) -> list[float]:
        """The state ``len(controls)`` periods after ``x``, control ``controls[i]`` held over
        period i.

        Raises
        ------
        ValueError
            If ``x`` does not have n entries.
        """
        x = [float(v) for v in x]
        if len(x) != self.n:
            raise ValueError(f"x: must have length {self.n} (order n), got {len(x)}")
        for u in controls:
            u = float(u)
            x = [_dot(row, x) + g * u for row, g in zip(self._phi, self._gamma)]
        return x

    def predict_over(self, x: Sequence[float], u: float, h: float) -> np.ndarray:
        """The state a time ``h`` (any h >= 0) after ``x`` with ``u`` held (one expm)."""
        Phi, Gamma = zoh_matrices(self.a, h)
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ValueError(f"x: must have length {self.n} (order n), got {x.size}")
        return Phi @ x + Gamma * float(u)


def _dot(row: Sequence[float], x: Sequence[float]) -> float:
    acc = 0.0
    for r, v in zip(row, x):
        acc += r * v
    return acc


class ApplicationDelay:
    """How many periods after its input's sample time a control will be applied.

    The plant publishes sample k at its timer tick for t_k and, at the next tick, applies the
    latest control it has.  The inputs arrive at monotonic times r_k; the smallest
    ``r_j - t_j`` over the last ``window`` inputs (``base``) marks the wall time of a tick
    plus the fastest delivery.  A control ready at ``ready`` is then ``ready - base - t_k``
    (the age of its input, >= 0) after the tick of t_k and is applied at the first later tick:
    ``m = floor(age / dt) + 1`` periods after t_k, unless ``fixed`` > 0 gives m.

    Parameters
    ----------
    dt : float
        Sample period (s).
    fixed : int
        0: measure; 1..:data:`MAX_PERIODS`: m is this (``latency.periods``).
    window : int
        Inputs over which the base is the minimum.
    """

    def __init__(self, dt: float, fixed: int = 0, window: int = 500) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt}")
        self.dt = float(dt)
        self.fixed = PERIODS.check(fixed)
        self.window = int(window)
        self.reset()

    def reset(self) -> None:
        """Forget every arrival (a new episode, a jump of the sample clock)."""
        self._offsets: deque = deque()   # (t, r - t), increasing t, offsets increasing
        self._n = 0
        self.last_t: Optional[float] = None

    def observe(self, t: float, received: float) -> Optional[str]:
        """Record the input of sample time ``t`` received at monotonic ``received``.

        Returns None when the input may be predicted, else the cause it may not:
        ``"duplicate"`` (the same sample again), ``"out_of_order"`` (earlier than the last),
        ``"clock_jump"`` (not a whole number of periods, at most :data:`MAX_PERIODS`, after
        the last: the estimate starts again),
        ``"not_finite"``.
        """
        if not (math.isfinite(t) and math.isfinite(received)):
            return "not_finite"
        last = self.last_t
        if last is not None:
            if t == last:
                return "duplicate"
            if t < last:
                return "out_of_order"
            steps = (t - last) / self.dt
            if abs(steps - round(steps)) > 0.25 or steps > MAX_PERIODS + 0.5:
                # not a whole number of periods on from the last (a gap of missed samples
                # is one): the plant's clock jumped, the tick phase is measured again
                self.reset()
                self._push(t, received)
                self.last_t = t
                return "clock_jump"
        self._push(t, received)
        self.last_t = t
        return None

    def _push(self, t: float, received: float) -> None:
        off = received - t
        q = self._offsets
        while q and q[-1][1] >= off:   # a monotone deque: the minimum is q[0]
            q.pop()
        q.append((t, off))
        while q[0][0] < t - self.window * self.dt:
            q.popleft()

    @property
    def base(self) -> Optional[float]:
        """min(r_j - t_j) over the window (None before the first input)."""
        return self._offsets[0][1] if self._offsets else None

    def periods(self, t: float, ready: float) -> tuple[Optional[int], Optional[str]]:
        """``(m, None)``: the control from sample ``t`` ready at ``ready`` acts m periods after
        t; ``(None, cause)`` when no prediction is to be made: ``"no_estimate"``,
        ``"negative_delay"`` (a clock anomaly), ``"late"`` (the input is more than
        :data:`MAX_PERIODS` old: an absurd delay).
        """
        if self.fixed:
            return self.fixed, None
        base = self.base
        if base is None:
            return None, "no_estimate"
        age = ready - base - t
        if not math.isfinite(age) or age < -1e-9:
            return None, "negative_delay"
        m = int(max(age, 0.0) / self.dt) + 1
        if m > MAX_PERIODS:
            return None, "late"
        return m, None


class AppliedControls:
    """The controls a plant reports holding (``applied_control``: u over [t, t + dt)).

    In real time the plant applies, from each of its samples on, the newest control it has
    received, and says which with the sample.  Periods it integrated without publishing them
    (a late tick catching up) held the control of its next published sample; a plant that
    takes plans held each such period's own entry, which its reports do not carry (so an
    observer integrates such a gap with the next report's control: docs/realtime.md).  A
    report of an earlier sample than the last one is of a new episode: the old ones are
    forgotten then.

    Parameters
    ----------
    dt : float
        Sample period (s).
    keep : int
        Reports kept (the newest).
    """

    def __init__(self, dt: float, keep: int = 256) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt}")
        self.dt = float(dt)
        self.keep = int(keep)
        self.reset()

    def reset(self) -> None:
        """Forget every report."""
        self._u: dict[int, float] = {}
        self._order: deque = deque()

    @property
    def seen(self) -> bool:
        """Whether there are reports (of this episode)."""
        return bool(self._u)

    def _index(self, t: float) -> int:
        return int(round(t / self.dt))

    def add(self, t: float, u: float) -> None:
        """The plant holds ``u`` from its sample at ``t`` on."""
        k = self._index(t)
        if self._order and k < self._order[-1]:
            self.reset()   # the plant's sample time restarted: a new episode
        if k not in self._u:
            self._order.append(k)
            if len(self._order) > self.keep:
                self._u.pop(self._order.popleft(), None)
        self._u[k] = float(u)

    def at(self, t: float) -> Optional[float]:
        """The control held from the sample at ``t`` on, if reported."""
        return self._u.get(self._index(t))

    def over(self, t0: float, t1: float) -> Optional[list[tuple[float, float, float]]]:
        """``[(start, end, u), ...]``: the controls held over [t0, t1] (sample times), one
        piece per run of equal controls; None when a period is not known yet (no report at
        or after it, up to t1).
        """
        k0, k1 = self._index(t0), self._index(t1)
        dt = self.dt
        pieces: list[list] = []
        nxt: Optional[float] = None   # the report after a gap, for the periods in the gap
        for j in range(k0, k1):
            u = self._u.get(j)
            if u is None:
                if nxt is None:
                    nxt = next((self._u[i] for i in range(j + 1, k1 + 1) if i in self._u), None)
                    if nxt is None:
                        return None
                u = nxt
            else:
                nxt = None
            start = t0 if j == k0 else j * dt
            end = t1 if j == k1 - 1 else (j + 1) * dt
            if pieces and pieces[-1][2] == u:
                pieces[-1][1] = end
            else:
                pieces.append([start, end, u])
        return [tuple(p) for p in pieces]


class Prediction(NamedTuple):
    """What :meth:`LatencyCompensator.predict` gives the law."""

    t: float                 #: the time to evaluate the law at
    x: list                  #: the state there (the input itself without prediction)
    periods: int             #: periods predicted (0: none)
    cause: Optional[str]     #: why not predicted, or None


class LatencyCompensator:
    """The controller's prediction of its input to the time the control will act.

    The horizon m (periods from the input's sample time to the application of the control
    computed from it) is measured, or fixed (``latency.periods``).  Measured: from the
    plant's reports (:meth:`report`), which say from which sample on it applied each
    control this controller sent, an exact delay per control; without reports (a plant that
    does not publish ``applied_control``) estimated from the inputs' arrival times
    (:class:`ApplicationDelay`).  The horizon *changes only after the measurement has said
    the same for ``settle`` consecutive times*: each change moves the time the law is
    evaluated at by whole periods, a jump of the control that near tp, where the gains are
    largest, costs more than the prediction gains; until a first horizon is settled there is
    no prediction.  For the same reason, with the reports every input is predicted with the
    horizon, also one that :class:`ApplicationDelay` would leave out (late, after a gap).
    The state is predicted with the exact model over the m periods, with the control the
    plant held over each: the one it reported for the input's own period, later ones from
    the controls sent (each from the sample the plant reported it from, or else from the
    time it was predicted to act).

    Parameters
    ----------
    a : sequence of float
        System vector (``system.a``).
    dt : float
        Sample period (s).
    fixed : int
        ``latency.periods``: 0 = measure m, else m.
    settle : int
        Consecutive equal measurements before the horizon changes (1: follow every one).

    Attributes
    ----------
    horizon : int or None
        The periods predicted now (None: none settled yet).
    predicted, reported, measured : int
        Predictions made; of them, started from a reported control; delays measured from
        the reports.
    """

    def __init__(self, a: Sequence[float], dt: float, fixed: int = 0,
                 settle: int = SETTLE.default) -> None:
        self.predictor = ModelPredictor(a, dt)
        self.delay = ApplicationDelay(dt, fixed)
        self.applied = AppliedControls(dt)
        self.dt = self.predictor.dt
        self.settle = max(1, int(settle))
        self.reset()

    def reset(self) -> None:
        """A new episode: no arrivals, controls or horizon (the plant's reports of the new
        episode, which may come before its first input, are kept: :class:`AppliedControls`
        forgets the old ones itself).
        """
        self.delay.reset()
        self._sent: deque = deque(maxlen=4 * MAX_PERIODS)   # [acts from, u, input's t]
        self._last_report: Optional[float] = None
        self.horizon: Optional[int] = None
        self._candidate: Optional[int] = None
        self._run = 0
        self.predicted = self.reported = self.measured = 0

    def arrived(self, t: float, received: float) -> Optional[str]:
        """An input of sample time ``t`` arrived at monotonic ``received``
        (:meth:`ApplicationDelay.observe`: None, or why it must not be predicted).
        """
        return self.delay.observe(t, received)

    def report(self, t: float, u: float) -> None:
        """The plant holds ``u`` from its sample at ``t`` on (``applied_control``).  A control
        new since the last report is one this controller sent: its delay is measured.
        """
        self.applied.add(t, u)
        if u == self._last_report:
            return
        self._last_report = u
        for entry in reversed(self._sent):   # the newest control of that value
            if entry[1] == u:
                m = int(round((t - entry[2]) / self.dt))
                if 1 <= m <= MAX_PERIODS:
                    entry[0] = t
                    self.measured += 1
                    self._horizon(m)
                return

    def _horizon(self, m: int) -> Optional[int]:
        """The horizon after the measurement ``m``: it becomes m once m was measured
        ``settle`` times in a row (a fixed m at once); None before.
        """
        if self.delay.fixed:
            self.horizon = m
            return m
        if m == self._candidate:
            self._run += 1
        else:
            self._candidate, self._run = m, 1
        if self._run >= self.settle:
            self.horizon = m
        return self.horizon

    def predict(self, t: float, x: Sequence[float], now: float,
                cause: Optional[str] = None) -> Prediction:
        """The law's time and state for the input ``(t, x)`` evaluated at monotonic ``now``;
        ``cause``: the arrival's (from :meth:`arrived`).
        """
        if self.measured and not self.delay.fixed:
            # the delay from the plant's reports: every input is predicted the same way, also
            # one that came late or after a gap (switching the prediction off for one sample
            # would move the law's time back by the horizon, at the largest gains near tp)
            m, cause = self.horizon, None if self.horizon else "settling"
        else:
            m = None
            if cause is None:
                m, cause = self.delay.periods(t, now)
            if cause is None:
                m = self._horizon(m)
                if m is None:
                    cause = "settling"
        if cause is not None:
            return Prediction(t, list(x), 0, cause)
        dt = self.dt
        first = self.applied.at(t)
        if first is not None:
            self.reported += 1
        controls = [first if first is not None else self._sent_for(t)] + \
            [self._sent_for(t + i * dt) for i in range(1, m)]
        xp = self.predictor.predict(x, controls)
        if not all(map(math.isfinite, xp)):
            return Prediction(t, list(x), 0, "not_finite")
        self.predicted += 1
        return Prediction(t + m * dt, xp, m, None)

    def sent(self, t: float, prediction: Prediction, u: float) -> None:
        """The control ``u`` computed for the input of time ``t`` was published."""
        acts = prediction.t if prediction.periods else t + self.dt
        self._sent.append([acts, float(u), t])

    def _sent_for(self, t: float) -> float:
        """The control held in the period from ``t``: of the controls sent, the one expected
        to act latest at or before ``t``; 0 before the first, as the plant starts with u = 0.
        """
        eps = 1e-9 * self.dt
        best, held = -math.inf, 0.0
        for ts, u, _ in self._sent:
            if best <= ts <= t + eps:   # equal times: the later sent wins, as at the plant
                best, held = ts, u
        return held


def plan_entry(controls: Sequence[float], j: int) -> float:
    """The control a plan gives the sample ``j`` periods after its own: entry j (u_j), the
    first before it and the last after it.
    """
    return controls[min(max(j, 1), len(controls)) - 1]


class ControlPlanner:
    """The controller's plan: the controls of the next ``steps`` samples from one input.

    ``latency.compensation: plan``.  From the input (t_s, x_s) the state is predicted with
    the exact model, x_{j+1} = Phi x_j + Gamma u_j, starting with the control the plant
    reports holding over [t_s, t_{s+1}) (``applied_control``; else the entry of the newest
    plan sent for that sample, else 0), and the law is evaluated at every later sample:
    u_j = law(t_{s+j}, x_{s+j}), j = 1..steps.  A plant that takes plans applies at each
    sample k the entry for k of the newest plan it has (:class:`HeldControl`), so the control
    acting over a period is the law at that period's own sample time and predicted state,
    whatever the loop's delay, up to ``steps`` periods: with an exact model and no
    disturbance, the lockstep loop's control.  Unlike :class:`LatencyCompensator` there is
    no horizon to estimate, so nothing to get wrong when the delay changes.

    Parameters
    ----------
    a : sequence of float
        System vector (``system.a``).
    rate_hz : float
        Sample rate (the sample times are ``k / rate_hz``, as the plant's).
    steps : int
        ``latency.plan_steps``.
    applied : AppliedControls, optional
        The plant's reports, when another reader of them keeps them already (the
        controller's :class:`LatencyCompensator`); else its own, fed by :meth:`report`.

    Attributes
    ----------
    planned, reported : int
        Plans made; of them, started from a reported control.
    """

    def __init__(self, a: Sequence[float], rate_hz: float, steps: int = PLAN_STEPS.default,
                 applied: Optional[AppliedControls] = None) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz: must be a finite rate > 0, got {rate_hz}")
        self.rate = float(rate_hz)
        self.predictor = ModelPredictor(a, 1.0 / self.rate)
        self.applied = AppliedControls(self.predictor.dt) if applied is None else applied
        self.steps = PLAN_STEPS.check(steps)
        self.reset()

    def reset(self) -> None:
        """A new episode: no plans sent (the reports are kept, as by
        :meth:`LatencyCompensator.reset`).
        """
        self._plans: deque = deque(maxlen=4)   # (k of the input, controls for k+1, ...)
        self.planned = self.reported = 0

    def report(self, t: float, u: float) -> None:
        """The plant holds ``u`` from its sample at ``t`` on (``applied_control``)."""
        self.applied.add(t, u)

    def _entry(self, k: int) -> Optional[float]:
        """The newest sent plan's control for sample k, if one covers it."""
        for ks, controls in reversed(self._plans):
            if ks < k:
                return plan_entry(controls, k - ks)
        return None

    def first_control(self, t: float) -> float:
        """The control held over the period from the input's sample ``t``: reported, or the
        newest plan's entry for it, or 0 (the plant starts with u = 0).
        """
        u = self.applied.at(t)
        if u is not None:
            self.reported += 1
            return u
        u = self._entry(int(round(t * self.rate)))
        return 0.0 if u is None else u

    def plan(self, t: float, x: Sequence[float], law: Callable[[float, list], float]
             ) -> list[float]:
        """The controls for the samples after ``t`` (``steps`` of them) from the input
        ``(t, x)``; ``law(t, x)`` gives u (finite: the caller's concern).  Each period after
        the first is predicted with this plan's own entry: with an exact model every plan
        then has the same entry for a sample (a fixed point: the lockstep loop's control),
        whichever of them the plant holds.  Predicting with the entries of earlier plans
        where this one is expected late instead makes the plans disagree, which near tp
        grows (diverged in ``pt_core.realtime_sim``'s heavy timing).

        Raises
        ------
        ValueError
            If ``x`` does not have n entries.
        """
        k = int(round(t * self.rate))
        xj = self.predictor.predict(x, [self.first_control(t)])
        controls = []
        for j in range(1, self.steps + 1):
            u = float(law((k + j) / self.rate, xj))
            controls.append(u)
            if j < self.steps:
                xj = self.predictor.predict(xj, [u])
        self._plans.append((k, controls))
        self.planned += 1
        return controls


class HeldControl(NamedTuple):
    """What a plant holds: the newest single control and the newest plan, each by the sample
    it was computed from.

    A control ``(t, u)`` acts from the plant's next sample on; a plan ``(t, u_1..u_m)``
    (``control_plan``) gives u_j for the sample j periods after t, and its last entry after
    that.  The controller publishes a plan's first entry as a control too, first, so that the
    next sample need not wait for the rest of the plan; the two come on topics with no order
    between them.  So at a sample the plan gives the control when it is from the same sample
    as the control or a later one; when the control is newer, the control gives its own next
    sample, and an older plan that still covers a later sample gives that one (the control is
    the law for its next sample only, the plan's entry the law for that later sample).
    """

    control_source: float = -math.inf   #: sample time the control was computed from
    u: float = 0.0                      #: the control
    plan_source: float = -math.inf      #: sample time the plan was computed from
    plan: tuple = ()                    #: the plan's controls, u_1..u_m
    received: float = 0.0               #: monotonic time the newer of the two arrived

    def with_control(self, source: float, u: float, received: float
                     ) -> Optional["HeldControl"]:
        """The hold with the control ``(source, u)``, or None if it is older than the one held
        (one of the same sample replaces it: the controller's u = 0 when deactivated).
        """
        if source < self.control_source:
            return None
        return self._replace(control_source=source, u=float(u), received=received)

    def with_plan(self, source: float, controls: Sequence[float], received: float
                  ) -> Optional["HeldControl"]:
        """The hold with the plan ``(source, controls)``, or None if it is older than the one
        held (one of the same sample replaces it).
        """
        if source < self.plan_source or not controls:
            return None
        return self._replace(plan_source=source, plan=tuple(map(float, controls)),
                             received=received)

    def at(self, t: float, dt: float) -> float:
        """The control for the period from the sample at ``t``."""
        if self.plan:
            j = int(round((t - self.plan_source) / dt))
            entry = plan_entry(self.plan, j)
            if self.plan_source >= self.control_source:
                return entry
            if j <= len(self.plan) and round((t - self.control_source) / dt) > 1:
                return entry
        return self.u


def held_by_stamp(recent: Sequence[tuple[float, float]], t_prev: float, dt: float,
                  latest: Optional[float]) -> float:
    """Without the plant's report: the control held over [t_prev, t_prev + dt], taken to be
    the newest of ``recent`` ((stamp, u) received) stamped at least one period before
    ``t_prev`` (a control acts from the tick after its sample at the earliest); ``latest``
    (or 0) when none is.
    """
    limit = t_prev - dt * (1.0 - 1e-6)
    best, held = -math.inf, (latest if latest is not None else 0.0)
    for ts, u in recent:
        if best <= ts <= limit:
            best, held = ts, u
    return held


def observe_over(observer, pieces: Sequence[tuple[float, float, float]], t0: float, y0: float,
                 t1: float, y1: float) -> np.ndarray:
    """Advance ``observer`` (:class:`pt_core.observer.PrescribedTimeObserver`) from t0 to t1
    over ``pieces`` [(start, end, u), ...] of held control, the output between y0 (at t0)
    and y1 (at t1) as its ``output_hold`` says; one piece is one ``step`` (the lockstep call).
    """
    xhat = None
    linear = observer.output_hold == "linear"
    span = t1 - t0
    for start, end, u in pieces:
        ya = y0 + (y1 - y0) * ((start - t0) / span) if linear and start != t0 else y0
        yb = y0 + (y1 - y0) * ((end - t0) / span) if linear and end != t1 else y1
        xhat = observer.step(start, end - start, u, ya, yb)
    return observer.xhat if xhat is None else xhat
